//! The shipped Zenoh configurations of `config/fleet/` against the wire
//! contract (`hvac_setpoint::wire`): the router's access control lets each
//! bus write every key of its own space and the back end read every bus's,
//! and the bus's downsampling thins the contract's setpoint key. A key
//! template changed in the code and not in these files fails here.

use hvac_setpoint::wire::Template;
use serde_json::Value;
use zenoh::key_expr::KeyExpr;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn config(name: &str) -> zenoh::Config {
    let path = format!("{ROOT}/config/fleet/{name}");
    zenoh::Config::from_file(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn json(c: &zenoh::Config, key: &str) -> Value {
    serde_json::from_str(&c.get_json(key).unwrap()).unwrap()
}

/// Whether one of `exprs` includes `key`.
fn covered(exprs: &[String], key: &str) -> bool {
    let k = KeyExpr::try_from(key.to_owned()).unwrap();
    exprs.iter().any(|e| KeyExpr::try_from(e.clone()).unwrap().includes(&k))
}

fn rule_exprs(rules: &Value, id: &str) -> Vec<String> {
    let r = rules
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["id"] == id)
        .unwrap_or_else(|| panic!("no rule {id}"));
    r["key_exprs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_owned())
        .collect()
}

/// Every key a daemon writes for `vehicle`, the advanced publisher's
/// cache and heartbeat under `@adv` included.
fn daemon_keys(vehicle: &str) -> Vec<String> {
    let mut keys: Vec<String> = Template::DAEMON_OUTPUTS.iter().map(|(_, t)| t.key(vehicle)).collect();
    keys.push(format!("{}/@adv/pub/x/y", Template::SETPOINT.key(vehicle)));
    keys
}

#[test]
fn the_routers_access_control_covers_the_contracts_keys() {
    let rules = json(&config("router.json5"), "access_control/rules");
    for vehicle in ["bus-4201", "bus-4202"] {
        let own = rule_exprs(&rules, &format!("{vehicle}-own-keys"));
        for key in daemon_keys(vehicle) {
            assert!(covered(&own, &key), "{vehicle}: {key} is not in {own:?}");
        }
        // And nothing of another bus.
        for key in daemon_keys("bus-9999") {
            assert!(!covered(&own, &key), "{vehicle} may write {key}");
        }
    }
    for id in ["backend-reads", "backend-hears", "buses-hear"] {
        let exprs = rule_exprs(&rules, id);
        for t in [Template::SETPOINT, Template::STATUS, Template::ALIVE] {
            let every_bus = t.all();
            let k = KeyExpr::try_from(every_bus.clone()).unwrap();
            assert!(
                exprs.iter().any(|e| KeyExpr::try_from(e.clone()).unwrap().includes(&k)),
                "{id}: {every_bus} is not in {exprs:?}"
            );
        }
        assert!(covered(&exprs, &daemon_keys("any-bus")[3]), "{id}: the @adv keys");
    }
}

#[test]
fn the_buss_downsampling_thins_the_contracts_setpoint_key() {
    let d = json(&config("bus-client.json5"), "downsampling");
    let key = d[0]["rules"][0]["key_expr"].as_str().unwrap();
    assert_eq!(key, Template::SETPOINT.key("bus-4201"));
}
