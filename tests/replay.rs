//! `hvac-setpoint replay` on logs whose clock or sources are broken, as
//! published logs are: a gap is not service time (and a timestamp in the
//! year 9999 no absurd figure), 1 kHz door flapping costs the same per
//! frame however long it goes on, and frames from the daemon's own source
//! address are reported as an address conflict. The black-box tests run
//! the binary (`HVAC_SETPOINT_BIN` names another build, to see them fail
//! on the code before a fix).

mod common;

use common::{TempDir, replay};
use hvac_setpoint::daemon::condition::DoorInput;

const T0: u64 = 1_700_000_000;

/// An AMB frame (ambient −5 °C) at `t_s`, as `candump -L` writes it.
fn amb(t_s: f64) -> String {
    format!("({t_s:.6}) vcan0 18FEF517#FFFFFFD022FFFFFF\n")
}

/// The number before `unit` on the summary line that starts with `key`.
fn figure(text: &str, key: &str, unit: &str) -> f64 {
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with(key))
        .unwrap_or_else(|| panic!("no `{key}` line in:\n{text}"));
    let at = line.find(unit).unwrap_or_else(|| panic!("no `{unit}` in `{line}`"));
    let num: String = line[..at]
        .trim_end()
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    num.parse()
        .unwrap_or_else(|_| panic!("no number before `{unit}` in `{line}`"))
}

#[test]
fn a_gap_in_the_log_is_not_service_time() {
    // 30 s of frames, 12 h of nothing (a parked bus), 30 s of frames.
    let dir = TempDir::new("replay-gap");
    let log = dir.0.join("gap.log");
    let mut text = String::new();
    for i in 0..30 {
        text += &amb((T0 + i) as f64);
    }
    for i in 0..30 {
        text += &amb((T0 + 12 * 3600 + 30 + i) as f64);
    }
    std::fs::write(&log, text).unwrap();
    let (code, out, err) = replay(&log, &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    let hours = figure(&out, "summary:", "h of setpoints");
    assert!(hours < 0.05, "about 60 s of service, not the gap: {hours} h\n{out}");
    assert!(out.contains("12.00 h of gaps in the log, not counted"), "{out}");
    let kwh = figure(&out, "energy", "kWh with these setpoints");
    assert!(kwh < 1.0, "{kwh} kWh for a minute of service\n{out}");
    let over = figure(&out, "energy", "h)");
    assert!(over < 0.05, "energy over {over} h\n{out}");
    assert!(err.contains("1 gap(s) longer than 600 s, 43201 s in all"), "{err}");
    // A shorter --max-gap-s makes a 20 s pause a gap too; the default not.
    let pause = dir.0.join("pause.log");
    let mut text = String::new();
    for i in 0..30 {
        text += &amb((T0 + i) as f64);
    }
    for i in 0..30 {
        text += &amb((T0 + 50 + i) as f64);
    }
    std::fs::write(&pause, text).unwrap();
    let (_, out, _) = replay(&pause, &[]);
    assert!(
        !out.contains("of gaps"),
        "a 21 s pause is service time by default: {out}"
    );
    let (_, out, _) = replay(&pause, &["--max-gap-s", "10"]);
    assert!(out.contains("21 s of gaps in the log, not counted"), "{out}");
}

#[test]
fn a_timestamp_in_the_year_9999_gives_no_absurd_figures() {
    let dir = TempDir::new("replay-9999");
    let log = dir.0.join("y9999.log");
    let mut text = String::new();
    for i in 0..30 {
        text += &amb((T0 + i) as f64);
    }
    text += "(253402300799.000000) vcan0 18FEF517#FFFFFFD022FFFFFF\n";
    for i in 0..30 {
        text += &amb((T0 + 30 + i) as f64);
    }
    std::fs::write(&log, text).unwrap();
    let (code, out, err) = replay(&log, &[]);
    assert_eq!(code, 1, "timestamps going back are a problem of the log: {err}");
    let hours = figure(&out, "summary:", "h of setpoints");
    assert!(hours < 0.05, "{hours} h of setpoints\n{out}");
    let kwh = figure(&out, "energy", "kWh with these setpoints");
    assert!(kwh < 1.0, "{kwh} kWh\n{out}");
    assert!(out.contains("days of gaps in the log, not counted"), "{out}");
    assert!(err.contains("line 31: a gap of"), "{err}");
}

#[test]
fn frames_from_the_daemons_own_address_are_an_address_conflict() {
    // Someone else sends CM1 and HVAC_SETPOINT from 0x27, the daemon's
    // address as shipped (j1939.address).
    let dir = TempDir::new("replay-own");
    let log = dir.0.join("own.log");
    let mut text = String::new();
    for i in 0..10 {
        text += &amb((T0 + i) as f64);
        text += &format!("({}.500000) vcan0 18E01927#40FFFFFFFFFFFFFF\n", T0 + i);
        text += &format!("({}.600000) vcan0 18FF5027#FFFFFFFFFFFFFFFF\n", T0 + i);
    }
    // The same PGNs from another address are no conflict.
    text += &format!("({}.000000) vcan0 18E01931#40FFFFFFFFFFFFFF\n", T0 + 11);
    std::fs::write(&log, text).unwrap();
    let (code, out, err) = replay(&log, &[]);
    assert_eq!(code, 1, "an address conflict is a problem of the log: {out}\n{err}");
    assert!(
        err.contains("line 2: frame 18E01927 (PGN 0xE000) comes from source address 0x27, the daemon's own"),
        "{err}"
    );
    assert!(err.contains("line 3: frame 18FF5027 (PGN 0xFF50)"), "{err}");
    assert_eq!(
        err.matches("comes from source address").count(),
        2,
        "one report per PGN: {err}"
    );
    assert!(
        err.contains("address conflict: 20 frame(s) from the daemon's own source address"),
        "{err}"
    );
}

#[test]
fn door_flapping_costs_the_same_per_sample_however_long_it_goes_on() {
    // 1 kHz flapping doors inside the shipped 600 s window: every sample
    // is a change, and each is followed by an evaluation, as the pipeline
    // does for every frame. Each evaluation walked all the changes in the
    // window (quadratic replay time: 0.73, 2.77, 10.6 s for 30, 60, 120 s
    // of flapping); the work per sample must not grow with the history.
    let steps_per_sample = |secs: u32| {
        let mut d = DoorInput::new(600.0, 30.0);
        for i in 0..secs * 1000 {
            let t = f64::from(i) * 1e-3;
            d.sample(t, i % 2 == 1);
            let f = d.open_fraction(t).unwrap();
            assert!((0.0..=1.0).contains(&f), "{f} at {t} s");
        }
        let f = d.open_fraction(f64::from(secs)).unwrap();
        assert!((f - 0.5).abs() < 1e-3, "open half the time: {f}");
        d.work_steps() as f64 / f64::from(secs * 1000)
    };
    let (short, long) = (steps_per_sample(10), steps_per_sample(40));
    assert!(
        long < 1.5 * short + 4.0 && long < 100.0,
        "work per sample grows with the history: {short:.1} steps per sample over 10 s, {long:.1} over 40 s"
    );
}

#[test]
fn the_door_fraction_is_exact_across_the_window() {
    // Open 10 s of every 40 s for 2000 s, window 600 s: 25 % open; the
    // window's start cuts an open period in half at some times.
    let mut d = DoorInput::new(600.0, 30.0);
    let mut t = 0.0;
    while t < 2000.0 {
        d.sample(t, true);
        d.sample(t + 10.0, false);
        t += 40.0;
    }
    d.sample(2000.0, false);
    let f = d.open_fraction(2000.0).unwrap();
    assert!((f - 0.25).abs() < 1e-9, "{f}");
    // At 2005 s the window [1405, 2005] holds 14 open periods (1440 …
    // 1960 start them) and a 5 s tail of the one that started at 1400.
    let f = d.open_fraction(2005.0).unwrap();
    assert!((f - 145.0 / 600.0).abs() < 1e-9, "{f}");
    let mut d = DoorInput::new(100.0, 30.0);
    d.sample(0.0, true);
    d.sample(150.0, true);
    assert_eq!(d.open_fraction(150.0), Some(1.0));
    d.sample(160.0, false);
    let f = d.open_fraction(200.0).unwrap();
    assert!((f - 0.60).abs() < 1e-9, "{f}");
}
