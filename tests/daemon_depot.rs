//! The real daemon binary with depot preconditioning on, Zenoh on
//! loopback only: plugged in and a departure a few minutes ahead, it
//! publishes a plan on `bus/{vehicle}/hvac/precondition` and (the plan
//! starting at once, so close to departure) holds the plan's setpoint;
//! a bad and a past departure are counted and change nothing; unplugged,
//! the table's setpoints resume.

mod common;

use std::time::{Duration, Instant};

use common::{Daemon, ROOT, SLOW, counter, edit, shipped_config, unix_now, zenoh_inputs};
use hvac_setpoint::wire::Template;
use serde_json::Value;
use zenoh::Wait;

const VEHICLE: &str = "depot-bus";

fn config(port: u16) -> String {
    let mut e = zenoh_inputs();
    e.extend([
        edit("output.period_ms", 200),
        edit("output.rate_limit_k_per_min", 1_000_000.0),
        edit("depot.enabled", true),
        edit("depot.depot_file", format!("{ROOT}/config/depot.toml")),
        edit("depot.bus_file", format!("{ROOT}/config/bus.toml")),
    ]);
    for input in ["ambient", "irradiance", "passengers"] {
        e.push(edit(format!("inputs.{input}.tau_s"), 0.0));
    }
    shipped_config(VEHICLE, port, &e)
}

fn json(s: &zenoh::sample::Sample) -> Value {
    serde_json::from_slice(&s.payload().to_bytes()).expect("JSON payload")
}

/// The next sample on `rx` for which `pred` holds, feeding the inputs
/// meanwhile (so they never go stale).
fn wait_for(
    d: &mut Daemon,
    s: &zenoh::Session,
    rx: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    what: &str,
    pred: impl Fn(&Value) -> bool,
) -> Value {
    let t0 = Instant::now();
    loop {
        feed(s);
        if let Ok(Some(sample)) = rx.recv_timeout(Duration::from_millis(200)) {
            let v = json(&sample);
            if pred(&v) {
                return v;
            }
        }
        d.assert_running();
        // (Up to a minute more: a plan starts on the minute.)
        let limit = SLOW + Duration::from_secs(60);
        assert!(
            t0.elapsed() < limit,
            "no message where {what} within {limit:?}\n{}",
            d.log()
        );
    }
}

fn feed(s: &zenoh::Session) {
    for (k, v) in [("ambient", "-5"), ("ghi", "0"), ("passengers", "0"), ("doors", "2")] {
        s.put(format!("bus/{VEHICLE}/in/{k}"), v).wait().unwrap();
    }
}

fn rfc3339(unix_s: f64) -> String {
    chrono::DateTime::from_timestamp(unix_s as i64, 0).unwrap().to_rfc3339()
}

#[test]
fn plugged_in_with_a_departure_ahead_the_daemon_plans_and_holds_the_plan() {
    let mut d = Daemon::spawn("depot", VEHICLE, |_, port| config(port), |_, _| {});
    let s = d.session();
    let plans = s
        .declare_subscriber(Template::PRECONDITION.key(VEHICLE))
        .wait()
        .unwrap();
    let setpoints = s.declare_subscriber(Template::SETPOINT.key(VEHICLE)).wait().unwrap();
    // The table's setpoints first, with the ambient known.
    let normal = wait_for(&mut d, &s, &setpoints, "status ok", |v| {
        v["status"] == "ok" && v["inputs"]["t_amb_c"]["value"] == -5.0
    });
    assert!(normal["precondition"].is_null());

    let departure = (unix_now() + 240.0).floor();
    s.put(Template::PLUGGED_IN.key(VEHICLE), "true").wait().unwrap();
    s.put(Template::DEPARTURE.key(VEHICLE), format!("\"{}\"", rfc3339(departure)))
        .wait()
        .unwrap();
    let t_sent = Instant::now();
    let plan = wait_for(&mut d, &s, &plans, "a plan", |v| !v["setpoint_c"].is_null());
    let took_s = t_sent.elapsed().as_secs_f64();
    assert_eq!(plan["schema"], "hvac-setpoint/precondition/1");
    assert_eq!(plan["vehicle"], VEHICLE);
    assert_eq!(plan["plugged_in"], true);
    assert_eq!(plan["departure_unix_s"], departure);
    assert_eq!(plan["departure_source"], "received");
    assert_eq!(plan["t_amb_c"], -5.0);
    assert_eq!(plan["heating"], true, "a preheat at −5 °C: {plan}");
    let start_min = plan["start_before_departure_min"].as_f64().unwrap();
    assert!((0.0..=4.0).contains(&start_min), "{plan}");
    let setpoint = plan["setpoint_c"].as_f64().unwrap();
    let service = plan["service_heat_c"].as_f64().unwrap();
    assert!(
        setpoint >= service - 1.0 - 1e-9 && setpoint <= service + 6.0 + 1e-9,
        "{plan}"
    );
    assert!(plan["grid_kwh"].as_f64().unwrap() > 0.0, "{plan}");
    assert!(plan["battery_kwh_saved"].as_f64().unwrap().is_finite(), "{plan}");
    assert!(plan["pmv_at_departure"].as_f64().unwrap().is_finite(), "{plan}");
    assert!(plan["in_window"].is_boolean());
    let start = plan["start_unix_s"].as_f64().unwrap();
    assert!((start - (departure - start_min * 60.0)).abs() < 1e-6);
    eprintln!(
        "plan in {took_s:.2} s: start {start_min} min before departure at {setpoint:.2} °C, grid {} kWh, saved {} kWh, PMV {} (in window {})",
        plan["grid_kwh"], plan["battery_kwh_saved"], plan["pmv_at_departure"], plan["in_window"]
    );

    // Before the start the table's setpoints; from the start (the planner
    // starts on the minute, so at most a minute from now) the plan's, the
    // controller's target with it, status unchanged.
    if start > unix_now() + 1.0 {
        assert_eq!(plan["state"], "waiting", "{plan}");
    }
    {
        let held = wait_for(&mut d, &s, &setpoints, "the plan's setpoint", |v| {
            !v["precondition"].is_null()
        });
        assert!(unix_now() >= start - 0.5, "held before its start {start}");
        assert_eq!(held["heating_setpoint_c"].as_f64().unwrap(), setpoint, "{held}");
        assert_eq!(held["t_cab_target_c"].as_f64().unwrap(), setpoint, "{held}");
        assert_eq!(held["mode"], "heating");
        assert_eq!(held["precondition"]["state"], "preconditioning");
        assert_eq!(held["status"], "ok");
        let pre = wait_for(&mut d, &s, &plans, "state preconditioning", |v| {
            v["state"] == "preconditioning"
        });
        assert_eq!(pre["setpoint_c"].as_f64().unwrap(), setpoint);
    }

    // A bad and a past departure: counted, the plan stands.
    for bad in ["\"tomorrow at five\"", "05:10", "{\"t\": 1}"] {
        s.put(Template::DEPARTURE.key(VEHICLE), bad).wait().unwrap();
    }
    s.put(
        Template::DEPARTURE.key(VEHICLE),
        format!("\"{}\"", rfc3339(unix_now() - 600.0)),
    )
    .wait()
    .unwrap();
    s.put(Template::PLUGGED_IN.key(VEHICLE), "maybe").wait().unwrap();
    let st = d.wait_status(&s, "the bad depot samples counted", SLOW, |st| {
        st["counters"]["depot_bad_payload"].as_u64() >= Some(4)
            && st["counters"]["depot_past_departures"].as_u64() >= Some(1)
    });
    assert!(counter(&st, "depot_plans") >= 1);
    assert!(counter(&st, "depot_publishes") >= 1);
    d.assert_running();
    let still = wait_for(&mut d, &s, &setpoints, "a setpoint after the bad samples", |_| true);
    {
        assert_eq!(still["heating_setpoint_c"].as_f64().unwrap(), setpoint, "{still}");
    }

    // Unplugged: the plan goes, the table's setpoints come back.
    s.put(Template::PLUGGED_IN.key(VEHICLE), "false").wait().unwrap();
    let off = wait_for(&mut d, &s, &plans, "state unplugged", |v| v["state"] == "unplugged");
    assert!(off["setpoint_c"].is_null());
    let back = wait_for(&mut d, &s, &setpoints, "the table's setpoint again", |v| {
        v["precondition"].is_null()
    });
    assert_eq!(back["heating_setpoint_c"], normal["heating_setpoint_c"], "{back}");
    d.terminate();
}
