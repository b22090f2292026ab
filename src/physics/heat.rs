//! The heat flows between the four thermal reservoirs (paper eqs. 1–14)
//! and the steady-state balance (eq. 16) that the solvers drive to zero.
//!
//! All temperatures here are in kelvin. The solvers evaluate these same
//! functions, so the flows they report are exactly the ones they balanced.

use serde::Serialize;

use crate::physics::cabin_air_config::AirOverride;
use crate::physics::model::{BusModel, SIGMA_W_PER_M2K4, Scenario};
use crate::physics::solar::{self, SolarGains};

/// The four reservoir temperatures (K). `t_rh_k` is ignored when the
/// radiant heaters are off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Temps {
    pub t_cab_k: f64,
    pub t_rh_k: f64,
    pub t_si_k: f64,
    pub t_so_k: f64,
}

/// Every heat flow of Figs. 5/6 (W), signed as in eq. (16).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct HeatFlows {
    /// Passengers' metabolic heat, eq. (1).
    pub q_pass_w: f64,
    /// Convection radiant panels → cabin air, eq. (2).
    pub q_h_rh_w: f64,
    /// Convection cabin air → inner shell, eq. (3).
    pub q_h_si_w: f64,
    /// Convection outer shell → ambient, eq. (4).
    pub q_h_so_w: f64,
    /// Conduction inner → outer shell, eq. (5).
    pub q_k_w: f64,
    /// Door losses cabin → ambient, eq. (6).
    pub q_door_w: f64,
    /// Sensible loss of the outdoor air the unit takes in and the shell
    /// lets in, cabin → ambient: ρ∞·c_p·(V_fresh + V_leak)·(T_cab − T∞).
    /// Zero, and not written, without the bus file's `[cabin_air]`.
    #[serde(skip_serializing_if = "is_zero")]
    pub q_vent_w: f64,
    /// Solar heat on the outer shell, eq. (10).
    pub q_sol_so_w: f64,
    /// Solar heat absorbed by the cabin air, eq. (11).
    pub q_sol_cab_w: f64,
    /// Solar heat absorbed by the inner shell, eq. (12).
    pub q_sol_si_w: f64,
    /// Radiation outer shell → ambient, eq. (13).
    pub q_r_so_w: f64,
    /// Radiation radiant panels → inner shell, eq. (14).
    pub q_r_rh_w: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// The scenario-dependent constants of the balance, computed once per
/// scenario and radiant-heater choice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalanceTerms {
    pub t_inf_k: f64,
    pub q_pass_w: f64,
    pub gains: SolarGains,
    /// Door coefficient times ζ_door (W/K), eq. (6).
    pub door_w_per_k: f64,
    /// ρ∞·c_p·(V_fresh + V_leak) (W/K): the fresh air and leakage
    /// ([`crate::physics::cabin_air_config`]), 0 without them.
    pub vent_w_per_k: f64,
    /// V_fresh, the outdoor air through the unit (m³/h) in `vent_w_per_k`.
    pub v_fresh_m3_h: f64,
    /// h_si·A_body, inner shell ↔ cabin air convection (W/K), eq. (3).
    pub hsi_a_w_per_k: f64,
    /// h_so·A_body, outer shell ↔ ambient convection (W/K), eq. (4).
    pub hso_a_w_per_k: f64,
    /// k_body·A_body, conduction through the shell (W/K), eq. (5).
    pub k_a_w_per_k: f64,
    /// σ·A_body (W/K⁴).
    pub sigma_a_body_w_per_k4: f64,
    /// A_rh when the panels are on, else 0 (m²).
    pub a_rh_m2: f64,
    /// h_rh·A_rh (W/K), 0 when off.
    pub hrh_a_w_per_k: f64,
    /// T_rh (K) when on.
    pub t_rh_k: f64,
}

impl BalanceTerms {
    pub fn new(model: &BusModel, sc: &Scenario, rh_on: bool) -> Self {
        Self::with_air(model, sc, rh_on, &AirOverride::default())
    }

    /// [`Self::new`] with the unit's outdoor air `air.v_fresh_m3_h` (m³/h)
    /// instead of the bus file's flow for the scenario's passengers (a
    /// demand-controlled flow, [`crate::solver::fresh_air`]); `None` takes
    /// the bus file's, and without `[cabin_air]` there is no fresh air.
    pub fn with_air(model: &BusModel, sc: &Scenario, rh_on: bool, air: &AirOverride) -> Self {
        let c = &model.config;
        let v_fresh_m3_h = c.cabin_air.as_ref().map_or(0.0, |a| {
            air.v_fresh_m3_h.unwrap_or_else(|| a.fresh_air_m3_h(sc.passengers))
        });
        let a_body = c.shell.a_body_m2;
        let a_rh = if rh_on { model.a_rh_m2 } else { 0.0 };
        BalanceTerms {
            t_inf_k: crate::physics::model::KELVIN_OFFSET + sc.t_amb_c,
            q_pass_w: sc.passengers * c.passengers.q_met_w,
            gains: solar::solar_gains(&c.shell, sc.dni_w_m2, sc.dhi_w_m2, sc.sun_altitude_deg, sc.zeta_sh),
            door_w_per_k: model.door_coeff_w_per_k * sc.door_open_frac,
            vent_w_per_k: c.cabin_air.as_ref().map_or(0.0, |a| {
                crate::physics::cabin_air::ventilation_w_per_k(
                    c.air.rho_inf_kg_per_m3,
                    c.air.c_p_air_j_per_kgk,
                    v_fresh_m3_h + a.leakage_m3_h,
                )
            }),
            v_fresh_m3_h,
            hsi_a_w_per_k: c.convection.h_si_w_per_m2k * a_body,
            hso_a_w_per_k: c.convection.h_so_w_per_m2k * a_body,
            k_a_w_per_k: c.shell.k_body_w_per_m2k * a_body,
            sigma_a_body_w_per_k4: SIGMA_W_PER_M2K4 * a_body,
            a_rh_m2: a_rh,
            hrh_a_w_per_k: c.convection.h_rh_w_per_m2k * a_rh,
            t_rh_k: crate::physics::model::KELVIN_OFFSET + model.t_rh_target_c,
        }
    }

    /// These terms with the unit's outdoor air at `v_fresh_m3_h` (m³/h):
    /// the same as [`Self::with_air`] with that flow, without computing
    /// again what does not depend on it (the dynamic bus's damper moves
    /// at every sample).
    pub fn with_fresh_air(mut self, model: &BusModel, v_fresh_m3_h: f64) -> Self {
        let c = &model.config;
        if let Some(a) = c.cabin_air.as_ref() {
            self.vent_w_per_k = crate::physics::cabin_air::ventilation_w_per_k(
                c.air.rho_inf_kg_per_m3,
                c.air.c_p_air_j_per_kgk,
                v_fresh_m3_h + a.leakage_m3_h,
            );
            self.v_fresh_m3_h = v_fresh_m3_h;
        }
        self
    }

    /// Door loss (W) and its derivative in T_cab (W/K), eq. (6):
    /// Q_door = coeff·ζ_door·√(|T_cab − T∞|/T∞)·(T_cab − T∞).
    pub fn door_loss_w(&self, t_cab_k: f64) -> (f64, f64) {
        let dt = t_cab_k - self.t_inf_k;
        let root = (dt.abs() / self.t_inf_k).sqrt();
        (self.door_w_per_k * root * dt, 1.5 * self.door_w_per_k * root)
    }

    /// Everything the cabin air loses to outdoor air (W) and its
    /// derivative in T_cab (W/K): the doors' eq. (6) and the fresh air and
    /// leakage's ρ∞·c_p·V·(T_cab − T∞). The door loss alone without
    /// `[cabin_air]`, to the bit.
    pub fn exchange_loss_w(&self, t_cab_k: f64) -> (f64, f64) {
        let (q_door, d_door) = self.door_loss_w(t_cab_k);
        (
            q_door + self.vent_w_per_k * (t_cab_k - self.t_inf_k),
            d_door + self.vent_w_per_k,
        )
    }

    /// Radiation panels → inner shell (W), eq. (14).
    pub fn q_r_rh_w(&self, t_si_k: f64) -> f64 {
        SIGMA_W_PER_M2K4 * self.a_rh_m2 * (self.t_rh_k.powi(4) - t_si_k.powi(4))
    }

    /// Radiation outer shell → ambient (W), eq. (13).
    pub fn q_r_so_w(&self, t_so_k: f64) -> f64 {
        self.sigma_a_body_w_per_k4 * (t_so_k.powi(4) - self.t_inf_k.powi(4))
    }

    /// All flows at a state.
    pub fn flows(&self, t: &Temps) -> HeatFlows {
        let rh_on = self.a_rh_m2 > 0.0;
        HeatFlows {
            q_pass_w: self.q_pass_w,
            q_h_rh_w: if rh_on {
                self.hrh_a_w_per_k * (t.t_rh_k - t.t_cab_k)
            } else {
                0.0
            },
            q_h_si_w: self.hsi_a_w_per_k * (t.t_cab_k - t.t_si_k),
            q_h_so_w: self.hso_a_w_per_k * (t.t_so_k - self.t_inf_k),
            q_k_w: self.k_a_w_per_k * (t.t_si_k - t.t_so_k),
            q_door_w: self.door_loss_w(t.t_cab_k).0,
            q_vent_w: self.vent_w_per_k * (t.t_cab_k - self.t_inf_k),
            q_sol_so_w: self.gains.q_sol_so_w,
            q_sol_cab_w: self.gains.q_sol_cab_w,
            q_sol_si_w: self.gains.q_sol_si_w,
            q_r_so_w: self.q_r_so_w(t.t_so_k),
            q_r_rh_w: if rh_on { self.q_r_rh_w(t.t_si_k) } else { 0.0 },
        }
    }
}

/// The four rows of eq. (16) (W): cabin air, radiant panels, inner shell,
/// outer shell. Zero at a steady state.
///
/// A solved state balances: its heat flows, put back into eq. (16), leave
/// residuals of micro-watts, and the cabin row is the sum of the flows
/// into the cabin air.
///
/// ```
/// use hvac_setpoint::physics::heat::balance_residuals_w;
/// use hvac_setpoint::physics::model::{BusModel, Scenario};
/// use hvac_setpoint::solver::{PmvWindow, SolveOptions, solve};
///
/// let bus = BusModel::bundled();
/// let sc = Scenario {
///     t_amb_c: 28.0,
///     dni_w_m2: 600.0,
///     dhi_w_m2: 120.0,
///     sun_altitude_deg: 50.0,
///     passengers: 50.0,
///     door_open_frac: 0.15,
///     zeta_sh: 0.3,
/// };
/// let s = solve(&bus, &sc, PmvWindow::DEFAULT, SolveOptions::default())?.best;
/// let r = balance_residuals_w(&s.flows, s.q_hvac_w, s.p_rh_w);
/// assert!(r.iter().all(|x| x.abs() < 1e-3), "{r:?}");
/// let f = &s.flows;
/// let into_cabin = f.q_pass_w + f.q_h_rh_w + f.q_sol_cab_w + s.q_hvac_w;
/// assert!((into_cabin - (f.q_h_si_w + f.q_door_w)).abs() < 1e-3);
/// // Hot and sunny with a full bus: the unit cools.
/// assert!(s.q_hvac_w < 0.0);
/// # Ok::<(), hvac_setpoint::solver::SolveError>(())
/// ```
pub fn balance_residuals_w(f: &HeatFlows, q_hvac_w: f64, p_rh_w: f64) -> [f64; 4] {
    [
        f.q_pass_w + f.q_h_rh_w - f.q_h_si_w - f.q_door_w - f.q_vent_w + f.q_sol_cab_w + q_hvac_w,
        p_rh_w - f.q_r_rh_w - f.q_h_rh_w,
        f.q_r_rh_w + f.q_h_si_w + f.q_sol_si_w - f.q_k_w,
        f.q_k_w - f.q_h_so_w - f.q_r_so_w + f.q_sol_so_w,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn door_loss_matches_eq6_by_hand() {
        let m = BusModel::bundled();
        let sc = Scenario {
            t_amb_c: 0.0,
            dni_w_m2: 0.0,
            dhi_w_m2: 0.0,
            sun_altitude_deg: 0.0,
            passengers: 0.0,
            door_open_frac: 0.1,
            zeta_sh: 0.0,
        };
        let b = BalanceTerms::new(&m, &sc, false);
        // 1.25·1005·0.6·√(9.81·1.95³)/3 · √(20/273.15) · 20 · 4.4 · 0.1
        let by_hand = 1.25 * 1005.0 * 0.6 * (9.81f64 * 1.95f64.powi(3)).sqrt() / 3.0
            * (20.0f64 / 273.15).sqrt()
            * 20.0
            * 4.4
            * 0.1;
        let (q, dq) = b.door_loss_w(293.15);
        assert!((q - by_hand).abs() < 1e-9, "{q} vs {by_hand}");
        let h = 1e-5;
        let num = (b.door_loss_w(293.15 + h).0 - b.door_loss_w(293.15 - h).0) / (2.0 * h);
        assert!((dq - num).abs() < 1e-4 * dq);
    }
}
