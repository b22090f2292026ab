//! `hvac-setpoint calibrate --logs`: a week of candump logs simulated by
//! the project's own dynamic bus (`dynamic::run::simulate`, closed loop
//! under the "daemon fallback" baseline curve) from a "true" bus whose
//! shell conductance, door exchange and COP differ from the bundled bus's
//! (×1.3, ×1.5, ×0.85), written by the simulator's candump writer (the
//! DBC's quantisation of each signal) with sensor noise added to the cabin
//! and ambient temperatures and the power; five days fitted, two held out.
//! The fit is the library's, as the binary runs it; the binary itself on a
//! shorter log, for its interface and errors.

mod common;

use std::f64::consts::PI;
use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

use hvac_setpoint::baseline::BaselinesConfig;
use hvac_setpoint::calibrate::logs::{DEFAULT_POWER_SIGNAL, LogReader, Window};
use hvac_setpoint::calibrate::params::{Param, scaled_bus};
use hvac_setpoint::calibrate::{self, Calibration};
use hvac_setpoint::can::candump::Timestamp;
use hvac_setpoint::can::{DEFAULT_DBC, DEFAULT_DBC_PATH, Decoder};
use hvac_setpoint::dynamic::candump::{Segment, TrafficOptions, write_traffic};
use hvac_setpoint::dynamic::policy::{Curve, Panels};
use hvac_setpoint::dynamic::run::{Conditions, DynamicBus, Moment, RunOptions, Sample, Start, simulate};
use hvac_setpoint::hvac::HvacSystem;
use hvac_setpoint::physics::config::BusConfig;
use hvac_setpoint::physics::ghi::GhiDecomposition;
use hvac_setpoint::physics::model::{BusModel, Scenario};
use hvac_setpoint::solver::PmvWindow;

const TRUTH: [f64; 4] = [1.3, 1.5, 1.0, 0.85];
const CONTROLLER: &str = "daemon fallback";
/// 2026-01-05 00:00 UTC: a winter week (the shading of January).
const T0_S: u64 = 1_767_571_200;
const WARM_UP_S: usize = 6 * 3600;
const DAYS: usize = 7;

fn ghi() -> GhiDecomposition {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/grid.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    hvac_setpoint::table::grid::GridConfig::from_toml_str(&text, &path)
        .unwrap()
        .ghi
}

/// A city route in winter: the ambient temperature swinging over the day
/// and over a few days, the sun by day, a stop every 2 min whose doors
/// stay open 10–35 s, the count on board changing at each stop.
struct Route {
    ghi: GhiDecomposition,
    zeta_sh: f64,
}

impl Conditions for Route {
    fn at(&mut self, t_s: f64) -> Result<Moment, String> {
        let h = (t_s / 3600.0) % 24.0;
        let d = t_s / 86_400.0;
        let t_amb_c = -1.0 + 5.0 * (2.0 * PI * (h - 9.0) / 24.0).sin() + 5.0 * (2.0 * PI * d / 3.3).sin();
        let clear = 0.55 + 0.45 * (2.0 * PI * d / 2.1).sin();
        let ghi_w_m2 = if (8.0..16.0).contains(&h) {
            450.0 * clear * (PI * (h - 8.0) / 8.0).sin()
        } else {
            0.0
        };
        let stop = (t_s / 120.0).floor();
        let passengers = (45.0 + 30.0 * (2.0 * PI * (h - 7.0) / 12.0).sin() + 10.0 * (stop * 0.7).sin())
            .clamp(0.0, 100.0)
            .round();
        let open_s = 22.0 + 12.0 * (2.0 * PI * t_s / 7_000.0).sin();
        let door_open_frac = if t_s % 120.0 < open_s { 1.0 } else { 0.0 };
        let irr = self.ghi.decompose(ghi_w_m2, None);
        Ok(Moment {
            scenario: Scenario {
                t_amb_c,
                dni_w_m2: irr.dni_w_m2,
                dhi_w_m2: irr.dhi_w_m2,
                sun_altitude_deg: irr.sun_altitude_deg,
                passengers,
                door_open_frac,
                zeta_sh: self.zeta_sh,
            },
            ghi_w_m2,
            outdoor: Default::default(),
        })
    }
}

/// A deterministic normal deviate (xorshift and Box–Muller).
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        (-2.0 * self.uniform().ln()).sqrt() * (2.0 * PI * self.uniform()).cos()
    }
}

/// The true bus's week at 1 Hz (after a warm-up), with sensor noise.
fn samples() -> &'static [Sample] {
    static S: OnceLock<Vec<Sample>> = OnceLock::new();
    S.get_or_init(|| simulate_days(DAYS))
}

/// `days` days of the true bus at 1 Hz after the warm-up, with sensor noise.
fn simulate_days(days: usize) -> Vec<Sample> {
    simulate_days_of(TRUTH, days, 0x9E37_79B9_7F4A_7C15)
}

/// `days` days at 1 Hz after the warm-up of the bus whose parameters are
/// `truth` (the scales of `Param::ALL`), with the sensor noise of `seed`.
fn simulate_days_of(truth: [f64; 4], days: usize, seed: u64) -> Vec<Sample> {
    let cfg = scaled_bus(&BusConfig::bundled(), &truth);
    let model = BusModel::new(cfg.clone()).unwrap();
    let hvac = HvacSystem::from_bus(&cfg, cfg.hvac.heating);
    let bus = DynamicBus::new(&model, &hvac, PmvWindow::DEFAULT).unwrap();
    let baseline = BaselinesConfig::bundled()
        .baselines
        .into_iter()
        .find(|b| b.name == CONTROLLER)
        .unwrap();
    let mut route = Route {
        ghi: ghi(),
        zeta_sh: model.zeta_sh(Some(1)),
    };
    let mut policy = Curve {
        curve: baseline.curve,
        panels: Panels::Never,
    };
    let run = simulate(
        &bus,
        &mut route,
        &mut policy,
        Start::Uniform(18.0),
        RunOptions {
            duration_s: (WARM_UP_S + days * 86_400) as f64 + 1.0,
            record_every: Some(1),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let mut noise = Noise(seed.max(1));
    run.samples
        .into_iter()
        .map(|mut s| {
            // ASSUMED sensors: cabin and ambient ±0.1 K and ±0.2 K (1σ),
            // the power meter ±2 %.
            s.t_cab_c += 0.1 * noise.normal();
            s.t_amb_c += 0.2 * noise.normal();
            s.p_hvac_w *= 1.0 + 0.02 * noise.normal();
            s
        })
        .collect()
}

fn decoder() -> Decoder {
    Decoder::from_dbc_str(DEFAULT_DBC, DEFAULT_DBC_PATH).unwrap()
}

/// The log of `days` days (from the end of the warm-up), day by day.
fn for_each_day_log(days: usize, f: impl FnMut(usize, &[u8])) {
    for_each_day_log_of(samples(), days, f)
}

fn for_each_day_log_of(s: &[Sample], days: usize, mut f: impl FnMut(usize, &[u8])) {
    let dec = decoder();
    let mut buf = Vec::new();
    for day in 0..days {
        let from = s.partition_point(|x| x.t_s < (WARM_UP_S + day * 86_400) as f64);
        let to = s.partition_point(|x| x.t_s <= (WARM_UP_S + (day + 1) * 86_400) as f64);
        buf.clear();
        let seg = [Segment {
            start: Timestamp::new(T0_S - WARM_UP_S as u64, 0),
            samples: &s[from.saturating_sub(1)..to],
        }];
        write_traffic(&mut buf, &dec, &TrafficOptions::default(), &seg).unwrap();
        f(day, &buf);
    }
}

fn windows(days: usize) -> Vec<Window> {
    windows_of(samples(), days)
}

fn windows_of(s: &[Sample], days: usize) -> Vec<Window> {
    let dec = decoder();
    let mut reader = LogReader::new(&dec, DEFAULT_POWER_SIGNAL, 3600.0).unwrap();
    for_each_day_log_of(s, days, |day, text| {
        reader.read(text, &format!("day{day}.log")).unwrap()
    });
    reader.finish()
}

/// The first `days` days' logs written to `dir` as `day{N}.log`.
fn write_day_logs(dir: &Path, days: usize) -> Vec<std::path::PathBuf> {
    let mut paths = Vec::new();
    for_each_day_log(days, |day, text| {
        let p = dir.join(format!("day{day}.log"));
        std::fs::write(&p, text).unwrap();
        paths.push(p);
    });
    paths
}

fn calibration() -> &'static Calibration {
    static C: OnceLock<Calibration> = OnceLock::new();
    C.get_or_init(|| {
        let w = windows(DAYS);
        let cal = calibrate::calibrate_logs(&BusConfig::bundled(), &ghi(), &w, 2.0).unwrap();
        eprintln!("{:#?}", cal.fit.params);
        eprintln!("notes {:?}", cal.notes);
        eprintln!(
            "holdout {:?}, t_cab RMSE {:?} K, fit {:?}, {:.2} s",
            cal.holdout, cal.t_cab_rmse_k, cal.fit_metrics, cal.seconds
        );
        cal
    })
}

#[test]
fn five_days_of_logs_identify_shell_doors_and_cop() {
    let cal = calibration();
    assert!(cal.fitted_periods >= 60, "{} steady hours fitted", cal.fitted_periods);
    // Passengers, doors and the sun vary: shell, doors and COP are apart.
    for p in [Param::ShellConductance, Param::DoorExchange, Param::CopScale] {
        let pf = cal.fit.params.iter().find(|f| f.param == p).unwrap();
        assert!(pf.identifiable, "{}: {:?}", p.name(), pf.reason);
    }
    // The COP, which every hour's energy carries, is recovered.
    let cop = cal.fit.params.iter().find(|f| f.param == Param::CopScale).unwrap();
    let est = cop.estimate.unwrap();
    assert!((est - TRUTH[3]).abs() <= 0.05 * TRUTH[3], "cop_scale {est:.4}");
}

#[test]
fn five_days_of_logs_recover_every_identifiable_parameter_within_5_percent() {
    let cal = calibration();
    for (pf, truth) in cal.fit.params.iter().zip(TRUTH) {
        if let Some(est) = pf.estimate {
            assert!(
                (est - truth).abs() <= 0.05 * truth,
                "{}: {est:.4} vs {truth}",
                pf.param.name()
            );
        }
    }
}

#[test]
fn the_held_out_days_meet_the_energy_targets() {
    let h = calibration().holdout.expect("held-out metrics");
    assert!(h.n >= 30, "{} held-out hours", h.n);
    assert!(h.cv_rmse_pct <= 10.0, "CV(RMSE) {:.2} %", h.cv_rmse_pct);
    assert!(h.nmbe_pct.abs() <= 2.0, "NMBE {:.2} %", h.nmbe_pct);
}

#[test]
fn the_held_out_days_meet_the_cabin_target() {
    let k = calibration().t_cab_rmse_k.expect("a cabin RMSE");
    assert!(k <= 0.3, "cabin RMSE {k:.3} K");
}

/// Random true buses inside the bounds (a tenth of each range away from
/// them, where the noise could push an estimate out), a week each under
/// the same route and controller, five days fitted and two held out:
/// every parameter the fit calls identifiable within 5 % of the truth,
/// the held-out days within the energy and cabin targets.
mod random_true_buses {
    use super::*;
    use proptest::prelude::*;

    fn recovers(f: [f64; 4], seed: u64) -> Result<(), TestCaseError> {
        let truth: [f64; 4] = std::array::from_fn(|i| {
            let (lo, hi) = Param::ALL[i].bounds();
            lo + f[i] * (hi - lo)
        });
        let s = simulate_days_of(truth, DAYS, seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
        let w = windows_of(&s, DAYS);
        let cal = calibrate::calibrate_logs(&BusConfig::bundled(), &ghi(), &w, 2.0).unwrap();
        eprintln!(
            "truth {truth:?}: {:?}; holdout {:?}, cabin {:?} K",
            cal.fit
                .params
                .iter()
                .map(|p| (p.param.name(), p.estimate, p.std_error))
                .collect::<Vec<_>>(),
            cal.holdout,
            cal.t_cab_rmse_k
        );
        for (pf, t) in cal.fit.params.iter().zip(truth) {
            match pf.estimate {
                Some(e) => prop_assert!(
                    (e - t).abs() <= 0.05 * t,
                    "{}: {e:.4} ± {:?} vs {t:.4}",
                    pf.param.name(),
                    pf.std_error
                ),
                None => prop_assert!(pf.reason.is_some(), "{}: no estimate and no reason", pf.param.name()),
            }
        }
        let h = cal.holdout.expect("held-out metrics");
        prop_assert!(h.cv_rmse_pct <= 10.0 && h.nmbe_pct.abs() <= 2.0, "{h:?}");
        let k = cal.t_cab_rmse_k.expect("a cabin RMSE");
        prop_assert!(k <= 0.3, "cabin RMSE {k:.3} K");
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 4, ..ProptestConfig::default() })]
        #[test]
        fn are_recovered_from_their_logs(f in prop::array::uniform4(0.1f64..0.9), seed in 0u64..1000) {
            recovers(f, seed)?;
        }
    }
}

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

#[test]
fn the_binary_reads_logs_and_writes_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let paths = write_day_logs(dir.path(), 2);
    let out = dir.path().join("calibrated.toml");
    let report = dir.path().join("cal.md");
    let o = bin()
        .args(["calibrate", "--logs"])
        .args(&paths)
        .args(["--bus", "config/bus.toml", "--holdout-days", "0.5", "--json", "--out"])
        .arg(&out)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for p in Param::ALL {
        let e = &v["parameters"][p.name()];
        assert!(e["identifiable"].is_boolean(), "{v}");
        assert!(e.get("estimate").is_some() && e.get("std_error").is_some(), "{v}");
    }
    for k in ["cv_rmse_pct", "nmbe_pct", "t_cab_rmse_k"] {
        assert!(v["holdout"].get(k).is_some(), "{k}: {}", v["holdout"]);
    }
    let text = std::fs::read_to_string(&out).unwrap();
    BusConfig::from_toml_str(&text, &out).unwrap();
    let md = std::fs::read_to_string(&report).unwrap();
    assert!(md.contains("quasi-stationary"), "{md}");
    // The residual plots beside the report, linked from it.
    for name in ["cal-residuals-time.svg", "cal-residuals-ambient.svg"] {
        let svg = std::fs::read_to_string(dir.path().join(name)).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("held out"), "{name}");
        assert!(md.contains(&format!("]({name})")), "{name} is not linked");
    }

    // Both records, or neither: a usage error.
    let csv = dir.path().join("a.csv");
    std::fs::write(&csv, "start,hours,t_amb_c,hvac_kwh\n").unwrap();
    let o = bin()
        .args(["calibrate", "--aggregates"])
        .arg(&csv)
        .arg("--logs")
        .arg(&paths[0])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--logs"));
    let o = bin().args(["calibrate", "--out"]).arg(&out).output().unwrap();
    assert!(!o.status.success());

    // A log without a cabin temperature: the file and the signal named.
    let text = std::fs::read_to_string(&paths[0]).unwrap();
    let no_cabin: String = text
        .lines()
        .filter(|l| !l.contains(" 18FEF517#"))
        .map(|l| format!("{l}\n"))
        .collect();
    let bad = dir.path().join("no-cabin.log");
    std::fs::write(&bad, no_cabin).unwrap();
    let e = refused(&bad, &out);
    assert!(e.contains("no-cabin.log") && e.contains("SPN 170"), "{e}");
    // A line that is not candump: the file and the line.
    let bad = dir.path().join("garbled.log");
    std::fs::write(&bad, format!("{}not a frame\n", &text[..text.find('\n').unwrap() + 1])).unwrap();
    let e = refused(&bad, &out);
    assert!(e.contains("garbled.log line 2"), "{e}");
}

/// scipy's least_squares on the same residual function (the binary's
/// `--residuals-stdin` with the same logs) lands on the same parameters
/// (1e-3 relative) as the binary's own fit: three days, the last held out.
#[test]
fn scipy_least_squares_agrees_on_the_logs() {
    let dir = tempfile::tempdir().unwrap();
    let paths = write_day_logs(dir.path(), 3);
    let out = dir.path().join("calibrated.toml");
    let record: Vec<std::ffi::OsString> = ["--logs".into()]
        .into_iter()
        .chain(paths.iter().map(|p| p.clone().into_os_string()))
        .chain(["--holdout-days", "1", "--bus", "config/bus.toml"].map(Into::into))
        .collect();
    let o = bin()
        .args(["calibrate"])
        .args(&record)
        .args(["--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let free: Vec<&str> = Param::ALL
        .iter()
        .map(|p| p.name())
        .filter(|n| v["parameters"][n]["identifiable"] == true)
        .collect();
    assert!(free.len() >= 2, "{v}");
    let py = common::python::scipy_least_squares(
        &record,
        &Param::ALL.map(|p| p.name()),
        &Param::ALL.map(|p| p.bounds()),
        &free,
    );
    eprintln!("Rust {}\nscipy {py}", v["parameters"]);
    for n in free {
        let (r, s) = (
            v["parameters"][n]["estimate"].as_f64().unwrap(),
            py["estimate"][n].as_f64().unwrap(),
        );
        assert!((r - s).abs() <= 1e-3 * s.abs(), "{n}: Rust {r}, scipy {s}");
    }
}

/// The error of `calibrate --logs LOG --out OUT`, which must fail.
fn refused(log: &Path, out: &Path) -> String {
    let o = bin()
        .args(["calibrate", "--logs"])
        .arg(log)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The benchmark's record (docs/calibration.md, "Speed"): ten days of
/// logs at 1 Hz written to `$CALIBRATE_LOGS_DIR`, to be timed as
/// `hvac-setpoint calibrate --logs DIR/*.log` runs them.
#[test]
#[ignore = "writes the benchmark's ten days of logs to $CALIBRATE_LOGS_DIR"]
fn write_ten_days_of_logs_for_the_benchmark() {
    let dir = std::path::PathBuf::from(std::env::var("CALIBRATE_LOGS_DIR").expect("CALIBRATE_LOGS_DIR"));
    std::fs::create_dir_all(&dir).unwrap();
    let s = simulate_days(10);
    for_each_day_log_of(&s, 10, |day, text| {
        std::fs::write(dir.join(format!("day{day:02}.log")), text).unwrap()
    });
}
