//! `hvac-setpoint study`: the year-round study of the paper's Secs. 4–5 as
//! one command; a thin front over [`crate::study`].

use std::path::PathBuf;

use std::io::Write;

use clap::Args;

use crate::study::config::DstRule;
use crate::study::report::files;
use crate::study::{self, StudyOptions};

#[derive(Debug, Args)]
#[command(after_long_help = "\
What it does:
  1. Scenarios: every hour of the weather year inside the service hours
     (local time) is one scenario: T∞, DNI, DHI from the file, the sun's
     altitude (NREL SPA), the month's shading from the bus file, and a
     passenger count and door-open fraction drawn from the documented
     distributions of the study file (fixed seed: the same set on every
     machine).
  2. Every scenario is solved exactly for PTC-AC and HP-AC, each without
     and with radiant ceiling heaters of every size and temperature of the
     sweep, at every PMV window [−w, w] of the study file.
  3. Sensitivity: every listed bus parameter ±1 % (HP-AC, PMV ±1).
  4. Averages as in the paper's Sec. 4.3 (monthly means, then the mean of
     the months; PPD, not PMV).
  5. Savings against today's setpoint curves (config/baselines.toml, or
     --baselines FILE with your own curves): each baseline curve held by a
     thermostat in every hour, for PTC-AC, HP-AC and each with radiant
     panels; the savings of the optimal setpoints at equal annual mean PPD
     (read off the Pareto front) and with no hour less comfortable (each
     hour's optimum within the baseline's |PMV|), in % and kWh per bus and
     year; side by side at the comparison window: the exact optimum, the
     setpoint table queried hour by hour, a single-input curve derived from
     the optimal states (see `hvac-setpoint curve`) and the baselines.

Outputs in --out DIR:
  scenarios.csv          the scenario set
  scenario_results.csv   per scenario: HP-AC state, PTC-AC power (PMV ±1)
  monthly.csv            Fig. 7 data          fig7_monthly.svg
  pareto.csv             Fig. 8 data          fig8_pareto.svg
  savings_by_window.csv  savings at every window
  sensitivity.csv        Fig. 9 data          fig9_sensitivity.svg
  fig3_scenarios.svg     scenario overview
  failures.csv           solves that failed (header only when none)
  baselines.csv          every baseline × concept: power, PPD, hours outside
                         PMV ±0.5 / ±1, savings at equal PPD and with no
                         hour worse (% and kWh per bus-year)
  baselines_monthly.csv  heating and cooling energy per month (kWh)
  side_by_side.csv       optimum, table, derived curve, baselines
  derived_curve.csv      t_amb_c,heating_setpoint_c,cooling_setpoint_c
  fig10_baselines.svg    the curves over the optimal hourly setpoints, and
                         the baselines as points on the Pareto plot
  summary.md             headline numbers beside the paper's, and why they differ
  summary.json           the same numbers (scenarios, hp_vs_ptc_saving_pct,
                         rh_with_ptc_saving_pct, rh_with_hp_saving_pct,
                         heating_to_cooling_heat_ratio, sensitivity, baselines,
                         comparison, runtime_s, …)

--quick runs the documented subset of the study file's [quick] table
(every 20th scenario, 5 windows, one radiant configuration per concept,
the full sensitivity) in a few seconds.

Examples:
  hvac-setpoint study --out study-out
  hvac-setpoint study --quick --out /tmp/quick
  hvac-setpoint study --weather my_tmy.csv --lat 47.37 --lon 8.54 --out zurich
  hvac-setpoint study --scenarios-only --out /tmp/sc")]
pub struct StudyArgs {
    /// Output directory (created if missing; files in it are replaced).
    #[arg(long)]
    pub out: PathBuf,
    /// Run the documented subset of the study file's [quick] table.
    #[arg(long)]
    pub quick: bool,
    /// Write only the scenario set (scenarios.csv, fig3_scenarios.svg).
    #[arg(long)]
    pub scenarios_only: bool,
    /// Weather file (PVGIS hourly CSV with time(UTC), T2m, Gb(n), Gd(h));
    /// default: the study file's location.weather_file.
    #[arg(long)]
    pub weather: Option<PathBuf>,
    /// Latitude (degrees north); default: the weather file's header, or the
    /// study file's location.
    #[arg(long, allow_hyphen_values = true)]
    pub lat: Option<f64>,
    /// Longitude (degrees east); default as for --lat.
    #[arg(long, allow_hyphen_values = true)]
    pub lon: Option<f64>,
    /// Standard-time UTC offset of the local civil time (hours), for the
    /// service hours and day types; default: the study file's.
    #[arg(long, allow_hyphen_values = true)]
    pub utc_offset: Option<f64>,
    /// Summer-time rule of the local civil time; default: the study file's.
    #[arg(long, value_enum)]
    pub dst: Option<DstRule>,
    /// Study configuration file.
    #[arg(long, default_value = crate::study::config::DEFAULT_STUDY_FILE)]
    pub study: PathBuf,
    /// Bus parameter file.
    #[arg(long, default_value = crate::config::DEFAULT_BUS_FILE)]
    pub bus: PathBuf,
    /// Baseline setpoint curves to measure the savings against (format:
    /// config/baselines.toml).
    #[arg(long, default_value = crate::study::baselines::DEFAULT_BASELINES_FILE)]
    pub baselines: PathBuf,
    /// Leave the savings against the baselines out.
    #[arg(long, conflicts_with = "baselines")]
    pub no_baselines: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar (it is also hidden when stderr is not a terminal).
    #[arg(long)]
    pub no_progress: bool,
}

pub fn run(a: StudyArgs) -> anyhow::Result<()> {
    let mut w = super::stdout();
    if let Some(lat) = a.lat
        && !(-90.0..=90.0).contains(&lat)
    {
        anyhow::bail!("--lat {lat} is outside −90…90°");
    }
    if let Some(lon) = a.lon
        && !(-180.0..=180.0).contains(&lon)
    {
        anyhow::bail!("--lon {lon} is outside −180…180° (east positive)");
    }
    if let Some(h) = a.utc_offset
        && !(-12.0..=14.0).contains(&h)
    {
        anyhow::bail!("--utc-offset {h} is not a UTC offset in hours (−12…14)");
    }
    let opts = StudyOptions {
        study_file: a.study,
        bus_file: a.bus,
        weather_file: a.weather,
        lat_deg: a.lat,
        lon_deg: a.lon,
        utc_offset_h: a.utc_offset,
        dst: a.dst,
        quick: a.quick,
        scenarios_only: a.scenarios_only,
        baselines_file: (!a.no_baselines).then_some(a.baselines),
        progress: !a.no_progress,
    };
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = a.threads {
        if n == 0 {
            anyhow::bail!("--threads must be at least 1");
        }
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start worker threads: {e}"))?;
    let r = pool.install(|| study::run_and_write(&opts, &a.out))?;
    let out = a.out.display();
    writeln!(
        w,
        "{} scenarios{} → {out}/{}",
        r.set.scenarios.len(),
        if r.quick { " (quick subset)" } else { "" },
        files::SCENARIOS
    )?;
    if let (Some(h), Some(sens)) = (&r.headline, &r.sensitivity) {
        writeln!(w, "PMV window ±{}:", h.half_width)?;
        writeln!(w, "  HP-AC saving over PTC-AC          {:6.1} %", h.hp_vs_ptc.pct)?;
        writeln!(w, "  radiant heaters added to PTC-AC   {:6.1} %", h.rh_with_ptc.pct)?;
        writeln!(w, "  radiant heaters added to HP-AC    {:6.1} %", h.rh_with_hp.pct)?;
        writeln!(
            w,
            "  heating / cooling heat            {:6.1}",
            h.heating_to_cooling_heat_ratio
        )?;
        if let Some(top) = sens.rows.first() {
            writeln!(
                w,
                "  largest sensitivity: {} ({:+.2} % / {:+.2} %)",
                top.parameter, top.up_pct, top.down_pct
            )?;
        }
        writeln!(
            w,
            "  solves {} (failed {}), max |residual| {:.1e} W",
            h.solves, h.failed_solves, h.max_abs_residual_w
        )?;
        writeln!(
            w,
            "summary → {out}/{} and {out}/{}",
            files::SUMMARY_MD,
            files::SUMMARY_JSON
        )?;
    }
    if let Some(b) = &r.baselines {
        writeln!(
            w,
            "Savings of the optimal setpoints against {} baselines:",
            b.baselines.len()
        )?;
        for base in &b.baselines {
            let cells: Vec<String> = base
                .families
                .iter()
                .map(|f| {
                    format!(
                        "{} {:.1} % at equal PPD, {:.1} % no hour worse",
                        f.family.label(),
                        f.equal_ppd.saving_pct,
                        f.no_hour_worse.saving_pct
                    )
                })
                .collect();
            writeln!(w, "  {:<20} {}", base.name, cells.join("; "))?;
        }
        writeln!(
            w,
            "  → {out}/{} and {out}/{}",
            crate::study::baseline_report::files::BASELINES,
            crate::study::baseline_report::files::SIDE_BY_SIDE
        )?;
    }
    writeln!(w, "runtime_s {:.2}", r.runtime_s)?;
    w.flush()?;
    Ok(())
}
