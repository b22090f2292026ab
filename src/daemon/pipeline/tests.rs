//! Tests of the pipeline (`mod.rs`): publish contract, rate limit,
//! status, and the passenger counts and cabin feedback it takes.

use super::*;
use std::path::Path;

/// The bundled config with edits (each must match: see `edit_bundled`).
fn pipeline(edits: &[(&str, &str)]) -> Pipeline {
    let text = crate::daemon::config::edit_bundled(edits);
    let cfg = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml")).unwrap();
    let table = Table::load(concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table")).unwrap();
    Pipeline::new(Arc::new(cfg), Arc::new(table), Arc::new(Counters::default()), 0.0).unwrap()
}

fn feed(p: &mut Pipeline, t: f64, ambient: f64) {
    p.on_reading(t, InputId::Ambient, Reading::Value(ambient));
    p.on_reading(t, InputId::IrradianceMax, Reading::Value(100.0));
    p.on_reading(t, InputId::Irradiance, Reading::Value(0.0));
    p.on_reading(t, InputId::Passengers(PassengerCount::OnBoard), Reading::Value(30.0));
    p.on_reading(t, InputId::Doors, Reading::Value(2.0));
}

#[test]
fn setpoint_changes_are_rate_limited() {
    // 2 K/min, no filter: start in the cold, then jump to summer.
    let mut p = pipeline(&[
        ("tau_s = 60.0", "tau_s = 0.0"),
        ("max_step_per_s = 5.0", "max_step_per_s = 1000.0"),
    ]);
    feed(&mut p, 0.0, -10.0);
    let first = p.poll(0.0, 0.0).unwrap();
    assert_eq!(first.status, Status::Ok);
    let h0 = first.heating_setpoint_c;
    let mut last = h0;
    let mut t_last = 0.0;
    for i in 1..=120 {
        let t = i as f64 * 0.5;
        feed(&mut p, t, 30.0);
        if let Some(m) = p.poll(t, t) {
            // Never faster than 2 K/min between consecutive messages.
            assert!((m.heating_setpoint_c - last).abs() <= 2.0 / 60.0 * 1.0 + 1e-9 || i == 1);
            last = m.heating_setpoint_c;
            t_last = t;
        }
    }
    // By its last message it has moved 2 K/min towards summer's (or
    // reached it).
    let mut free = pipeline(&[
        ("tau_s = 60.0", "tau_s = 0.0"),
        ("rate_limit_k_per_min = 2.0", "rate_limit_k_per_min = 1e9"),
    ]);
    feed(&mut free, 0.0, 30.0);
    let target = free.poll(0.0, 0.0).unwrap().heating_setpoint_c;
    let step = 2.0 / 60.0 * t_last;
    let expected = h0 + (target - h0).clamp(-step, step);
    assert!(
        (target - h0).abs() > 0.1,
        "the jump must move the setpoint ({h0} → {target})"
    );
    assert!(
        (last - expected).abs() < 1e-6,
        "{h0} → {last}, expected {expected} (target {target})"
    );
}

#[test]
fn the_first_good_setpoint_is_not_ramped_from_the_start_up_fallback() {
    let mut p = pipeline(&[
        ("tau_s = 60.0", "tau_s = 0.0"),
        ("max_step_per_s = 5.0", "max_step_per_s = 1000.0"),
    ]);
    let fallback = p.poll(0.0, 0.0).unwrap();
    assert_eq!(fallback.status, Status::Fallback, "no input yet");
    feed(&mut p, 0.8, -10.0);
    let first = p.poll(0.8, 0.8).unwrap();
    assert_eq!(first.status, Status::Ok);
    let mut free = pipeline(&[
        ("tau_s = 60.0", "tau_s = 0.0"),
        ("rate_limit_k_per_min = 2.0", "rate_limit_k_per_min = 1e9"),
    ]);
    feed(&mut free, 0.0, -10.0);
    let target = free.poll(0.0, 0.0).unwrap();
    assert!(
        (fallback.heating_setpoint_c - target.heating_setpoint_c).abs() > 0.1,
        "the step must be large enough to be rate-limited otherwise"
    );
    assert_eq!(first.heating_setpoint_c, target.heating_setpoint_c);
    assert_eq!(first.cooling_setpoint_c, target.cooling_setpoint_c);
    // From then on the limit holds (2 K/min): a jump to summer 1.2 s
    // later moves the setpoint by 0.04 K at most.
    feed(&mut p, 2.0, 30.0);
    let moved = p.poll(2.0, 2.0).unwrap();
    let step = (moved.heating_setpoint_c - first.heating_setpoint_c).abs();
    assert!(step > 0.0 && step <= 2.0 / 60.0 * 1.2 + 1e-9, "moved {step} K");
}

#[test]
fn publishes_on_period_and_on_change_only() {
    let mut p = pipeline(&[("tau_s = 60.0", "tau_s = 0.0")]);
    feed(&mut p, 0.0, -10.0);
    assert!(p.poll(0.0, 0.0).is_some());
    // Same inputs 0.3 s later: nothing new, period 1 s not elapsed.
    feed(&mut p, 0.3, -10.0);
    assert!(p.poll(0.3, 0.3).is_none());
    feed(&mut p, 1.0, -10.0);
    assert!(p.poll(1.0, 1.0).is_some());
}

#[test]
fn missing_signals_are_counted_not_used() {
    let mut p = pipeline(&[]);
    p.on_reading(0.0, InputId::Ambient, Reading::Missing);
    assert_eq!(p.counters.snapshot().signals_not_available, 1);
    let m = p.poll(0.0, 0.0).unwrap();
    assert_eq!(m.status, Status::Fallback);
    assert_eq!((m.heating_setpoint_c, m.cooling_setpoint_c), (19.0, 26.0));
}

#[test]
fn the_period_restarts_at_every_message() {
    // An on-change message at 0.5 s: the next periodic one is due 1 s
    // later (1.5 s), not at the old tick (2 s).
    let mut p = pipeline(&[
        ("tau_s = 60.0", "tau_s = 0.0"),
        ("max_step_per_s = 5.0", "max_step_per_s = 1000.0"),
    ]);
    feed(&mut p, 0.0, -10.0);
    assert!(p.poll(0.0, 0.0).is_some());
    assert_eq!(p.next_due_s(), 1.0);
    feed(&mut p, 0.5, 20.0);
    assert!(p.poll(0.5, 0.5).is_some(), "a large change goes out at once");
    assert_eq!(p.next_due_s(), 1.5);
    assert!(p.poll(1.2, 1.2).is_none());
    assert!(p.poll(1.5, 1.5).is_some());
}

#[test]
fn a_rejected_step_of_a_required_input_is_a_reason() {
    let mut p = pipeline(&[("tau_s = 60.0", "tau_s = 0.0")]);
    feed(&mut p, 0.0, -10.0);
    assert_eq!(p.poll(0.0, 0.0).unwrap().status, Status::Ok);
    // 30 K in a second: implausible (max_step_per_s = 5).
    p.on_reading(1.0, InputId::Ambient, Reading::Value(20.0));
    assert_eq!(p.counters.snapshot().samples_rejected, 1);
    feed(&mut p, 1.0, -10.0);
    let m = p.poll(1.0, 1.0).unwrap();
    assert_eq!(m.status, Status::Degraded, "{m:?}");
    assert!(
        m.reasons.iter().any(|r| r.contains("ambient: implausible")),
        "{:?}",
        m.reasons
    );
    assert!(m.inputs.t_amb_c.rejected_recently);
    assert_eq!(m.inputs.t_amb_c.value, Some(-10.0));
    // Once the rejection is older than stale_after_s (10 s): ok again.
    for t in 2..=12 {
        feed(&mut p, t as f64, -10.0);
    }
    let m = p.poll(12.0, 12.0).unwrap();
    assert_eq!(m.status, Status::Ok, "{:?}", m.reasons);
}

#[test]
fn an_absurd_value_after_staleness_is_rejected_not_clamped() {
    let mut p = pipeline(&[]);
    feed(&mut p, 0.0, -10.0);
    p.poll(0.0, 0.0);
    // 100 s later (stale after 10 s), 1e308 °C.
    p.on_reading(100.0, InputId::Ambient, Reading::Value(1e308));
    let m = p.poll(100.0, 100.0).unwrap();
    assert_eq!(m.inputs.t_amb_c.value, None, "stale: no value, {m:?}");
    assert_eq!(m.status, Status::Degraded);
    assert!(
        m.reasons.iter().any(|r| r.contains("ambient: implausible")),
        "{:?}",
        m.reasons
    );
    assert_eq!(p.counters.snapshot().samples_clamped, 0);
    assert!(
        m.reasons
            .iter()
            .any(|r| r.starts_with("inputs.ambient: implausible sample 1e308 outside")),
        "{:?}",
        m.reasons
    );
}

#[test]
fn optional_inputs_on_their_default_degrade_with_a_reason() {
    // The README's "Status" section: an optional input on its default
    // is `degraded`, with the reason naming it.
    let mut p = pipeline(&[]);
    p.on_reading(0.0, InputId::Ambient, Reading::Value(5.0));
    let m = p.poll(0.0, 0.0).unwrap();
    assert_eq!(m.status, Status::Degraded);
    assert!(
        m.reasons.iter().any(|r| r == "passengers stale: default 30 used"),
        "{:?}",
        m.reasons
    );
    assert!(m.inputs.passengers.defaulted && m.inputs.passengers.value == Some(30.0));
    assert!(m.t_cab_c.is_some(), "the table's setpoint, not the fallback");
}

fn latest_passengers(p: &mut Pipeline, t: f64) -> (Option<f64>, SetpointMessage) {
    let m = p.stopping(t, t);
    (m.inputs.passengers.value, m)
}

#[test]
fn boardings_are_integrated_not_taken_as_the_occupancy() {
    let mut p = pipeline(&[("tau_s = 60.0", "tau_s = 0.0")]);
    let count = |p: &mut Pipeline, t: f64, kind: PassengerCount, n: f64| {
        p.on_reading(t, InputId::Ambient, Reading::Value(-5.0));
        p.on_reading(t, InputId::Passengers(kind), Reading::Value(n));
    };
    count(&mut p, 0.0, PassengerCount::OnBoard, 40.0);
    assert_eq!(latest_passengers(&mut p, 0.0).0, Some(40.0));
    count(&mut p, 0.05, PassengerCount::Boarded, 25.0);
    count(&mut p, 0.06, PassengerCount::Boarded, 25.0);
    // 50 boarded within 0.1 s: more than max_step_per_s (200/s) allows for
    // a count on board, but a stop's boardings are no jump of a sensor.
    assert_eq!(latest_passengers(&mut p, 0.1).0, Some(90.0));
    count(&mut p, 0.2, PassengerCount::Exited, 100.0);
    let (v, m) = latest_passengers(&mut p, 0.2);
    assert_eq!(v, Some(0.0));
    assert_eq!(m.passenger_count.clamped_since_absolute, 10.0);
    let c = p.counters.snapshot();
    assert_eq!(
        (
            c.passenger_counts_on_board,
            c.passenger_counts_boarding,
            c.passenger_counts_exiting
        ),
        (1, 2, 1)
    );
}

#[test]
fn a_drifted_count_is_a_reason_and_an_absolute_count_clears_it() {
    let mut p = pipeline(&[("tau_s = 60.0", "tau_s = 0.0"), ("max_drift = 10.0", "max_drift = 0.5")]);
    feed(&mut p, 0.0, -5.0);
    assert_eq!(p.poll(0.0, 0.0).unwrap().status, Status::Ok);
    // 26 movements × 0.02 = 0.52 > 0.5.
    for i in 0..13 {
        let t = 1.0 + f64::from(i);
        p.on_reading(t, InputId::Passengers(PassengerCount::Boarded), Reading::Value(1.0));
        p.on_reading(t, InputId::Passengers(PassengerCount::Exited), Reading::Value(1.0));
        p.on_reading(t, InputId::Ambient, Reading::Value(-5.0));
        p.on_reading(t, InputId::Doors, Reading::Value(2.0));
    }
    let m = p.poll(14.0, 14.0).unwrap();
    assert_eq!(m.status, Status::Degraded, "{:?}", m.reasons);
    assert!(
        m.reasons.iter().any(|r| r.contains("may have drifted by up to 0.5")),
        "{:?}",
        m.reasons
    );
    feed(&mut p, 15.0, -5.0);
    let m = p.poll(15.0, 15.0).unwrap();
    assert_eq!(m.status, Status::Ok, "{:?}", m.reasons);
    assert_eq!(m.passenger_count.last_drift, Some(0.0));
}

#[test]
fn the_target_and_the_cabin_feedback_are_in_each_message() {
    let mut p = pipeline(&[
        ("tau_s = 60.0", "tau_s = 0.0"),
        (
            "tau_s = 30.0\nstale_after_s = 10.0",
            "tau_s = 0.0\nstale_after_s = 10.0",
        ),
        ("\nafter_s = 900.0", "\nafter_s = 5.0"),
    ]);
    feed(&mut p, 0.0, -10.0);
    let m = p.poll(0.0, 0.0).unwrap();
    assert_eq!(m.mode, Some(crate::solver::Mode::Heating));
    assert_eq!(m.t_cab_target_c, m.heating_setpoint_c, "heating: the heating setpoint");
    assert_eq!(
        (m.t_cab_measured_c, m.rh_measured_pct, m.t_cab_error_k),
        (None, None, None)
    );
    assert_eq!(m.rh_table_pct, Some(40.0));
    let cold = m.t_cab_target_c - 3.0;
    let mut last = m;
    for t in 1..=7 {
        let t = f64::from(t);
        feed(&mut p, t, -10.0);
        p.on_reading(t, InputId::CabTemperature, Reading::Value(cold));
        p.on_reading(t, InputId::CabHumidity, Reading::Value(35.0));
        last = p.stopping(t, t);
        if t <= 6.0 {
            assert!(
                last.reasons.iter().all(|r| !r.contains("not reaching")),
                "t {t}: {:?}",
                last.reasons
            );
        }
    }
    assert_eq!(last.t_cab_measured_c, Some(cold));
    assert_eq!(last.rh_measured_pct, Some(35.0));
    // The drier cabin (35 % against the table's 40 %) raised the target by
    // the humidity's shift; the error is against the raised target.
    let shift = last
        .humidity_shift
        .expect("a fresh humidity reading moves the setpoints");
    assert!(shift.heating_k > 0.0, "{shift:?}");
    assert!((last.t_cab_error_k.unwrap() - (cold - last.t_cab_target_c)).abs() < 1e-9);
    assert!(
        (last.t_cab_error_k.unwrap() + 3.0 + shift.heating_k).abs() < 1e-6,
        "{last:?}"
    );
    assert_eq!(last.t_cab_off_target_s, Some(6.0));
    assert!(
        last.reasons.iter().any(|r| r.contains("not reaching")),
        "{:?}",
        last.reasons
    );
    // In the fallback (no ambient): the middle of the fallback band.
    let mut f = pipeline(&[]);
    let m = f.poll(0.0, 0.0).unwrap();
    assert_eq!((m.status, m.t_cab_target_c), (Status::Fallback, 22.5));
}

#[test]
fn messages_carry_the_baselines_power_and_the_energy_adds_up() {
    let mut p = pipeline(&[("tau_s = 60.0", "tau_s = 0.0")]);
    let file = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/baselines.toml"));
    let b = Arc::new(LiveBaseline::load(file, "fixed 22 °C", p.table()).unwrap());
    p.set_baseline(Some(b.clone()));
    let mut msgs = Vec::new();
    for t in 0..=10 {
        let t = t as f64;
        feed(&mut p, t, -5.0);
        if let Some(m) = p.poll(t, t) {
            msgs.push(m);
        }
    }
    let m = msgs.last().unwrap();
    assert_eq!(m.baseline.as_deref(), Some("fixed 22 °C"));
    let base = m.p_baseline_w.expect("a baseline power in an ok message");
    let want = b.power_w(-5.0, 0.0, 30.0, 0.0).unwrap();
    assert!((base - want).abs() < 1e-9, "{base} vs {want}");
    assert!(
        m.p_tot_w.unwrap() < base,
        "the optimum draws less than holding 22 °C at −5 °C"
    );
    // Each message's powers held until the next: 10 s of both.
    let e = p.energy();
    assert!((e.covered_s - 10.0).abs() < 1e-9, "{e:?}");
    let by_hand: f64 = msgs
        .windows(2)
        .map(|w| w[0].p_tot_w.unwrap() * (w[1].time_unix_s - w[0].time_unix_s))
        .sum::<f64>()
        / 3600.0;
    assert!(
        (e.e_optimal_wh - by_hand).abs() < 1e-9,
        "{} vs {by_hand}",
        e.e_optimal_wh
    );
    assert!(e.saving_pct().unwrap() > 0.0);
}

#[test]
fn a_depot_plan_replaces_the_setpoint_only_while_it_is_held() {
    use crate::wire::precondition::{PreconditionState, PreconditionUsed};
    let mut p = pipeline(&[("tau_s = 60.0", "tau_s = 0.0")]);
    feed(&mut p, 0.0, -5.0);
    let normal = p.poll(0.0, 0.0).unwrap();
    assert_eq!(normal.precondition, None);
    let held = PreconditionUsed {
        state: PreconditionState::Preconditioning,
        setpoint_c: normal.heating_setpoint_c + 3.0,
        heating: true,
        departure_unix_s: 1800.0,
    };
    p.set_precondition(Some(held));
    feed(&mut p, 0.5, -5.0);
    // Published at once (the setpoint moved), the plan's, not rate-limited.
    let m = p.poll(0.5, 0.5).expect("a message at once");
    assert_eq!(m.heating_setpoint_c, held.setpoint_c);
    assert!(m.cooling_setpoint_c >= m.heating_setpoint_c);
    assert_eq!(m.mode, Some(crate::solver::Mode::Heating));
    assert_eq!(
        m.t_cab_target_c, held.setpoint_c,
        "the controller's target is the plan's"
    );
    assert_eq!(m.precondition, Some(held));
    assert_eq!(m.status, normal.status);
    // A precool holds the cooling setpoint.
    let cool = PreconditionUsed {
        setpoint_c: 18.0,
        heating: false,
        ..held
    };
    p.set_precondition(Some(cool));
    let m = p.poll(1.0, 1.0).unwrap();
    assert_eq!(
        (m.cooling_setpoint_c, m.mode),
        (18.0, Some(crate::solver::Mode::Cooling))
    );
    assert!(m.heating_setpoint_c <= 18.0);
    // Released: the table's again, ramped by the rate limit from the
    // plan's.
    p.set_precondition(None);
    let m = p.poll(2.0, 2.0).unwrap();
    assert_eq!(m.precondition, None);
    assert_eq!(m.mode, normal.mode);
    let later = (0..1200).find_map(|i| {
        let t = 3.0 + f64::from(i);
        feed(&mut p, t, -5.0);
        p.poll(t, t)
            .filter(|m| (m.heating_setpoint_c - normal.heating_setpoint_c).abs() < 1e-9)
    });
    assert!(later.is_some(), "the table's setpoint comes back");
    // A NaN setpoint is never held.
    p.set_precondition(Some(PreconditionUsed {
        setpoint_c: f64::NAN,
        ..held
    }));
    assert_eq!(p.poll(5000.0, 5000.0).unwrap().precondition, None);
}

/// Feed every input at `t` and poll a message.
fn fed_message(p: &mut Pipeline, t: f64, ambient: f64) -> SetpointMessage {
    feed(p, t, ambient);
    p.stopping(t, t)
}

fn health<'a>(h: &'a [SignalHealth], name: &str) -> &'a SignalHealth {
    h.iter().find(|s| s.signal == name).expect(name)
}

#[test]
fn an_unfilled_cabin_field_is_rejected_counted_and_named() {
    // A chassis controller's AMB with raw 0x0000 in SPN 170: −273 °C.
    let mut p = pipeline(&[]);
    for t in 0..5 {
        p.on_reading(f64::from(t), InputId::CabTemperature, Reading::Value(-273.0));
    }
    let m = fed_message(&mut p, 5.0, 5.0);
    assert_eq!(m.t_cab_measured_c, None, "never used");
    let r = m
        .reasons
        .iter()
        .find(|r| r.starts_with("feedback.cabin_temperature: implausible sample -273"))
        .unwrap_or_else(|| panic!("{:?}", m.reasons));
    assert!(r.contains("[-40, 70]") && r.contains("5 since start"), "{r}");
    assert!(r.contains("start; the last plausible") && !r.contains("  "), "{r}");
    assert_eq!(p.counters.snapshot().samples_implausible, 5);
    let h = p.signal_health();
    let cab = health(&h, "feedback.cabin_temperature");
    assert_eq!((cab.rejected_implausible, cab.last_implausible), (5, Some(-273.0)));
    assert_eq!(cab.plausible, [Some(-40.0), Some(70.0)]);
    // The rest of the message is the table's; the status only degraded.
    let mut q = pipeline(&[]);
    feed(&mut q, 5.0, 5.0);
    let clean = q.poll(5.0, 5.0).unwrap();
    assert_eq!(clean.status, Status::Ok, "{:?}", clean.reasons);
    let m = p.poll(5.0, 5.0).unwrap();
    assert_eq!(m.status, Status::Degraded, "{:?}", m.reasons);
    // Once the last rejection is older than stale_after_s (10 s), and the
    // field is filled, the reason is gone.
    for t in 6..=16 {
        feed(&mut p, f64::from(t), 5.0);
        p.on_reading(f64::from(t), InputId::CabTemperature, Reading::Value(21.0));
    }
    let m = p.poll(16.0, 16.0).unwrap();
    assert!(!m.reasons.iter().any(|r| r.contains("implausible")), "{:?}", m.reasons);
    assert_eq!(m.t_cab_measured_c.map(|t| t.round()), Some(21.0));
}

#[test]
fn the_ambient_band_rejects_what_the_default_band_clamps() {
    // Shipped: [-50, 60]; 61 °C is rejected and named.
    let mut p = pipeline(&[]);
    feed(&mut p, 0.0, 20.0);
    p.on_reading(1.0, InputId::Ambient, Reading::Value(61.0));
    let m = p.poll(1.0, 1.0).unwrap();
    assert_eq!(m.status, Status::Degraded);
    assert!(
        m.reasons
            .iter()
            .any(|r| r.starts_with("inputs.ambient: implausible sample 61 outside")),
        "{:?}",
        m.reasons
    );
    assert_eq!(m.inputs.t_amb_c.value, Some(20.0));
    // Without the key the band is [min, max] widened by its width, as
    // before the key existed: 61 °C is clamped to max = 60.
    let mut d = pipeline(&[("plausible = [-50.0, 60.0]\n", "")]);
    d.on_reading(0.0, InputId::Ambient, Reading::Value(61.0));
    assert_eq!(d.counters.snapshot().samples_clamped, 1);
    assert_eq!(d.counters.snapshot().samples_implausible, 0);
    let h = d.signal_health();
    assert_eq!(health(&h, "inputs.ambient").plausible, [Some(-140.0), Some(160.0)]);
}

#[test]
fn a_stuck_value_is_flagged_once_and_still_used() {
    let mut p = pipeline(&[("stuck_after_s = 7200.0\n", "stuck_after_s = 60.0\n")]);
    for t in 0..=60 {
        feed(&mut p, f64::from(t), -3.0);
    }
    let m = p.poll(60.0, 60.0).unwrap();
    assert!(!m.reasons.iter().any(|r| r.contains("stuck")), "{:?}", m.reasons);
    for t in 61..=90 {
        feed(&mut p, f64::from(t), -3.0);
        p.poll(f64::from(t), f64::from(t));
    }
    let m = p.stopping(90.0, 90.0);
    let r = m
        .reasons
        .iter()
        .find(|r| r.starts_with("inputs.ambient: the value -3 unchanged for 90 s"))
        .unwrap_or_else(|| panic!("{:?}", m.reasons));
    assert!(
        r.contains("stuck_after_s 60") && r.contains("sensor may be stuck") && !r.contains("  "),
        "{r}"
    );
    assert_eq!(m.inputs.t_amb_c.value, Some(-3.0), "still used");
    assert!(m.t_cab_c.is_some(), "the table's setpoint, not the fallback");
    // Flagged once over 30 evaluations: one episode.
    assert_eq!(p.counters.snapshot().signals_stuck, 1);
    let h = p.signal_health();
    let a = health(&h, "inputs.ambient");
    assert!(a.stuck && a.stuck_episodes == 1 && a.stuck_after_s == 60.0, "{a:?}");
    // Passengers (stuck-at off as shipped) are constant too: no flag.
    assert!(!health(&h, "inputs.passengers").stuck);
    // Out of service (plugged in): not stuck, and the clock restarts.
    p.set_in_service(false);
    feed(&mut p, 91.0, -3.0);
    let m = p.poll(91.0, 91.0).unwrap();
    assert!(!m.reasons.iter().any(|r| r.contains("stuck")), "{:?}", m.reasons);
    p.set_in_service(true);
    for t in 92..=140 {
        feed(&mut p, f64::from(t), -3.0);
    }
    let m = p.stopping(140.0, 140.0);
    assert!(
        !m.reasons.iter().any(|r| r.contains("stuck")),
        "49 s in service: {:?}",
        m.reasons
    );
    // A change of the value ends it.
    let mut q = pipeline(&[("stuck_after_s = 7200.0\n", "stuck_after_s = 60.0\n")]);
    for t in 0..=90 {
        feed(&mut q, f64::from(t), if t == 45 { -3.03125 } else { -3.0 });
    }
    let m = q.stopping(90.0, 90.0);
    assert!(!m.reasons.iter().any(|r| r.contains("stuck")), "{:?}", m.reasons);
}

fn from_source(t: f64, address: u8, input: InputId, reading: Reading) -> Event {
    let mut ev = Event::one(t, input, reading);
    ev.source_address = Some(address);
    ev
}

#[test]
fn the_first_valid_source_is_used_and_the_sources_are_listed() {
    let mut p = pipeline(&[("tau_s = 60.0", "tau_s = 0.0")]);
    // Two nodes send DC1; 0x21 says "not available", 0x17 has the doors.
    for t in 0..3 {
        let t = f64::from(t);
        p.on_arrival(&from_source(t, 0x21, InputId::Doors, Reading::Missing));
        p.on_arrival(&from_source(t, 0x17, InputId::Doors, Reading::Value(0.0)));
        // Both send an ambient; 0x17's came first and is the one used.
        p.on_arrival(&from_source(t, 0x17, InputId::Ambient, Reading::Value(4.0)));
        p.on_arrival(&from_source(t, 0x21, InputId::Ambient, Reading::Value(30.0)));
    }
    let m = p.stopping(3.0, 3.0);
    assert_eq!(m.inputs.t_amb_c.value, Some(4.0));
    assert_eq!(m.inputs.door_open_frac.value, Some(1.0), "0x17's doors open (raw 0)");
    let c = p.counters.snapshot();
    assert_eq!(c.readings_other_source, 3);
    assert_eq!(c.signals_not_available, 3);
    let h = p.signal_health();
    let doors = health(&h, "inputs.doors");
    assert_eq!(doors.source_used, Some(0x17));
    let seen: Vec<_> = doors
        .sources_seen
        .iter()
        .map(|s| (s.address, s.readings, s.valid))
        .collect();
    assert_eq!(seen, [(0x17, 3, 3), (0x21, 3, 0)]);
    let amb = health(&h, "inputs.ambient");
    assert_eq!(amb.sources_seen.iter().map(|s| s.ignored).collect::<Vec<_>>(), [0, 3]);
    // A Zenoh sample (no source address) is always taken.
    p.on_arrival(&Event::one(4.0, InputId::Ambient, Reading::Value(4.5)));
    assert_eq!(p.stopping(4.0, 4.0).inputs.t_amb_c.value, Some(4.5));
}

#[test]
fn a_preferred_source_is_the_only_one_used() {
    let mut p = pipeline(&[
        ("tau_s = 60.0", "tau_s = 0.0"),
        (
            "stuck_after_s = 7200.0\n",
            "stuck_after_s = 7200.0\npreferred_source_address = 0x21\n",
        ),
    ]);
    p.on_arrival(&from_source(0.0, 0x17, InputId::Ambient, Reading::Value(4.0)));
    assert_eq!(p.stopping(0.0, 0.0).inputs.t_amb_c.value, None);
    p.on_arrival(&from_source(1.0, 0x21, InputId::Ambient, Reading::Value(6.0)));
    p.on_arrival(&from_source(1.0, 0x17, InputId::Ambient, Reading::Value(4.0)));
    assert_eq!(p.stopping(1.0, 1.0).inputs.t_amb_c.value, Some(6.0));
    let h = p.signal_health();
    let a = health(&h, "inputs.ambient");
    assert_eq!((a.preferred_source_address, a.source_used), (Some(0x21), Some(0x21)));
    assert_eq!(p.counters.snapshot().readings_other_source, 2);
    // Refused: not a J1939 source address.
    let text = crate::daemon::config::edit_bundled(&[(
        "stuck_after_s = 7200.0\n",
        "stuck_after_s = 7200.0\npreferred_source_address = 254\n",
    )]);
    let e = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("inputs.ambient.preferred_source_address = 254"), "{e}");
}

/// A small table of the shipped bus with its cabin air modelled
/// (`config/grid-cabin-air.toml`, fewer breakpoints).
fn cabin_air_table() -> Table {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("config/grid-cabin-air.toml")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for (name, bp) in [
        ("t_amb_c", "[-15.0, -10.0, -5.0]"),
        ("ghi_w_m2", "[0.0, 75.0]"),
        ("passengers", "[10.0, 35.0, 70.0]"),
        ("door_open_frac", "[0.0, 0.07, 0.2]"),
        ("rh_amb_pct", "[40.0, 55.0, 70.0]"),
    ] {
        let i = lines
            .iter()
            .position(|l| l.trim() == format!("name = \"{name}\""))
            .unwrap();
        lines[i + 1] = format!("breakpoints = {bp}");
    }
    let loaded =
        crate::table::grid::GridConfig::load_text(lines.join("\n"), &root.join("config/grid-test.toml")).unwrap();
    let file = crate::table::build::build(&loaded, false).unwrap();
    Table::from_bytes(&crate::table::file::encode(&file)).unwrap()
}

#[test]
fn a_cabin_air_table_gives_the_fresh_air_command_and_the_cabins_humidity() {
    let text = crate::daemon::config::edit_bundled(&[]);
    let cfg = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml")).unwrap();
    let table = Arc::new(cabin_air_table());
    let mut p = Pipeline::new(Arc::new(cfg), table.clone(), Arc::new(Counters::default()), 0.0).unwrap();
    let m = fed_message(&mut p, 0.0, -10.0);
    assert_eq!(m.mode, Some(crate::solver::Mode::Heating));
    let a = m.cabin_air.expect("the cabin air of a table that models it");
    // The message's cabin air is the table's at the inputs the message
    // reports (the bus file's outdoor humidity: no ambient humidity input).
    let q = crate::table::TableInputs::new(
        m.inputs.t_amb_c.value.unwrap(),
        m.inputs.ghi_w_m2.value.unwrap(),
        m.inputs.passengers.value.unwrap(),
        m.inputs.door_open_frac.value.unwrap(),
    );
    let w = table.default_window_index().unwrap();
    let want = table.query_air(&q, w, &table.query(&q, w)).unwrap();
    assert_eq!(a, want);
    assert!(
        a.v_fresh_m3_h >= 0.0 && a.co2_ppm.is_some_and(|c| c <= a.co2_limit_ppm + 1.0),
        "{a:?}"
    );
    assert_eq!(
        m.rh_table_pct,
        Some(a.rh_cab_pct),
        "the table's comfort humidity is the cabin's"
    );
    let json = serde_json::to_value(&m).unwrap();
    assert_eq!(json["cabin_air"]["v_fresh_m3_h"], a.v_fresh_m3_h);
    // The dry table's message has no cabin air at all.
    let dry = serde_json::to_value(fed_message(&mut pipeline(&[]), 0.0, -10.0)).unwrap();
    assert!(dry.get("cabin_air").is_none(), "{dry}");
}

#[test]
fn the_measured_outdoor_humidity_and_cabin_co2_reach_the_fresh_air_command() {
    let text = crate::daemon::config::edit_bundled(&[]);
    let mut cfg = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml")).unwrap();
    for s in [&mut cfg.feedback.cabin_co2, &mut cfg.feedback.ambient_humidity] {
        s.enabled = true;
        s.tau_s = Some(0.0);
        s.max_step_per_s = None;
    }
    let k = cfg.feedback.co2_integral_m3_h_per_ppm_s;
    let table = Arc::new(cabin_air_table());
    let w = table.default_window_index().unwrap();
    let mut p = Pipeline::new(Arc::new(cfg), table.clone(), Arc::new(Counters::default()), 0.0).unwrap();
    let query = |m: &SetpointMessage, rh: Option<f64>| {
        let mut q = crate::table::TableInputs::new(
            m.inputs.t_amb_c.value.unwrap(),
            m.inputs.ghi_w_m2.value.unwrap(),
            m.inputs.passengers.value.unwrap(),
            m.inputs.door_open_frac.value.unwrap(),
        );
        q.rh_amb_pct = rh;
        table.query_air(&q, w, &table.query(&q, w)).unwrap()
    };
    // Nothing measured: the bus file's outdoor humidity, the table's command.
    let m0 = fed_message(&mut p, 0.0, -10.0);
    let a0 = m0.cabin_air.unwrap();
    assert_eq!((m0.co2_measured_ppm, m0.rh_amb_measured_pct), (None, None));
    assert_eq!(a0, query(&m0, None));
    let json = serde_json::to_value(&m0).unwrap();
    assert!(json.get("co2_measured_ppm").is_none() && json["cabin_air"].get("v_fresh_co2_m3_h").is_none());
    // The outdoor humidity measured: the table's states at it.
    p.on_reading(1.0, InputId::AmbHumidity, Reading::Value(70.0));
    let m1 = fed_message(&mut p, 1.0, -10.0);
    let a1 = m1.cabin_air.unwrap();
    assert_eq!(m1.rh_amb_measured_pct, Some(70.0));
    assert_eq!(a1, query(&m1, Some(70.0)));
    assert_eq!(a1.rh_amb_pct, 70.0);
    assert!(
        a0.rh_amb_pct != 70.0 && a1.rh_cab_pct > a0.rh_cab_pct,
        "{a0:?} → {a1:?}"
    );
    // The cabin 200 ppm above the limit for 60 s: the command raised by
    // k · 200 ppm · 60 s over the table's.
    let over_ppm = a1.co2_limit_ppm + 200.0;
    let mut m = m1.clone();
    for t in 2..=62 {
        let t = f64::from(t);
        p.on_reading(t, InputId::AmbHumidity, Reading::Value(70.0));
        p.on_reading(t, InputId::CabCo2, Reading::Value(over_ppm));
        m = fed_message(&mut p, t, -10.0);
    }
    let a = m.cabin_air.unwrap();
    assert_eq!(m.co2_measured_ppm, Some(over_ppm));
    let extra = a.v_fresh_co2_m3_h.expect("the CO2 correction");
    assert!((extra - k * 200.0 * 60.0).abs() < 1e-6, "{extra}");
    let table_a = query(&m, Some(70.0));
    assert!((a.v_fresh_m3_h - (table_a.v_fresh_m3_h + extra)).abs() < 1e-9, "{a:?}");
    assert!(a.co2_ppm.unwrap() < table_a.co2_ppm.unwrap());
    // The sensor silent past its stale_after_s: the table's command again.
    for t in 63..=80 {
        p.on_reading(f64::from(t), InputId::AmbHumidity, Reading::Value(70.0));
        m = fed_message(&mut p, f64::from(t), -10.0);
    }
    assert_eq!(m.co2_measured_ppm, None);
    assert_eq!(m.cabin_air.unwrap(), query(&m, Some(70.0)));
}

#[test]
fn the_measured_cabin_humidity_moves_the_setpoints_by_what_keeps_the_pmv() {
    use crate::table::humidity::HumidityModel;
    // No rate limit: the setpoints go where the table and the shift put them.
    let mut p = pipeline(&[("rate_limit_k_per_min = 2.0", "rate_limit_k_per_min = 1e9")]);
    let w = p.window;
    let m0 = fed_message(&mut p, 0.0, -5.0);
    assert!(
        m0.humidity_shift.is_none(),
        "no humidity measured: the table's setpoints"
    );
    let json = serde_json::to_value(&m0).unwrap();
    assert!(json.get("humidity_shift").is_none(), "{json}");
    // A humid cabin: both setpoints lower by the table model's shifts.
    p.on_reading(1.0, InputId::CabHumidity, Reading::Value(60.0));
    let m1 = fed_message(&mut p, 1.0, -5.0);
    let u = m1.humidity_shift.expect("the shift");
    let i = &m1.inputs;
    let q = crate::table::TableInputs::new(
        i.t_amb_c.value.unwrap(),
        i.ghi_w_m2.value.unwrap(),
        i.passengers.value.unwrap(),
        i.door_open_frac.value.unwrap(),
    );
    let model = HumidityModel::of_table(p.table()).unwrap();
    let want = model.shifts_k(&q, w, m1.rh_on.unwrap(), 40.0, 60.0).unwrap();
    assert_eq!([u.heating_k, u.cooling_k], want);
    assert_eq!((u.rh_measured_pct, u.rh_table_pct, u.limited), (60.0, 40.0, false));
    assert!(want[0] < -0.2 && want[1] < -0.2, "{want:?}");
    let sp = p.table().query(&q, w);
    assert!((m1.heating_setpoint_c - (sp.heating_setpoint_c + want[0])).abs() < 1e-9);
    assert!((m1.cooling_setpoint_c - (sp.cooling_setpoint_c + want[1])).abs() < 1e-9);
    assert_eq!(m1.mode, Some(crate::solver::Mode::Heating));
    assert!((m1.t_cab_c.unwrap() - m1.heating_setpoint_c).abs() < 1e-12);
    assert_eq!(m1.reasons, ["daemon stopping"], "no other reason");
    // The sensor silent past its stale_after_s (10 s): the table's again.
    let mut m = m1;
    for t in 2..=13 {
        m = fed_message(&mut p, f64::from(t), -5.0);
    }
    assert!(m.humidity_shift.is_none() && m.rh_measured_pct.is_none());
    assert!((m.heating_setpoint_c - sp.heating_setpoint_c).abs() < 1e-9);
    // A saturated cabin: the shift (about −2.5 K) held at max_shift_k, degraded.
    p.on_reading(14.0, InputId::CabHumidity, Reading::Value(100.0));
    feed(&mut p, 14.0, -5.0);
    let m = p.evaluate(14.0, 14.0);
    let u = m.humidity_shift.expect("the shift");
    assert!(u.limited && u.heating_k == -1.5 && u.cooling_k == -1.5, "{u:?}");
    assert_eq!(m.status, Status::Degraded);
    assert!(m.reasons.iter().any(|r| r.contains("held at 1.5 K")), "{:?}", m.reasons);
    assert!((m.heating_setpoint_c - (sp.heating_setpoint_c - 1.5)).abs() < 1e-9);
    // Off in the config: reported, not used.
    let mut off = pipeline(&[
        ("rate_limit_k_per_min = 2.0", "rate_limit_k_per_min = 1e9"),
        (
            "[feedback.humidity_correction]\nenabled = true",
            "[feedback.humidity_correction]\nenabled = false",
        ),
    ]);
    off.on_reading(0.0, InputId::CabHumidity, Reading::Value(60.0));
    let m = fed_message(&mut off, 0.0, -5.0);
    assert_eq!((m.rh_measured_pct, m.humidity_shift), (Some(60.0), None));
    assert!((m.heating_setpoint_c - sp.heating_setpoint_c).abs() < 1e-9);
}

#[test]
fn a_cabin_air_tables_humidity_is_the_reference_of_the_shift() {
    let text = crate::daemon::config::edit_bundled(&[("rate_limit_k_per_min = 2.0", "rate_limit_k_per_min = 1e9")]);
    let cfg = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml")).unwrap();
    let table = Arc::new(cabin_air_table());
    let mut p = Pipeline::new(Arc::new(cfg), table, Arc::new(Counters::default()), 0.0).unwrap();
    let m0 = fed_message(&mut p, 0.0, -10.0);
    let rh_state = m0.cabin_air.unwrap().rh_cab_pct;
    // The sensor reads the table's state: nothing to move.
    p.on_reading(1.0, InputId::CabHumidity, Reading::Value(rh_state));
    let m1 = fed_message(&mut p, 1.0, -10.0);
    let u = m1.humidity_shift.unwrap();
    assert_eq!((u.heating_k, u.cooling_k, u.rh_table_pct), (0.0, 0.0, rh_state));
    assert_eq!(m1.heating_setpoint_c, m0.heating_setpoint_c);
    // 20 points more humid than the state: lower.
    p.on_reading(12.0, InputId::CabHumidity, Reading::Value(rh_state + 20.0));
    let m2 = fed_message(&mut p, 12.0, -10.0);
    assert!(m2.humidity_shift.unwrap().heating_k < -0.2, "{:?}", m2.humidity_shift);
    assert!(m2.heating_setpoint_c < m0.heating_setpoint_c - 0.2);
}
