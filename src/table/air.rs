//! The cabin air in a setpoint table: for a bus whose cabin air is
//! modelled (its `[cabin_air]` computes the humidity, or outdoor air
//! enters with the doors closed), the table stores beside every state it
//! keeps the cabin's humidity and the air it exchanges, and the unit's
//! outdoor-air flow the states were solved at; a query gives the fresh-air
//! command, the cabin's relative humidity and CO2 of the state it chose.
//!
//! Per grid point, window and radiant branch the block holds
//! [`AIR_FIELDS`]: the flow V_fresh (the bus file's for the passengers, or
//! demand control's choice for that window and branch, at which its
//! passive, heating and cooling states are then solved), and for each of
//! the three states the cabin's RH and the door exchange (m³/h of outdoor
//! air, eq. 6 as a flow). The CO2 is not stored: it is the steady CO2
//! balance of those flows, C = C∞ + 10⁶ · G / (V_fresh + V_leak + V_door)
//! with G the passengers' CO2 (m³/h), worked out at the query from the
//! interpolated flows, so it stays exact where the flows are and defined
//! where no air enters (then none). Interpolation is the table's own
//! multilinear one ([`super::interp::RectGrid::interpolate`]); the block's
//! layout is the main data's (window-major, then grid point, then branch).
//!
//! In such a table the main records' `q_heat_w` and `q_cool_w` are the
//! unit's load: the cabin's heat and the latent heat its coil condenses,
//! which the COP prices (as the solver does), so a query's power is the
//! solve's.

use serde::Serialize;

use super::file::{AirBlock, FieldInfo};
use super::grid::AxisName;
use super::{Setpoint, TableInputs};
use crate::physics::cabin_air_config::{AirOverride, CabinAirConfig, FreshAir, Humidity};
use crate::physics::config::BusConfig;
use crate::physics::model::{BusModel, Scenario};
use crate::solver::{Mode, RadiantChoice, SolveError, SolveOptions, State, cabin_air_with, fresh_air, solve_with_air};

/// Per-branch values of the cabin air block, with their units.
pub const AIR_FIELDS: [(&str, &str); 7] = [
    ("v_fresh_m3_h", "m³/h"),
    ("passive_rh_cab_pct", "%"),
    ("passive_door_air_m3_h", "m³/h"),
    ("heat_rh_cab_pct", "%"),
    ("heat_door_air_m3_h", "m³/h"),
    ("cool_rh_cab_pct", "%"),
    ("cool_door_air_m3_h", "m³/h"),
];
/// Values per branch in the block.
pub const NA: usize = AIR_FIELDS.len();

/// The block's field list for `branches`.
pub fn field_list(branches: &[String]) -> Vec<FieldInfo> {
    branches
        .iter()
        .flat_map(|b| {
            AIR_FIELDS.iter().map(move |(n, u)| FieldInfo {
                name: format!("{b}.{n}"),
                unit: (*u).into(),
            })
        })
        .collect()
}

/// Whether a table of `bus` carries the block: the bus's cabin air
/// differs from the paper's dry cabin.
pub fn modelled(bus: &BusConfig) -> bool {
    bus.cabin_air
        .as_ref()
        .is_some_and(|a| a.humidity == Humidity::Balance || a.fresh_air != FreshAir::None || a.leakage_m3_h > 0.0)
}

/// The cabin air of a query's answer, named as in `solve --json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AirSetpoint {
    /// The unit's outdoor air: the fresh-air command (m³/h).
    pub v_fresh_m3_h: f64,
    /// All outdoor air that enters with the doors closed: the unit's and
    /// the shell's leakage (m³/h).
    pub fresh_air_m3_h: f64,
    /// The door exchange as a flow of outdoor air (m³/h).
    pub door_air_m3_h: f64,
    /// The cabin's relative humidity (%).
    pub rh_cab_pct: f64,
    /// The cabin's CO2 (ppm); `None` where no outdoor air enters.
    pub co2_ppm: Option<f64>,
    pub co2_limit_ppm: f64,
    /// The outdoor air's relative humidity the states are at (%): the
    /// query's on a table with that axis, else the bus file's.
    pub rh_amb_pct: f64,
    /// The daemon's correction of the command from the cabin's measured
    /// CO2 (m³/h added to the table's; absent without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub v_fresh_co2_m3_h: Option<f64>,
}

impl AirSetpoint {
    /// The same state with the unit's outdoor air at `v_fresh_m3_h` (a
    /// correction of the command, e.g. from a measured CO2): all outdoor
    /// air and the CO2 the steady balance gives at the same generation,
    /// G = (C − C∞)·V_out before, C' = C∞ + G / V_out' after. The cabin's
    /// RH and the powers stay the table's (the state was solved at the
    /// table's flow).
    pub fn with_unit_flow(&self, v_fresh_m3_h: f64, cfg: &CabinAirConfig) -> AirSetpoint {
        let v_out_m3_h = self.fresh_air_m3_h + self.door_air_m3_h;
        let fresh_air_m3_h = v_fresh_m3_h + cfg.leakage_m3_h;
        let v_out_new_m3_h = fresh_air_m3_h + self.door_air_m3_h;
        let excess_ppm_m3_h = self.co2_ppm.map_or(0.0, |c| (c - cfg.co2_outdoor_ppm) * v_out_m3_h);
        AirSetpoint {
            v_fresh_m3_h,
            fresh_air_m3_h,
            co2_ppm: (v_out_new_m3_h > 0.0).then(|| cfg.co2_outdoor_ppm + excess_ppm_m3_h / v_out_new_m3_h),
            ..*self
        }
    }
}

/// One grid point's block records, window by window, [`NA`] values per
/// branch. `outdoor`: the point's ambient humidity (its axis) or `None`
/// for the bus file's.
pub(super) fn record(
    model: &BusModel,
    sc: &Scenario,
    windows: &[super::grid::WindowSpec],
    branches: usize,
    outdoor: AirOverride,
) -> Result<(Vec<f32>, Vec<f32>), SolveError> {
    use super::NB;
    let mut rec = vec![0.0f32; windows.len() * branches * NB];
    let mut air = vec![0.0f32; windows.len() * branches * NA];
    let demand = fresh_air::is_demand(model);
    // Without demand control every window's states share one flow, and
    // one solver.
    let shared = (!demand)
        .then(|| crate::solver::ScenarioSolver::with_air(model, sc, outdoor))
        .transpose()?;
    for (w, win) in windows.iter().enumerate() {
        let window = crate::solver::PmvWindow::new(win.pmv_min, win.pmv_max)?;
        for b in 0..branches {
            let rh_on = b == 1;
            let own;
            let solver = match &shared {
                Some(s) => s,
                None => {
                    let opts = SolveOptions {
                        radiant: if rh_on { RadiantChoice::On } else { RadiantChoice::Off },
                        ..SolveOptions::default()
                    };
                    let chosen = solve_with_air(model, sc, window, opts, outdoor)?.best;
                    own = crate::solver::ScenarioSolver::with_air(
                        model,
                        sc,
                        outdoor.with_fresh_air(chosen.v_fresh_m3_h),
                    )?;
                    &own
                }
            };
            let p = solver.passive(rh_on)?;
            let h = solver.at_pmv(win.pmv_min, rh_on)?;
            let c = solver.at_pmv(win.pmv_max, rh_on)?;
            let (cab_p, cab_h, cab_c) = (
                cabin(model, sc, &p, &outdoor),
                cabin(model, sc, &h, &outdoor),
                cabin(model, sc, &c, &outdoor),
            );
            let mut values = super::record_values(&p, &h, &c);
            // The unit's load: the cabin's heat and what its coil
            // condenses, which the COP prices (the heating setpoint's coil
            // is dry: its latent term is 0).
            values[4] = (h.q_hvac_w - cab_h.q_latent_w) as f32;
            values[7] = (c.q_hvac_w - cab_c.q_latent_w) as f32;
            let o = (w * branches + b) * NB;
            rec[o..o + NB].copy_from_slice(&values);
            let o = (w * branches + b) * NA;
            air[o..o + NA].copy_from_slice(&[
                p.v_fresh_m3_h as f32,
                cab_p.rh_cab_pct as f32,
                cab_p.door_air_m3_h as f32,
                cab_h.rh_cab_pct as f32,
                cab_h.door_air_m3_h as f32,
                cab_c.rh_cab_pct as f32,
                cab_c.door_air_m3_h as f32,
            ]);
        }
    }
    Ok((rec, air))
}

/// The cabin air at a state: its RH, door exchange and the coil's latent
/// load.
struct Cabin {
    rh_cab_pct: f64,
    door_air_m3_h: f64,
    q_latent_w: f64,
}

fn cabin(model: &BusModel, sc: &Scenario, state: &State, outdoor: &AirOverride) -> Cabin {
    match cabin_air_with(model, sc, state, outdoor) {
        Some(r) => Cabin {
            rh_cab_pct: r.rh_cab_pct,
            door_air_m3_h: r.door_air_m3_h,
            q_latent_w: r.q_latent_w,
        },
        // Not for a bus whose cabin air is modelled; NaN fails the
        // loader's checks rather than passing for a number.
        None => Cabin {
            rh_cab_pct: f64::NAN,
            door_air_m3_h: f64::NAN,
            q_latent_w: 0.0,
        },
    }
}

/// What a loaded table needs to answer for the cabin air.
#[derive(Debug, Clone)]
pub(super) struct AirData {
    pub data: Vec<f32>,
    pub cfg: CabinAirConfig,
}

impl AirData {
    /// Check a block against the table's layout and physics; the message
    /// says what is wrong.
    pub(super) fn check(
        block: AirBlock,
        header: &super::file::TableHeader,
        points: usize,
        bus: &BusConfig,
    ) -> Result<Self, String> {
        let Some(mut cfg) = bus.cabin_air.clone() else {
            return Err("a cabin air block, but the embedded bus file has no [cabin_air]".into());
        };
        // The model the grid picked for the bus's cabin air.
        let grid = super::grid::GridConfig::from_toml_str(
            &header.grid_toml,
            std::path::Path::new("<grid config embedded in the table>"),
        )
        .map_err(|e| e.to_string())?;
        if let Some(o) = grid.cabin_air {
            cfg.humidity = o.humidity.unwrap_or(cfg.humidity);
            cfg.fresh_air = o.fresh_air.unwrap_or(cfg.fresh_air);
        }
        if block.fields != field_list(&header.branches) {
            return Err("the cabin air's field list does not match this version's layout".into());
        }
        let want = header.windows.len() * points * header.branches.len() * NA;
        if block.data.len() != want {
            return Err(format!("{} cabin air values, {want} expected", block.data.len()));
        }
        for (i, v) in block.data.iter().enumerate() {
            let field = AIR_FIELDS[i % NA].0;
            let ok = v.is_finite() && *v >= 0.0 && (!field.ends_with("rh_cab_pct") || *v <= 100.0 + 1e-3);
            if !ok {
                return Err(format!("cabin air value {i} ({field}) = {v} is not physical"));
            }
        }
        Ok(AirData { data: block.data, cfg })
    }
}

/// The unit's outdoor air at a query: the bus file's flow for the
/// passengers where it is fixed; under demand control the interpolated
/// choice `v_interp_m3_h`, but never below the flow that holds the CO2
/// limit (the CO2 balance is algebraic in the flows, so that floor is
/// exact at the query's own passengers and door exchange, where an
/// interpolated flow can fall short across a corner that needed none),
/// and while heating exactly that floor: heating takes the least air
/// ([`crate::solver::fresh_air`]), which interpolation across the floor's
/// kink would overestimate.
fn fresh_air_command(
    cfg: &CabinAirConfig,
    v_interp_m3_h: f64,
    passengers: f64,
    g_m3_h: f64,
    door_air_m3_h: f64,
    mode: Mode,
) -> f64 {
    let v_min = cfg.fresh_air_m3_h(passengers);
    if cfg.fresh_air != FreshAir::Demand {
        return v_min;
    }
    let v_max = cfg.fresh_air_max_m3_h;
    let margin_ppm = cfg.co2_limit_ppm - cfg.co2_outdoor_ppm;
    let floor = if margin_ppm > 0.0 {
        1e6 * g_m3_h / margin_ppm - cfg.leakage_m3_h - door_air_m3_h
    } else {
        v_max
    };
    let floor = floor.max(v_min).min(v_max);
    match mode {
        Mode::Heating => floor,
        _ => v_interp_m3_h.max(floor).min(v_max),
    }
}

/// An input's value for an axis (NaN: not given); the humidity's default
/// `rh_amb_default_pct`.
fn axis_input(inputs: &TableInputs, name: AxisName, rh_amb_default_pct: f64) -> f64 {
    match name {
        AxisName::TAmbC => inputs.t_amb_c,
        AxisName::GhiWM2 => inputs.ghi_w_m2,
        AxisName::Passengers => inputs.passengers,
        AxisName::DoorOpenFrac => inputs.door_open_frac,
        AxisName::SunAltitudeDeg => inputs.sun_altitude_deg.unwrap_or(f64::NAN),
        AxisName::ZetaSh => inputs.zeta_sh.unwrap_or(f64::NAN),
        AxisName::RhAmbPct => inputs.rh_amb_pct.unwrap_or(rh_amb_default_pct),
    }
}

impl super::Table {
    /// Whether the table carries the cabin air (its bus models it).
    pub fn has_cabin_air(&self) -> bool {
        self.air.is_some()
    }

    /// The cabin air of `sp`, the answer of [`Self::query`] to the same
    /// `inputs` and `window`: the branch and mode it chose, interpolated
    /// like it. `None` for a table without the block.
    pub fn query_air(&self, inputs: &TableInputs, window: usize, sp: &Setpoint) -> Option<AirSetpoint> {
        let air = self.air.as_ref()?;
        let x: Vec<f64> = self
            .header
            .axes
            .iter()
            .map(|a| axis_input(inputs, a.name, self.plan.rh_amb_default_pct))
            .collect();
        let loc = self.grid.locate(&x);
        let record_len = self.branches * NA;
        let block = self.grid.points() * record_len;
        let data = &air.data[window * block..(window + 1) * block];
        let b = usize::from(sp.rh_on && self.branches > 1);
        let mut v = [0.0f64; NA];
        self.grid.interpolate(data, record_len, &loc, &[(b * NA, NA)], &mut v);
        let (rh_cab_pct, door_air_m3_h) = match sp.mode {
            Mode::Passive => (v[1], v[2]),
            Mode::Heating => (v[3], v[4]),
            Mode::Cooling => (v[5], v[6]),
        };
        let cfg = &air.cfg;
        // The passengers the states were solved for: the axis clamps.
        let passengers = match self.header.axes.iter().find(|a| a.name == AxisName::Passengers) {
            Some(a) => inputs
                .passengers
                .max(a.breakpoints[0])
                .min(a.breakpoints[a.breakpoints.len() - 1]),
            None => self.header.defaults.passengers.unwrap_or(inputs.passengers),
        };
        let g_m3_h = passengers.max(0.0) * cfg.co2_l_h_per_passenger / 1000.0;
        let v_fresh_m3_h = fresh_air_command(cfg, v[0], passengers, g_m3_h, door_air_m3_h, sp.mode);
        let fresh_air_m3_h = v_fresh_m3_h + cfg.leakage_m3_h;
        let v_out_m3_h = fresh_air_m3_h + door_air_m3_h;
        Some(AirSetpoint {
            v_fresh_m3_h,
            fresh_air_m3_h,
            door_air_m3_h,
            rh_cab_pct,
            co2_ppm: (v_out_m3_h > 0.0).then(|| cfg.co2_outdoor_ppm + 1e6 * g_m3_h / v_out_m3_h),
            co2_limit_ppm: cfg.co2_limit_ppm,
            rh_amb_pct: match self.header.axes.iter().any(|a| a.name == AxisName::RhAmbPct) {
                true => inputs.rh_amb_pct.unwrap_or(self.plan.rh_amb_default_pct),
                false => self.plan.rh_amb_default_pct,
            },
            v_fresh_co2_m3_h: None,
        })
    }

    /// The cabin air's settings of the bus the table was built for (None:
    /// a table of the dry cabin).
    pub fn air_config(&self) -> Option<&CabinAirConfig> {
        self.air.as_ref().map(|a| &a.cfg)
    }
}
