//! `hvac-setpoint precondition` from the outside: the plan's fields, a
//! plan that saves battery energy at a cold depot and reaches the window
//! at departure within the charger's limit, and the errors for a
//! departure in the past, no charger and a bad depot file.

use std::process::{Command, Output};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn precondition(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"))
        .current_dir(ROOT)
        .arg("precondition")
        .args(args)
        .output()
        .unwrap()
}

fn f(v: &serde_json::Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} is not a number: {v}"))
}

#[test]
fn a_cold_depot_plan_reaches_the_window_and_saves_battery() {
    let o = precondition(&["--ambient", "0", "--departure-in", "150", "--grid-kw", "15", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let start = f(&v, "start_before_departure_min");
    assert!(start > 0.0 && start <= 150.0, "{v}");
    assert!(f(&v, "grid_kwh") > 0.0, "{v}");
    assert!(f(&v, "battery_kwh_saved") > 0.0, "{v}");
    let pmv = f(&v, "pmv_at_departure");
    assert!((-0.5..=0.5).contains(&pmv), "{v}");
    assert_eq!(v["in_window"], true, "{v}");
    assert!(f(&v, "peak_grid_w") <= 15_000.0 + 1e-6, "{v}");
    // Without preconditioning the soaked bus leaves far outside the window.
    assert!(f(&v, "pmv_at_departure_without") < -1.0, "{v}");
    // Today's practice is computed beside it, with the same limit.
    for p in ["practice_fixed_power", "practice_setpoint_hour"] {
        assert!(v[p]["peak_grid_w"].as_f64().unwrap() <= 15_000.0 + 1e-6, "{p}: {v}");
    }
    // The plan is no worse than either practice by its own measure where
    // the practice reaches the window too.
    for p in ["practice_fixed_power", "practice_setpoint_hour"] {
        if v[p]["in_window"] == true {
            assert!(
                f(&v, "objective_kwh") <= v[p]["objective_kwh"].as_f64().unwrap() + 1e-9,
                "{p}: {v}"
            );
        }
    }
}

fn fails_with(args: &[&str], needle: &str) {
    let o = precondition(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: want {needle:?} in {err}");
}

#[test]
fn bad_input_is_refused_with_what_to_change() {
    fails_with(&["--ambient", "0", "--departure-in", "-5"], "must be in the future");
    fails_with(
        &["--ambient", "0", "--departure-in", "60", "--grid-kw", "0"],
        "--grid-kw 0",
    );
    fails_with(&["--ambient", "0", "--departure", "25:99"], "HH:MM");
    fails_with(&["--ambient", "99", "--departure-in", "60"], "--ambient 99");
    let dir = tempfile::tempdir().unwrap();
    let depot = std::fs::read_to_string(format!("{ROOT}/config/depot.toml")).unwrap();
    let bad = dir.path().join("depot.toml");
    std::fs::write(&bad, depot.replace("limit_kw = 20.0", "limit_kw = -1.0")).unwrap();
    fails_with(
        &[
            "--ambient",
            "0",
            "--departure-in",
            "60",
            "--depot",
            bad.to_str().unwrap(),
        ],
        "grid.limit_kw",
    );
    let bus = std::fs::read_to_string(format!("{ROOT}/config/bus.toml")).unwrap();
    let zero = dir.path().join("bus.toml");
    std::fs::write(&zero, bus.replace("c_int_j_per_k = 1200000.0", "c_int_j_per_k = 0.0")).unwrap();
    fails_with(
        &[
            "--ambient",
            "0",
            "--departure-in",
            "60",
            "--bus",
            zero.to_str().unwrap(),
        ],
        "dynamic.c_int_j_per_k",
    );
}
