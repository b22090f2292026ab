//! The year-round study (`hvac-setpoint study --quick`), run as a user
//! would: the Sec. 4.3 aggregation against a hand computation, byte-
//! identical scenario files from two runs, the balance of every solve,
//! well-formed SVGs, the summary's keys, the runtime of `--quick`, and the
//! error messages.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use hvac_setpoint::study::aggregate::{MonthlyMean, annual_mean};
use hvac_setpoint::study::{self, StudyOptions};
use hvac_setpoint::testing::Edit;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hvac-study-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Two `--quick` runs into two directories (shared by the tests).
fn quick_runs() -> &'static (PathBuf, PathBuf) {
    static RUNS: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    RUNS.get_or_init(|| {
        let dirs = (scratch("quick-a"), scratch("quick-b"));
        for d in [&dirs.0, &dirs.1] {
            let out = bin()
                .args(["study", "--quick", "--no-progress", "--out"])
                .arg(d)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "study --quick failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(String::from_utf8_lossy(&out.stdout).contains("runtime_s"));
        }
        dirs
    })
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn read_csv(path: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| header.iter().cloned().zip(l.split(',').map(String::from)).collect())
        .collect()
}

#[test]
fn aggregation_matches_a_hand_computed_example() {
    // Hand example: January 1, 2, 3 W (mean 2), February none, July 10 W.
    // Sec. 4.3: mean of the monthly means = (2 + 10) / 2 = 6 W, not the
    // plain mean (1 + 2 + 3 + 10) / 4 = 4 W.
    assert_eq!(annual_mean([(1, 1.0), (1, 2.0), (1, 3.0), (7, 10.0)]), 6.0);
    // PPD is averaged, not PMV: PMV +1 in July and −1 in January average to
    // a PMV of 0 (PPD 5 %), but the mean PPD is 26.1 %.
    let ppd = hvac_setpoint::comfort::pmv::ppd_from_pmv;
    let mut m = MonthlyMean::default();
    m.add(1, ppd(-1.0));
    m.add(7, ppd(1.0));
    assert!((m.annual() - 26.1).abs() < 0.1, "{}", m.annual());
    assert!((ppd(0.0) - 5.0).abs() < 1e-9);

    // The study's own aggregate equals the hand computation from its
    // per-scenario output.
    let (a, _) = quick_runs();
    let rows = read_csv(&a.join("scenario_results.csv"));
    let by_month = |col: &str| -> f64 {
        let mut sums = [0.0f64; 12];
        let mut n = [0u32; 12];
        for r in &rows {
            let mo: usize = r["month"].parse().unwrap();
            sums[mo - 1] += r[col].parse::<f64>().unwrap();
            n[mo - 1] += 1;
        }
        let means: Vec<f64> = (0..12).filter(|&i| n[i] > 0).map(|i| sums[i] / n[i] as f64).collect();
        means.iter().sum::<f64>() / means.len() as f64
    };
    let s = summary(a);
    let hp = s["annual_means"]["hp_ac"]["power_w"].as_f64().unwrap();
    let ptc = s["annual_means"]["ptc_ac"]["power_w"].as_f64().unwrap();
    let ppd_hp = s["annual_means"]["hp_ac"]["ppd_pct"].as_f64().unwrap();
    // The CSV rounds to 1 mW and 1e-4 %.
    assert!(
        (by_month("p_hvac_hp_ac_w") - hp).abs() < 1e-2,
        "{} vs {hp}",
        by_month("p_hvac_hp_ac_w")
    );
    assert!((by_month("p_hvac_ptc_ac_w") - ptc).abs() < 1e-2);
    assert!((by_month("ppd_pct") - ppd_hp).abs() < 1e-3);
    let saving = 100.0 * (1.0 - hp / ptc);
    assert!((s["hp_vs_ptc_saving_pct"].as_f64().unwrap() - saving).abs() < 1e-9);
}

#[test]
fn two_runs_write_identical_files() {
    let (a, b) = quick_runs();
    for f in [
        "scenarios.csv",
        "scenario_results.csv",
        "monthly.csv",
        "pareto.csv",
        "savings_by_window.csv",
        "sensitivity.csv",
        "fig3_scenarios.svg",
        "fig7_monthly.svg",
        "fig8_pareto.svg",
        "fig9_sensitivity.svg",
    ] {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(x == y, "{f} differs between two runs");
    }
    // The quick scenarios are the full set's rows, unchanged.
    let full = scratch("scenarios-only");
    let out = bin()
        .args(["study", "--scenarios-only", "--no-progress", "--out"])
        .arg(&full)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let full_text = std::fs::read_to_string(full.join("scenarios.csv")).unwrap();
    let quick_text = std::fs::read_to_string(a.join("scenarios.csv")).unwrap();
    let full_rows: Vec<&str> = full_text.lines().collect();
    for row in quick_text.lines().skip(1) {
        let i: usize = row.split(',').next().unwrap().parse().unwrap();
        assert_eq!(full_rows[i + 1], row);
    }
    assert_eq!(full_rows.len() - 1, 365 * 19);
}

#[test]
fn every_solve_satisfies_the_balance() {
    let (a, _) = quick_runs();
    let s = summary(a);
    assert_eq!(s["failed_solves"], 0, "{s}");
    let worst = s["max_abs_residual_w"].as_f64().unwrap();
    assert!(worst < 1e-6, "largest eq. (16) residual {worst} W");
    assert!(s["solves"].as_u64().unwrap() > 10_000);
    let failures = std::fs::read_to_string(a.join("failures.csv")).unwrap();
    assert_eq!(failures.lines().count(), 1, "{failures}");

    // The same through the library, checking each concept and window.
    let opts = StudyOptions {
        quick: true,
        study_file: Path::new(env!("CARGO_MANIFEST_DIR")).join("config/study.toml"),
        bus_file: Path::new(env!("CARGO_MANIFEST_DIR")).join("config/bus.toml"),
        weather_file: Some(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("data/weather/pvgis_tmy_45.000N_8.000E_2005_2016.csv"),
        ),
        ..StudyOptions::default()
    };
    let r = study::run(&opts).unwrap();
    let eval = r.evaluation.as_ref().unwrap();
    assert!(eval.failures.is_empty());
    for (c, per_window) in r.concepts.iter().zip(&eval.stats) {
        for (w, st) in r.half_widths.iter().zip(per_window) {
            assert_eq!(st.solves as usize, r.set.scenarios.len(), "{} ±{w}", c.label());
            assert!(
                st.max_abs_residual_w < 1e-6,
                "{} ±{w}: {}",
                c.label(),
                st.max_abs_residual_w
            );
        }
    }
    assert!(r.sensitivity.as_ref().unwrap().max_abs_residual_w < 1e-6);
}

#[test]
fn svgs_are_well_formed() {
    let (a, _) = quick_runs();
    for f in [
        "fig3_scenarios.svg",
        "fig7_monthly.svg",
        "fig8_pareto.svg",
        "fig9_sensitivity.svg",
    ] {
        let text = std::fs::read_to_string(a.join(f)).unwrap();
        let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(doc.root_element().tag_name().name(), "svg", "{f}");
        assert!(
            doc.descendants().filter(|n| n.is_element()).count() > 50,
            "{f} looks empty"
        );
    }
}

#[test]
fn summary_has_the_documented_keys_and_quick_is_fast() {
    let (a, _) = quick_runs();
    let s = summary(a);
    for key in [
        "scenarios",
        "hp_vs_ptc_saving_pct",
        "rh_with_ptc_saving_pct",
        "rh_with_hp_saving_pct",
        "heating_to_cooling_heat_ratio",
        "sensitivity",
        "runtime_s",
    ] {
        assert!(s.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(s["quick"], true);
    assert_eq!(s["scenarios"], 347);
    let sens = s["sensitivity"].as_array().unwrap();
    assert!(sens.len() >= 30);
    for row in sens {
        assert!(row["parameter"].is_string() && row["up_pct"].is_f64() && row["down_pct"].is_f64());
    }
    let influence = |r: &serde_json::Value| {
        r["up_pct"]
            .as_f64()
            .unwrap()
            .abs()
            .max(r["down_pct"].as_f64().unwrap().abs())
    };
    assert!(sens.windows(2).all(|w| influence(&w[0]) >= influence(&w[1])));
    // Physical sanity: HP saves over PTC; a better heating COP saves power.
    assert!(s["hp_vs_ptc_saving_pct"].as_f64().unwrap() > 0.0);
    let g = sens
        .iter()
        .find(|r| r["parameter"] == "gamma_hp (heating COP)")
        .unwrap();
    assert!(g["up_pct"].as_f64().unwrap() < 0.0 && g["down_pct"].as_f64().unwrap() > 0.0);
    let md = std::fs::read_to_string(a.join("summary.md")).unwrap();
    assert!(md.contains("paper") && md.contains("Quick run"));
    if !cfg!(debug_assertions) {
        let t = s["runtime_s"].as_f64().unwrap();
        assert!(t < 10.0, "--quick took {t} s in release");
    }
}

#[test]
fn errors_name_the_problem() {
    let dir = scratch("errors");
    std::fs::create_dir_all(&dir).unwrap();
    let out_dir = dir.join("o");
    // `hvac-setpoint study ARGS… --out DIR`: its success and its stderr.
    let study = |args: &[&std::ffi::OsStr]| {
        let out = bin()
            .arg("study")
            .args(args)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap();
        (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let os = |s: &'static str| std::ffi::OsStr::new(s);
    // An unknown key in the study file is named with the file.
    let bad = dir.join("study.toml");
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("config/study.toml")).unwrap();
    let quick_with_bad = [os("--quick"), os("--no-progress"), os("--study"), bad.as_os_str()];
    std::fs::write(&bad, text.edit("seed = 2023", "seed = 2023\nsed = 1")).unwrap();
    let (ok, err) = study(&quick_with_bad);
    assert!(!ok && err.contains("sed") && err.contains("study.toml"), "{err}");
    // A sensitivity key that is not in the bus file.
    std::fs::write(&bad, text.edit("\"shell.k_body_w_per_m2k\"", "\"shell.k_bdy\"")).unwrap();
    let (ok, err) = study(&quick_with_bad);
    assert!(!ok && err.contains("shell.k_bdy"), "{err}");
    // A weather file without a place needs --lat/--lon (two rows, so
    // --partial-year: a file that is not a year is refused otherwise).
    let w = dir.join("w.csv");
    std::fs::write(
        &w,
        "time(UTC),T2m,Gb(n),Gd(h)\n20090101:0800,2.0,500.0,30.0\n20090101:0900,3.0,500.0,30.0\n",
    )
    .unwrap();
    let (ok, err) = study(&[
        os("--scenarios-only"),
        os("--no-progress"),
        os("--weather"),
        w.as_os_str(),
    ]);
    assert!(!ok && err.contains("8,760"), "{err}");
    let (ok, err) = study(&[
        os("--scenarios-only"),
        os("--no-progress"),
        os("--partial-year"),
        os("--weather"),
        w.as_os_str(),
    ]);
    assert!(!ok && err.contains("--lat"), "{err}");
    let (ok, err) = study(&[
        os("--scenarios-only"),
        os("--no-progress"),
        os("--partial-year"),
        os("--lat"),
        os("45"),
        os("--lon"),
        os("8"),
        os("--weather"),
        w.as_os_str(),
    ]);
    assert!(ok, "{err}");
    let sc = std::fs::read_to_string(dir.join("o/scenarios.csv")).unwrap();
    assert_eq!(sc.lines().count(), 3, "{sc}");
}

/// A config file that cannot be read is named with the flag (or key) its
/// path came from: a missing study or baselines file used to say "pass an
/// existing file with --bus".
#[test]
fn a_missing_config_file_names_its_own_flag() {
    let dir = scratch("missing");
    for (flag, hint) in [
        ("--study", "--study"),
        ("--bus", "--bus"),
        ("--baselines", "--baselines"),
        ("--climates-file", "--climates-file"),
    ] {
        let missing = dir.join("no-such-file.toml");
        let mut cmd = bin();
        cmd.args(["study", "--quick", "--no-progress", flag]).arg(&missing);
        if flag == "--climates-file" {
            cmd.arg("--climates");
        }
        let out = cmd.arg("--out").arg(dir.join("o")).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flag}: {err}");
        assert!(
            err.contains("no-such-file.toml") && err.contains(&format!("pass an existing file with {hint}")),
            "{flag}: {err}"
        );
        for other in ["--study", "--bus", "--baselines", "--climates-file"]
            .iter()
            .filter(|o| **o != hint)
        {
            assert!(
                !err.contains(&format!("with {other}")),
                "{flag}: the message names {other}: {err}"
            );
        }
    }
}
