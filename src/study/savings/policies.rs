//! What a setpoint policy (a baseline curve, the setpoint table, a derived
//! curve, the exact optimum) costs and gives over the study year, for each
//! HVAC concept: one priced [`Hour`] per scenario, aggregated by the
//! paper's Sec. 4.3 scheme ([`PolicyStats`]: monthly means, then the mean
//! of the months; comfort as PPD).
//!
//! The states do not depend on the heating COP (the same T_cab gives the
//! same heat whatever produces it), so one state per scenario serves
//! PTC-AC and HP-AC; [`price`] turns it into electric power with the
//! concept's COP, as [`crate::study::concepts::Outcome::choose`] does for the
//! optimal states.

use serde::Serialize;

use crate::physics::cop::CopModel;
use crate::solver::{Mode, State};
use crate::study::aggregate::MonthlyMean;
use crate::study::concepts::{Concept, Family, Outcome};

/// One concept family as the savings see it: the family, the concept of
/// the study's list whose model (panels) stands for it, and its COP.
#[derive(Debug, Clone)]
pub struct FamilyRef {
    pub family: Family,
    /// Index into the study's concepts.
    pub concept: usize,
    pub label: String,
    pub cop: CopModel,
    /// Whether the concept has radiant panels.
    pub radiant: bool,
}

impl FamilyRef {
    pub fn new(concepts: &[Concept], family: Family, concept: usize) -> Self {
        let c = &concepts[concept];
        debug_assert_eq!(c.family, family);
        FamilyRef {
            family,
            concept,
            label: c.label(),
            cop: c.model.cop.clone(),
            radiant: c.radiant.is_some(),
        }
    }
}

/// One scenario under one policy and concept, priced.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Hour {
    pub t_cab_c: f64,
    pub q_hvac_w: f64,
    pub p_tot_w: f64,
    /// Electric power for heating (HVAC in heating mode plus the panels) and
    /// for cooling (W).
    pub p_heat_w: f64,
    pub p_cool_w: f64,
    pub pmv: f64,
    pub ppd: f64,
    pub mode: Mode,
    pub rh_on: bool,
}

/// Price a state with a concept's COP at ambient `t_amb_c`.
pub fn price(s: &State, cop: &CopModel, t_amb_c: f64) -> Hour {
    let p_hvac_w = cop.electric_power_w(s.q_hvac_w, s.t_cab_c - t_amb_c);
    Hour {
        t_cab_c: s.t_cab_c,
        q_hvac_w: s.q_hvac_w,
        p_tot_w: p_hvac_w + s.p_rh_w,
        p_heat_w: if s.mode == Mode::Heating { p_hvac_w } else { 0.0 } + s.p_rh_w,
        p_cool_w: if s.mode == Mode::Cooling { p_hvac_w } else { 0.0 },
        pmv: s.pmv,
        ppd: s.ppd,
        mode: s.mode,
        rh_on: s.rh_on,
    }
}

/// An optimal outcome of the study's solver as an [`Hour`].
pub fn from_outcome(o: &Outcome) -> Hour {
    Hour {
        t_cab_c: o.t_cab_c,
        q_hvac_w: o.q_hvac_w,
        p_tot_w: o.p_tot_w,
        p_heat_w: if o.mode == Mode::Heating { o.p_hvac_w } else { 0.0 } + o.p_rh_w,
        p_cool_w: if o.mode == Mode::Cooling { o.p_hvac_w } else { 0.0 },
        pmv: o.pmv,
        ppd: o.ppd,
        mode: o.mode,
        rh_on: o.rh_on,
    }
}

/// Sec. 4.3 aggregates of one policy and concept.
#[derive(Debug, Clone, Default)]
pub struct PolicyStats {
    pub p_tot_w: MonthlyMean,
    pub p_heat_w: MonthlyMean,
    pub p_cool_w: MonthlyMean,
    pub ppd_pct: MonthlyMean,
    /// Shares (0/1 per hour) of |PMV| > 0.5 and > 1.
    pub outside_0_5: MonthlyMean,
    pub outside_1: MonthlyMean,
    /// Hours with the panels on.
    pub rh_on: MonthlyMean,
    pub hours: u64,
}

/// A PMV this far beyond a limit still counts as on it (the solver's
/// states at a limit carry Brent's T_cab tolerance).
const PMV_EDGE_TOL: f64 = 1e-6;

impl PolicyStats {
    pub fn add(&mut self, month: u32, h: &Hour) {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        self.p_tot_w.add(month, h.p_tot_w);
        self.p_heat_w.add(month, h.p_heat_w);
        self.p_cool_w.add(month, h.p_cool_w);
        self.ppd_pct.add(month, h.ppd);
        self.outside_0_5.add(month, flag(h.pmv.abs() > 0.5 + PMV_EDGE_TOL));
        self.outside_1.add(month, flag(h.pmv.abs() > 1.0 + PMV_EDGE_TOL));
        self.rh_on.add(month, flag(h.rh_on));
        self.hours += 1;
    }

    /// Energy per calendar month (kWh) for `hours_by_month` service hours:
    /// the month's mean power times its hours (the sum over the hours in a
    /// full run; an estimate from the subset with `--quick`).
    pub fn energy_kwh_by_month(m: &MonthlyMean, hours_by_month: &[u64; 12]) -> [f64; 12] {
        let means = m.monthly();
        std::array::from_fn(|i| means[i].map_or(0.0, |p| p * hours_by_month[i] as f64 / 1000.0))
    }
}

/// The annual figures of one policy and concept, as reported.
#[derive(Debug, Clone, Serialize)]
pub struct PolicySummary {
    pub mean_power_w: f64,
    pub mean_ppd_pct: f64,
    pub share_outside_pmv_0_5: f64,
    pub share_outside_pmv_1: f64,
    pub heating_kwh_by_month: [f64; 12],
    pub cooling_kwh_by_month: [f64; 12],
    /// Sec. 4.3 mean power times the service hours of the year (kWh).
    pub kwh_per_bus_year: f64,
    pub hours: u64,
}

impl PolicySummary {
    pub fn of(s: &PolicyStats, hours_by_month: &[u64; 12]) -> Self {
        let service_hours: u64 = hours_by_month.iter().sum();
        PolicySummary {
            mean_power_w: s.p_tot_w.annual(),
            mean_ppd_pct: s.ppd_pct.annual(),
            share_outside_pmv_0_5: s.outside_0_5.annual(),
            share_outside_pmv_1: s.outside_1.annual(),
            heating_kwh_by_month: PolicyStats::energy_kwh_by_month(&s.p_heat_w, hours_by_month),
            cooling_kwh_by_month: PolicyStats::energy_kwh_by_month(&s.p_cool_w, hours_by_month),
            kwh_per_bus_year: s.p_tot_w.annual() * service_hours as f64 / 1000.0,
            hours: s.hours,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::model::{BusModel, Scenario};
    use crate::solver::ScenarioSolver;

    #[test]
    fn pricing_splits_heating_and_cooling_power() {
        let m = BusModel::bundled();
        let sc = Scenario {
            t_amb_c: 0.0,
            dni_w_m2: 0.0,
            dhi_w_m2: 0.0,
            sun_altitude_deg: -10.0,
            passengers: 20.0,
            door_open_frac: 0.1,
            zeta_sh: 0.5,
        };
        let sv = ScenarioSolver::new(&m, &sc).unwrap();
        let warm = sv.at_t_cab(21.0, false).unwrap();
        assert_eq!(warm.mode, Mode::Heating);
        let h = price(&warm, &m.cop, sc.t_amb_c);
        assert!((h.p_tot_w - warm.p_tot_w).abs() < 1e-9 && h.p_heat_w == h.p_tot_w && h.p_cool_w == 0.0);
        let ptc = m.with_heating(crate::physics::config::Heating::Ptc);
        assert!((price(&warm, &ptc.cop, sc.t_amb_c).p_tot_w - warm.q_hvac_w).abs() < 1e-9);
        let cold = sv.at_t_cab(-5.0, false).unwrap();
        assert_eq!(cold.mode, Mode::Cooling);
        let c = price(&cold, &m.cop, sc.t_amb_c);
        assert!(c.p_cool_w > 0.0 && c.p_heat_w == 0.0 && c.p_cool_w == c.p_tot_w);
        let mut st = PolicyStats::default();
        st.add(1, &h);
        st.add(7, &c);
        let s = PolicySummary::of(&st, &[31 * 19, 0, 0, 0, 0, 0, 31 * 19, 0, 0, 0, 0, 0]);
        assert!((s.mean_power_w - (h.p_tot_w + c.p_tot_w) / 2.0).abs() < 1e-9);
        assert!((s.heating_kwh_by_month[0] - h.p_tot_w * 589.0 / 1000.0).abs() < 1e-9);
        assert!((s.cooling_kwh_by_month[6] - c.p_tot_w * 589.0 / 1000.0).abs() < 1e-9);
    }
}
