//! Local discomfort (`comfort::local`, EN ISO 7730:2005 clause 6) against
//! ladybug-comfort's `radiant_asymmetry_ppd` (the same four equations, as
//! ASHRAE 55 Fig. 5.2.4.1 draws them), an independent implementation in
//! the test venv (`tests/python/venv.sh`; `bash tests/run.sh` names it in
//! `HVAC_TEST_PYTHON`).
//!
//! Compared inside each equation's validity range (ladybug holds the value
//! at the range's end beyond it; the project evaluates the equation as
//! written) and where ladybug's value is not negative (the warm wall's
//! offset gives −1.1 % at 0 K, which the project floors at 0). Then the
//! solver's report: the worst counted passenger's asymmetry under the
//! panels, by hand from the model's view factors; and a bus file without
//! `[local_comfort]` solves to the same states, only without the report.

mod common;

use std::process::Command;

use hvac_setpoint::comfort::local::LocalDiscomfort;
use hvac_setpoint::comfort::local::{Asymmetry, pd_radiant_asymmetry_pct, warm_ceiling_asymmetry_k};
use hvac_setpoint::physics::config::BusConfig;
use hvac_setpoint::physics::model::{BusModel, Scenario};
use hvac_setpoint::solver::{PmvWindow, RadiantChoice, SolveOptions, State, local_discomfort, solve};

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

fn winter() -> Scenario {
    Scenario {
        t_amb_c: -10.0,
        dni_w_m2: 0.0,
        dhi_w_m2: 0.0,
        sun_altitude_deg: -5.0,
        passengers: 40.0,
        door_open_frac: 0.1,
        zeta_sh: 0.5,
    }
}

fn solved(bus: &BusModel, radiant: RadiantChoice) -> (State, Option<LocalDiscomfort>) {
    let opts = SolveOptions {
        radiant,
        ..SolveOptions::default()
    };
    let s = solve(bus, &winter(), PmvWindow::DEFAULT, opts).unwrap().best;
    (s, local_discomfort(bus, &winter(), &s))
}

#[test]
fn the_panels_radiant_asymmetry_is_the_worst_counted_passengers() {
    let bus = BusModel::bundled();
    let (on, l) = solved(&bus, RadiantChoice::On);
    let l = l.expect("the bundled bus reports local discomfort");
    // By hand from the model's view factors: the largest asymmetry among
    // the 40 passengers counted, from the solved panel and shell temperatures.
    let worst = bus.rh_up_view_factors[..40]
        .iter()
        .map(|&f| warm_ceiling_asymmetry_k(f, on.t_rh_c.unwrap(), on.t_si_c))
        .fold(0.0, f64::max);
    assert!((l.radiant_asymmetry_k - worst).abs() < 1e-12, "{l:?} vs {worst}");
    assert!(l.radiant_asymmetry_k > 1.0, "{l:?}");
    assert_eq!(
        l.pd_radiant_asymmetry_pct,
        pd_radiant_asymmetry_pct(Asymmetry::WarmCeiling, l.radiant_asymmetry_k)
    );
    // Category B allows PD < 5 % (and a draught rate < 20 %).
    assert_eq!(
        l.within_category,
        l.pd_radiant_asymmetry_pct < 5.0 && l.draught_rate_pct < 20.0
    );
    // Hotter panels, more asymmetry.
    let hot = bus.with_radiant_heaters(1.0, 90.0).unwrap();
    let l90 = solved(&hot, RadiantChoice::On).1.unwrap();
    assert!(l90.radiant_asymmetry_k > l.radiant_asymmetry_k, "{l90:?} vs {l:?}");
    // Without the panels there is none.
    let off = solved(&bus, RadiantChoice::Off).1.unwrap();
    assert_eq!(off.radiant_asymmetry_k, 0.0);
}

#[test]
fn without_the_section_nothing_else_changes() {
    let with = BusModel::bundled();
    let mut cfg = with.config.clone();
    cfg.local_comfort = None;
    let without = BusModel::new(cfg).unwrap();
    assert!(without.rh_up_view_factors.is_empty());
    for radiant in [RadiantChoice::On, RadiantChoice::Off, RadiantChoice::Auto] {
        let ((a, la), (b, lb)) = (solved(&with, radiant), solved(&without, radiant));
        assert!(la.is_some() && lb.is_none());
        assert_eq!(a, b, "{radiant:?}");
    }
}

#[test]
fn a_bad_local_comfort_key_is_named() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/bus.toml")).unwrap();
    for (from, to, key) in [
        (
            "plane_height_m = 1.1",
            "plane_height_m = 3.0",
            "local_comfort.plane_height_m",
        ),
        (
            "turbulence_pct = 40.0",
            "turbulence_pct = -1.0",
            "local_comfort.turbulence_pct",
        ),
        ("category = \"B\"", "category = \"D\"", "local_comfort.category"),
    ] {
        assert!(text.contains(from), "{from}");
        let e = BusConfig::from_toml_str(&text.replace(from, to), std::path::Path::new("b.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("b.toml") && e.contains(key), "{e}");
    }
}
