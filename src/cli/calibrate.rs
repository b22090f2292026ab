//! `hvac-setpoint calibrate`: fit the bus file to an operator's aggregate
//! record (`--aggregates`) or time series (`--logs`, candump logs; see
//! [`crate::calibrate`]), write the calibrated bus file and the report;
//! `--residuals-stdin` serves either fit's residual function to an
//! independent optimiser (the scipy cross-check of the tests).

use std::io::{BufRead, Write};
use std::path::PathBuf;

use anyhow::{Context, anyhow};
use clap::{ArgGroup, Args};

use crate::baseline::BaselinesConfig;
use crate::calibrate::fit::EnergyModel;
use crate::calibrate::{self, Calibration, aggregates, logs, params::Param, report, signature::Signature};
use crate::physics::config::BusConfig;

#[derive(Debug, Args)]
#[command(group(ArgGroup::new("record").required(true).args(["aggregates", "logs"])))]
#[command(after_long_help = "\
Examples:
  hvac-setpoint calibrate --aggregates fleet-2025.csv --controller \"daemon fallback\" \\
      --bus config/bus.toml --out calibrated.toml --report cal.md
  hvac-setpoint calibrate --logs day1.log day2.log day3.log --bus config/bus.toml \\
      --out calibrated.toml --holdout-days 2 --report cal.md
  hvac-setpoint table build --bus calibrated.toml --out lookup/calibrated.table

The CSV: a header `start,hours,t_amb_c,hvac_kwh` and, where known,
`passengers,door_frac,ghi_w_m2` (period means); one row per period, each
starting where the one before ended (a gap is an error). The model of a
period is the baseline controller's steady-state electric power at the
period's mean conditions times its hours (an energy signature, ASHRAE
Guideline 14's inverse models); an absent optional column is 0 in every
period. Fitted: four bounded scales of the bus file, prior 1 (shell
conductance `shell.k_body_w_per_m2k`; door exchange `doors.c_d`; solar
aperture `shell.alpha_paint` and `shell.tau_win`; COP `hvac.heat_pump.eta`
and `hvac.air_conditioner.eta`). A scale the record cannot determine stays
at 1 and is reported as not identifiable. Every fifth period is held out
of the fit and scored by CV(RMSE) and NMBE (Guideline 14, n − p degrees of
freedom). See docs/calibration.md.

The logs (`candump -L`, as `simulate --candump` writes them), decoded with
the DBC (default: the bundled config/bus.dbc): cabin temperature SPN 170,
ambient SPN 171, irradiance SPN 2610, the doors (DC2), the count on board
(PC) and the HVAC electric power (--power-signal MESSAGE.SIGNAL). They are
cut into hourly windows; a window whose cabin temperature held steady is
modelled by the steady state at its mean conditions and measured cabin
temperature (quasi-stationary windows), the others are left out. The last
--holdout-days days are held out and scored by hourly CV(RMSE), NMBE and
the cabin-temperature RMSE (K).

--residuals-stdin (for cross-checks, with --aggregates or --logs): reads lines of four
scales in the order above from stdin and writes, per line, a JSON array of
the fitted periods' (or steady windows') residuals E_model − E_measured
(kWh); nothing else is done.")]
pub struct CalibrateArgs {
    /// The aggregate record (CSV, see below).
    #[arg(long, value_name = "FILE.csv")]
    pub aggregates: Option<PathBuf>,
    /// The time-series record: candump -L logs (see below).
    #[arg(long, value_name = "LOG", num_args = 1..)]
    pub logs: Vec<PathBuf>,
    /// The baseline the buses ran (a `name` of the baselines file), with
    /// --aggregates.
    #[arg(
        long,
        value_name = "BASELINE_NAME",
        required_unless_present = "logs",
        conflicts_with = "logs"
    )]
    pub controller: Option<String>,
    /// The prior bus file (default: config/bus.toml, else the built-in).
    #[arg(long)]
    pub bus: Option<PathBuf>,
    /// Baselines file with the controller (default: config/baselines.toml).
    #[arg(long)]
    pub baselines: Option<PathBuf>,
    /// Grid config whose `[ghi]` turns a mean GHI into the model's sun
    /// (default: config/grid.toml).
    #[arg(long)]
    pub grid: Option<PathBuf>,
    /// Where to write the calibrated bus file.
    #[arg(long, required_unless_present = "residuals_stdin")]
    pub out: Option<PathBuf>,
    /// Also write the report as Markdown here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Print the report as JSON instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Hold out every N-th period from the fit for the metrics (0: none),
    /// with --aggregates.
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub holdout_every: usize,
    /// Hold out the last N days of the logs from the fit, with --logs.
    #[arg(long, default_value_t = 2.0, value_name = "N", conflicts_with = "aggregates")]
    pub holdout_days: f64,
    /// The CAN database of the logs (default: the bundled config/bus.dbc).
    #[arg(long, conflicts_with = "aggregates")]
    pub dbc: Option<PathBuf>,
    /// The DBC signal of the HVAC's electric power in the logs.
    #[arg(long, value_name = "MESSAGE.SIGNAL", default_value = logs::DEFAULT_POWER_SIGNAL)]
    pub power_signal: String,
    /// Serve the residual function on stdin/stdout instead of fitting.
    #[arg(long)]
    pub residuals_stdin: bool,
}

/// The decoder of `--dbc`, or the bundled one.
fn decoder(dbc: Option<&std::path::Path>) -> anyhow::Result<crate::can::Decoder> {
    Ok(match dbc {
        Some(p) => crate::can::Decoder::from_dbc_file(p)?,
        None => crate::can::Decoder::from_dbc_str(crate::can::DEFAULT_DBC, crate::can::DEFAULT_DBC_PATH)?,
    })
}

/// Read the logs into hourly windows.
pub fn read_logs(
    paths: &[PathBuf],
    decoder: &crate::can::Decoder,
    power_signal: &str,
) -> anyhow::Result<Vec<logs::Window>> {
    let mut reader = logs::LogReader::new(decoder, power_signal, 3600.0).map_err(|e| anyhow!(e))?;
    for p in paths {
        let f = std::fs::File::open(p).with_context(|| format!("cannot read {}", p.display()))?;
        reader
            .read(std::io::BufReader::with_capacity(1 << 16, f), &p.display().to_string())
            .map_err(|e| anyhow!(e))?;
    }
    Ok(reader.finish())
}

pub fn run(a: CalibrateArgs) -> anyhow::Result<()> {
    let bus_found = crate::defaults::find("bus.toml", a.bus.as_deref(), "--bus");
    let base_found = crate::defaults::find("baselines.toml", a.baselines.as_deref(), "--baselines");
    let grid_found = crate::defaults::find("grid.toml", a.grid.as_deref(), "--grid");
    for (role, f) in [
        ("bus file", &bus_found),
        ("baselines", &base_found),
        ("grid config", &grid_found),
    ] {
        super::defaults::using(role, f);
    }
    let bus_text = crate::physics::config::read_file(&bus_found.path, "pass an existing file with --bus")?;
    let prior = BusConfig::from_toml_str(&bus_text, &bus_found.path)?;
    let grid_text = crate::physics::config::read_file(&grid_found.path, "pass an existing file with --grid")?;
    let ghi = crate::table::grid::GridConfig::from_toml_str(&grid_text, &grid_found.path)?.ghi;
    let Some(aggregates_path) = a.aggregates.clone() else {
        if !(a.holdout_days.is_finite() && a.holdout_days >= 0.0) {
            return Err(anyhow!("--holdout-days {}: give a number of days ≥ 0", a.holdout_days));
        }
        let dec = decoder(a.dbc.as_deref())?;
        let windows = read_logs(&a.logs, &dec, &a.power_signal)?;
        let source = a
            .logs
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" ");
        if a.residuals_stdin {
            let lp = calibrate::logs_problem(&prior, &ghi, &windows, a.holdout_days).map_err(|e| anyhow!(e))?;
            return serve(&lp.model, &lp.fitted, &lp.y_kwh).map_err(|e| anyhow!(e));
        }
        let cal = calibrate::calibrate_logs(&prior, &ghi, &windows, a.holdout_days).map_err(|e| anyhow!(e))?;
        return write_outputs(
            &a,
            &cal,
            &bus_text,
            &bus_found.path,
            &source,
            "as recorded (closed loop)",
        );
    };
    let controller = a
        .controller
        .clone()
        .ok_or_else(|| anyhow!("--controller is needed with --aggregates"))?;
    let baselines = BaselinesConfig::load(&base_found.path)?;
    let baseline = baselines
        .baselines
        .iter()
        .find(|b| b.name == controller)
        .ok_or_else(|| {
            let names: Vec<String> = baselines.baselines.iter().map(|b| format!("{:?}", b.name)).collect();
            anyhow!(
                "{}: no baseline named {:?} (there are {})",
                base_found.path.display(),
                controller,
                names.join(", ")
            )
        })?;
    let csv_text = crate::bounded_io::read_text_capped(
        &aggregates_path,
        crate::bounded_io::caps::CONFIG_BYTES * 16,
        "aggregate record",
    )
    .with_context(|| format!("cannot read {}", aggregates_path.display()))?;
    let periods = aggregates::parse(&csv_text, &aggregates_path)?;
    let source = aggregates_path.display().to_string();
    let prefix = |e: String| anyhow!("{source}: {e}");
    if a.residuals_stdin {
        return serve_residuals(&prior, baseline, &ghi, &periods, a.holdout_every).map_err(prefix);
    }
    let cal = calibrate::calibrate_aggregates(&prior, baseline, &ghi, &periods, a.holdout_every).map_err(prefix)?;
    write_outputs(&a, &cal, &bus_text, &bus_found.path, &source, &controller)
}

/// The calibrated bus file, the report and the summary (or the JSON).
fn write_outputs(
    a: &CalibrateArgs,
    cal: &Calibration,
    bus_text: &str,
    bus_path: &std::path::Path,
    source: &str,
    controller: &str,
) -> anyhow::Result<()> {
    let prior = BusConfig::from_toml_str(bus_text, bus_path)?;
    let out_path = a.out.as_ref().ok_or_else(|| anyhow!("--out is needed"))?;
    let text = calibrate::bus_file::calibrated_text(bus_text, bus_path, &prior, &cal.fit, source, cal.fitted_periods)
        .map_err(|e| anyhow!(e))?;
    std::fs::write(out_path, text).with_context(|| format!("cannot write {}", out_path.display()))?;
    let bus_name = bus_path.display().to_string();
    if let Some(r) = &a.report {
        let (time, ambient) = calibrate::plot::write_beside(cal, r).map_err(|e| anyhow!(e))?;
        let name = |p: &std::path::Path| {
            p.file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned())
        };
        let md = format!(
            "{}\n## Residual plots\n\n![Residuals against time]({})\n\n![Residuals against the ambient temperature]({})\n",
            report::markdown(cal, source, controller, &bus_name),
            name(&time),
            name(&ambient)
        );
        std::fs::write(r, md).with_context(|| format!("cannot write {}", r.display()))?;
    }
    let mut out = super::stdout();
    if a.json {
        let v = report::json(
            cal,
            source,
            controller,
            &bus_name,
            Some(&out_path.display().to_string()),
        );
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        for pf in &cal.fit.params {
            match (pf.estimate, pf.std_error) {
                (Some(e), Some(se)) => writeln!(out, "{:<24} {e:.4} ± {se:.4}", pf.param.name())?,
                _ => writeln!(
                    out,
                    "{:<24} not identifiable ({}); prior kept",
                    pf.param.name(),
                    pf.reason.as_deref().unwrap_or("")
                )?,
            }
        }
        match &cal.holdout {
            Some(m) => writeln!(
                out,
                "held out: {} periods, CV(RMSE) {:.2} %, NMBE {:+.2} %",
                m.n, m.cv_rmse_pct, m.nmbe_pct
            )?,
            None => writeln!(out, "held out: no metrics (too few periods)")?,
        }
        if let Some(k) = cal.t_cab_rmse_k {
            writeln!(out, "held out: cabin-temperature RMSE {k:.3} K")?;
        }
        writeln!(out, "wrote {} ({:.2} s)", out_path.display(), cal.seconds)?;
    }
    Ok(())
}

/// The aggregate fit's residual function on stdin/stdout.
fn serve_residuals(
    prior: &BusConfig,
    baseline: &crate::baseline::Baseline,
    ghi: &crate::physics::ghi::GhiDecomposition,
    periods: &[aggregates::Period],
    holdout_every: usize,
) -> Result<(), String> {
    let sig = Signature::new(prior, baseline, ghi, periods)?;
    let (fitted, _) = calibrate::split(periods.len(), holdout_every);
    let y: Vec<f64> = fitted.iter().map(|&i| periods[i].hvac_kwh).collect();
    serve(&sig, &fitted, &y)
}

/// The residual function of a fit, one evaluation per stdin line: the
/// model's energies of the periods `fitted` less the measured `y_kwh`.
fn serve(model: &dyn EnergyModel, fitted: &[usize], y_kwh: &[f64]) -> Result<(), String> {
    let stdin = std::io::stdin();
    let mut out = std::io::stdout().lock();
    for (n, line) in stdin.lock().lines().enumerate() {
        let line = line.map_err(|e| format!("stdin: {e}"))?;
        let v: Vec<f64> = line.split_whitespace().filter_map(|t| t.parse().ok()).collect();
        let scales: [f64; 4] = v.as_slice().try_into().map_err(|_| {
            format!(
                "stdin line {}: want four scales ({}), got {line:?}",
                n + 1,
                Param::ALL.map(|p| p.name()).join(" ")
            )
        })?;
        if let Some((p, v)) = Param::ALL.into_iter().zip(scales).find(|(p, v)| {
            let (lo, hi) = p.bounds();
            !(lo..=hi).contains(v)
        }) {
            return Err(format!(
                "stdin line {}: {} = {v} is outside its bounds {:?}",
                n + 1,
                p.name(),
                p.bounds()
            ));
        }
        let e = model.energies_kwh(&scales, fitted)?;
        let r: Vec<f64> = e.iter().zip(y_kwh).map(|(m, y)| m - y).collect();
        writeln!(out, "{}", serde_json::to_string(&r).map_err(|e| e.to_string())?).map_err(|e| e.to_string())?;
        out.flush().map_err(|e| e.to_string())?;
    }
    Ok(())
}
