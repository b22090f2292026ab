//! `hvac-setpoint study --dynamic`: the paper's time-scale claim tested
//! (issue 23's part 4): for every climate of config/climates.toml (or
//! every --weather file), every service day of the year closed loop
//! through the dynamic bus, under the daemon and each baseline, against
//! the steady state's prediction for the same hours; a thin front over
//! [`crate::closed_loop::year`] that writes its tables.

use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, anyhow};
use serde_json::json;

use super::study::StudyArgs;
use crate::baseline::BaselinesConfig;
use crate::closed_loop::year::{DaemonInputs, PolicyYear, YearPolicy, YearPolicyKind, run_year, savings_pct};
use crate::dynamic::run::DynamicBus;
use crate::physics::config::BusConfig;
use crate::physics::model::BusModel;
use crate::solver::PmvWindow;
use crate::study::climates::config::ClimatesConfig;

/// Output files in --out.
pub mod files {
    pub const POLICIES: &str = "dynamic_year.csv";
    pub const SAVINGS: &str = "dynamic_savings.csv";
    pub const SUMMARY_MD: &str = "dynamic_summary.md";
    pub const SUMMARY_JSON: &str = "dynamic_summary.json";
}

/// `--quick`: every this many service days (about 18 of a year).
pub const QUICK_DAY_STRIDE: usize = 20;

/// The name the daemon policy goes by in the tables.
const DAEMON: &str = "daemon";

struct ClimateYear {
    name: String,
    policies: Vec<PolicyYear>,
    runtime_s: f64,
}

pub fn run(a: &StudyArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let (study_file, bus_file) = (a.year.study_file(), a.year.bus_file());
    let climates_file = crate::defaults::find("climates.toml", a.climates_file.as_deref(), "--climates-file");
    let baselines_file = crate::defaults::find("baselines.toml", a.baselines.as_deref(), "--baselines");
    let daemon_file = crate::defaults::find("daemon.toml", None, "--daemon-config");
    let table_file = crate::defaults::find_table(None, "--table").map_err(|m| anyhow!(m))?;
    for (role, f) in [
        ("study file", &study_file),
        ("bus file", &bus_file),
        ("climates file", &climates_file),
        ("baselines file", &baselines_file),
        ("daemon config", &daemon_file),
        ("setpoint table", &table_file),
    ] {
        super::defaults::using(role, f);
    }
    let study = crate::study::config::StudyConfig::load(&study_file.path)?;
    let cfg = BusConfig::load(&bus_file.path)?;
    let hvac = super::simulate::hvac_system(&cfg, None)?;
    let model = BusModel::new(cfg)
        .with_context(|| bus_file.path.display().to_string())?
        .with_heating(hvac.cop.heating);
    let bus =
        DynamicBus::new(&model, &hvac, PmvWindow::DEFAULT).map_err(|e| anyhow!("{}: {e}", bus_file.path.display()))?;
    let daemon_cfg = crate::daemon::config::DaemonConfig::load(&daemon_file.path)?;
    let table = crate::table::Table::load(&table_file.path)?;
    let daemon = DaemonInputs {
        config: &daemon_cfg,
        table: &table,
    };
    let mut policies = vec![YearPolicy {
        name: DAEMON.into(),
        kind: YearPolicyKind::Daemon,
    }];
    if !a.no_baselines {
        let b = BaselinesConfig::load(&baselines_file.path)?;
        policies.extend(b.baselines.iter().map(|b| YearPolicy {
            name: b.name.clone(),
            kind: YearPolicyKind::Curve {
                curve: b.curve.clone(),
                panels: b.radiant_panels.into(),
            },
        }));
    }
    let climates = ClimatesConfig::load(&climates_file.path)?;
    let specs = crate::study::climates::climates_to_run(&climates, &a.weather);
    let stride = if a.quick { QUICK_DAY_STRIDE } else { 1 };
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = a.threads {
        anyhow::ensure!(n > 0, "--threads must be at least 1");
        pool = pool.num_threads(n);
    }
    let pool = pool.build().map_err(|e| anyhow!("cannot start worker threads: {e}"))?;
    let mut results = Vec::new();
    let mut w = super::stdout();
    for spec in &specs {
        let t0 = Instant::now();
        let (set, ..) = crate::study::climates::climate_scenarios(spec, &study, &model, false)?;
        let policies = pool
            .install(|| run_year(&bus, &set.scenarios, &policies, Some(&daemon), stride))
            .map_err(|e| anyhow!("{}: {e}", spec.weather_file.display()))?;
        let c = ClimateYear {
            name: spec.name.clone(),
            policies,
            runtime_s: t0.elapsed().as_secs_f64(),
        };
        let d = &c.policies[0];
        writeln!(
            w,
            "{:<28} {} days: daemon {:.1} kWh/day dynamic, {:.1} steady ({:+.1} %); {:.1} s",
            c.name,
            d.days,
            d.dynamic.energy_kwh / d.days.max(1) as f64,
            d.steady.energy_kwh / d.days.max(1) as f64,
            d.dynamic_excess_pct(),
            c.runtime_s
        )?;
        w.flush()?;
        results.push(c);
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let out = &a.out;
    write(out, files::POLICIES, &policies_csv(&results))?;
    write(out, files::SAVINGS, &savings_csv(&results))?;
    let runtime_s = started.elapsed().as_secs_f64();
    write(out, files::SUMMARY_MD, &summary_md(&results, a.quick, runtime_s))?;
    let json = summary_json(&results, a.quick, runtime_s);
    write(out, files::SUMMARY_JSON, &(serde_json::to_string_pretty(&json)? + "\n"))?;
    writeln!(
        w,
        "→ {0}/{1}, {0}/{2}, {0}/{3}, {0}/{4}; runtime_s {runtime_s:.1}",
        out.display(),
        files::POLICIES,
        files::SAVINGS,
        files::SUMMARY_MD,
        files::SUMMARY_JSON
    )?;
    w.flush()?;
    Ok(())
}

fn write(dir: &Path, name: &str, text: &str) -> anyhow::Result<()> {
    let p = dir.join(name);
    std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))
}

fn quote(s: &str) -> String {
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn per_day(kwh: f64, days: usize) -> f64 {
    kwh / days.max(1) as f64
}

fn policies_csv(r: &[ClimateYear]) -> String {
    let mut s = String::from(
        "climate,policy,days,hours,steady_kwh_per_day,dynamic_kwh_per_day,dynamic_excess_pct,\
         steady_first_hour_kwh_per_day,dynamic_first_hour_kwh_per_day,steady_outside_window_h_per_day,\
         dynamic_outside_window_h_per_day,dynamic_first_hour_outside_window_h_per_day,\
         mean_time_to_window_min,days_never_in_window,failed_hours\n",
    );
    for c in r {
        for p in &c.policies {
            let d = p.days;
            let _ = writeln!(
                s,
                "{},{},{},{},{:.4},{:.4},{:.2},{:.4},{:.4},{:.4},{:.4},{:.4},{},{},{}",
                quote(&c.name),
                quote(&p.policy),
                d,
                p.hours,
                per_day(p.steady.energy_kwh, d),
                per_day(p.dynamic.energy_kwh, d),
                p.dynamic_excess_pct(),
                per_day(p.steady_first_hour_kwh, d),
                per_day(p.dynamic_first_hour_kwh, d),
                per_day(p.steady.outside_window_h, d),
                per_day(p.dynamic.outside_window_h, d),
                per_day(p.dynamic_first_hour_outside_h, d),
                p.mean_time_to_window_min.map_or(String::new(), |m| format!("{m:.1}")),
                p.days_never_in_window,
                p.failed_hours
            );
        }
    }
    s
}

/// The daemon's saving against each baseline, steady and dynamic.
fn savings_rows(c: &ClimateYear) -> Vec<(&str, f64, f64)> {
    let Some(d) = c.policies.iter().find(|p| p.policy == DAEMON) else {
        return Vec::new();
    };
    c.policies
        .iter()
        .filter(|p| p.policy != DAEMON)
        .map(|b| {
            let (ss, dy) = savings_pct(b, d);
            (b.policy.as_str(), ss, dy)
        })
        .collect()
}

fn savings_csv(r: &[ClimateYear]) -> String {
    let mut s = String::from("climate,baseline,steady_saving_pct,dynamic_saving_pct,difference_pp\n");
    for c in r {
        for (b, ss, dy) in savings_rows(c) {
            let _ = writeln!(s, "{},{},{ss:.2},{dy:.2},{:.2}", quote(&c.name), quote(b), dy - ss);
        }
    }
    s
}

fn summary_md(r: &[ClimateYear], quick: bool, runtime_s: f64) -> String {
    let mut s = String::from("# The dynamic bus over the year, against the steady state\n\n");
    let _ = writeln!(
        s,
        "{}Every service day from a bus soaked overnight at the first hour's ambient temperature, \
         the doors opening at each stop, closed loop; the steady state holds each hour's mean \
         conditions at the same policy's setpoints. Energy in kWh per service day; \
         `excess` = (dynamic − steady) / steady.\n",
        if quick {
            format!("Quick subset: every {QUICK_DAY_STRIDE}th service day. ")
        } else {
            String::new()
        }
    );
    s.push_str("| climate | policy | days | steady kWh/day | dynamic kWh/day | excess | first hour's extra kWh/day | PMV outside h/day steady / dynamic | time to window |\n");
    s.push_str("|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for c in r {
        for p in &c.policies {
            let d = p.days;
            let first = format!("{:+.2}", per_day(p.dynamic_first_hour_kwh - p.steady_first_hour_kwh, d));
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.1} | {:.1} | {:+.1} % | {} | {:.2} / {:.2} | {} |",
                c.name,
                p.policy,
                d,
                per_day(p.steady.energy_kwh, d),
                per_day(p.dynamic.energy_kwh, d),
                p.dynamic_excess_pct(),
                first,
                per_day(p.steady.outside_window_h, d),
                per_day(p.dynamic.outside_window_h, d),
                p.mean_time_to_window_min
                    .map_or("never".into(), |m| format!("{m:.0} min")),
            );
        }
    }
    s.push_str("\n## The daemon's saving against each baseline\n\n");
    s.push_str("| climate | baseline | steady state | dynamic | difference |\n|---|---|---:|---:|---:|\n");
    for c in r {
        for (b, ss, dy) in savings_rows(c) {
            let _ = writeln!(s, "| {} | {b} | {ss:.1} % | {dy:.1} % | {:+.1} pp |", c.name, dy - ss);
        }
    }
    let _ = writeln!(s, "\nruntime {runtime_s:.1} s");
    s
}

fn summary_json(r: &[ClimateYear], quick: bool, runtime_s: f64) -> serde_json::Value {
    let climates: Vec<_> = r
        .iter()
        .map(|c| {
            let savings: Vec<_> = savings_rows(c)
                .into_iter()
                .map(|(b, ss, dy)| json!({"baseline": b, "steady_saving_pct": ss, "dynamic_saving_pct": dy}))
                .collect();
            json!({
                "climate": c.name,
                "runtime_s": c.runtime_s,
                "policies": c.policies,
                "daemon_savings": savings,
            })
        })
        .collect();
    json!({
        "quick": quick,
        "day_stride": if quick { QUICK_DAY_STRIDE } else { 1 },
        "climates": climates,
        "runtime_s": runtime_s,
    })
}
