//! What the bus would draw today (issue 11, "the savings live on the bus"):
//! the power of the configured baseline controller — a setpoint curve of
//! the ambient temperature from `config/baselines.toml`, held by heating or
//! cooling, idle in between (`baseline::hold`) — in the very
//! conditions of each published setpoint, from the same model the table was
//! built from (the bus config the table embeds, its heating concept, its
//! GHI decomposition and default shading) and priced by the same HVAC unit:
//! a table built with `--unit` (issue 14) prices the baseline's heat with
//! that unit's COP curves and capacities, as it prices its own setpoints;
//! where the unit cannot hold the baseline's setpoint, the baseline draws
//! what the unit draws at full capacity (the state the cabin reaches
//! there, as the climate study solves it). The study prices the same
//! baselines over the weather year; here each message carries
//! `p_baseline_w`, and the status queryable the energy both drew.
//!
//! Computed live rather than stored in the table: the baseline's state at a
//! fixed cabin temperature is one direct solve of eq. (16) (the nested
//! reduction, a few µs with the panels off), exact where table fields would
//! be interpolated, and a baseline chosen in `daemon.toml` needs no table
//! rebuild. It runs once per published message, not per input.

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::baseline::{BaselinesConfig, RadiantUse, SetpointCurve, hold};
use crate::hvac::{Delivery, HvacSystem};
use crate::physics::config::{BusConfig, ConfigError};
use crate::physics::ghi::GhiDecomposition;
use crate::physics::model::{BusModel, ModelError, Scenario};
use crate::solver::{ScenarioSolver, State};
use crate::table::Table;

#[derive(Debug, Error)]
pub enum BaselineError {
    #[error("baseline.file: {0}")]
    File(#[from] ConfigError),
    #[error("baseline.name = {name:?}: no such baseline in {file}; it has {available}")]
    NoSuchBaseline {
        name: String,
        file: PathBuf,
        available: String,
    },
    #[error("the bus config embedded in the table: {0}")]
    Bus(String),
    #[error("the bus model of the table: {0}")]
    Model(#[from] ModelError),
}

/// The configured baseline, ready to price a scenario.
pub struct LiveBaseline {
    pub name: String,
    curve: SetpointCurve,
    panels: bool,
    model: BusModel,
    ghi: GhiDecomposition,
    zeta_sh: f64,
    /// The table's HVAC unit (`table build --unit`); `None`: the bus
    /// file's curves, no capacity limits (the model's own pricing).
    system: Option<HvacSystem>,
}

impl std::fmt::Debug for LiveBaseline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveBaseline")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

impl LiveBaseline {
    /// The baseline `name` of the baselines file at `file`, on the model of
    /// `table`.
    pub fn load(file: &Path, name: &str, table: &Table) -> Result<Self, BaselineError> {
        let cfg = BaselinesConfig::load_named_by(file, "fix `baseline.file` in the daemon config")?;
        let b = cfg
            .baselines
            .iter()
            .find(|b| b.name == name)
            .ok_or_else(|| BaselineError::NoSuchBaseline {
                name: name.to_string(),
                file: file.to_owned(),
                available: cfg
                    .baselines
                    .iter()
                    .map(|b| format!("{:?}", b.name))
                    .collect::<Vec<_>>()
                    .join(", "),
            })?;
        let mut bus = BusConfig::from_toml_str(&table.header.bus_toml, Path::new("<bus config embedded in the table>"))
            .map_err(|e| BaselineError::Bus(e.to_string()))?;
        // The table's model: its heating concept, no capacity limits (as
        // `table::build::table_model`).
        bus.hvac.heating = table.heating();
        bus.hvac.q_heat_max_w = None;
        bus.hvac.q_cool_max_w = None;
        bus.hvac.p_rh_max_w = None;
        let model = BusModel::new(bus)?;
        Ok(LiveBaseline {
            name: b.name.clone(),
            curve: b.curve.clone(),
            panels: b.radiant_panels == RadiantUse::WhenHeating && model.has_radiant_heaters(),
            ghi: table.header.ghi.clone(),
            zeta_sh: table.header.defaults.zeta_sh.unwrap_or(0.0),
            system: table.system().cloned(),
            model,
        })
    }

    /// The baseline's electric power (W) at these inputs (ambient °C, GHI
    /// W/m², passengers, door-open fraction); None if the balance cannot be
    /// solved there.
    pub fn power_w(&self, t_amb_c: f64, ghi_w_m2: f64, passengers: f64, door_open_frac: f64) -> Option<f64> {
        let irr = self.ghi.decompose(ghi_w_m2.max(0.0), None);
        let sc = Scenario {
            t_amb_c,
            dni_w_m2: irr.dni_w_m2,
            dhi_w_m2: irr.dhi_w_m2,
            sun_altitude_deg: irr.sun_altitude_deg,
            passengers: passengers.clamp(0.0, self.model.capacity() as f64),
            door_open_frac: door_open_frac.clamp(0.0, 1.0),
            zeta_sh: self.zeta_sh,
        };
        let solver = ScenarioSolver::new(&self.model, &sc).ok()?;
        let (heat_c, cool_c) = self.curve.setpoints_c(t_amb_c);
        let state = hold(&solver, heat_c, cool_c, self.panels).ok()?;
        let p = match &self.system {
            None => state.p_tot_w,
            Some(sys) => priced_by(sys, &solver, &state, t_amb_c)?,
        };
        p.is_finite().then_some(p)
    }
}

/// The power (W) of `state` drawn through `sys`: HVAC at the unit's COP
/// with the backup at COP 1, plus the panels; beyond the unit's capacity,
/// the state at full capacity, priced there.
fn priced_by(sys: &HvacSystem, solver: &ScenarioSolver, state: &State, t_amb_c: f64) -> Option<f64> {
    match sys.price(state.q_hvac_w, state.t_cab_c - t_amb_c, t_amb_c) {
        Delivery::Held(p) => Some(p.p_hvac_w + state.p_rh_w),
        Delivery::Short { q_max_w } => {
            let at_max = if q_max_w == 0.0 {
                solver.passive(state.rh_on).ok()?
            } else {
                solver.at_q_hvac(q_max_w, state, state.rh_on).ok()?
            };
            let p = sys.price_at_capacity(at_max.q_hvac_w, at_max.t_cab_c - t_amb_c, t_amb_c);
            Some(p.p_hvac_w + at_max.p_rh_w)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::state_at_t_cab;

    #[test]
    fn a_fixed_22_baseline_draws_what_a_solve_at_22_draws() {
        let table = Table::load(concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table")).unwrap();
        let file = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/baselines.toml"));
        let b = LiveBaseline::load(file, "fixed 22 °C", &table).unwrap();
        let p = b.power_w(-5.0, 0.0, 30.0, 0.1).unwrap();
        let sc = Scenario {
            t_amb_c: -5.0,
            dni_w_m2: 0.0,
            dhi_w_m2: 0.0,
            sun_altitude_deg: table.header.ghi.decompose(0.0, None).sun_altitude_deg,
            passengers: 30.0,
            door_open_frac: 0.1,
            zeta_sh: table.header.defaults.zeta_sh.unwrap(),
        };
        let direct = state_at_t_cab(&b.model, &sc, 22.0, false).unwrap();
        assert!(direct.q_hvac_w > 0.0, "heating at −5 °C");
        assert!((p - direct.p_tot_w).abs() < 1e-9, "{p} vs {}", direct.p_tot_w);
        let e = LiveBaseline::load(file, "no such", &table).unwrap_err().to_string();
        assert!(e.contains("no such") && e.contains("fixed 22 °C"), "{e}");
    }
}
