//! The cabin's measured temperature and humidity, and the "not reaching
//! its target" reason.

use super::*;

#[test]
fn cabin_feedback_and_the_not_reaching_reason() {
    let _serial = serial();
    let dbc = Dbc::load();
    let mut d = start_with(
        "cabin",
        &[
            edit("feedback.after_s", 3.0),
            edit("feedback.cabin_temperature.tau_s", 0.0),
            edit("feedback.cabin_temperature.stale_after_s", STALE_S),
            edit("feedback.cabin_humidity.stale_after_s", STALE_S),
        ],
    );
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    d.wait_status(&s, "the CAN socket open", SLOW, |st| counter(st, "can_reconnects") >= 1);
    let mut bus = Bus::open();
    let mut seen = Vec::new();
    let inputs = case_frames(&dbc, -8.46875, 12.4, None, Some(12));
    let (_, v) = drive(&mut d, &mut bus, &rx, &mut seen, &inputs, "ok", |v| v["status"] == "ok");
    assert!(
        v["t_cab_measured_c"].is_null() && v["rh_measured_pct"].is_null(),
        "nothing measured yet: {v}"
    );
    assert_eq!(v["rh_table_pct"], 40.0, "config/bus.toml comfort.phi_cab_pct");
    let target = f(&v, &["t_cab_target_c"]);
    // 4 K below the target (on the 0.03125 K grid), RH 45.2 % (113 × 0.4).
    let cold = ((target - 4.0) / 0.03125).round() * 0.03125;
    let mut frames = case_frames(&dbc, -8.46875, 12.4, Some(cold), Some(12));
    let aai = RawFrame::new_extended(0x18FE_8C19, &[0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 113, 0xFF]).unwrap();
    frames.push(aai);
    let by_hand = f64::from(u16::from_le_bytes([frames[0].data[1], frames[0].data[2]])) * 0.03125 - 273.0;
    assert_eq!(by_hand, cold);
    let t0 = unix_now();
    let (_, v) = drive(&mut d, &mut bus, &rx, &mut seen, &frames, "the cabin measured", |v| {
        v["t_cab_measured_c"].as_f64() == Some(cold)
    });
    assert_eq!(
        v["rh_measured_pct"].as_f64().map(|x| (x * 10.0).round() / 10.0),
        Some(45.2),
        "{v}"
    );
    // The cabin more humid than the table's 40 %: both setpoints move by
    // what keeps the PMV (heating here), and the error is against the
    // moved target.
    let shift_k = f(&v, &["humidity_shift", "heating_k"]);
    assert!(shift_k < -0.05 && shift_k > -0.6, "45 % against 40 %: {v}");
    assert!((f(&v, &["t_cab_target_c"]) - (target + shift_k)).abs() < 1e-9, "{v}");
    let target = f(&v, &["t_cab_target_c"]);
    assert!((f(&v, &["t_cab_error_k"]) - (cold - target)).abs() < 1e-9);
    assert_eq!(v["status"], "ok", "not yet longer than after_s: {}", v["reasons"]);
    let (t_deg, v) = drive(
        &mut d,
        &mut bus,
        &rx,
        &mut seen,
        &frames,
        "degraded: not reaching",
        |v| v["status"] == "degraded",
    );
    let reasons = v["reasons"].to_string();
    assert!(
        reasons.contains("below its target") && reasons.contains("not reaching"),
        "{reasons}"
    );
    assert!(f(&v, &["t_cab_off_target_s"]) > 3.0);
    let after_s = t_deg - t0;
    assert!(after_s > 3.0, "degraded after {after_s} s, before after_s = 3 s");
    // Back at the target: ok again.
    let at_target = ((target / 0.03125).round()) * 0.03125;
    let mut frames = case_frames(&dbc, -8.46875, 12.4, Some(at_target), Some(12));
    frames.push(aai);
    let (_, v) = drive(&mut d, &mut bus, &rx, &mut seen, &frames, "ok at the target", |v| {
        v["status"] == "ok"
    });
    assert!(v["t_cab_off_target_s"].is_null() && f(&v, &["t_cab_error_k"]).abs() <= 0.03125);
    report(&format!(
        "cabin: target {target:.4} °C ({shift_k:+.3} K for RH 45.2 %); cabin {cold} °C, RH 45.2 % published as measured; degraded 'not reaching' \
         {after_s:.2} s after the first cold frame (after_s 3 s); ok again at the target"
    ));
    d.assert_running();
}

/// The air sensors (config/bus.dbc's CABIN_AIR): off as shipped, so the
/// frame changes nothing; enabled, the cabin's CO2 and the outdoor
/// humidity are published as measured (the shipped table is the dry
/// cabin's: no `cabin_air` to correct), and absent again once stale.
#[test]
fn the_air_sensors_are_published_when_enabled() {
    let _serial = serial();
    let dbc = Dbc::load();
    let air = dbc.frame("CABIN_AIR", &[("CabinCO2", 1234.0), ("AmbientRelativeHumidity", 62.4)]);
    assert_eq!(air.data[..3], [0xD2, 0x04, 156], "{:?}", air.data);
    let mut d = start_with(
        "air",
        &[
            edit("feedback.cabin_co2.enabled", true),
            edit("feedback.cabin_co2.tau_s", 0.0),
            edit("feedback.cabin_co2.stale_after_s", STALE_S),
            edit("feedback.ambient_humidity.enabled", true),
            edit("feedback.ambient_humidity.tau_s", 0.0),
            edit("feedback.ambient_humidity.stale_after_s", STALE_S),
        ],
    );
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    d.wait_status(&s, "the CAN socket open", SLOW, |st| counter(st, "can_reconnects") >= 1);
    let mut bus = Bus::open();
    let mut seen = Vec::new();
    let inputs = case_frames(&dbc, -8.46875, 12.4, None, Some(12));
    let (_, v) = drive(&mut d, &mut bus, &rx, &mut seen, &inputs, "ok", |v| v["status"] == "ok");
    assert!(
        v.get("co2_measured_ppm").is_none() && v.get("rh_amb_measured_pct").is_none(),
        "nothing measured yet: {v}"
    );
    let mut frames = inputs.clone();
    frames.push(air);
    let (_, v) = drive(&mut d, &mut bus, &rx, &mut seen, &frames, "the air measured", |v| {
        v["co2_measured_ppm"].as_f64() == Some(1234.0)
    });
    assert_eq!(
        v["rh_amb_measured_pct"].as_f64().map(|x| (x * 10.0).round() / 10.0),
        Some(62.4),
        "{v}"
    );
    assert_eq!(v["status"], "ok", "{}", v["reasons"]);
    assert!(v.get("cabin_air").is_none(), "the dry table has no cabin air: {v}");
    // The CABIN_AIR frames stop: stale, absent again, status unchanged.
    let t0 = unix_now();
    let (t_gone, v) = drive(&mut d, &mut bus, &rx, &mut seen, &inputs, "the air stale", |v| {
        v.get("co2_measured_ppm").is_none()
    });
    assert!(v.get("rh_amb_measured_pct").is_none() && v["status"] == "ok", "{v}");
    report(&format!(
        "air sensors: CO2 1234 ppm and outdoor RH 62.4 % published from CABIN_AIR; absent {:.2} s after the last frame \
         (stale_after_s {STALE_S} s)",
        t_gone - t0
    ));
    d.assert_running();
}
