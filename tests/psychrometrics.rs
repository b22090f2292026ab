//! The project's psychrometrics (`physics::psychro`) against PsychroLib
//! (Meyer & Thevenard 2019), an independent implementation of ASHRAE
//! Fundamentals 2017 ch. 1, in the test venv (`tests/python/venv.sh`;
//! `bash tests/run.sh` makes it and names it in `HVAC_TEST_PYTHON`).
//!
//! 2,000 random states over −60…70 °C, 1–100 % RH and 60–110 kPa (every
//! bus from a Finnish winter to a desert summer, sea level to 4,000 m):
//! saturation pressure, humidity ratio, relative humidity back from it,
//! enthalpy and dew point. The closed-form relations agree to rounding
//! (1e-12 relative); the dew point, an iteration in both, to 1e-6 K
//! (PsychroLib states 0.001 K as its tolerance; measured 4e-9 K).

mod common;

use std::io::Write;
use std::process::{Command, Stdio};

use hvac_setpoint::physics::psychro;
use rand::{Rng, SeedableRng};

const STATES: usize = 2_000;

const SCRIPT: &str = r#"
import sys, json
import psychrolib as p
p.SetUnitSystem(p.SI)
for line in sys.stdin:
    t, rh, pa = map(float, line.split())
    w = p.GetHumRatioFromRelHum(t, rh, pa)
    print(json.dumps({
        "p_ws": p.GetSatVapPres(t),
        "w": w,
        "rh_back": p.GetRelHumFromHumRatio(t, w, pa),
        "h": p.GetMoistAirEnthalpy(t, w),
        "t_dew": p.GetTDewPointFromHumRatio(t, w, pa),
        "w_sat": p.GetSatHumRatio(t, pa),
        "rho": p.GetMoistAirDensity(t, w, pa),
    }))
"#;

#[test]
fn psychrometrics_agree_with_psychrolib_on_random_states() {
    let (python, from) = common::python::python();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7730);
    let states: Vec<(f64, f64, f64)> = (0..STATES)
        .map(|_| {
            (
                rng.gen_range(-60.0..70.0),
                rng.gen_range(0.01..1.0),
                rng.gen_range(60_000.0..110_000.0),
            )
        })
        .collect();
    let mut child = Command::new(&python)
        .args(["-c", SCRIPT])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {} (from {from}): {e}", python.display()));
    // Written from a thread: the answers fill the stdout pipe while the
    // questions are still going in.
    let mut stdin = child.stdin.take().unwrap();
    let questions: String = states
        .iter()
        .map(|(t, rh, p)| format!("{t:.17e} {rh:.17e} {p:.17e}\n"))
        .collect();
    let writer = std::thread::spawn(move || stdin.write_all(questions.as_bytes()));
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    assert!(
        out.status.success(),
        "PsychroLib in {} failed: {}",
        python.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), STATES);

    let rel = |ours: f64, theirs: f64| (ours - theirs).abs() / theirs.abs().max(1e-300);
    let mut worst = [0.0f64; 7];
    for ((t, rh, p), r) in states.iter().zip(&rows) {
        let f = |k: &str| r[k].as_f64().unwrap();
        let w = psychro::humidity_ratio(*t, *rh, *p);
        let checks = [
            rel(psychro::saturation_pressure_pa(*t), f("p_ws")),
            rel(w, f("w")),
            (psychro::relative_humidity(*t, w, *p) - f("rh_back")).abs(),
            (psychro::enthalpy_j_per_kg(*t, w) - f("h")).abs() / 1_000.0,
            (psychro::dew_point_from_humidity_ratio_c(w, *p).unwrap() - f("t_dew")).abs(),
            rel(psychro::saturation_humidity_ratio(*t, *p), f("w_sat")),
            rel(psychro::moist_air_density_kg_per_m3(*t, w, *p), f("rho")),
        ];
        for (w, c) in worst.iter_mut().zip(checks) {
            *w = w.max(c);
        }
    }
    let names = [
        "p_ws (rel)",
        "W (rel)",
        "RH back (abs)",
        "h (kJ/kg)",
        "t_dew (K)",
        "W_sat (rel)",
        "ρ (rel)",
    ];
    let limits = [1e-12, 1e-12, 1e-12, 1e-9, 1e-6, 1e-12, 1e-12];
    for ((name, w), lim) in names.iter().zip(worst).zip(limits) {
        println!("{name}: worst {w:.3e} (limit {lim:e})");
        assert!(
            w <= lim,
            "{name}: worst difference {w:e} > {lim:e} over {STATES} states"
        );
    }
}
