//! `hvac-setpoint solve`: one scenario from the command line, printed as a
//! readable heat-flow table or as one JSON object.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, anyhow, bail};
use chrono::{DateTime, Utc};
use clap::Args;
use serde::Serialize;

use crate::physics::config::{BusConfig, Heating};
use crate::physics::model::{BusModel, Scenario};
use crate::physics::solar;
use crate::solver::{self, Method, PmvWindow, RadiantChoice, Solution, SolveOptions, State};

#[derive(Debug, Args)]
#[command(after_long_help = "\
Examples:
  hvac-setpoint solve --ambient -10 --passengers 40 --door 0.15
  hvac-setpoint solve --ambient 32 --dni 700 --dhi 120 --sun-altitude 55 --pmv-max 1 --json
  hvac-setpoint solve --ambient 5 --time 2024-01-15T08:00:00Z --lat 47.37 --lon 8.54 --dni 300 --dhi 80
  hvac-setpoint solve --ambient 30 --dni 600 --dhi 100 --sun-altitude 50 --t-cab 22 --json

The sun's altitude comes from --sun-altitude, or from --time with --lat and
--lon (NREL SPA). --time also selects the month's shading fraction from the
bus file; without it the file's zeta_sh_default applies unless --shade is
given. --t-cab holds the cabin air at a fixed temperature instead, as a
thermostat would (the state the baselines of `hvac-setpoint study` are
evaluated at).")]
pub struct SolveArgs {
    /// Ambient air temperature T∞ (°C).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub ambient: f64,
    /// Direct normal irradiance I_dni (W/m²).
    #[arg(long, default_value_t = 0.0)]
    pub dni: f64,
    /// Diffuse horizontal irradiance I_dhi (W/m²).
    #[arg(long, default_value_t = 0.0)]
    pub dhi: f64,
    /// Sun altitude above the horizon (degrees); conflicts with --time.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "time")]
    pub sun_altitude: Option<f64>,
    /// Time (RFC 3339, e.g. 2024-07-01T14:00:00+02:00) for the sun's
    /// position; needs --lat and --lon.
    #[arg(long, requires_all = ["lat", "lon"])]
    pub time: Option<String>,
    /// Latitude (degrees north) for --time.
    #[arg(long, allow_hyphen_values = true)]
    pub lat: Option<f64>,
    /// Longitude (degrees east) for --time.
    #[arg(long, allow_hyphen_values = true)]
    pub lon: Option<f64>,
    /// Global horizontal irradiance (W/m²) instead of --dni/--dhi: split
    /// into DNI, DHI and a representative sun altitude by the [ghi]
    /// decomposition of --grid, as the setpoint table does.
    #[arg(long, conflicts_with_all = ["dni", "dhi", "sun_altitude", "time"])]
    pub ghi: Option<f64>,
    /// Grid config whose [ghi] decomposition --ghi uses (default: the
    /// first of config/grid.toml, /etc/hvac-setpoint/grid.toml, the
    /// built-in copy).
    #[arg(long)]
    pub grid: Option<PathBuf>,
    /// Passengers on board (may be fractional, e.g. an hourly mean).
    #[arg(long, default_value_t = 30.0)]
    pub passengers: f64,
    /// Fraction of time the doors are open, 0…1.
    #[arg(long, default_value_t = 0.1)]
    pub door: f64,
    /// Fraction of time the bus is in the shade, 0…1 (default: from the bus
    /// file, by month with --time).
    #[arg(long)]
    pub shade: Option<f64>,
    /// Lower PMV limit Ψ_min (default: EN ISO 7730 category B, the same
    /// window `table query` and the shipped daemon config use).
    #[arg(long, default_value_t = PmvWindow::DEFAULT.min, allow_hyphen_values = true)]
    pub pmv_min: f64,
    /// Upper PMV limit Ψ_max (default: category B, as above).
    #[arg(long, default_value_t = PmvWindow::DEFAULT.max, allow_hyphen_values = true)]
    pub pmv_max: f64,
    /// Solution method: root finding (fast) or constrained optimisation.
    #[arg(long, value_enum, default_value_t = Method::Root)]
    pub method: Method,
    /// Heating concept; overrides the bus file's hvac.heating.
    #[arg(long, value_enum)]
    pub hvac: Option<HvacArg>,
    /// Radiant ceiling heaters: try both and keep the cheaper (auto), or
    /// force them on or off.
    #[arg(long, value_enum, default_value_t = RadiantChoice::Auto)]
    pub radiant: RadiantChoice,
    /// Hold the cabin air at this temperature (°C) instead of minimising the
    /// power: the state a thermostat holding T_cab reaches, heating or
    /// cooling as the balance needs, whatever the comfort (the PMV window is
    /// then not used). The panels are off unless --radiant on.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "method")]
    pub t_cab: Option<f64>,
    /// Cabin humidity: fixed at the bus file's comfort.phi_cab_pct (the
    /// paper), or the result of the cabin's water balance (passengers'
    /// vapour, door and fresh air, the evaporator's condensation), the PMV
    /// taken at it. Overrides [cabin_air] humidity.
    #[arg(long, value_enum)]
    pub humidity: Option<HumidityArg>,
    /// Outdoor air through the unit: none (the paper), the bus file's
    /// [cabin_air] rate per passenger within its minimum and maximum, or
    /// chosen on demand with the setpoints (the least power that keeps
    /// CO2 at co2_limit_ppm or below, at least
    /// fresh_air_demand_min_m3_h_per_passenger). Overrides
    /// [cabin_air] fresh_air.
    #[arg(long, value_enum)]
    pub fresh_air: Option<FreshAirArg>,
    /// Ambient relative humidity (%) for the water balance (default: the
    /// bus file's [cabin_air] rh_amb_pct).
    #[arg(long)]
    pub rh_amb: Option<f64>,
    /// Bus parameter file (default: the first of config/bus.toml,
    /// /etc/hvac-setpoint/bus.toml, the built-in copy; see `hvac-setpoint
    /// defaults`).
    #[arg(long)]
    pub bus: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum HvacArg {
    /// Reversible heat pump (heating COP from the bus file).
    Hp,
    /// PTC resistive heating (COP 1).
    Ptc,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum HumidityArg {
    /// At comfort.phi_cab_pct, all of the passengers' heat sensible.
    Fixed,
    /// From the cabin's water balance.
    Balance,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum FreshAirArg {
    /// No outdoor air through the unit.
    None,
    /// [cabin_air] fresh_air_m3_h_per_passenger, within its min and max.
    Fixed,
    /// Chosen with the setpoints: least power, CO2 ≤ co2_limit_ppm.
    Demand,
}

/// The bus file's `[cabin_air]` with the command line's overrides; an
/// override without the section is an error saying where to get one.
fn cabin_air_overrides(cfg: &mut BusConfig, a: &SolveArgs, bus_path: &std::path::Path) -> anyhow::Result<()> {
    use crate::physics::cabin_air_config::{FreshAir, Humidity};
    if a.humidity.is_none() && a.fresh_air.is_none() && a.rh_amb.is_none() {
        return Ok(());
    }
    let Some(air) = cfg.cabin_air.as_mut() else {
        bail!(
            "{}: --humidity, --fresh-air and --rh-amb need a [cabin_air] section in the bus file; copy it from the built-in bus file (`hvac-setpoint defaults write`)",
            bus_path.display()
        );
    };
    if let Some(h) = a.humidity {
        air.humidity = match h {
            HumidityArg::Fixed => Humidity::Fixed,
            HumidityArg::Balance => Humidity::Balance,
        };
    }
    if let Some(f) = a.fresh_air {
        air.fresh_air = match f {
            FreshAirArg::None => FreshAir::None,
            FreshAirArg::Fixed => FreshAir::Fixed,
            FreshAirArg::Demand => FreshAir::Demand,
        };
    }
    if let Some(rh) = a.rh_amb {
        if !(0.0..=100.0).contains(&rh) {
            bail!("--rh-amb {rh}: give a relative humidity in 0 … 100 %");
        }
        air.rh_amb_pct = rh;
    }
    Ok(())
}

#[derive(Serialize)]
struct Report<'a> {
    #[serde(flatten)]
    state: &'a State,
    sun_altitude_deg: f64,
    method: Method,
    hvac: Heating,
    scenario: Scenario,
    /// The PMV window, or `None` with --t-cab (the cabin held instead).
    #[serde(skip_serializing_if = "Option::is_none")]
    window: Option<PmvWindow>,
    #[serde(skip_serializing_if = "Option::is_none")]
    held_t_cab_c: Option<f64>,
    rh_off_p_tot_w: Option<f64>,
    rh_on_p_tot_w: Option<f64>,
    /// Local discomfort at the state (the bus file's `[local_comfort]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    local: Option<crate::comfort::local::LocalDiscomfort>,
    /// The cabin air (the bus file's `[cabin_air]`): `rh_cab_pct`,
    /// `co2_ppm`, `fresh_air_m3_h`, `door_air_m3_h`, `q_latent_w`, …
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    cabin_air: Option<solver::CabinAirReport>,
    /// The bus file read (`embedded:/bus.toml` for the built-in copy).
    bus_file: String,
    /// The grid config read for --ghi.
    #[serde(skip_serializing_if = "Option::is_none")]
    grid_file: Option<String>,
}

pub fn run(a: SolveArgs) -> anyhow::Result<()> {
    let bus = crate::defaults::find("bus.toml", a.bus.as_deref(), "--bus");
    if !a.json {
        super::defaults::using("bus file", &bus);
    }
    let mut cfg = BusConfig::load(&bus.path)?;
    cabin_air_overrides(&mut cfg, &a, &bus.path)?;
    let mut model = BusModel::new(cfg).with_context(|| bus.path.display().to_string())?;
    let mut grid_file = None;
    if let Some(h) = a.hvac {
        model = model.with_heating(match h {
            HvacArg::Hp => Heating::Hp,
            HvacArg::Ptc => Heating::Ptc,
        });
    }
    let (mut dni, mut dhi) = (a.dni, a.dhi);
    let (altitude, month) = match (&a.time, a.sun_altitude) {
        _ if a.ghi.is_some() => {
            let ghi = a.ghi.unwrap_or_default();
            if !ghi.is_finite() || ghi < 0.0 {
                bail!("--ghi {ghi} must be a finite irradiance ≥ 0 W/m²");
            }
            let found = crate::defaults::find("grid.toml", a.grid.as_deref(), "--grid");
            if !a.json {
                super::defaults::using("grid config", &found);
            }
            let grid = crate::table::grid::GridConfig::load(&found.path)?;
            grid_file = Some(found.path.display().to_string());
            let irr = grid.grid.ghi.decompose(ghi, None);
            (dni, dhi) = (irr.dni_w_m2, irr.dhi_w_m2);
            (irr.sun_altitude_deg, None)
        }
        (Some(t), _) => {
            let time: DateTime<Utc> = DateTime::parse_from_rfc3339(t)
                .map_err(|e| anyhow!("--time {t:?} is not an RFC 3339 time ({e}); write e.g. 2024-07-01T14:00:00Z"))?
                .with_timezone(&Utc);
            let (lat, lon) = (a.lat.unwrap_or_default(), a.lon.unwrap_or_default());
            let pos = solar::sun_position(&time, lat, lon)?;
            (pos.altitude_deg, Some(solar::month_of(&time)))
        }
        (None, Some(alt)) => (alt, None),
        (None, None) => {
            if a.dni > 0.0 {
                bail!("--dni needs the sun's altitude: give --sun-altitude, or --time with --lat/--lon");
            }
            (0.0, None)
        }
    };
    let scenario = Scenario {
        t_amb_c: a.ambient,
        dni_w_m2: dni,
        dhi_w_m2: dhi,
        sun_altitude_deg: altitude,
        passengers: a.passengers,
        door_open_frac: a.door,
        zeta_sh: a.shade.unwrap_or_else(|| model.zeta_sh(month)),
    };
    let window = PmvWindow::new(a.pmv_min, a.pmv_max).context("--pmv-min/--pmv-max")?;
    let sol = match a.t_cab {
        Some(t_cab_c) => {
            let rh_on = a.radiant == RadiantChoice::On;
            let s = solver::state_at_t_cab(&model, &scenario, t_cab_c, rh_on).context("--t-cab")?;
            Solution {
                method: Method::Root,
                best: s,
                rh_off: (!rh_on).then_some(s),
                rh_on: rh_on.then_some(s),
            }
        }
        None => solver::solve(
            &model,
            &scenario,
            window,
            SolveOptions {
                method: a.method,
                radiant: a.radiant,
            },
        )?,
    };
    let local = solver::local_discomfort(&model, &scenario, &sol.best);
    let cabin_air = solver::cabin_air(&model, &scenario, &sol.best);
    let mut out = super::stdout();
    if a.json {
        let report = Report {
            state: &sol.best,
            sun_altitude_deg: altitude,
            method: a.method,
            hvac: model.cop.heating,
            scenario,
            window: a.t_cab.is_none().then_some(window),
            held_t_cab_c: a.t_cab,
            rh_off_p_tot_w: sol.rh_off.map(|s| s.p_tot_w),
            rh_on_p_tot_w: sol.rh_on.map(|s| s.p_tot_w),
            local,
            cabin_air,
            bus_file: bus.path.display().to_string(),
            grid_file,
        };
        serde_json::to_writer_pretty(&mut out, &report)?;
        writeln!(out)?;
    } else {
        let text = table(
            &sol,
            &scenario,
            window,
            model.cop.heating,
            a.t_cab,
            local.as_ref(),
            cabin_air.as_ref(),
        );
        write!(out, "{text}")?;
    }
    out.flush()?;
    Ok(())
}

fn table(
    sol: &Solution,
    sc: &Scenario,
    w: PmvWindow,
    heating: Heating,
    held_t_cab_c: Option<f64>,
    local: Option<&crate::comfort::local::LocalDiscomfort>,
    air: Option<&solver::CabinAirReport>,
) -> String {
    let s = &sol.best;
    let f = &s.flows;
    let mut o = String::new();
    let mut line = |l: String| {
        o.push_str(&l);
        o.push('\n');
    };
    line(format!(
        "scenario   T∞ {:.1} °C, DNI {:.0} / DHI {:.0} W/m², sun {:.1}°, {:.1} passengers, doors open {:.0} %, shade {:.0} %",
        sc.t_amb_c,
        sc.dni_w_m2,
        sc.dhi_w_m2,
        sc.sun_altitude_deg,
        sc.passengers,
        100.0 * sc.door_open_frac,
        100.0 * sc.zeta_sh
    ));
    let goal = match held_t_cab_c {
        Some(t) => format!("cabin air held at {t} °C"),
        None => format!("PMV window [{}, {}]", w.min, w.max),
    };
    line(format!(
        "result     {} ({:?}, heating by {:?}), radiant heaters {}; {goal}",
        s.mode,
        sol.method,
        heating,
        if s.rh_on { "on" } else { "off" },
    ));
    line(String::new());
    line("temperatures".into());
    line(format!("  cabin air       T_cab  {:8.2} °C", s.t_cab_c));
    if let Some(t) = s.t_rh_c {
        line(format!("  radiant panels  T_rh   {t:8.2} °C"));
    }
    line(format!("  inner shell     T_si   {:8.2} °C", s.t_si_c));
    line(format!("  outer shell     T_so   {:8.2} °C", s.t_so_c));
    line(format!("  mean radiant    T_mr   {:8.2} °C", s.t_mr_c));
    line(String::new());
    line("heat flows (W)".into());
    let rows = [
        ("passengers", "Q_pass", f.q_pass_w, "(1)"),
        ("panels → cabin air", "Q_h,rh", f.q_h_rh_w, "(2)"),
        ("cabin air → inner shell", "Q_h,si", f.q_h_si_w, "(3)"),
        ("outer shell → ambient, conv.", "Q_h,so", f.q_h_so_w, "(4)"),
        ("conduction through shell", "Q_k", f.q_k_w, "(5)"),
        ("doors", "Q_door", f.q_door_w, "(6)"),
        ("fresh air and leakage", "Q_vent", f.q_vent_w, ""),
        ("solar on outer shell", "Q_sol,so", f.q_sol_so_w, "(10)"),
        ("solar into cabin air", "Q_sol,cab", f.q_sol_cab_w, "(11)"),
        ("solar on inner shell", "Q_sol,si", f.q_sol_si_w, "(12)"),
        ("outer shell → ambient, rad.", "Q_r,so", f.q_r_so_w, "(13)"),
        ("panels → inner shell, rad.", "Q_r,rh", f.q_r_rh_w, "(14)"),
        ("HVAC heat (+ heats)", "Q_hvac", s.q_hvac_w, "(16)"),
    ];
    for (name, sym, v, eq) in rows {
        if eq.is_empty() {
            // The fresh air's row only where the bus file has some.
            if v != 0.0 {
                line(format!("  {name:<30} {sym:<10} {v:10.1}"));
            }
            continue;
        }
        line(format!("  {name:<30} {sym:<10} {v:10.1}  eq. {eq}"));
    }
    line(String::new());
    line("electric power (W)".into());
    match s.cop {
        Some(c) => line(format!("  HVAC            P_hvac {:10.1}  (COP {c:.2})", s.p_hvac_w)),
        None => line(format!("  HVAC            P_hvac {:10.1}", s.p_hvac_w)),
    }
    line(format!("  radiant panels  P_rh   {:10.1}", s.p_rh_w));
    line(format!("  total           P_tot  {:10.1}", s.p_tot_w));
    line(String::new());
    line(format!(
        "comfort    PMV {:+.3}, PPD {:.1} %, clothing {:.2} clo",
        s.pmv, s.ppd, s.clo
    ));
    if let Some(l) = local {
        line(format!(
            "local      radiant asymmetry {:.2} K (PD {:.1} %), draught rate {:.1} %: {} the category's limits \
             (EN ISO 7730 Table A.1)",
            l.radiant_asymmetry_k,
            l.pd_radiant_asymmetry_pct,
            l.draught_rate_pct,
            if l.within_category { "within" } else { "outside" }
        ));
    }
    if let Some(a) = air {
        let co2 = a.co2_ppm.map_or("no outdoor air".to_string(), |c| {
            format!("CO2 {c:.0} ppm (limit {:.0})", a.co2_limit_ppm)
        });
        line(format!(
            "cabin air  RH {:.1} % ({}), {co2}, outdoor air {:.0} m³/h + doors {:.0} m³/h, latent: coil {:.0} W, passengers {:.0} W{}",
            a.rh_cab_pct,
            match a.humidity {
                crate::physics::cabin_air_config::Humidity::Fixed => "fixed",
                crate::physics::cabin_air_config::Humidity::Balance => "water balance",
            },
            a.fresh_air_m3_h,
            a.door_air_m3_h,
            a.q_latent_w,
            a.q_latent_pass_w,
            if a.window_condensate_kg_h > 0.0 {
                format!(", {:.2} kg/h condensing on the windows", a.window_condensate_kg_h)
            } else {
                String::new()
            }
        ));
    }
    if let (Some(off), Some(on)) = (&sol.rh_off, &sol.rh_on) {
        line(format!(
            "branches   panels off {:.1} W, panels on {:.1} W",
            off.p_tot_w, on.p_tot_w
        ));
    }
    line(format!(
        "balance    eq. (16) residuals {:.1e} {:.1e} {:.1e} {:.1e} W, {} evaluations",
        s.residuals_w[0], s.residuals_w[1], s.residuals_w[2], s.residuals_w[3], s.iterations
    ));
    o
}
