//! PGN 64960 passenger counts of each counter type.

use super::*;

#[test]
fn passenger_counts_of_each_type() {
    let _serial = serial();
    let dbc = Dbc::load();
    let mut d = start_with("pc", &[]);
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    d.wait_status(&s, "the CAN socket open", SLOW, |st| counter(st, "can_reconnects") >= 1);
    let mut bus = Bus::open();
    let inputs = case_frames(&dbc, -8.46875, 12.4, None, None);
    let mut seen = Vec::new();
    let passengers = |v: &Value| v["inputs"]["passengers"]["value"].as_f64();
    let mut log = Vec::new();
    // (type, count, occupancy after it; None: ignored, counted unknown).
    for (kind, n, want) in [
        (0u8, 40u8, Some(40.0)),
        (1, 3, Some(43.0)), // on the code before issue 12: 3
        (2, 10, Some(33.0)),
        (7, 99, None),
        (0xFF, 50, None),
        (2, 40, Some(0.0)),
        (0, 31, Some(31.0)),
    ] {
        let unknown0 = counter(&d.status(&s), "passenger_counts_unknown_type");
        bus.send(&pc(kind, n));
        match want {
            Some(w) => {
                let (_, v) = drive(
                    &mut d,
                    &mut bus,
                    &rx,
                    &mut seen,
                    &inputs,
                    &format!("passengers {w}"),
                    |v| v["status"] != "fallback" && passengers(v) == Some(w),
                );
                log.push(format!("type {kind} count {n} → {w}"));
                if kind == 0 && w == 31.0 {
                    assert_eq!(v["passenger_count"]["last_drift"], -31.0, "{}", v["passenger_count"]);
                }
                if w == 0.0 {
                    assert_eq!(v["passenger_count"]["clamped_since_absolute"], 7.0);
                }
            }
            None => {
                let st = d.wait_status(&s, "the unknown type counted", SLOW, |st| {
                    counter(st, "passenger_counts_unknown_type") > unknown0
                });
                let before = st["latest"]["inputs"]["passengers"]["value"].as_f64();
                // The next setpoints keep the count.
                let (_, v) = drive(&mut d, &mut bus, &rx, &mut seen, &inputs, "a setpoint after it", |v| {
                    v["seq"].as_u64() > st["latest"]["seq"].as_u64()
                });
                assert_eq!(passengers(&v), before, "type {kind} must not change the count");
                log.push(format!("type {kind} count {n} ignored"));
            }
        }
    }
    let st = d.status(&s);
    let c = &st["counters"];
    assert_eq!(
        (
            counter(&st, "passenger_counts_on_board"),
            counter(&st, "passenger_counts_boarding"),
            counter(&st, "passenger_counts_exiting"),
            counter(&st, "passenger_counts_unknown_type")
        ),
        (2, 1, 2, 2),
        "{c}"
    );
    report(&format!("passenger counts on {}: {}", iface(), log.join("; ")));
    d.assert_running();
}
