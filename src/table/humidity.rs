//! The setpoints' correction for the cabin's measured humidity.
//!
//! A table's setpoints hold the PMV at a window's limit for the cabin
//! humidity its model gives: the bus file's fixed `comfort.phi_cab_pct`
//! (the paper's dry cabin), or the water balance's RH of the state (a
//! cabin-air table). A cabin sensor that reads another humidity changes
//! the PMV at the same air temperature (EN ISO 7730 eq. (1): the skin's
//! diffusion and the respiration's latent loss fall as the vapour pressure
//! p_a rises), so the same comfort needs another air temperature. The
//! correction is worked out with the table's own model at the query's
//! inputs: the cabin temperature at the window's limit is solved (the
//! solver's root finding, eq. 25, with the shell following T_cab as in the
//! table's build) once at the table's humidity and once at the measured
//! one, and the difference
//!
//! `ΔT = T_cab(PMV = Ψ, φ_measured) − T_cab(PMV = Ψ, φ_table)`
//!
//! is added to the interpolated setpoint. Taking the difference of two
//! solves of one model leaves the table's interpolation error out of it.
//! The model is the table's bus without its air exchanges (the fresh air,
//! the doors' and the leakage's air change Q_hvac at a given T_cab, not
//! the shell's temperatures or the PMV there), the humidity held at each
//! φ in turn; the measured φ is taken as it is, the air's moisture not
//! followed as the setpoint moves (a few tenths of a kelvin move the RH by
//! about 2 % of itself per kelvin: a second-order change of the shift).

use std::path::Path;

use super::Table;
use super::grid::{AxisName, Defaults};
use crate::physics::cabin_air_config::AirOverride;
use crate::physics::config::BusConfig;
use crate::physics::ghi::GhiDecomposition;
use crate::physics::model::{BusModel, Scenario};
use crate::solver::{ScenarioSolver, SolveError};

use super::TableInputs;

/// A table's model for the humidity correction.
#[derive(Debug, Clone)]
pub struct HumidityModel {
    model: BusModel,
    ghi: GhiDecomposition,
    defaults: Defaults,
    /// Per axis of the table: its name and range (inputs are clamped to
    /// it, as the table's query clamps them).
    axes: Vec<(AxisName, f64, f64)>,
    /// Per window: its PMV limits (Ψ_min, Ψ_max).
    windows: Vec<(f64, f64)>,
}

impl HumidityModel {
    /// The model of `table`: the bus file it embeds, with the table's
    /// heating concept, no capacity limits and no air exchanges.
    pub fn of_table(table: &Table) -> Result<Self, String> {
        let h = &table.header;
        let mut bus = BusConfig::from_toml_str(&h.bus_toml, Path::new("<bus config embedded in the table>"))
            .map_err(|e| e.to_string())?;
        bus.hvac.heating = h.heating;
        bus.hvac.q_heat_max_w = None;
        bus.hvac.q_cool_max_w = None;
        bus.hvac.p_rh_max_w = None;
        bus.cabin_air = None;
        let model = BusModel::new(bus).map_err(|e| e.to_string())?;
        Ok(HumidityModel {
            model,
            ghi: h.ghi.clone(),
            defaults: h.defaults,
            axes: h
                .axes
                .iter()
                .map(|a| (a.name, a.breakpoints[0], a.breakpoints[a.breakpoints.len() - 1]))
                .collect(),
            windows: h.windows.iter().map(|w| (w.pmv_min, w.pmv_max)).collect(),
        })
    }

    /// The scenario the table answers `inputs` at: each axis' input clamped
    /// to its range, the grid's defaults for the rest, the GHI decomposed
    /// as in the build (`build::scenario_at`).
    pub fn scenario(&self, inputs: &TableInputs) -> Scenario {
        let input = |name: AxisName| match name {
            AxisName::TAmbC => Some(inputs.t_amb_c),
            AxisName::GhiWM2 => Some(inputs.ghi_w_m2),
            AxisName::Passengers => Some(inputs.passengers),
            AxisName::DoorOpenFrac => Some(inputs.door_open_frac),
            AxisName::SunAltitudeDeg => inputs.sun_altitude_deg,
            AxisName::ZetaSh => inputs.zeta_sh,
            AxisName::RhAmbPct => inputs.rh_amb_pct,
        };
        let value = |name: AxisName| match self.axes.iter().find(|a| a.0 == name) {
            Some(&(_, lo, hi)) => input(name).map(|v| v.clamp(lo, hi)).or(Some(lo)),
            None => self.defaults.get(name),
        };
        super::build::scenario_of(value, &self.ghi)
    }

    /// The cabin temperature (°C) at PMV = `target` with the panels
    /// `rh_on`, the cabin at `rh_cab_pct`.
    pub fn t_cab_at(&self, sc: &Scenario, target: f64, rh_on: bool, rh_cab_pct: f64) -> Result<f64, SolveError> {
        let air = AirOverride {
            rh_cab_pct: Some(rh_cab_pct),
            ..AirOverride::default()
        };
        Ok(ScenarioSolver::with_air(&self.model, sc, air)?
            .at_pmv(target, rh_on)?
            .t_cab_c)
    }

    /// The shifts (K) of the heating and the cooling setpoint of `window`
    /// at `inputs` (panels `rh_on`) for a cabin at `rh_measured_pct`
    /// instead of the table's `rh_table_pct`.
    pub fn shifts_k(
        &self,
        inputs: &TableInputs,
        window: usize,
        rh_on: bool,
        rh_table_pct: f64,
        rh_measured_pct: f64,
    ) -> Result<[f64; 2], SolveError> {
        let Some(&(pmv_min, pmv_max)) = self.windows.get(window) else {
            return Ok([0.0; 2]);
        };
        let sc = self.scenario(inputs);
        let mut out = [0.0; 2];
        for (o, target) in out.iter_mut().zip([pmv_min, pmv_max]) {
            *o = self.t_cab_at(&sc, target, rh_on, rh_measured_pct)?
                - self.t_cab_at(&sc, target, rh_on, rh_table_pct)?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comfort::pmv::PmvContext;

    fn table() -> Table {
        Table::load(concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table")).expect("the shipped table")
    }

    #[test]
    fn at_the_tables_humidity_it_gives_the_tables_setpoints_at_its_grid_points() {
        let t = table();
        let m = HumidityModel::of_table(&t).unwrap();
        let rh_table = t.comfort_rh_pct().unwrap();
        let mut checked = 0;
        for (t_amb_c, ghi, pax, door) in [
            (-10.0, 0.0, 20.0, 0.12),
            (0.0, 250.0, 50.0, 0.0),
            (30.0, 650.0, 35.0, 0.2),
        ] {
            let q = TableInputs::new(t_amb_c, ghi, pax, door);
            let sp = t.query(&q, 0);
            let sc = m.scenario(&q);
            let (lo, hi) = m.windows[0];
            let heat = m.t_cab_at(&sc, lo, sp.rh_on, rh_table).unwrap();
            let cool = m.t_cab_at(&sc, hi, sp.rh_on, rh_table).unwrap();
            // The table stores f32 and interpolates: on a grid point only
            // the storage's rounding is left.
            assert!(
                (heat - sp.heating_setpoint_c).abs() < 1e-3,
                "{t_amb_c}: {heat} vs {}",
                sp.heating_setpoint_c
            );
            assert!(
                (cool - sp.cooling_setpoint_c).abs() < 1e-3,
                "{t_amb_c}: {cool} vs {}",
                sp.cooling_setpoint_c
            );
            assert_eq!(m.shifts_k(&q, 0, sp.rh_on, rh_table, rh_table).unwrap(), [0.0, 0.0]);
            checked += 1;
        }
        assert_eq!(checked, 3);
    }

    #[test]
    fn a_humid_cabin_is_held_cooler_by_what_keeps_the_pmv() {
        let t = table();
        let m = HumidityModel::of_table(&t).unwrap();
        let q = TableInputs::new(-5.0, 0.0, 40.0, 0.1);
        let sp = t.query(&q, 0);
        let [heat_k, cool_k] = m.shifts_k(&q, 0, sp.rh_on, 40.0, 60.0).unwrap();
        // Moister air: less evaporative loss, so cooler air for the same
        // PMV; Fanger's sensitivity near neutrality is a few hundredths of
        // a kelvin per %RH.
        assert!((-1.2..-0.2).contains(&heat_k), "{heat_k}");
        assert!((-1.2..-0.2).contains(&cool_k), "{cool_k}");
        // Drier: warmer.
        let [dry_heat_k, _] = m.shifts_k(&q, 0, sp.rh_on, 40.0, 20.0).unwrap();
        assert!(dry_heat_k > 0.2, "{dry_heat_k}");
        // Checked with the PMV alone: the PMV of the shifted air at the
        // measured humidity equals that of the table's air at the table's,
        // the radiant temperature as the solver found it at each.
        let sc = m.scenario(&q);
        let (lo, _) = m.windows[0];
        let at = |rh: f64| {
            let air = AirOverride {
                rh_cab_pct: Some(rh),
                ..Default::default()
            };
            ScenarioSolver::with_air(&m.model, &sc, air)
                .unwrap()
                .at_pmv(lo, sp.rh_on)
                .unwrap()
        };
        let (s40, s60) = (at(40.0), at(60.0));
        assert!((s60.t_cab_c - s40.t_cab_c - heat_k).abs() < 1e-12);
        if !sp.rh_on {
            // One passenger seen only by the shell: the PMV by the
            // comfort module's own function, at the solver's T_mr.
            let c = &m.model.config;
            let clo = crate::comfort::clothing::clothing_insulation_clo(sc.t_amb_c, c.comfort.clo_floor)
                * c.comfort.clo_scale.unwrap_or(1.0);
            let pmv = |t_a: f64, t_r: f64, rh: f64| {
                PmvContext::new(t_a, c.comfort.v_cab_m_per_s, rh, c.passengers.met, clo, 0.0).pmv(t_r)
            };
            let p40 = pmv(s40.t_cab_c, s40.t_mr_c, 40.0);
            let p60 = pmv(s60.t_cab_c, s60.t_mr_c, 60.0);
            assert!((p40 - lo).abs() < 1e-6 && (p60 - lo).abs() < 1e-6, "{p40} {p60}");
        }
    }
}
