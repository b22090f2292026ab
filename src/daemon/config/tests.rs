//! Tests of the daemon config (`mod.rs`, `inputs.rs`, `interfaces.rs`): the
//! shipped file, errors naming the key, defaults, restart-only keys.

use super::*;
use crate::testing::Edit;

const BUNDLED: &str = include_str!("../../../config/daemon.toml");

/// The bundled file with `from` replaced by `to`; fails if `from` is
/// not in it (a test must never silently test the unedited file).
fn edited(from: &str, to: &str) -> String {
    edit_bundled(&[(from, to)])
}

fn parse(text: &str) -> DaemonConfig {
    DaemonConfig::from_toml_str(text, Path::new("daemon.toml")).unwrap()
}

#[test]
fn reload_sees_which_keys_need_a_restart() {
    let old = parse(BUNDLED);
    assert!(old.restart_only_changes(&old.clone()).is_empty());
    // Live keys: no restart needed.
    let live = parse(
        &edited("often …\nperiod_ms = 1000", "often …\nperiod_ms = 250").edit("grace_s = 300.0", "grace_s = 5.0"),
    );
    assert!(old.restart_only_changes(&live).is_empty());
    // Restart-only keys are named.
    let new = parse(
        &edited("vehicle = \"bus-4201\"", "vehicle = \"bus-9\"")
            .edit("listen = [\"tcp/127.0.0.1:7447\"]", "listen = [\"tcp/127.0.0.1:7448\"]"),
    );
    assert_eq!(old.restart_only_changes(&new), ["vehicle", "zenoh.listen"]);
    let new = parse(&edited("interface = \"vcan0\"", "interface = \"can0\""));
    assert_eq!(old.restart_only_changes(&new), ["can.interface"]);
    // The bus interfaces (issue 12): CM1 and the CAN signals and limits
    // of the passenger count and the cabin feedback are live …
    let live = parse(
        &edited(
            "enabled = false\nmessage = \"CM1\"",
            "enabled = true\nmessage = \"CM1\"",
        )
        .edit("period_ms = 1000\n# J1939", "period_ms = 100\n# J1939")
        .edit("destination_address = 0x19", "destination_address = 0x1A")
        .edit("type_signal = \"PassengerCountType\"", "type_signal = \"\"")
        .edit("max_drift = 10.0", "max_drift = 4.0")
        .edit("margin_k = 2.0", "margin_k = 1.0")
        .edit("signal = \"RelativeHumidity\"", "signal = \"Other\""),
    );
    assert!(live.output.cm1.enabled && live.output.cm1.period_ms == 100);
    assert_eq!(live.output.cm1.destination_address, 0x1A);
    assert!(
        old.restart_only_changes(&live).is_empty(),
        "{:?}",
        old.restart_only_changes(&live)
    );
    // … their Zenoh subscriptions are not.
    let new = parse(
        &edited("door_counts = \"increments\"", "door_counts = \"totals\"")
            .edit("door/*\"", "doors/*\"")
            .edit(
                "source = \"can\"\nmessage = \"AAI\"",
                "source = \"zenoh\"\nkey = \"bus/{vehicle}/cabin/rh\"\nmessage = \"AAI\"",
            ),
    );
    assert_eq!(
        old.restart_only_changes(&new),
        [
            "passenger_count.door_counts_key",
            "passenger_count.door_counts",
            "feedback.cabin_humidity.source"
        ]
    );
}

#[test]
fn the_bus_interface_sections_default_to_their_shipped_values() {
    // An older daemon.toml, without the sections of issue 12, loads
    // with the values the shipped file sets.
    let shipped = parse(BUNDLED);
    let cut = |text: &str, from: &str, to: &str| {
        let (a, b) = (text.find(from).unwrap(), text.find(to).unwrap());
        format!("{}{}", &text[..a], &text[b..])
    };
    let old_style = cut(BUNDLED, "\n[output.cm1]\n", "\n[fallback]\n");
    let old_style = &old_style[..old_style.find("\n[passenger_count]\n").unwrap()];
    assert!(!old_style.contains("cm1") && !old_style.contains("[feedback"));
    let old = parse(old_style);
    assert_eq!(old.output.cm1, shipped.output.cm1);
    assert_eq!(old.passenger_count, shipped.passenger_count);
    assert_eq!(old.feedback, shipped.feedback);
    // Without [j1939] (cut with [output.cm1]) the NAME, range and policy
    // are the shipped ones, and so is the address the daemon claims.
    assert_eq!(old.j1939_address(), shipped.j1939_address());
    let mut old = old;
    old.j1939.address = shipped.j1939.address;
    assert_eq!(old, shipped);
    // And the new keys are checked, naming the key.
    for (from, to, key) in [
        (
            "period_ms = 1000\n# J1939",
            "period_ms = 0\n# J1939",
            "output.cm1.period_ms",
        ),
        ("address = 0x27", "address = 0xFE", "j1939.address"),
        (
            "address_range = [0x80, 0xF7]",
            "address_range = [0xF7, 0x80]",
            "j1939.address_range",
        ),
        (
            "\nvehicle_system = 0",
            "\nvehicle_system = 200",
            "j1939.name.vehicle_system",
        ),
        ("cm1_yield_s = 5.0", "cm1_yield_s = -1.0", "j1939.cm1_yield_s"),
        ("cm1_policy = \"yield\"", "cm1_policy = \"maybe\"", "cm1_policy"),
        (
            "destination_address = 0x19",
            "destination_address = 0x19\nsource_address = 0x30",
            "output.cm1.source_address",
        ),
        ("max_drift = 10.0", "max_drift = -1.0", "passenger_count.max_drift"),
        ("\nafter_s = 900.0", "\nafter_s = nan", "feedback.after_s"),
        (
            "door_counts = \"increments\"",
            "door_counts = \"sometimes\"",
            "door_counts",
        ),
    ] {
        let e = DaemonConfig::from_toml_str(&edited(from, to), Path::new("d.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && e.contains("d.toml"), "{key}: {e}");
    }
}

#[test]
fn the_j1939_node_takes_the_older_cm1_address_and_is_restart_only() {
    let shipped = parse(BUNDLED);
    assert_eq!(shipped.j1939_address(), 0x27);
    assert_eq!(shipped.j1939.name.name().0, 0x9000_1508_0000_0000);
    assert_eq!(shipped.j1939.cm1_policy, crate::daemon::config::Cm1Policy::Yield);
    // A file from before [j1939] that set output.cm1.source_address.
    let older = parse(&edited("address = 0x27\n", "").edit(
        "destination_address = 0x19",
        "destination_address = 0x19\nsource_address = 0x30",
    ));
    assert_eq!(older.j1939_address(), 0x30);
    assert_eq!(shipped.restart_only_changes(&older), ["j1939"]);
    let moved = parse(&edited("cm1_policy = \"yield\"", "cm1_policy = \"warn\""));
    assert_eq!(shipped.restart_only_changes(&moved), ["j1939"]);
}

#[test]
fn zenoh_limits_are_required_positive_and_default_when_absent() {
    let c = parse(BUNDLED);
    assert_eq!(
        (c.zenoh.accept_timeout_ms, c.zenoh.accept_pending, c.zenoh.max_sessions),
        (2000, 16, 32)
    );
    let e = DaemonConfig::from_toml_str(
        &edited("accept_pending = 16", "accept_pending = 0"),
        Path::new("d.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("zenoh.accept_pending"), "{e}");
    let old_style = edited("accept_pending = 16\n", "");
    assert_eq!(parse(&old_style).zenoh.accept_pending, 16);
}

#[test]
fn bundled_config_loads() {
    let c = DaemonConfig::from_toml_str(BUNDLED, Path::new("daemon.toml")).unwrap();
    assert_eq!(c.key(&c.output.key), "bus/bus-4201/hvac/setpoint");
    assert_eq!(c.fallback.setpoints(Some(-30.0)), (18.0, 26.0));
    assert_eq!(c.fallback.setpoints(Some(7.5)), (19.5, 26.0));
    assert_eq!(c.fallback.setpoints(None), (19.0, 26.0));
}

#[test]
fn errors_name_the_key_and_file() {
    let bad = edited("stale_after_s = 10.0\nmin = -40.0", "stale_after_s = -1.0\nmin = -40.0");
    let e = DaemonConfig::from_toml_str(&bad, Path::new("x/daemon.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("inputs.ambient.stale_after_s") && e.contains("x/daemon.toml"),
        "{e}"
    );
    let bad = edited("often …\nperiod_ms = 1000", "often …\nperiod_ms = 1000\nperiod = 3");
    let e = DaemonConfig::from_toml_str(&bad, Path::new("daemon.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("period"), "{e}");
}

fn refused(text: &str) -> String {
    DaemonConfig::from_toml_str(text, Path::new("daemon.toml"))
        .unwrap_err()
        .to_string()
}

#[test]
fn the_output_keys_are_the_wire_contracts_or_refused() {
    let c = parse(BUNDLED);
    for (name, configured, t) in c.output.contract_keys() {
        assert_eq!(configured, t.as_str(), "{name}");
    }
    // Left out: the contract's.
    let none = parse(
        &edited("key = \"bus/{vehicle}/hvac/setpoint\"\n", "")
            .edit("status_key = \"bus/{vehicle}/hvac/status\"\n", "")
            .edit("liveliness_key = \"bus/{vehicle}/hvac/alive\"\n", ""),
    );
    assert_eq!(none.output, c.output);
    // Anything the fleet would not read is refused, naming the key.
    for (from, to, name) in [
        (
            "key = \"bus/{vehicle}/hvac/setpoint\"",
            "key = \"fleet/{vehicle}/setpoint\"",
            "output.key",
        ),
        (
            "status_key = \"bus/{vehicle}/hvac/status\"",
            "status_key = \"bus/{vehicle}/status\"",
            "output.status_key",
        ),
        (
            "liveliness_key = \"bus/{vehicle}/hvac/alive\"",
            "liveliness_key = \"bus/x/hvac/alive\"",
            "output.liveliness_key",
        ),
    ] {
        let e = refused(&edited(from, to));
        assert!(
            e.contains("daemon.toml") && e.contains(name) && e.contains("bus/{vehicle}/hvac/"),
            "{e}"
        );
    }
}

#[test]
fn vehicle_ids_the_fleet_cannot_carry_are_refused_at_load() {
    for bad in ["@42", "bus\\\\", "a/b", "", "tab\\there"] {
        let e = refused(&edited("vehicle = \"bus-4201\"", &format!("vehicle = \"{bad}\"")));
        assert!(e.contains("daemon.toml") && e.contains("vehicle ="), "{bad}: {e}");
    }
}

#[test]
fn the_depot_section_defaults_to_its_shipped_values_and_names_bad_keys() {
    let shipped = parse(BUNDLED);
    assert_eq!(shipped.depot, DepotDaemonConfig::default());
    assert!(!shipped.depot.enabled);
    let without = &BUNDLED[..BUNDLED.find("\n# Depot preconditioning").unwrap()];
    assert_eq!(parse(without).depot, shipped.depot);
    let on = parse(&edited("timetable = []", "timetable = [\"05:10\", \"13:40\"]"));
    assert_eq!(on.depot.timetable_times().len(), 2);
    for (from, to, key) in [
        ("timetable = []", "timetable = [\"5h10\"]", "depot.timetable"),
        ("timetable = []", "timetable = [\"25:00\"]", "depot.timetable"),
        ("replan_every_s = 300.0", "replan_every_s = 0.0", "depot.replan_every_s"),
        ("replan_every_s = 300.0", "replan_every_s = nan", "depot.replan_every_s"),
        ("replan_every_s = 300.0", "replan_every_s = 300.0\nreplan = 1", "replan"),
        ("values = [1.0]", "values = [1.0]\nvalue = 1", "value"),
        (
            "departure_key = \"bus/{vehicle}/hvac/departure\"",
            "departure_key = \"bus/*/hvac/departure\"",
            "depot.departure_key",
        ),
        (
            "key = \"bus/{vehicle}/hvac/plugged_in\"",
            "key = \"\"",
            "depot.plugged_in.key",
        ),
        (
            "source = \"zenoh\"\nkey = \"bus/{vehicle}/hvac/plugged_in\"",
            "source = \"j1939\"\nkey = \"x\"",
            "source",
        ),
    ] {
        let e = DaemonConfig::from_toml_str(&edited(from, to), Path::new("d.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && e.contains("d.toml"), "{key}: {e}");
    }
    // A CAN plugged-in signal needs the DBC's message and signal.
    let e = refused(&edit_bundled(&[
        ("enabled = false\n# The planner", "enabled = true\n# The planner"),
        (
            "source = \"zenoh\"\nkey = \"bus/{vehicle}/hvac/plugged_in\"",
            "source = \"can\"\nkey = \"\"",
        ),
    ]));
    assert!(e.contains("depot.plugged_in.source") && e.contains("DBC"), "{e}");
    // The subscriptions need a restart; the timetable does not.
    let a = parse(BUNDLED);
    let b = parse(&edited("timetable = []", "timetable = [\"05:10\"]"));
    assert!(a.restart_only_changes(&b).is_empty());
    let c = parse(&edited(
        "departure_key = \"bus/{vehicle}/hvac/departure\"",
        "departure_key = \"depot/{vehicle}/departure\"",
    ));
    assert_eq!(a.restart_only_changes(&c), ["depot.departure_key"]);
}

#[test]
fn plausibility_keys_are_optional_checked_and_name_their_key() {
    // Without them (a file from before they existed): the band derived
    // from [min, max], stuck-at off, no preferred source.
    let mut old = BUNDLED.to_string();
    for line in BUNDLED.lines() {
        if line.starts_with("plausible = ") || line.starts_with("stuck_after_s = ") {
            old = old.replace(&format!("{line}\n"), "");
        }
    }
    assert!(!old.contains("\nplausible =") && !old.contains("\nstuck_after_s ="));
    let c = parse(&old);
    let a = c.inputs.ambient.scalar_spec();
    assert_eq!(
        (a.plausible_min, a.plausible_max, a.stuck_after_s),
        (-140.0, 160.0, 0.0)
    );
    let cab = c.feedback.cabin_temperature.scalar_spec();
    assert_eq!((cab.plausible_min, cab.plausible_max), (-150.0, 180.0));
    // Shipped: the bands of config/daemon.toml.
    let s = parse(BUNDLED);
    let a = s.inputs.ambient.scalar_spec();
    assert_eq!(
        (a.plausible_min, a.plausible_max, a.stuck_after_s),
        (-50.0, 60.0, 7200.0)
    );
    assert_eq!(s.inputs.passengers.plausible, Some([0.0, 160.0]));
    assert_eq!(s.feedback.cabin_temperature.plausible, Some([-40.0, 70.0]));
    for (from, to, key) in [
        (
            "plausible = [-50.0, 60.0]",
            "plausible = [60.0, -50.0]",
            "inputs.ambient.plausible",
        ),
        (
            "plausible = [-40.0, 70.0]",
            "plausible = [nan, 70.0]",
            "feedback.cabin_temperature.plausible",
        ),
        (
            "(off) for it.\nstuck_after_s = 7200.0",
            "(off) for it.\nstuck_after_s = -1.0",
            "inputs.ambient.stuck_after_s",
        ),
        (
            "plausible = [0.0, 1500.0]",
            "plausible = [0.0, 1500.0]\nplausibel = 3",
            "plausibel",
        ),
    ] {
        let e = DaemonConfig::from_toml_str(&edited(from, to), Path::new("d.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && e.contains("d.toml"), "{key}: {e}");
    }
}
