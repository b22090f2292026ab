//! Local discomfort (`comfort::local`, EN ISO 7730:2005 clause 6) against
//! ladybug-comfort's `radiant_asymmetry_ppd` (the same four equations, as
//! ASHRAE 55 Fig. 5.2.4.1 draws them), an independent implementation in
//! the test venv (`tests/python/venv.sh`; `bash tests/run.sh` names it in
//! `HVAC_TEST_PYTHON`).
//!
//! Compared inside each equation's validity range (ladybug holds the value
//! at the range's end beyond it; the project evaluates the equation as
//! written) and where ladybug's value is not negative (the warm wall's
//! offset gives −1.1 % at 0 K, which the project floors at 0).

mod common;

use std::process::Command;

use hvac_setpoint::comfort::local::{Asymmetry, pd_radiant_asymmetry_pct};

#[test]
fn radiant_asymmetry_pd_agrees_with_ladybug_comfort() {
    let (python, from) = common::python::python();
    let kinds = [
        (Asymmetry::WarmCeiling, 0, 23.0),
        (Asymmetry::CoolWall, 1, 15.0),
        (Asymmetry::CoolCeiling, 2, 15.0),
        (Asymmetry::WarmWall, 3, 35.0),
    ];
    let script = "import json\nfrom ladybug_comfort.local import radiant_asymmetry_ppd as f\n\
                  print(json.dumps([[f(i * 0.05, k) for i in range(0, 701)] for k in range(4)]))";
    let out = Command::new(&python)
        .args(["-c", script])
        .output()
        .unwrap_or_else(|e| panic!("cannot start {} (from {from}): {e}", python.display()));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let theirs: Vec<Vec<f64>> = serde_json::from_slice(&out.stdout).unwrap();
    let mut compared = 0;
    for ((kind, _, max_k), theirs) in kinds.iter().zip(&theirs) {
        for (i, &pd) in theirs.iter().enumerate() {
            let dt = i as f64 * 0.05;
            if dt > *max_k || pd < 0.0 {
                continue;
            }
            let ours = pd_radiant_asymmetry_pct(*kind, dt);
            assert!((ours - pd).abs() < 1e-12, "{kind:?} at {dt} K: {ours} vs ladybug {pd}");
            compared += 1;
        }
    }
    assert!(compared > 1_500, "only {compared} points compared");
}
