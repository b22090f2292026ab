//! The savings against today's setpoint curves (issue 11): the baseline
//! controller against direct solves at the same cabin temperature, the
//! savings at equal PPD and with no hour worse over every shipped baseline
//! and concept on the bundled year, the derived curve between the table and
//! the worst baseline, the curve's averaged comfort, and `curve` output
//! read back with the daemon's own `[fallback]` type.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use hvac_setpoint::daemon::config::{DaemonConfig, FallbackConfig};
use hvac_setpoint::solver::{self, Method, Mode, PmvWindow, RadiantChoice, ScenarioSolver, SolveOptions};
use hvac_setpoint::study::baselines::{BaselinesConfig, SetpointCurve};
use hvac_setpoint::study::concepts::Family;
use hvac_setpoint::study::policies::Hour;
use hvac_setpoint::study::savings::BaselineStudy;
use hvac_setpoint::study::{self, StudyOptions, StudyResults, curve};
use hvac_setpoint::testing::Edit;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"));
    c.current_dir(root());
    c
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hvac-savings-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn options(quick: bool) -> StudyOptions {
    StudyOptions {
        quick,
        study_file: root().join("config/study.toml"),
        bus_file: root().join("config/bus.toml"),
        baselines_file: Some(root().join("config/baselines.toml")),
        ..StudyOptions::default()
    }
}

/// The study on the bundled year (full, as the README reports it), once.
fn full() -> &'static StudyResults {
    static RUN: OnceLock<StudyResults> = OnceLock::new();
    RUN.get_or_init(|| {
        // The comparison table path in config/baselines.toml is relative to
        // the working directory.
        std::env::set_current_dir(root()).unwrap();
        study::run(&options(false)).unwrap()
    })
}

fn quick() -> &'static StudyResults {
    static RUN: OnceLock<StudyResults> = OnceLock::new();
    RUN.get_or_init(|| {
        std::env::set_current_dir(root()).unwrap();
        study::run(&options(true)).unwrap()
    })
}

fn savings(r: &StudyResults) -> &BaselineStudy {
    r.baselines.as_ref().expect("baselines evaluated")
}

fn family_index(b: &BaselineStudy, f: Family) -> usize {
    b.families.iter().position(|x| x.family == f).unwrap()
}

#[test]
fn fixed_22_reproduces_direct_solves_at_22() {
    let r = quick();
    let b = savings(r);
    let bi = b.baselines.iter().position(|x| x.name == "fixed 22 °C").unwrap();
    let (hp, ptc) = (&r.concepts[1], &r.concepts[0]);
    assert!(hp.family == Family::HpAc && ptc.family == Family::PtcAc);
    let (fhp, fptc) = (family_index(b, Family::HpAc), family_index(b, Family::PtcAc));
    let (mut heating, mut cooling) = (0, 0);
    for (k, s) in r.set.scenarios.iter().enumerate() {
        let h = b.hours[k].baselines[bi][fhp].expect("solved");
        let p = b.hours[k].baselines[bi][fptc].expect("solved");
        // The same balance at T_cab = 22 °C, solved directly.
        let direct = solver::state_at_t_cab(&hp.model, &s.scenario, 22.0, false).unwrap();
        assert!((h.t_cab_c - 22.0).abs() < 1e-9, "{}", h.t_cab_c);
        assert!((h.p_tot_w - direct.p_tot_w).abs() <= 1e-9 * direct.p_tot_w.max(1.0));
        assert!((h.pmv - direct.pmv).abs() < 1e-12 && (h.ppd - direct.ppd).abs() < 1e-9);
        let direct_ptc = solver::state_at_t_cab(&ptc.model, &s.scenario, 22.0, false).unwrap();
        assert!((p.p_tot_w - direct_ptc.p_tot_w).abs() <= 1e-9 * direct_ptc.p_tot_w.max(1.0));
        match direct.mode {
            Mode::Heating => heating += 1,
            Mode::Cooling => cooling += 1,
            Mode::Passive => {}
        }
        // An independent path every 10th hour: the optimisation solver
        // (COBYLA over the coupled Newton balance) asked for exactly the
        // baseline's PMV must land at 22 °C with the same power.
        if k % 10 == 0 {
            let w = PmvWindow::new(h.pmv, h.pmv).unwrap();
            let o = solver::solve(
                &hp.model,
                &s.scenario,
                w,
                SolveOptions {
                    method: Method::Optimize,
                    radiant: RadiantChoice::Off,
                },
            )
            .unwrap()
            .best;
            assert!((o.t_cab_c - 22.0).abs() <= 0.01, "scenario {k}: T_cab {}", o.t_cab_c);
            assert!(
                (o.p_tot_w - h.p_tot_w).abs() <= (1e-3 * h.p_tot_w).max(1.0),
                "scenario {k}: {} vs {}",
                o.p_tot_w,
                h.p_tot_w
            );
        }
    }
    assert!(
        heating > 50 && cooling > 20,
        "{heating} heating, {cooling} cooling hours"
    );

    // `solve --t-cab 22` prints the same state for a scenario of the set.
    let s = &r.set.scenarios[40].scenario;
    let out = bin()
        .args(["solve", "--json", "--hvac", "hp", "--t-cab", "22"])
        .args(["--ambient", &s.t_amb_c.to_string(), "--dni", &s.dni_w_m2.to_string()])
        .args(["--dhi", &s.dhi_w_m2.to_string()])
        .arg(format!("--sun-altitude={}", s.sun_altitude_deg))
        .args([
            "--passengers",
            &s.passengers.to_string(),
            "--door",
            &s.door_open_frac.to_string(),
        ])
        .args(["--shade", &s.zeta_sh.to_string()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let h = b.hours[40].baselines[bi][fhp].unwrap();
    assert!((j["t_cab_c"].as_f64().unwrap() - 22.0).abs() < 1e-9);
    assert!((j["p_tot_w"].as_f64().unwrap() - h.p_tot_w).abs() <= 1e-9 * h.p_tot_w.max(1.0));
    assert!((j["pmv"].as_f64().unwrap() - h.pmv).abs() < 1e-12);
    assert_eq!(j["held_t_cab_c"].as_f64(), Some(22.0));
}

#[test]
fn optimal_setpoints_never_draw_more_at_equal_ppd_nor_with_no_hour_worse() {
    let r = full();
    let b = savings(r);
    assert!(b.failures.is_empty(), "{:?}", &b.failures[..b.failures.len().min(3)]);
    let shipped = BaselinesConfig::load(root().join("config/baselines.toml")).unwrap();
    assert_eq!(b.baselines.len(), shipped.baselines.len());
    assert_eq!(b.families.len(), 4);
    for base in &b.baselines {
        assert_eq!(base.families.len(), 4);
        for f in &base.families {
            let what = format!("{} / {}", base.name, f.family.label());
            let e = &f.equal_ppd;
            assert!(!e.beyond_front, "{what}: beyond the front");
            assert!(
                e.optimal_power_w <= f.baseline.mean_power_w,
                "{what}: at equal PPD the optimum draws {} W, the baseline {} W",
                e.optimal_power_w,
                f.baseline.mean_power_w
            );
            assert!(e.saving_pct >= 0.0 && e.saving_kwh_per_bus_year >= 0.0, "{what}");
            let n = &f.no_hour_worse;
            assert!(
                n.max_pmv_excess <= 1e-6,
                "{what}: an hour worse by {} PMV",
                n.max_pmv_excess
            );
            assert!(n.optimal_ppd_pct <= f.baseline.mean_ppd_pct + 1e-9, "{what}");
            assert!(n.saving_pct >= -1e-6, "{what}: {}", n.saving_pct);
            assert_eq!(f.baseline.hours as usize, r.set.scenarios.len(), "{what}");
        }
    }
    // Hour by hour: the optimum at the baseline's |PMV| never draws more.
    for (bi, base) in b.baselines.iter().enumerate() {
        for fi in 0..4 {
            for h in &b.hours {
                let (opt, bl) = (h.no_worse[bi][fi].unwrap(), h.baselines[bi][fi].unwrap());
                assert!(
                    opt.p_tot_w <= bl.p_tot_w + 1e-6 * bl.p_tot_w + 1e-3,
                    "{} / {fi}: {} W vs {} W",
                    base.name,
                    opt.p_tot_w,
                    bl.p_tot_w
                );
                assert!(opt.pmv.abs() <= bl.pmv.abs() + 1e-6);
            }
        }
    }
    // The heat pump's COP enters only the heating: where no baseline hour
    // heats past neutral, no heating can be saved with no hour worse, and
    // the saving is the same in watts for PTC-AC and HP-AC.
    let (fp, fh) = (family_index(b, Family::PtcAc), family_index(b, Family::HpAc));
    for (bi, base) in b.baselines.iter().enumerate() {
        let warm_heating = b
            .hours
            .iter()
            .filter(|h| h.baselines[bi][fh].is_some_and(|x| x.mode == Mode::Heating && x.pmv > 0.0))
            .count();
        let cooled_past_neutral = b
            .hours
            .iter()
            .filter(|h| h.baselines[bi][fh].is_some_and(|x| x.mode == Mode::Cooling && x.pmv < 0.0))
            .count();
        let watts = |f: usize| {
            let x = &base.families[f];
            x.baseline.mean_power_w - x.no_hour_worse.optimal_power_w
        };
        eprintln!(
            "{}: {warm_heating} heating hours above neutral, {cooled_past_neutral} cooling hours below; \
             saved with no hour worse {:.1} W (PTC-AC), {:.1} W (HP-AC)",
            base.name,
            watts(fp),
            watts(fh)
        );
        if warm_heating == 0 {
            assert!(
                (watts(fp) - watts(fh)).abs() <= 1e-6 * watts(fh).abs().max(1.0),
                "{}",
                base.name
            );
        }
    }
    // The energy per month adds up to the sum over the year's hours.
    for (bi, base) in b.baselines.iter().enumerate() {
        for f in &base.families {
            let months: f64 = f
                .baseline
                .heating_kwh_by_month
                .iter()
                .chain(&f.baseline.cooling_kwh_by_month)
                .sum();
            let fi = family_index(b, f.family);
            let direct: f64 = b
                .hours
                .iter()
                .map(|h| h.baselines[bi][fi].unwrap().p_tot_w)
                .sum::<f64>()
                / 1000.0;
            assert!(
                (months - direct).abs() <= 1e-6 * direct,
                "{}: {months} vs {direct} kWh",
                base.name
            );
        }
    }
}

#[test]
fn derived_curve_lies_between_the_table_and_the_worst_baseline() {
    let r = full();
    let b = savings(r);
    assert!(b.table_note.is_none(), "{:?}", b.table_note);
    let row = |kind: &str| b.side_by_side.iter().find(|x| x.kind == kind).unwrap();
    let (table, curve) = (row("table"), row("curve"));
    let baselines: Vec<_> = b.side_by_side.iter().filter(|x| x.kind == "baseline").collect();
    assert_eq!(baselines.len(), b.baselines.len());
    for (k, c) in curve.cells.iter().enumerate() {
        let t = &table.cells[k];
        let worst_excess = baselines
            .iter()
            .map(|x| x.cells[k].excess_over_front_pct)
            .fold(f64::NEG_INFINITY, f64::max);
        let worst_outside = baselines
            .iter()
            .map(|x| x.cells[k].mean_pmv_outside_window)
            .fold(f64::NEG_INFINITY, f64::max);
        let fam = c.family.label();
        // No worse than the worst shipped baseline: in energy at equal
        // annual mean PPD and in comfort hour by hour.
        assert!(
            c.excess_over_front_pct <= worst_excess,
            "{fam}: curve {} % over the front, worst baseline {worst_excess} %",
            c.excess_over_front_pct
        );
        assert!(c.mean_pmv_outside_window <= worst_outside, "{fam}");
        assert!(
            c.share_outside_window_by_0_1
                <= baselines
                    .iter()
                    .map(|x| x.cells[k].share_outside_window_by_0_1)
                    .fold(0.0, f64::max)
        );
        // No better than the table hour by hour: the table keeps each hour
        // closer to the window.
        assert!(
            t.mean_pmv_outside_window <= c.mean_pmv_outside_window,
            "{fam}: table {} vs curve {} mean PMV outside the window",
            t.mean_pmv_outside_window,
            c.mean_pmv_outside_window
        );
        assert!(t.share_outside_window_by_0_1 <= c.share_outside_window_by_0_1, "{fam}");
        eprintln!(
            "{fam}: over the front at equal PPD: table {:+.2} %, curve {:+.2} %, worst baseline {:+.2} %; \
             mean PMV outside window {}: table {:.4}, curve {:.4}, worst baseline {:.4}",
            t.excess_over_front_pct,
            c.excess_over_front_pct,
            worst_excess,
            b.window_name,
            t.mean_pmv_outside_window,
            c.mean_pmv_outside_window,
            worst_outside
        );
    }
}

#[test]
fn derived_curve_keeps_the_window_on_average_with_the_least_heating_and_cooling() {
    let r = quick();
    let b = savings(r);
    let model = &r.concepts[1].model;
    let scenarios = &r.set.scenarios;
    let w = b.window;
    let breakpoints: Vec<f64> = b.curve.bins.iter().map(|x| x.t_amb_c).collect();
    // Each bin again, by the definition: the hours nearest to its
    // breakpoint, the mean PMV of those the optimum heats (cools) with the
    // cabin held at a constant setpoint.
    let mut checked = 0;
    for bin in &b.curve.bins {
        let ks: Vec<usize> = (0..scenarios.len())
            .filter(|&k| {
                let t = scenarios[k].scenario.t_amb_c;
                let d = (t - bin.t_amb_c).abs();
                breakpoints
                    .iter()
                    .all(|&o| o == bin.t_amb_c || (t - o).abs() > d || ((t - o).abs() == d && o > bin.t_amb_c))
                    && b.window_hours[k].is_some()
            })
            .collect();
        assert_eq!(ks.len(), bin.hours, "bin {}", bin.t_amb_c);
        let mean = |t: f64, heat: bool| {
            let mut v = Vec::new();
            for &k in &ks {
                let wh = b.window_hours[k].as_ref().unwrap();
                let needs = if heat {
                    wh.passive.pmv < w.min
                } else {
                    wh.passive.pmv > w.max
                };
                if !needs {
                    continue;
                }
                let sv = ScenarioSolver::new(model, &scenarios[k].scenario).unwrap();
                let held = if heat {
                    wh.passive.t_cab_c < t
                } else {
                    wh.passive.t_cab_c > t
                };
                v.push(if held {
                    sv.at_t_cab(t, false).unwrap().pmv
                } else {
                    wh.passive.pmv
                });
            }
            v.iter().sum::<f64>() / v.len() as f64
        };
        if bin.heating_hours > 0 {
            assert!(
                mean(bin.heating_setpoint_c, true) >= w.min - 1e-9,
                "bin {}",
                bin.t_amb_c
            );
            assert!(
                mean(bin.heating_setpoint_c - 0.02, true) < w.min,
                "bin {}: not the least",
                bin.t_amb_c
            );
            checked += 1;
        }
        if bin.cooling_hours > 0 && !bin.clash {
            assert!(
                mean(bin.cooling_setpoint_c, false) <= w.max + 1e-9,
                "bin {}",
                bin.t_amb_c
            );
            assert!(
                mean(bin.cooling_setpoint_c + 0.02, false) > w.max,
                "bin {}: not the highest",
                bin.t_amb_c
            );
            checked += 1;
        }
    }
    assert!(checked >= 10, "{checked} bin sides checked");
    // The same derivation from scratch reproduces the study's curve.
    let again = curve::derive(
        model,
        scenarios,
        &curve::window_hours(model, scenarios, w),
        &b.window_name,
        w,
        &breakpoints,
    )
    .unwrap();
    assert_eq!(again.curve(), b.curve.curve());
}

#[test]
fn a_curve_derived_from_other_days_does_as_well_as_the_table() {
    // Derive the curve from the even days of the year, apply it on the odd
    // days, and compare there with the curve derived from the odd days
    // themselves, the exact optimum and the table (HP-AC, window B).
    use chrono::Datelike;
    use hvac_setpoint::study::all_windows;
    use hvac_setpoint::study::hourly::curve_hours;
    use hvac_setpoint::study::policies::{PolicyStats, price};
    let r = full();
    let b = savings(r);
    let fi = family_index(b, Family::HpAc);
    let fam = &b.families[fi];
    let model = &r.concepts[1].model;
    let w = b.window;
    let breakpoints: Vec<f64> = (0..27).map(|i| -25.0 + 2.5 * i as f64).collect();
    let (even, odd): (Vec<usize>, Vec<usize>) =
        (0..r.set.scenarios.len()).partition(|&k| r.set.scenarios[k].local.ordinal().is_multiple_of(2));
    let pick = |ks: &[usize]| ks.iter().map(|&k| r.set.scenarios[k].clone()).collect::<Vec<_>>();
    let (sc_even, sc_odd) = (pick(&even), pick(&odd));
    let wh_even: Vec<_> = even.iter().map(|&k| b.window_hours[k].clone()).collect();
    let wh_odd: Vec<_> = odd.iter().map(|&k| b.window_hours[k].clone()).collect();
    let from_even = curve::derive(model, &sc_even, &wh_even, "B", w, &breakpoints).unwrap();
    let from_odd = curve::derive(model, &sc_odd, &wh_odd, "B", w, &breakpoints).unwrap();
    // The odd days' front over every window.
    let levels = &r.half_widths;
    let level_hours: Vec<_> = sc_odd
        .iter()
        .map(|s| all_windows::level_hour(&ScenarioSolver::new(model, &s.scenario).unwrap(), levels).ok())
        .collect();
    let front = all_windows::front(&all_windows::window_points(&sc_odd, &level_hours, levels, fam));
    let summary = |hours: &mut dyn Iterator<Item = (u32, hvac_setpoint::study::policies::Hour)>| {
        let mut st = PolicyStats::default();
        let mut far = 0usize;
        for (month, h) in hours {
            st.add(month, &h);
            far += usize::from(h.pmv < w.min - 0.1 || h.pmv > w.max + 0.1);
        }
        let (p, ppd) = (st.p_tot_w.annual(), st.ppd_pct.annual());
        (p, ppd, all_windows::excess_over_front_pct(&front, p, ppd), far)
    };
    let applied = |c: &curve::DerivedCurve| {
        let hs = curve_hours(model, &c.curve(), std::slice::from_ref(fam), &sc_odd);
        summary(&mut sc_odd.iter().zip(hs).map(|(s, h)| (s.month, h.unwrap()[0])))
    };
    let (oos, ins) = (applied(&from_even), applied(&from_odd));
    let opt = summary(&mut sc_odd.iter().zip(&wh_odd).map(|(s, h)| {
        (
            s.month,
            price(&h.as_ref().unwrap().optimum, &fam.cop, s.scenario.t_amb_c),
        )
    }));
    eprintln!(
        "odd days, HP-AC: curve from the even days {:.1} W, {:.3} % PPD, {:+.2} % over the front; from the odd \
         days {:.1} W, {:.3} %, {:+.2} %; optimum {:.1} W, {:.3} %, {:+.2} %",
        oos.0, oos.1, oos.2, ins.0, ins.1, ins.2, opt.0, opt.1, opt.2
    );
    assert_eq!(
        oos.3, 0,
        "hours more than 0.1 PMV outside window B with the curve of the other days"
    );
    // Fitted to other days, the curve is still no further above the front
    // than the table (which is fitted to no year) on the same days.
    let table = summary(
        &mut odd
            .iter()
            .map(|&k| (r.set.scenarios[k].month, b.hours[k].table[fi].unwrap())),
    );
    eprintln!(
        "odd days, HP-AC: table {:.1} W, {:.3} %, {:+.2} %",
        table.0, table.1, table.2
    );
    assert!(
        oos.2 <= table.2,
        "curve {:+.2} % vs table {:+.2} % over the front",
        oos.2,
        table.2
    );
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FallbackOnly {
    fallback: FallbackConfig,
}

#[test]
fn curve_output_round_trips_as_the_daemons_fallback() {
    let dir = scratch("curve");
    let csv = dir.join("curve.csv");
    let out = bin()
        .args(["curve", "--window", "B", "--out"])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t_amb_c,heating_setpoint_c,cooling_setpoint_c"));
    let rows: Vec<[f64; 3]> = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    assert!(rows.len() >= 10, "{text}");
    let snippet = std::fs::read_to_string(dir.join("curve.toml")).unwrap();
    let parsed: FallbackOnly = toml::from_str(&snippet).unwrap();
    assert_eq!(parsed.fallback.curve, rows);
    // Spliced into the shipped daemon config in place of its [fallback],
    // it passes the daemon's own validation.
    let daemon = std::fs::read_to_string(root().join("config/daemon.toml")).unwrap();
    let shipped = DaemonConfig::from_toml_str(&daemon, Path::new("config/daemon.toml")).unwrap();
    assert_eq!(parsed.fallback.grace_s, shipped.fallback.grace_s);
    assert_eq!(parsed.fallback.unknown_ambient, shipped.fallback.unknown_ambient);
    let start = daemon.find("[fallback]").unwrap();
    let end = start + daemon[start..].find("\n[inputs").unwrap();
    let spliced = format!("{}{}\n{}", &daemon[..start], snippet, &daemon[end..]);
    let cfg = DaemonConfig::from_toml_str(&spliced, Path::new("spliced/daemon.toml")).unwrap();
    assert_eq!(cfg.fallback.curve, rows);
    // The daemon's interpolation and the study's curve agree everywhere.
    let ours = SetpointCurve { rows: rows.clone() };
    for i in 0..=400 {
        let t = -30.0 + 0.17 * i as f64;
        let (h, c) = ours.setpoints_c(t);
        let (dh, dc) = cfg.fallback.setpoints(Some(t));
        assert!((h - dh).abs() < 1e-12 && (c - dc).abs() < 1e-12, "{t}");
    }
    // The CLI's curve is the study's (same year, window, breakpoints).
    assert_eq!(ours, savings(full()).curve.curve());
    // A window the table does not have is an error naming the choices.
    let out = bin()
        .args(["curve", "--window", "Z", "--out"])
        .arg(dir.join("z.csv"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("operator"), "{err}");
}

#[test]
fn the_daemon_fallback_baseline_is_the_daemons_curve() {
    let daemon = DaemonConfig::from_toml_str(
        &std::fs::read_to_string(root().join("config/daemon.toml")).unwrap(),
        Path::new("config/daemon.toml"),
    )
    .unwrap();
    let cfg = BaselinesConfig::load(root().join("config/baselines.toml")).unwrap();
    let b = cfg.baselines.iter().find(|b| b.name == "daemon fallback").unwrap();
    assert_eq!(b.curve.rows, daemon.fallback.curve);
    for t in [-40.0, -20.0, -3.3, 0.0, 7.5, 22.0, 35.0, 50.0] {
        assert_eq!(b.curve.setpoints_c(t), daemon.fallback.setpoints(Some(t)));
    }
}

#[test]
fn outputs_are_written_and_reproducible() {
    let (a, c) = (scratch("quick-a"), scratch("quick-b"));
    for d in [&a, &c] {
        let out = bin()
            .args(["study", "--quick", "--no-progress", "--out"])
            .arg(d)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    for f in [
        "baselines.csv",
        "baselines_monthly.csv",
        "side_by_side.csv",
        "pmv_windows.csv",
        "derived_curve.csv",
        "fig10_baselines.svg",
    ] {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(c.join(f)).unwrap());
        assert!(!x.is_empty() && x == y, "{f} differs between two runs");
    }
    let svg = std::fs::read_to_string(a.join("fig10_baselines.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert!(doc.descendants().filter(|n| n.is_element()).count() > 200);
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    let bl = s["baselines"].as_array().unwrap();
    assert_eq!(bl.len(), 5);
    for e in bl {
        assert!(e["name"].is_string() && e["source"].as_str().unwrap().len() > 20);
        let concepts = e["concepts"].as_array().unwrap();
        let names: Vec<&str> = concepts.iter().map(|c| c["concept"].as_str().unwrap()).collect();
        assert_eq!(names, ["PTC-AC", "PTC-AC+RH", "HP-AC", "HP-AC+RH"]);
        for c in concepts {
            for k in [
                "mean_power_w",
                "mean_ppd_pct",
                "saving_equal_ppd_pct",
                "saving_no_hour_worse_pct",
            ] {
                assert!(c[k].is_f64(), "{k} in {c}");
            }
        }
    }
    assert_eq!(s["comparison"]["window"], "B");
    let md = std::fs::read_to_string(a.join("summary.md")).unwrap();
    assert!(md.contains("What it saves against today's setpoint curves") && md.contains("UIC 553"));
    // --no-baselines leaves them out.
    let d = scratch("none");
    let out = bin()
        .args(["study", "--quick", "--no-progress", "--no-baselines", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(!d.join("baselines.csv").exists());
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert!(s.get("baselines").is_none());
}

#[test]
fn a_baseline_may_run_the_panels_while_heating() {
    // The same curve with the panels off and "when_heating": on the +RH
    // concepts the panels run in heating hours (the HVAC makes up the
    // rest, the air held at the same setpoint, so the mean radiant
    // temperature and the PMV rise); the concepts without panels do not
    // change.
    let d = scratch("panels");
    let file = d.join("panels.toml");
    let entry = |name: &str, panels: &str| {
        format!(
            "[[baseline]]\nname = \"{name}\"\nsource = \"test: the fixed 22 °C curve\"\n\
             radiant_panels = \"{panels}\"\ncurve = [[0.0, 22.0, 22.0]]\n"
        )
    };
    std::fs::write(
        &file,
        format!(
            "[comparison]\ntable = \"lookup/default.table\"\nwindow = \"B\"\n{}{}",
            entry("off", "off"),
            entry("panels", "when_heating")
        ),
    )
    .unwrap();
    std::env::set_current_dir(root()).unwrap();
    let r = study::run(&StudyOptions {
        baselines_file: Some(file),
        ..options(true)
    })
    .unwrap();
    let b = savings(&r);
    // The same state up to the PMV iteration's last bits (its warm start
    // depends on what the solver evaluated before).
    let same = |x: &Hour, y: &Hour| {
        x.mode == y.mode
            && x.rh_on == y.rh_on
            && (x.p_tot_w - y.p_tot_w).abs() <= 1e-9 * x.p_tot_w.max(1.0)
            && (x.pmv - y.pmv).abs() < 1e-9
    };
    let (mut on, mut heating) = (0, 0);
    for f in Family::ALL {
        let fi = family_index(b, f);
        for h in &b.hours {
            let (off, pan) = (h.baselines[0][fi].unwrap(), h.baselines[1][fi].unwrap());
            assert!((off.t_cab_c - pan.t_cab_c).abs() < 1e-9);
            if !b.families[fi].radiant || off.mode != Mode::Heating {
                assert!(same(&off, &pan), "{}: {off:?} vs {pan:?}", f.label());
                continue;
            }
            heating += 1;
            if pan.rh_on {
                on += 1;
                assert!(pan.pmv > off.pmv, "{}: PMV {} vs {}", f.label(), pan.pmv, off.pmv);
                assert!(pan.q_hvac_w < off.q_hvac_w && pan.q_hvac_w >= 0.0);
            } else {
                assert!(same(&off, &pan), "{}: {off:?} vs {pan:?}", f.label());
            }
        }
    }
    assert!(on > heating / 2, "panels on in {on} of {heating} heating hours");
}

#[test]
fn a_bad_baselines_file_is_named() {
    let d = scratch("bad");
    let text = std::fs::read_to_string(root().join("config/baselines.toml")).unwrap();
    let bad = d.join("mine.toml");
    std::fs::write(
        &bad,
        text.replacen("curve = [[0.0, 22.0, 22.0]]", "curve = [[0.0, 23.0, 22.0]]", 1),
    )
    .unwrap();
    let out = bin()
        .args(["study", "--quick", "--no-progress", "--baselines"])
        .arg(&bad)
        .arg("--out")
        .arg(d.join("o"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("mine.toml") && err.contains("baseline[1].curve[1]"),
        "{err}"
    );
    std::fs::write(&bad, text.edit("window = \"B\"", "window = \"nope\"")).unwrap();
    let out = bin()
        .args(["study", "--quick", "--no-progress", "--baselines"])
        .arg(&bad)
        .arg("--out")
        .arg(d.join("o"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("nope") && err.contains("mine.toml"),
        "{err}"
    );
}
