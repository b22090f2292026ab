//! `hvac-setpoint study --dynamic` from the outside, on one climate's
//! quick subset: its files, a row per policy, and the paper's time-scale
//! claim as the model gives it (the dynamic year within a few per cent
//! of the steady state for the same hours, the excess mostly in the first
//! hour after a cold pull-out).

use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

#[test]
fn the_dynamic_year_stays_near_the_steady_state_and_writes_its_tables() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"))
        .current_dir(ROOT)
        .args([
            "study",
            "--dynamic",
            "--quick",
            "--weather",
            "data/weather/USA_IL_Chicago.OHare.Intl.AP.725300_TMY3.epw",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "dynamic_year.csv",
        "dynamic_savings.csv",
        "dynamic_summary.md",
        "dynamic_summary.json",
    ] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("dynamic_summary.json")).unwrap()).unwrap();
    let c = &v["climates"][0];
    let policies = c["policies"].as_array().unwrap();
    let baselines = std::fs::read_to_string(format!("{ROOT}/config/baselines.toml")).unwrap();
    let n_baselines = baselines.lines().filter(|l| l.trim() == "[[baseline]]").count();
    assert_eq!(policies.len(), 1 + n_baselines, "{c}");
    assert_eq!(policies[0]["policy"], "daemon");
    for p in policies {
        let steady = p["steady"]["energy_kwh"].as_f64().unwrap();
        let dynamic = p["dynamic"]["energy_kwh"].as_f64().unwrap();
        assert!(steady > 0.0 && dynamic > 0.0, "{p}");
        let excess = (dynamic - steady) / steady;
        assert!(
            excess.abs() < 0.10,
            "{}: dynamic {dynamic:.1} kWh against steady {steady:.1}",
            p["policy"]
        );
        assert!(p["days"].as_u64().unwrap() >= 15, "{p}");
        assert_eq!(p["failed_hours"], 0, "{p}");
    }
    let savings = std::fs::read_to_string(dir.path().join("dynamic_savings.csv")).unwrap();
    assert_eq!(savings.lines().count(), 1 + n_baselines, "{savings}");
}
