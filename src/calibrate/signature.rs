//! The model of an aggregate record, an energy signature (the inverse
//! models of ASHRAE Guideline 14, here built on the bus's physics): a
//! period's HVAC energy is the baseline controller's steady-state electric
//! power at the period's mean conditions times its hours.
//!
//! This is the steady-state model at the mean, not the mean of the model:
//! a day whose hours swing across the controller's dead band is an
//! approximation, the same one every degree-day signature makes. A period's
//! conditions are its CSV values; an absent column is 0 (no passengers, the
//! doors closed, no sun) for every period, so the parameter it carries is
//! then not identifiable. The sun altitude of a mean GHI is the grid file's
//! representative altitude (`[ghi]` of `config/grid.toml`), the shading the
//! bus file's for the period's starting month.

use chrono::Datelike;

use crate::baseline::{Baseline, RadiantUse, hold};
use crate::calibrate::aggregates::Period;
use crate::calibrate::fit::EnergyModel;
use crate::calibrate::params::scaled_bus;
use crate::physics::config::BusConfig;
use crate::physics::ghi::GhiDecomposition;
use crate::physics::model::{BusModel, Scenario};
use crate::solver::ScenarioSolver;

/// The prior bus, the controller and the periods' scenarios.
pub struct Signature {
    prior: BusConfig,
    base: BusModel,
    baseline: Baseline,
    /// (scenario, hours, CSV line) per period.
    periods: Vec<(Scenario, f64, u64)>,
}

impl Signature {
    /// Prepare the model of `periods` under `baseline` on the `prior` bus.
    pub fn new(
        prior: &BusConfig,
        baseline: &Baseline,
        ghi: &GhiDecomposition,
        periods: &[Period],
    ) -> Result<Self, String> {
        let base = BusModel::new(prior.clone()).map_err(|e| format!("the bus cannot be built: {e}"))?;
        let scenarios = periods
            .iter()
            .map(|p| {
                let irr = ghi.decompose(p.ghi_w_m2.unwrap_or(0.0), None);
                let sc = Scenario {
                    t_amb_c: p.t_amb_c,
                    dni_w_m2: irr.dni_w_m2,
                    dhi_w_m2: irr.dhi_w_m2,
                    sun_altitude_deg: irr.sun_altitude_deg,
                    passengers: p.passengers.unwrap_or(0.0),
                    door_open_frac: p.door_frac.unwrap_or(0.0),
                    zeta_sh: base.zeta_sh(Some(p.start.month())),
                };
                sc.validate(base.capacity())
                    .map_err(|e| format!("line {}: {e} (the bus carries {} passengers)", p.line, base.capacity()))?;
                Ok((sc, p.hours, p.line))
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(Signature {
            prior: prior.clone(),
            base,
            baseline: baseline.clone(),
            periods: scenarios,
        })
    }

    /// Number of periods.
    pub fn len(&self) -> usize {
        self.periods.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.periods.is_empty()
    }

    /// The prior bus.
    pub fn prior(&self) -> &BusConfig {
        &self.prior
    }

    /// The model's HVAC energy (kWh) of the periods `which` (indices) with
    /// the parameters at `scales` (in the order of [`super::params::Param::ALL`]).
    pub fn energies_kwh(&self, scales: &[f64; 4], which: &[usize]) -> Result<Vec<f64>, String> {
        let model = self
            .base
            .with_config(scaled_bus(&self.prior, scales))
            .map_err(|e| format!("the scaled bus cannot be built: {e}"))?;
        let panels = self.baseline.radiant_panels == RadiantUse::WhenHeating && model.has_radiant_heaters();
        which
            .iter()
            .map(|&i| {
                let (sc, hours, line) = self.periods.get(i).ok_or("period index out of range")?;
                let solver = ScenarioSolver::new(&model, sc).map_err(|e| format!("line {line}: {e}"))?;
                let (heat_c, cool_c) = self.baseline.curve.setpoints_c(sc.t_amb_c);
                let s = hold(&solver, heat_c, cool_c, panels)
                    .map_err(|e| format!("line {line}: the controller cannot hold the cabin: {e}"))?;
                Ok(s.p_tot_w * hours / 1000.0)
            })
            .collect()
    }
}

impl EnergyModel for Signature {
    fn energies_kwh(&self, scales: &[f64; 4], which: &[usize]) -> Result<Vec<f64>, String> {
        Signature::energies_kwh(self, scales, which)
    }
}
