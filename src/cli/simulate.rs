//! `hvac-setpoint simulate`: the dynamic bus in closed loop, under
//! constant conditions or through service days of a weather year, with
//! the setpoints of a policy; a summary (text or JSON) and the time
//! series as CSV.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow, bail};
use chrono::{Datelike, NaiveDate, Timelike};
use clap::Args;
use serde::Serialize;

use super::solve::HvacArg;
use crate::baseline::{BaselinesConfig, SetpointCurve};
use crate::can::candump::Timestamp;
use crate::closed_loop::daemon_policy::Daemon;
use crate::dynamic::candump::{Segment, TrafficOptions, write_traffic};
use crate::dynamic::plot::run_svg;
use crate::dynamic::policy::{Curve, Fixed, Panels};
use crate::dynamic::run::{Constant, DynamicBus, Moment, Policy, Run, RunOptions, Sample, Start, Summary, simulate};
use crate::dynamic::service::{ServiceDay, days};
use crate::hvac::{HvacSystem, HvacUnit};
use crate::physics::config::{BusConfig, Heating};
use crate::physics::model::{BusModel, Scenario};
use crate::solver::{PmvWindow, RadiantChoice};

#[derive(Debug, Args)]
#[command(after_long_help = "\
Examples:
  hvac-setpoint simulate --ambient -10 --passengers 40 --door 0.1 --hours 3 --policy fixed:20 --json
  hvac-setpoint simulate --ambient 32 --ghi 700 --hours 2 --policy daemon --out run.csv
  hvac-setpoint simulate --date 2023-01-16 --policy baseline:'VDV 236 (heating 20 °C)' --json
  hvac-setpoint simulate --weather data/weather/12839.tm2 --date 2023-07-01 --days 7 --policy daemon
  hvac-setpoint simulate --date 2023-01-16 --policy daemon --candump day.log --plot day.svg

Policies: fixed:T_CAB_C (heating and cooling setpoint T), curve:FILE (a CSV
t_amb_c,heating_setpoint_c,cooling_setpoint_c as `hvac-setpoint curve`
writes), baseline:NAME (a curve of --baselines), daemon (the daemon's own
pipeline on --table with --daemon-config, fed the simulated bus's signals).

With --date the conditions are the study's hourly scenarios of the weather
year (--weather, or the study file's), service hours only, the doors opening
at a stop every 2 min for the hour's door fraction; each day starts from a
bus soaked at the first hour's ambient temperature unless --start-cabin-c.
Without --date they are constant (--ambient, --ghi, --passengers, --door as
a mean door fraction) for --hours.

--candump writes the frames the simulated bus sends (AMB with the cabin
temperature, AMB2, DC1, DC2, the passenger counter, HVAC_POWER with the
unit's and the panels' electric power) through the bundled config/bus.dbc,
a --date run from its first service hour in UTC (later days on the
following dates), constant conditions from 2024-01-01 00:00 UTC; `hvac-setpoint replay` reads it. About 4.3 MB per hour.

The HVAC unit's capacity and COP come from config/hvac/today.toml (its heat
pump and AC; --hvac ptc heats with config/hvac/ptc.toml), the heat
capacities and the controller from the bus file's [dynamic] section.")]
pub struct SimulateArgs {
    /// Ambient temperature (°C), constant conditions.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub ambient: f64,
    /// Global horizontal irradiance (W/m²), split as `solve --ghi` does.
    #[arg(long, default_value_t = 0.0)]
    pub ghi: f64,
    /// Passengers on board.
    #[arg(long, default_value_t = 30.0)]
    pub passengers: f64,
    /// Mean fraction of time the doors are open, 0…1.
    #[arg(long, default_value_t = 0.1)]
    pub door: f64,
    /// Duration of a constant-conditions run (h).
    #[arg(long, default_value_t = 2.0)]
    pub hours: f64,
    /// Where the setpoints come from: fixed:T, curve:FILE, baseline:NAME,
    /// daemon.
    #[arg(long, default_value = "daemon")]
    pub policy: String,
    /// Every reservoir at this temperature at the start (°C) instead of
    /// soaked at the ambient temperature.
    #[arg(long, allow_hyphen_values = true)]
    pub start_cabin_c: Option<f64>,
    /// Service days from this date (YYYY-MM-DD, local) of the weather year;
    /// matched by month and day (a typical year's months come from
    /// different years).
    #[arg(long)]
    pub date: Option<String>,
    /// Number of service days from --date.
    #[arg(long, default_value_t = 1, requires = "date")]
    pub days: u32,
    /// Weather file (PVGIS, TMY2, TMY3, EPW; default: the study file's).
    #[arg(long, requires = "date")]
    pub weather: Option<PathBuf>,
    /// Study file for the service hours, passengers and doors of --date.
    #[arg(long)]
    pub study: Option<PathBuf>,
    /// Heating concept.
    #[arg(long, value_enum)]
    pub hvac: Option<HvacArg>,
    /// Radiant panels for fixed: policies (auto: while the unit heats).
    #[arg(long, value_enum, default_value_t = RadiantChoice::Auto)]
    pub radiant: RadiantChoice,
    /// Bus parameter file (needs a [dynamic] section).
    #[arg(long)]
    pub bus: Option<PathBuf>,
    /// Setpoint table for the daemon policy.
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Daemon config for the daemon policy.
    #[arg(long)]
    pub daemon_config: Option<PathBuf>,
    /// Baselines file for baseline: policies.
    #[arg(long)]
    pub baselines: Option<PathBuf>,
    /// Write the time series (every second) as CSV.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the simulated bus's CAN traffic as a `candump -L` log (AMB with
    /// the cabin temperature, AMB2, DC1, DC2, the passenger counter and
    /// HVAC_POWER, through the bundled config/bus.dbc; see docs/dynamic.md).
    #[arg(long, value_name = "FILE.log")]
    pub candump: Option<PathBuf>,
    /// Draw the run (temperatures and setpoints, PMV and its window, power,
    /// ambient, doors) as SVG.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct DayReport {
    date: String,
    #[serde(flatten)]
    summary: Summary,
}

#[derive(Serialize)]
struct Report {
    policy: String,
    bus_file: String,
    #[serde(flatten)]
    total: Summary,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    days: Vec<DayReport>,
}

/// The HVAC system of the run: today's unit, or the PTC heater with
/// today's AC.
pub(crate) fn hvac_system(bus: &BusConfig, hvac: Option<HvacArg>) -> anyhow::Result<HvacSystem> {
    let heating = match hvac {
        Some(HvacArg::Ptc) => Heating::Ptc,
        Some(HvacArg::Hp) => Heating::Hp,
        None => bus.hvac.heating,
    };
    HvacSystem::todays(heating, |name| {
        let f = crate::defaults::find(name, None, "--hvac");
        HvacUnit::load(&f.path, bus).map_err(|e| e.to_string())
    })
    .map_err(|e| anyhow!(e))
}

fn read_curve_csv(path: &Path) -> anyhow::Result<SetpointCurve> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || (i == 0 && line.starts_with("t_amb_c")) {
            continue;
        }
        let v: Vec<f64> = line
            .split(',')
            .map(|f| f.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| {
                anyhow!(
                    "{}:{}: {e}: want t_amb_c,heating_setpoint_c,cooling_setpoint_c",
                    path.display(),
                    i + 1
                )
            })?;
        let [t, h, c] = v[..] else {
            bail!(
                "{}:{}: want 3 numbers, t_amb_c,heating_setpoint_c,cooling_setpoint_c",
                path.display(),
                i + 1
            );
        };
        rows.push([t, h, c]);
    }
    let curve = SetpointCurve { rows };
    curve.validate(path, "curve")?;
    Ok(curve)
}

fn policy(a: &SimulateArgs) -> anyhow::Result<Box<dyn Policy>> {
    let spec = a.policy.as_str();
    if let Some(t) = spec.strip_prefix("fixed:") {
        let t_cab_c: f64 = t
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && (0.0..=60.0).contains(v))
            .ok_or_else(|| anyhow!("--policy {spec}: give the cabin temperature in °C, 0…60, e.g. fixed:20"))?;
        let panels = match a.radiant {
            RadiantChoice::On => Panels::Always,
            RadiantChoice::Off => Panels::Never,
            RadiantChoice::Auto => Panels::WhenHeating,
        };
        return Ok(Box::new(Fixed { t_cab_c, panels }));
    }
    if let Some(file) = spec.strip_prefix("curve:") {
        return Ok(Box::new(Curve {
            curve: read_curve_csv(Path::new(file))?,
            panels: Panels::Never,
        }));
    }
    if spec == "curve" {
        bail!("--policy curve needs the curve's file: curve:FILE, a CSV that `hvac-setpoint curve --out FILE` writes");
    }
    if let Some(name) = spec.strip_prefix("baseline:") {
        let f = crate::defaults::find("baselines.toml", a.baselines.as_deref(), "--baselines");
        let cfg = BaselinesConfig::load(&f.path)?;
        let Some(b) = cfg.baselines.iter().find(|b| b.name == name) else {
            let names: Vec<&str> = cfg.baselines.iter().map(|b| b.name.as_str()).collect();
            bail!(
                "--policy {spec}: {} has no baseline {name:?}; it has {names:?}",
                f.path.display()
            );
        };
        return Ok(Box::new(Curve {
            curve: b.curve.clone(),
            panels: b.radiant_panels.into(),
        }));
    }
    if spec == "daemon" {
        let cf = crate::defaults::find("daemon.toml", a.daemon_config.as_deref(), "--daemon-config");
        let cfg = crate::daemon::config::DaemonConfig::load(&cf.path)?;
        let tf = crate::defaults::find_table(a.table.as_deref(), "--table").map_err(|m| anyhow!(m))?;
        let table = crate::table::Table::load(&tf.path)?;
        return Ok(Box::new(
            Daemon::new(cfg, table).map_err(|e| anyhow!("{}: {e}", tf.path.display()))?,
        ));
    }
    bail!("--policy {spec:?}: give fixed:T_CAB_C, curve:FILE, baseline:NAME or daemon")
}

pub fn run(a: SimulateArgs) -> anyhow::Result<()> {
    let bus_file = crate::defaults::find("bus.toml", a.bus.as_deref(), "--bus");
    if !a.json {
        super::defaults::using("bus file", &bus_file);
    }
    let cfg = BusConfig::load(&bus_file.path)?;
    let hvac = hvac_system(&cfg, a.hvac)?;
    let mut model = BusModel::new(cfg).with_context(|| bus_file.path.display().to_string())?;
    model = model.with_heating(hvac.cop.heating);
    let dynbus =
        DynamicBus::new(&model, &hvac, PmvWindow::DEFAULT).map_err(|e| anyhow!("{}: {e}", bus_file.path.display()))?;
    let mut policy = policy(&a)?;
    let start = match a.start_cabin_c {
        Some(t) if t.is_finite() && (-60.0..=80.0).contains(&t) => Start::Uniform(t),
        Some(t) => bail!("--start-cabin-c {t}: give a temperature in −60…80 °C"),
        None => Start::Soaked,
    };
    let run = Runner {
        dynbus: &dynbus,
        start,
        record: (a.out.is_some() || a.candump.is_some() || a.plot.is_some()).then_some(1),
    };
    let (total, rec) = match &a.date {
        Some(date) => run.service_days(&a, date, &bus_file.path, &model, policy.as_mut())?,
        None => run.constant(&a, &model, policy.as_mut())?,
    };
    write_outputs(&a, &rec, &dynbus)?;
    let report = Report {
        policy: a.policy.clone(),
        bus_file: bus_file.path.display().to_string(),
        total,
        days: rec.days,
    };
    let mut out = super::stdout();
    if a.json {
        serde_json::to_writer(&mut out, &report)?;
        writeln!(out)?;
    } else {
        print_report(&mut out, &report)?;
    }
    out.flush()?;
    Ok(())
}

/// What a run recorded: its samples, each day's samples with the log time
/// of its t_s = 0 (for --candump), and each day's summary.
#[derive(Default)]
struct Recorded {
    samples: Vec<Sample>,
    segments: Vec<(Timestamp, std::ops::Range<usize>)>,
    days: Vec<DayReport>,
}

/// How every run of one command is made: the bus, its start, and whether
/// every step is recorded.
struct Runner<'a> {
    dynbus: &'a DynamicBus<'a>,
    start: Start,
    record: Option<usize>,
}

impl Runner<'_> {
    /// `--date` (and `--days`): the service days of the weather year, each
    /// from the same start, one after the other on the log's clock.
    fn service_days(
        &self,
        a: &SimulateArgs,
        date: &str,
        bus_path: &std::path::Path,
        model: &BusModel,
        policy: &mut dyn Policy,
    ) -> anyhow::Result<(Summary, Recorded)> {
        let (dynbus, start, record) = (self.dynbus, self.start, self.record);
        let mut rec = Recorded::default();
        let from = NaiveDate::parse_from_str(date, "%Y-%m-%d")
            .map_err(|e| anyhow!("--date {date:?}: {e}; write YYYY-MM-DD, e.g. 2023-01-16"))?;
        let to = from + chrono::Days::new(u64::from(a.days.max(1)));
        let study_file = crate::defaults::find("study.toml", a.study.as_deref(), "--study");
        let study = crate::study::config::StudyConfig::load(&study_file.path)?;
        let opts = crate::study::StudyOptions {
            study_file: study_file.path.clone(),
            bus_file: bus_path.to_path_buf(),
            weather_file: a.weather.clone(),
            // Only the days asked for are used: a file of some months serves.
            partial_year: true,
            ..Default::default()
        };
        let (set, _, _) = crate::study::scenarios(&opts, &study, model)?;
        // A typical year's months come from different years: days are
        // matched by month and day, the year of --date ignored.
        let wanted: Vec<(u32, u32)> = from
            .iter_days()
            .take_while(|d| *d < to)
            .map(|d| (d.month(), d.day()))
            .collect();
        let covers = match (set.scenarios.first(), set.scenarios.last()) {
            (Some(a), Some(b)) => format!(
                "its service hours run from {} to {}",
                a.local.format("%d %b"),
                b.local.format("%d %b")
            ),
            _ => "it has no service hours at all".to_string(),
        };
        let mut hours: Vec<_> = set
            .scenarios
            .into_iter()
            .filter(|s| wanted.contains(&(s.local.month(), s.local.day())))
            .collect();
        hours.sort_by_key(|s| {
            let key = (s.local.month(), s.local.day());
            (wanted.iter().position(|w| *w == key), s.local.hour())
        });
        let weather = a
            .weather
            .as_ref()
            .map_or(study.location.weather_file.clone(), |w| w.clone());
        if hours.is_empty() {
            bail!(
                "{}: no service hours on {from}{} (days are matched by month and day); {covers}: give a --date inside it, or a weather file for the whole year",
                weather.display(),
                if a.days > 1 {
                    format!(" … {to}")
                } else {
                    String::new()
                }
            );
        }
        let mut runs = Vec::new();
        for day in days(&hours) {
            let r = simulate(
                dynbus,
                &mut ServiceDay { hours: day },
                policy,
                start,
                RunOptions {
                    duration_s: day.len() as f64 * 3600.0,
                    record_every: record,
                    step_s: None,
                    ..RunOptions::default()
                },
            )?;
            rec.days.push(DayReport {
                date: day[0].local.date().to_string(),
                summary: r.summary,
            });
            runs.push((r, on_the_log_clock(&runs, day[0].time_utc, day[0].local)));
        }
        let mut t0 = 0.0;
        for (r, (utc, _)) in &runs {
            let from = rec.samples.len();
            rec.samples
                .extend(r.samples.iter().map(|s| Sample { t_s: s.t_s + t0, ..*s }));
            rec.segments.push((log_start(*utc, t0), from..rec.samples.len()));
            t0 += r.summary.hours * 3600.0;
        }
        let runs: Vec<Run> = runs.into_iter().map(|(r, _)| r).collect();
        Ok((sum(&runs), rec))
    }

    /// Constant conditions for `--hours`.
    fn constant(
        &self,
        a: &SimulateArgs,
        model: &BusModel,
        policy: &mut dyn Policy,
    ) -> anyhow::Result<(Summary, Recorded)> {
        let (dynbus, start, record) = (self.dynbus, self.start, self.record);
        if !(a.hours.is_finite() && a.hours > 0.0 && a.hours <= 24.0 * 366.0) {
            bail!("--hours {}: give a duration > 0 h (at most a year)", a.hours);
        }
        let grid_file = crate::defaults::find("grid.toml", None, "--grid");
        let grid = crate::table::grid::GridConfig::load(&grid_file.path)?;
        if !a.ghi.is_finite() || a.ghi < 0.0 {
            bail!("--ghi {} must be a finite irradiance ≥ 0 W/m²", a.ghi);
        }
        let irr = grid.grid.ghi.decompose(a.ghi, None);
        let sc = Scenario {
            t_amb_c: a.ambient,
            dni_w_m2: irr.dni_w_m2,
            dhi_w_m2: irr.dhi_w_m2,
            sun_altitude_deg: irr.sun_altitude_deg,
            passengers: a.passengers,
            door_open_frac: a.door,
            zeta_sh: model.zeta_sh(None),
        };
        sc.validate(model.capacity())
            .context("the conditions (--ambient, --passengers, --door)")?;
        let r = simulate(
            dynbus,
            &mut Constant(Moment {
                outdoor: Default::default(),
                scenario: sc,
                ghi_w_m2: a.ghi,
            }),
            policy,
            start,
            RunOptions {
                duration_s: a.hours * 3600.0,
                record_every: record,
                step_s: None,
                ..RunOptions::default()
            },
        )?;
        let n = r.samples.len();
        let rec = Recorded {
            samples: r.samples,
            segments: vec![(Timestamp::new(CONSTANT_LOG_START_S, 0), 0..n)],
            days: Vec::new(),
        };
        Ok((r.summary, rec))
    }
}

/// `--out`, `--candump` and `--plot`.
fn write_outputs(a: &SimulateArgs, rec: &Recorded, dynbus: &DynamicBus) -> anyhow::Result<()> {
    let samples = &rec.samples;
    if let Some(path) = &a.out {
        write_csv(path, samples)?;
    }
    if let Some(path) = &a.candump {
        let parts: Vec<Segment> = rec
            .segments
            .iter()
            .map(|(start, range)| Segment {
                start: *start,
                samples: &samples[range.clone()],
            })
            .collect();
        write_candump(path, &parts)?;
    }
    if let Some(path) = &a.plot {
        let title = match &a.date {
            Some(d) => format!(
                "simulate --policy {} --date {d}{}",
                a.policy,
                a.weather
                    .as_ref()
                    .and_then(|w| w.file_name())
                    .map_or(String::new(), |w| format!(" --weather {}", w.to_string_lossy()))
            ),
            None => format!("simulate --policy {} (constant conditions)", a.policy),
        };
        let svg = run_svg(samples, dynbus.window, &title).map_err(|e| anyhow!("--plot {}: {e}", path.display()))?;
        std::fs::write(path, svg)
            .with_context(|| format!("--plot: cannot write {}; give a writable FILE.svg", path.display()))?;
    }
    Ok(())
}

/// The report as text.
fn print_report(out: &mut impl Write, report: &Report) -> anyhow::Result<()> {
    let s = &report.total;
    writeln!(out, "policy {}: {:.2} h", report.policy, s.hours)?;
    writeln!(
        out,
        "  energy {:.3} kWh (HVAC {:.3}, panels {:.3}), peak {:.0} W",
        s.energy_kwh, s.hvac_kwh, s.panels_kwh, s.peak_power_w
    )?;
    let ttw = s
        .time_to_window_min
        .map_or("never".to_string(), |m| format!("{m:.1} min"));
    writeln!(
        out,
        "  PMV outside the window {:.2} h (by more than 0.1: {:.2} h; {:.3} PMV·h), time to the window {ttw}, setpoint unmet {:.2} h",
        s.outside_window_h, s.outside_window_by_0_1_h, s.pmv_hours_outside, s.unmet_h
    )?;
    let f = &s.last;
    writeln!(
        out,
        "  at the end: cabin {:.2} °C, interior {:.2} °C, inner shell {:.2} °C, outer shell {:.2} °C{}, {:.0} W, PMV {:.2}",
        f.t_cab_c,
        f.t_int_c,
        f.t_si_c,
        f.t_so_c,
        f.t_rh_c.map_or(String::new(), |t| format!(", panels {t:.1} °C")),
        f.p_tot_w,
        f.pmv
    )?;
    if let Some(co2) = s.co2_max_ppm {
        writeln!(
            out,
            "  cabin air: CO2 up to {co2:.0} ppm ({:.2} h above the limit), RH {:.0} … {:.0} %, outdoor air {:.0} m³, latent coil heat {:.3} kWh",
            s.co2_above_limit_h,
            s.rh_cab_min_pct.unwrap_or(f64::NAN),
            s.rh_cab_max_pct.unwrap_or(f64::NAN),
            s.fresh_air_m3,
            s.latent_kwh
        )?;
    }
    for d in &report.days {
        writeln!(
            out,
            "  {}: {:.2} kWh, outside the window {:.2} h (by more than 0.1: {:.2} h), time to the window {}",
            d.date,
            d.summary.energy_kwh,
            d.summary.outside_window_h,
            d.summary.outside_window_by_0_1_h,
            d.summary
                .time_to_window_min
                .map_or("never".to_string(), |m| format!("{m:.1} min"))
        )?;
    }
    Ok(())
}

/// The days' summaries added up (the last day's final state).
fn sum(runs: &[Run]) -> Summary {
    let mut t = runs[0].summary;
    let mut offset_h = t.hours;
    for r in &runs[1..] {
        let s = &r.summary;
        t.energy_kwh += s.energy_kwh;
        t.hvac_kwh += s.hvac_kwh;
        t.panels_kwh += s.panels_kwh;
        t.peak_power_w = t.peak_power_w.max(s.peak_power_w);
        t.outside_window_h += s.outside_window_h;
        t.outside_window_by_0_1_h += s.outside_window_by_0_1_h;
        t.pmv_hours_outside += s.pmv_hours_outside;
        if t.time_to_window_min.is_none() {
            t.time_to_window_min = s.time_to_window_min.map(|m| m + offset_h * 60.0);
        }
        t.unmet_h += s.unmet_h;
        t.first_hour_kwh += s.first_hour_kwh;
        t.first_hour_outside_window_h += s.first_hour_outside_window_h;
        t.boundary_j += s.boundary_j;
        t.stored_j += s.stored_j;
        t.moved_j += s.moved_j;
        t.latent_kwh += s.latent_kwh;
        t.fresh_air_m3 += s.fresh_air_m3;
        t.co2_max_ppm = max_of(t.co2_max_ppm, s.co2_max_ppm, f64::max);
        t.co2_above_limit_h += s.co2_above_limit_h;
        t.rh_cab_min_pct = max_of(t.rh_cab_min_pct, s.rh_cab_min_pct, f64::min);
        t.rh_cab_max_pct = max_of(t.rh_cab_max_pct, s.rh_cab_max_pct, f64::max);
        t.window_condensate_kg += s.window_condensate_kg;
        t.hours += s.hours;
        t.last = s.last;
        offset_h += s.hours;
    }
    t
}

/// Two optional extremes combined by `pick` (either where one is absent).
fn max_of(a: Option<f64>, b: Option<f64>, pick: fn(f64, f64) -> f64) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(pick(a, b)),
        (a, b) => a.or(b),
    }
}

/// The log time of a constant-conditions run's start: 2024-01-01 00:00 UTC.
const CONSTANT_LOG_START_S: u64 = 1_704_067_200;

/// A day's start on the --candump clock (UTC, and its local time): its own
/// for the first day; a later day's the first day's, as many calendar days
/// on as their local dates are apart and at its own local hour, so the
/// clock runs forward where the typical year's days come from different
/// years (31 Dec of one year, 1 Jan of an earlier one).
fn on_the_log_clock(
    runs: &[(Run, (chrono::DateTime<chrono::Utc>, chrono::NaiveDateTime))],
    utc: chrono::DateTime<chrono::Utc>,
    local: chrono::NaiveDateTime,
) -> (chrono::DateTime<chrono::Utc>, chrono::NaiveDateTime) {
    let Some((_, (utc0, local0))) = runs.first() else {
        return (utc, local);
    };
    let days = i64::try_from(runs.len()).unwrap_or(0);
    let day = local0.date() + chrono::Days::new(days.unsigned_abs());
    let local_here = day.and_time(local.time());
    (*utc0 + (local_here - *local0), local_here)
}

/// The log time of a day's t_s = 0 when its first hour begins at `utc`
/// and its samples are offset by `t0_s` in the run's series.
fn log_start(utc: chrono::DateTime<chrono::Utc>, t0_s: f64) -> Timestamp {
    let us = utc.timestamp_micros().max(0) as u64;
    Timestamp::from_micros(us.saturating_sub((t0_s * 1e6).round() as u64))
}

fn write_candump(path: &Path, segments: &[Segment]) -> anyhow::Result<()> {
    // The bundled database: the frames are the project's, not a user DBC's.
    let decoder = crate::can::Decoder::from_dbc_str(crate::can::DEFAULT_DBC, crate::can::DEFAULT_DBC_PATH)?;
    let f = std::fs::File::create(path)
        .with_context(|| format!("--candump: cannot create {}; give a writable FILE.log", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    write_traffic(&mut w, &decoder, &TrafficOptions::default(), segments)
        .with_context(|| format!("--candump: writing {}", path.display()))?;
    Ok(())
}

fn write_csv(path: &Path, samples: &[Sample]) -> anyhow::Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut w = csv::Writer::from_writer(std::io::BufWriter::new(f));
    for s in samples {
        w.serialize(s).with_context(|| format!("writing {}", path.display()))?;
    }
    w.flush().with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
