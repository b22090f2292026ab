//! Frames through the DBC → the table's setpoint.

use super::*;

#[test]
fn setpoints_match_the_table() {
    let _serial = serial();
    let dbc = Dbc::load();
    let mut d = start("table");
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    wait_can_open(&mut d, &s);
    let mut bus = Bus::open();

    for (i, (name, case)) in [("winter", WINTER), ("summer", SUMMER)].into_iter().enumerate() {
        if i > 0 {
            // A step this large is implausible for the daemon (ambient
            // max_step_per_s = 5 K/s) unless the inputs were stale in
            // between, as after a long stop: let them go stale first.
            std::thread::sleep(Duration::from_secs_f64(STALE_S + 0.5));
        }
        let t0 = Instant::now();
        let got = drive(&mut d, &mut bus, &rx, &dbc, &case);
        let first_ok_s = t0.elapsed().as_secs_f64();
        let want = dbc.inputs(&case);
        let q = table_query(&want);
        let mut worst = 0.0f64;
        for k in [
            "heating_setpoint_c",
            "cooling_setpoint_c",
            "t_cab_c",
            "p_tot_w",
            "pmv",
            "ppd",
        ] {
            let (a, b) = (f(&got, &[k]), f(&q, &[k]));
            assert!((a - b).abs() <= 1e-9, "{name}: {k}: daemon {a} vs table query {b}");
            worst = worst.max((a - b).abs());
        }
        assert_eq!(got["status"], "ok", "{name}: {got}");
        assert_eq!(got["mode"], q["mode"], "{name}: mode");
        assert_eq!(got["rh_on"], q["rh_on"], "{name}: radiant panels");
        assert_eq!(got["table"]["identity"], q["table_identity"]);
        report(&format!(
            "table: {name} (T∞ {} °C, GHI {:.1} W/m², {} passengers, doors closed): heat < {:.4} °C, cool > {:.4} °C, \
             {}, P_tot {:.0} W; daemon vs table query max |Δ| {worst:.1e} (first ok setpoint {first_ok_s:.2} s after the first frames)",
            want[0],
            want[1],
            want[2],
            f(&got, &["heating_setpoint_c"]),
            f(&got, &["cooling_setpoint_c"]),
            got["mode"].as_str().unwrap_or("-"),
            f(&got, &["p_tot_w"]),
        ));
    }
    assert_eq!(table_query(&dbc.inputs(&WINTER))["mode"], "heating");
    assert_eq!(table_query(&dbc.inputs(&SUMMER))["mode"], "cooling");
    d.assert_running();
}
