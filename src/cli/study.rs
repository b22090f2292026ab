//! `hvac-setpoint study`: the year-round study of the paper's Secs. 4–5 as
//! one command; a thin front over [`crate::study`].

use std::path::PathBuf;

use std::io::Write;

use clap::Args;

use crate::defaults;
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

Climate study (--climates, or --weather more than once):
  every climate of config/climates.toml × every concept: PTC-AC, today's
  heat pump, R744, R134a and R1234yf heat pumps (config/hvac/), each heat
  pump with and without its PTC backup, each with and without radiant
  panels, with the units' heating and cooling capacities (hours the bus
  cannot hold the window are counted as unmet, with their PMV); the
  tipping points (the winner per climate and by how much); the sizing
  sweep of each heat pump's heating capacity with the exact smallest
  capacity that holds the window. Extra outputs: climates.csv,
  tipping_points.csv, sizing.csv, sizing_required.csv, fig11_climates.svg,
  fig12_sizing.svg, and the Climates and Sizing sections of
  summary.md (the `climates` object of summary.json). With --ventilated,
  on the bus with its cabin air: the water and CO2 balances at each
  hour's outdoor humidity, the fixed fresh air per passenger of today's
  buses, the coil's latent heat priced with the sensible, so that the
  tipping points, unmet hours and sizing include them.

Dynamic year (--dynamic): every climate (or --weather file) × the daemon
and each baseline: every service day through the dynamic bus (a bus soaked
overnight, the doors at each stop, the unit's PI, the daemon's own
pipeline) against the steady state for the same hours; --quick every 20th
day. Outputs: dynamic_year.csv, dynamic_savings.csv, dynamic_summary.md,
dynamic_summary.json.

Cabin air (--cabin-air): every climate (or --weather file) × three
cabins: the paper's dry one, the water and CO2 balances at the hour's
own humidity with the bus file's fixed fresh air per passenger, and with
the fresh air chosen on demand (CO2 within its limit, free cooling);
energy, unmet hours, latent heat, cabin humidity and CO2. Outputs:
cabin_air.csv, cabin_air_monthly.csv, cabin_air_summary.md,
cabin_air_summary.json, fig13_cabin_air.svg.

--quick runs the documented subset of the study file's [quick] table
(every 20th scenario, 5 windows, one radiant configuration per concept,
the full sensitivity) in a few seconds.

Examples:
  hvac-setpoint study --out study-out
  hvac-setpoint study --quick --out /tmp/quick
  hvac-setpoint study --weather my_tmy.csv --lat 47.37 --lon 8.54 --out zurich
  hvac-setpoint study --weather data/weather/USA_IL_Chicago.OHare.Intl.AP.725300_TMY3.epw --dst us --out chicago
  hvac-setpoint study --climates --out climates
  hvac-setpoint study --climates --ventilated --out climates-ventilated
  hvac-setpoint study --dynamic --out dynamic
  hvac-setpoint study --cabin-air --out cabin-air
  hvac-setpoint study --weather a.epw --weather b.csv --out two-climates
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
    /// Weather file: PVGIS CSV, NREL TMY3 CSV, TMY2 or EnergyPlus EPW (the
    /// format is recognised from the content); default: the study file's
    /// location.weather_file. Given once: the whole study on that year.
    /// Given more than once (or with --climates): the climate study on
    /// these years, the main study on the study file's.
    #[arg(long)]
    pub weather: Vec<PathBuf>,
    /// Also run the climate study: every climate of
    /// --climates-file (or every --weather file) × every concept of its
    /// systems, the tipping points and the heat pumps' sizing sweep.
    #[arg(long)]
    pub climates: bool,
    /// With the climate study: the bus with its cabin air (the bus file's
    /// [cabin_air] water and CO2 balances at each hour's outdoor humidity
    /// and pressure, with the fixed fresh air per passenger) instead of
    /// the paper's dry cabin.
    #[arg(long, conflicts_with_all = ["dynamic", "cabin_air"])]
    pub ventilated: bool,
    /// The dynamic bus over the year instead: every service day of every
    /// climate (or --weather file) closed loop under the daemon and each
    /// baseline, against the steady state for the same hours
    /// (dynamic_year.csv, dynamic_savings.csv, dynamic_summary.md/.json).
    #[arg(long, conflicts_with_all = ["climates", "scenarios_only"])]
    pub dynamic: bool,
    /// The cabin air over the year instead: every climate (or --weather
    /// file), the paper's dry cabin against the water and CO2 balances
    /// with fixed and with demand-controlled fresh air (cabin_air.csv,
    /// cabin_air_monthly.csv, cabin_air_summary.md/.json,
    /// fig13_cabin_air.svg).
    #[arg(long, conflicts_with_all = ["climates", "scenarios_only", "dynamic"])]
    pub cabin_air: bool,
    /// The climate study's configuration: climates, HVAC systems (unit
    /// files of config/hvac/), variants, windows, sizing sweep (default:
    /// the first of config/climates.toml, /etc/hvac-setpoint/climates.toml,
    /// the built-in copy).
    #[arg(long)]
    pub climates_file: Option<PathBuf>,
    #[command(flatten)]
    pub year: super::year::YearArgs,
    /// Baseline setpoint curves to measure the savings against, in the
    /// format of config/baselines.toml (default: the first of
    /// config/baselines.toml, /etc/hvac-setpoint/baselines.toml, the
    /// built-in copy).
    #[arg(long)]
    pub baselines: Option<PathBuf>,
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

/// The steady-state study; `--dynamic` is dispatched to `dynamic_year::run`
/// by the command table in `cli/mod.rs`.
pub fn run(a: StudyArgs) -> anyhow::Result<()> {
    let mut w = super::stdout();
    a.year.check()?;
    let climate_study = a.climates || a.weather.len() > 1;
    if a.ventilated && !climate_study {
        anyhow::bail!(
            "--ventilated applies to the climate study: add --climates (or give --weather more than once); \
             for the cabin air of one year use --cabin-air"
        );
    }
    let (main_weather, climate_weather) = if climate_study {
        (None, a.weather.clone())
    } else {
        (a.weather.first().cloned(), Vec::new())
    };
    if climate_study && a.year.sets_the_place() {
        anyhow::bail!(
            "--lat, --lon, --utc-offset and --dst apply to one --weather file; the climate study takes each \
             climate's place and clock from its file and config/climates.toml"
        );
    }
    let (study_file, bus_file) = (a.year.study_file(), a.year.bus_file());
    let baselines = (!a.no_baselines).then(|| defaults::find("baselines.toml", a.baselines.as_deref(), "--baselines"));
    let climates =
        climate_study.then(|| defaults::find("climates.toml", a.climates_file.as_deref(), "--climates-file"));
    let named = [
        ("study file", Some(&study_file)),
        ("bus file", Some(&bus_file)),
        ("baselines file", baselines.as_ref()),
        ("climates file", climates.as_ref()),
    ];
    for (role, f) in named {
        if let Some(f) = f {
            super::defaults::using(role, f);
        }
    }
    if main_weather.is_none() {
        let study = crate::study::config::StudyConfig::load(&study_file.path)?;
        super::year::check_weather_file(&study, &study_file, None)?;
    }
    let opts = StudyOptions {
        quick: a.quick,
        scenarios_only: a.scenarios_only,
        baselines_file: baselines.map(|f| f.path),
        climates: climates.map(|f| crate::study::climates::ClimateOptions {
            climates_file: f.path,
            weather_files: climate_weather,
            quick: a.quick,
            ventilated: a.ventilated,
        }),
        progress: !a.no_progress,
        ..a.year.options(main_weather)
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
            crate::study::savings::baseline_report::files::BASELINES,
            crate::study::savings::baseline_report::files::SIDE_BY_SIDE
        )?;
    }
    if let Some(c) = &r.climates {
        use crate::study::climates::report as cr;
        writeln!(
            w,
            "Climates ({} × {} concepts, PMV ±{}): winner, MWh per bus and year",
            c.climates.len(),
            c.climates.first().map_or(0, |x| x.concepts.len()),
            c.half_widths[0]
        )?;
        for t in cr::tipping(c, 0) {
            let cl = &c.climates[t.climate];
            writeln!(
                w,
                "  {:<28} {} {:.1}{}; {:.1} s",
                cl.spec.name,
                t.winner,
                t.winner_fig.energy_kwh / 1000.0,
                if t.winner_fig.unmet_h > 0 {
                    format!(" ({} h unmet)", t.winner_fig.unmet_h)
                } else {
                    String::new()
                },
                cl.runtime_s
            )?;
        }
        writeln!(
            w,
            "  → {out}/{}, {out}/{}, {out}/{}; climate study {:.2} s",
            cr::files::CLIMATES,
            cr::files::TIPPING,
            cr::files::SIZING,
            c.runtime_s
        )?;
    }
    writeln!(w, "runtime_s {:.2}", r.runtime_s)?;
    w.flush()?;
    Ok(())
}
