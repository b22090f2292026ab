//! `hvac-setpoint precondition`: when to start preheating (or precooling)
//! at the depot, on grid power, and which cabin setpoint to hold, so that
//! the battery spends least in service; a thin front over
//! [`crate::dynamic::precondition`].

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, anyhow, bail};
use chrono::{Local, NaiveTime, Timelike};
use clap::Args;
use serde::Serialize;

use super::solve::HvacArg;
use crate::dynamic::precondition::{DepotConfig, Outcome, Plan, Request, plan};
use crate::dynamic::run::DynamicBus;
use crate::physics::config::BusConfig;
use crate::physics::model::BusModel;
use crate::solver::PmvWindow;
use crate::table::TableInputs;

#[derive(Debug, Args)]
#[command(after_long_help = "\
What it does:
  The bus stands plugged in at the depot, soaked at --ambient. From a start
  time before departure the HVAC holds one cabin setpoint on grid power
  (its electric power within --grid-kw); at departure the service block of
  config/depot.toml [service] begins on the battery (passengers, doors at
  every stop, the setpoints the table gives for those conditions). The plan
  minimises battery kWh + weight × grid kWh ([grid] weight) over the start
  (to the minute) and the setpoint, with the mean PMV at departure in the
  comfort window. Beside it, today's practice with the same model: full
  power for a fixed time (eflips-depot: 20 kW × 30 min) and the service
  setpoint an hour before departure below 15 °C (Solaris).

Output (--json): start_before_departure_min, setpoint_c, grid_kwh,
battery_kwh, battery_kwh_saved (against no preconditioning),
pmv_at_departure, t_cab_at_departure_c, t_int_at_departure_c, peak_grid_w,
objective_kwh, in_window, battery_kwh_without, practice_fixed_power,
practice_setpoint_hour, heating (a preheat or a precool), evaluations.

Examples:
  hvac-setpoint precondition --ambient -10 --departure-in 120 --json
  hvac-setpoint precondition --ambient -20 --departure-in 90 --grid-kw 10
  hvac-setpoint precondition --ambient 32 --ghi 400 --departure-in 60
  hvac-setpoint precondition --ambient -5 --departure 05:10")]
pub struct PreconditionArgs {
    /// Ambient temperature at the depot and in the first block (°C).
    #[arg(long, allow_hyphen_values = true)]
    pub ambient: f64,
    /// Global horizontal irradiance (W/m²), split as `solve --ghi` does.
    #[arg(long, default_value_t = 0.0)]
    pub ghi: f64,
    /// Minutes until departure.
    #[arg(
        long,
        allow_hyphen_values = true,
        required_unless_present = "departure",
        conflicts_with = "departure"
    )]
    pub departure_in: Option<f64>,
    /// Departure time today (HH:MM, local clock); it must be later than now.
    #[arg(long)]
    pub departure: Option<String>,
    /// The charger's power for the HVAC (kW); default: config/depot.toml.
    #[arg(long, allow_hyphen_values = true)]
    pub grid_kw: Option<f64>,
    /// Depot file (the grid's limit and weight, the service block).
    #[arg(long)]
    pub depot: Option<PathBuf>,
    /// Heating concept.
    #[arg(long, value_enum)]
    pub hvac: Option<HvacArg>,
    /// Bus parameter file (needs a [dynamic] section).
    #[arg(long)]
    pub bus: Option<PathBuf>,
    /// Setpoint table for the service block's setpoints.
    #[arg(long)]
    pub table: Option<PathBuf>,
    /// Daemon config (its comfort window picks the table's).
    #[arg(long)]
    pub daemon_config: Option<PathBuf>,
    /// Print the plan as one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn minutes_until(departure: &str) -> anyhow::Result<f64> {
    let t = NaiveTime::parse_from_str(departure, "%H:%M")
        .map_err(|e| anyhow!("--departure {departure:?}: {e}; write HH:MM, e.g. 05:10"))?;
    let now = Local::now().time();
    let min = (f64::from(t.num_seconds_from_midnight()) - f64::from(now.num_seconds_from_midnight())) / 60.0;
    if min <= 0.0 {
        bail!(
            "--departure {departure}: that is {:.0} min in the past (now {}); give a later time or --departure-in MIN",
            -min,
            now.format("%H:%M")
        );
    }
    Ok(min)
}

#[derive(Serialize)]
struct Report<'a> {
    bus_file: String,
    depot_file: String,
    ambient_c: f64,
    departure_in_min: f64,
    service_heat_c: f64,
    service_cool_c: f64,
    #[serde(flatten)]
    plan: &'a Plan,
}

pub fn run(a: PreconditionArgs) -> anyhow::Result<()> {
    let departure_in_min = match (&a.departure, a.departure_in) {
        (Some(d), _) => minutes_until(d)?,
        (None, Some(m)) => m,
        (None, None) => bail!("give --departure-in MIN or --departure HH:MM"),
    };
    if !(a.ambient.is_finite() && (-50.0..=55.0).contains(&a.ambient)) {
        bail!("--ambient {}: give the ambient temperature in −50…55 °C", a.ambient);
    }
    if !(a.ghi.is_finite() && a.ghi >= 0.0) {
        bail!("--ghi {} must be a finite irradiance ≥ 0 W/m²", a.ghi);
    }
    let bus_file = crate::defaults::find("bus.toml", a.bus.as_deref(), "--bus");
    let depot_file = crate::defaults::find("depot.toml", a.depot.as_deref(), "--depot");
    if !a.json {
        super::defaults::using("bus file", &bus_file);
        super::defaults::using("depot file", &depot_file);
    }
    let depot = DepotConfig::load(&depot_file.path)?;
    let cfg = BusConfig::load(&bus_file.path)?;
    let hvac = super::simulate::hvac_system(&cfg, a.hvac)?;
    let model = BusModel::new(cfg)
        .with_context(|| bus_file.path.display().to_string())?
        .with_heating(hvac.cop.heating);
    let bus =
        DynamicBus::new(&model, &hvac, PmvWindow::DEFAULT).map_err(|e| anyhow!("{}: {e}", bus_file.path.display()))?;
    let cf = crate::defaults::find("daemon.toml", a.daemon_config.as_deref(), "--daemon-config");
    let daemon = crate::daemon::config::DaemonConfig::load(&cf.path)?;
    let tf = crate::defaults::find_table(a.table.as_deref(), "--table").map_err(|m| anyhow!(m))?;
    let table = crate::table::Table::load(&tf.path)?;
    let window = table
        .window_index(&daemon.window)
        .map_err(|e| anyhow!("{}: {e}", cf.path.display()))?;
    let grid_file = crate::defaults::find("grid.toml", None, "--grid");
    let grid = crate::table::grid::GridConfig::load(&grid_file.path)?;
    let irr = grid.grid.ghi.decompose(a.ghi, None);
    let sp = table.query(
        &TableInputs::new(a.ambient, a.ghi, depot.service.passengers, depot.service.door_open_frac),
        window,
    );
    let req = Request {
        t_amb_c: a.ambient,
        dni_w_m2: irr.dni_w_m2,
        dhi_w_m2: irr.dhi_w_m2,
        sun_altitude_deg: irr.sun_altitude_deg,
        ghi_w_m2: a.ghi,
        zeta_sh: model.zeta_sh(None),
        departure_in_min,
        grid_kw: a.grid_kw.unwrap_or(depot.grid.limit_kw),
        service_heat_c: sp.heating_setpoint_c,
        service_cool_c: sp.cooling_setpoint_c,
    };
    let p = plan(&bus, &depot, &req)?;
    let report = Report {
        bus_file: bus_file.path.display().to_string(),
        depot_file: depot_file.path.display().to_string(),
        ambient_c: a.ambient,
        departure_in_min,
        service_heat_c: req.service_heat_c,
        service_cool_c: req.service_cool_c,
        plan: &p,
    };
    let mut out = super::stdout();
    if a.json {
        serde_json::to_writer(&mut out, &report)?;
        writeln!(out)?;
    } else {
        let b = &p.best;
        writeln!(
            out,
            "departure in {departure_in_min:.0} min at {:.1} °C; service setpoints {:.1}/{:.1} °C, {:.1} h block",
            a.ambient, req.service_heat_c, req.service_cool_c, p.block_h
        )?;
        writeln!(
            out,
            "plan: start {:.0} min before departure, hold {}, grid {:.2} kWh (peak {:.1} kW of {:.1}); battery {:.2} kWh, saved {:.2} kWh; PMV at departure {:.2}{}",
            b.start_before_departure_min,
            b.setpoint_c.map_or("full power".into(), |t| format!("{t:.1} °C")),
            b.grid_kwh,
            b.peak_grid_w / 1000.0,
            p.grid_kw,
            b.battery_kwh,
            b.battery_kwh_saved,
            b.pmv_at_departure,
            if b.in_window {
                ""
            } else {
                " (outside the window: no plan reaches it)"
            }
        )?;
        writeln!(
            out,
            "without: battery {:.2} kWh, PMV at departure {:.2}",
            p.battery_kwh_without, p.pmv_at_departure_without
        )?;
        let line = |name: &str, o: &Outcome| {
            format!(
                "{name}: {:.0} min, grid {:.2} kWh, battery saved {:.2} kWh, PMV at departure {:.2}",
                o.start_before_departure_min, o.grid_kwh, o.battery_kwh_saved, o.pmv_at_departure
            )
        };
        if let Some(o) = &p.practice_fixed_power {
            writeln!(out, "{}", line("practice, fixed power", o))?;
        }
        if let Some(o) = &p.practice_setpoint_hour {
            writeln!(out, "{}", line("practice, setpoint an hour before", o))?;
        }
    }
    out.flush()?;
    Ok(())
}
