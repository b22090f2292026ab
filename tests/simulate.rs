//! `hvac-setpoint simulate` from the outside: the summary's fields, a
//! closed loop that reaches its setpoint, the time series, service days
//! of the bundled weather year, and the errors for bad input.

use std::process::{Command, Output};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn simulate(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"))
        .current_dir(ROOT)
        .arg("simulate")
        .args(args)
        .output()
        .unwrap()
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = simulate(args);
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn f(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut v = v;
    for k in path {
        v = &v[*k];
    }
    v.as_f64().unwrap_or_else(|| panic!("{path:?} is not a number: {v}"))
}

#[test]
fn a_fixed_setpoint_is_reached_and_the_summary_has_its_fields() {
    let v = json(&[
        "--ambient",
        "-5",
        "--passengers",
        "40",
        "--door",
        "0.1",
        "--hours",
        "6",
        "--policy",
        "fixed:20",
        "--radiant",
        "off",
        "--json",
    ]);
    for k in ["energy_kwh", "outside_window_h", "hours", "peak_power_w", "unmet_h"] {
        assert!(v[k].is_number(), "{k}: {v}");
    }
    assert!(v["time_to_window_min"].is_number() || v["time_to_window_min"].is_null());
    for k in ["t_cab_c", "t_si_c", "t_so_c", "p_tot_w", "pmv"] {
        assert!(v["final"][k].is_number(), "final.{k}: {v}");
    }
    assert!(v["final"]["t_rh_c"].is_null(), "panels off: {v}");
    // After 6 h the PI holds the cabin at its setpoint (within the ripple
    // of the last sample).
    assert!((f(&v, &["final", "t_cab_c"]) - 20.0).abs() < 0.05, "{v}");
    // It drew what it was drawing, for 6 h, within the peak.
    let e = f(&v, &["energy_kwh"]);
    assert!(e > 0.0 && e <= f(&v, &["peak_power_w"]) * 6.0 / 1000.0, "{v}");
    // A warmer setpoint costs more.
    let warmer = json(&[
        "--ambient",
        "-5",
        "--passengers",
        "40",
        "--door",
        "0.1",
        "--hours",
        "6",
        "--policy",
        "fixed:22",
        "--radiant",
        "off",
        "--json",
    ]);
    assert!(f(&warmer, &["energy_kwh"]) > e);
}

#[test]
fn the_time_series_has_a_row_a_second() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.csv");
    let o = simulate(&[
        "--ambient",
        "30",
        "--ghi",
        "600",
        "--hours",
        "0.5",
        "--policy",
        "daemon",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    for col in [
        "t_s",
        "t_cab_c",
        "t_int_c",
        "t_rh_c",
        "t_si_c",
        "t_so_c",
        "pmv",
        "ppd",
        "p_tot_w",
        "heat_sp_c",
        "cool_sp_c",
    ] {
        assert!(header.split(',').any(|h| h == col), "{col} missing from {header}");
    }
    assert_eq!(lines.count(), 1800);
}

#[test]
fn service_days_come_from_the_weather_year() {
    let v = json(&[
        "--date",
        "2023-01-16",
        "--days",
        "2",
        "--policy",
        "baseline:fixed 22 °C",
        "--json",
    ]);
    let days = v["days"].as_array().unwrap();
    assert_eq!(days.len(), 2);
    // The study's service hours, 05:00–24:00.
    for d in days {
        assert!((f(d, &["hours"]) - 19.0).abs() < 1e-9, "{d}");
    }
    let sum: f64 = days.iter().map(|d| f(d, &["energy_kwh"])).sum();
    assert!((sum - f(&v, &["energy_kwh"])).abs() < 1e-9 * sum);
    // A winter day heats from a soaked bus: the window is reached late.
    assert!(f(&days[0], &["time_to_window_min"]) > 5.0, "{v}");
}

fn fails_with(args: &[&str], needle: &str) {
    let o = simulate(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: want {needle:?} in {err}");
}

#[test]
fn bad_input_is_refused_with_what_to_change() {
    let dir = tempfile::tempdir().unwrap();
    let bus = std::fs::read_to_string(format!("{ROOT}/config/bus.toml")).unwrap();
    let zero = dir.path().join("zero.toml");
    std::fs::write(&zero, bus.replace("c_int_j_per_k = 1200000.0", "c_int_j_per_k = 0.0")).unwrap();
    fails_with(
        &["--bus", zero.to_str().unwrap(), "--policy", "fixed:20"],
        "dynamic.c_int_j_per_k",
    );
    let none = dir.path().join("none.toml");
    std::fs::write(&none, &bus[..bus.find("[dynamic]").unwrap()]).unwrap();
    fails_with(
        &["--bus", none.to_str().unwrap(), "--policy", "fixed:20"],
        "no [dynamic] section",
    );
    fails_with(&["--policy", "fixed:hot"], "fixed:20");
    fails_with(&["--policy", "curve"], "curve:FILE");
    fails_with(&["--policy", "baseline:none such"], "has no baseline");
    fails_with(&["--policy", "sometimes"], "give fixed:T_CAB_C");
    fails_with(&["--date", "2023-02-30", "--policy", "fixed:20"], "YYYY-MM-DD");
    fails_with(&["--hours=-1", "--policy", "fixed:20"], "--hours");
    fails_with(&["--door", "1.5", "--policy", "fixed:20"], "door_open_frac");
}

#[test]
fn a_weather_file_without_the_date_is_refused_naming_what_it_covers() {
    // January of the Chicago TMY3 year only; July asked for.
    let full = std::fs::read_to_string(format!(
        "{ROOT}/data/weather/USA_IL_Chicago.OHare.Intl.AP.725300_TMY3.epw"
    ))
    .unwrap();
    let mut jan: Vec<&str> = full.lines().take(8).collect();
    jan.extend(full.lines().skip(8).filter(|l| l.split(',').nth(1) == Some("1")));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("january.epw");
    std::fs::write(&path, jan.join("\n") + "\n").unwrap();
    let o = simulate(&[
        "--weather",
        path.to_str().unwrap(),
        "--date",
        "2023-07-01",
        "--policy",
        "fixed:20",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no service hours on 2023-07-01"), "{err}");
    assert!(err.contains("Jan"), "{err}");
}
