//! The cabin air's water and CO2 in the dynamic bus: the humidity ratio
//! W (kg/kg) and the CO2 concentration C (ppm) as two more states, with
//! the cabin air's own mass and volume as their capacities,
//!
//! - M·dW/dt = m_pass(W) + ṁ_ex·(W∞ − W) − m_coil(W, T_cab, Q_hvac),
//! - V·dC/dt = G·N + V̇_ex·(C∞ − C) (·10⁻⁶ as a volume flow of CO2),
//!
//! where every term is the steady state's own
//! ([`crate::physics::cabin_air::water_rates`],
//! [`crate::physics::cabin_air::co2_generation_m3_h`] and
//! [`crate::physics::cabin_air::outdoor_air_m3_h`], the inputs built by
//! the solvers' [`crate::solver::humid`]): the passengers' vapour from
//! Fanger's evaporative terms, the exchange through the unit's fresh air,
//! the leakage and the doors (eq. 6 as a flow), and the coil's
//! condensation by the bypass-factor model. So a run at constant inputs
//! settles on the steady state's cabin humidity and CO2
//! (`tests.rs`, `the_cabin_air_settles_on_the_steady_state_s_rh_and_co2`).
//! M is the cabin air of the thermal reservoir, C_cab / c_p (the same air
//! holds the heat and the water), V = M/ρ∞ in the flows' own density.
//!
//! Why these states are not in the ROS2 system of [`super::integrate`]:
//! given the flows and the cabin temperature of a step they are linear in
//! C exactly and in W nearly (the passengers' vapour falls weakly with the
//! vapour pressure; the coil's condensation is piecewise linear in W, its
//! wet/dry switch a kink), and they feed back on the temperatures only
//! through the passengers' latent heat, a few per cent of their heat,
//! held over the step. Each step solves them exactly instead: C by its
//! exponential, W by the exponential Euler step on the balance
//! linearised at the step's start, W' = W + φ₁(s·h/M)·h·f(W)/M with
//! f the net water (kg/s), s = df/dW ≤ 0 and φ₁(z) = (eᶻ − 1)/z. That is
//! exact for a linear balance and unconditionally stable, and its fixed
//! point is f(W) = 0, the steady state's water balance itself; the five
//! reservoirs keep their 5×5 system and its kept step matrix, whose
//! factorisations would otherwise follow every damper move and every
//! wet/dry switch of the coil.
//!
//! Air above saturation at the cabin's temperature after a step condenses
//! on the windows, as in the steady state.

use crate::physics::cabin_air::{self, AirInputs, H_FG_J_PER_KG, WaterRates};
use crate::physics::dynamics::Dynamics;
use crate::physics::model::BusModel;
use crate::physics::psychro;

/// The cabin air's capacities for water and CO2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirCapacity {
    /// Dry-air mass of the cabin (kg): C_cab / c_p.
    pub m_air_kg: f64,
    /// Its volume at ρ∞ (m³), the CO2 balance's capacity.
    pub v_air_m3: f64,
}

impl AirCapacity {
    pub fn new(model: &BusModel, d: &Dynamics) -> Self {
        let air = &model.config.air;
        let m_air_kg = d.c_cab_j_per_k / air.c_p_air_j_per_kgk;
        AirCapacity {
            m_air_kg,
            v_air_m3: m_air_kg / air.rho_inf_kg_per_m3,
        }
    }
}

/// φ₁(z) = (eᶻ − 1)/z, 1 at z = 0.
fn phi1(z: f64) -> f64 {
    if z.abs() < 1e-10 { 1.0 + 0.5 * z } else { z.exp_m1() / z }
}

/// The humidity ratio after a step of `h_s` from `w` with the balance's
/// terms `r` at `w` (exponential Euler; see the module's text).
pub fn water_step(w: f64, r: &WaterRates, m_air_kg: f64, h_s: f64) -> f64 {
    let z = r.slope_kg_s * h_s / m_air_kg;
    (w + phi1(z) * h_s * r.net_kg_s / m_air_kg).max(0.0)
}

/// The CO2 (ppm) after a step of `h_s` from `c_ppm`, the flows of `inp`
/// held: exact.
pub fn co2_step(c_ppm: f64, inp: &AirInputs, v_air_m3: f64, h_s: f64) -> f64 {
    let g_ppm_m3_h = 1e6 * cabin_air::co2_generation_m3_h(inp);
    let v_out = cabin_air::outdoor_air_m3_h(inp);
    if v_out <= 0.0 {
        return c_ppm + g_ppm_m3_h * h_s / 3600.0 / v_air_m3;
    }
    // The steady state's CO2, C∞ + G·N/V̇, approached with V/V̇.
    let steady = inp.co2_outdoor_ppm + g_ppm_m3_h / v_out;
    steady + (c_ppm - steady) * (-v_out * h_s / 3600.0 / v_air_m3).exp()
}

/// What the water step leaves: the new humidity ratio and the water that
/// condensed on the windows over the step (kg), where the air would be
/// above saturation at `t_cab_c`.
pub fn saturate(w: f64, t_cab_c: f64, p_pa: f64) -> (f64, f64) {
    let w_sat = psychro::saturation_humidity_ratio(t_cab_c.clamp(psychro::T_MIN_C, psychro::T_MAX_C), p_pa);
    if w > w_sat { (w_sat, w - w_sat) } else { (w, 0.0) }
}

/// The latent heats of a step (W): the passengers' (out of the cabin
/// air's heat balance) and the coil's (the unit's load with the sensible).
pub fn latent_w(r: &WaterRates) -> (f64, f64) {
    (r.m_pass_kg_s * H_FG_J_PER_KG, r.m_coil_kg_s * H_FG_J_PER_KG)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs() -> AirInputs {
        AirInputs {
            t_amb_c: -5.0,
            rh_amb: 0.8,
            p_pa: psychro::P_STD_PA,
            t_cab_c: 20.0,
            passengers: 60.0,
            met: 1.2,
            a_du_m2: 1.79,
            v_fresh_m3_h: 600.0,
            v_leak_m3_h: 20.0,
            v_door_m3_h: 100.0,
            v_coil_m3_h: 6000.0,
            q_hvac_w: 8000.0,
            latent_into_hvac: false,
            bypass_factor: 0.1,
            rho_kg_per_m3: 1.25,
            c_p_j_per_kgk: 1005.0,
            co2_l_h_per_passenger: 17.0,
            co2_outdoor_ppm: 420.0,
        }
    }

    #[test]
    fn the_states_settle_on_the_steady_balances() {
        for q_hvac_w in [8000.0, -12_000.0] {
            let inp = AirInputs {
                q_hvac_w,
                t_amb_c: if q_hvac_w > 0.0 { -5.0 } else { 32.0 },
                t_cab_c: if q_hvac_w > 0.0 { 20.0 } else { 25.0 },
                ..inputs()
            };
            let steady = cabin_air::solve(&inp);
            let w_amb = cabin_air::ambient_humidity_ratio(&inp);
            let (mut w, mut c) = (w_amb, inp.co2_outdoor_ppm);
            for _ in 0..20_000 {
                let r = cabin_air::water_rates(&inp, w_amb, w);
                w = water_step(w, &r, 140.0, 1.0);
                c = co2_step(c, &inp, 112.0, 1.0);
            }
            assert!(
                (w - steady.w_cab).abs() < 1e-12 * steady.w_cab.max(1e-3),
                "{w} vs {}",
                steady.w_cab
            );
            let c_ss = steady.co2_ppm.unwrap();
            assert!((c - c_ss).abs() < 1e-9 * c_ss, "{c} vs {c_ss}");
        }
    }

    #[test]
    fn the_co2_step_is_exact_whatever_its_length() {
        let inp = inputs();
        let (mut fine, coarse) = (420.0, co2_step(420.0, &inp, 112.0, 600.0));
        for _ in 0..600 {
            fine = co2_step(fine, &inp, 112.0, 1.0);
        }
        assert!((fine - coarse).abs() < 1e-9 * coarse, "{fine} vs {coarse}");
        // Sealed: the passengers' CO2 accumulates linearly.
        let sealed = AirInputs {
            v_fresh_m3_h: 0.0,
            v_leak_m3_h: 0.0,
            v_door_m3_h: 0.0,
            ..inp
        };
        let c = co2_step(420.0, &sealed, 112.0, 3600.0);
        assert!((c - (420.0 + 1e6 * 60.0 * 0.017 / 112.0)).abs() < 1e-9, "{c}");
    }
}
