//! Coefficients of performance of the HVAC unit as functions of the
//! temperature lift T_cab − T∞ (paper eq. 15 and eq. 22).
//!
//! The paper fits "a simple function" of T_cab − T∞ to an R407c unit's data
//! and shows it only as a plot (Fig. 2). The form used here, a Carnot COP
//! between fixed reference heat-exchanger temperatures scaled by a
//! second-law efficiency, and its parameters are documented with their
//! sources in `config/bus.toml` (`[hvac.heat_pump]`, `[hvac.air_conditioner]`).
//! PTC heating has COP 1 (paper Sec. 5.2).

use crate::physics::config::{AirConditionerCurve, HeatPumpCurve, Heating};

/// The unit's two COP curves, ready to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub struct CopModel {
    pub heating: Heating,
    pub heat_pump: HeatPumpCurve,
    pub air_conditioner: AirConditionerCurve,
}

impl CopModel {
    /// Heating COP γ_hp at cabin-minus-ambient difference `dt_k` (K).
    #[inline]
    pub fn heating_cop(&self, dt_k: f64) -> f64 {
        match self.heating {
            Heating::Ptc => 1.0,
            Heating::Hp => {
                let c = &self.heat_pump;
                let lift = (dt_k + c.approach_k).max(1e-9);
                (c.eta * c.t_cond_ref_k / lift).clamp(c.cop_min, c.cop_max)
            }
        }
    }

    /// Cooling COP γ_ac at cabin-minus-ambient difference `dt_k` (K); the
    /// lift is T∞ − T_cab.
    #[inline]
    pub fn cooling_cop(&self, dt_k: f64) -> f64 {
        let c = &self.air_conditioner;
        let lift = (-dt_k + c.approach_k).max(1e-9);
        (c.eta * c.t_evap_ref_k / lift).clamp(c.cop_min, c.cop_max)
    }

    /// Electric power (W) for HVAC heat `q_hvac_w` (positive heats), eq. (15)
    /// with γ chosen by the sign of the heat, i.e. eq. (22) with one of
    /// Q_hp, Q_ac zero.
    #[inline]
    pub fn electric_power_w(&self, q_hvac_w: f64, dt_k: f64) -> f64 {
        if q_hvac_w >= 0.0 {
            q_hvac_w / self.heating_cop(dt_k)
        } else {
            -q_hvac_w / self.cooling_cop(dt_k)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::config::BusConfig;

    fn cop() -> CopModel {
        let c = BusConfig::bundled();
        CopModel {
            heating: Heating::Hp,
            heat_pump: c.hvac.heat_pump,
            air_conditioner: c.hvac.air_conditioner,
        }
    }

    #[test]
    fn heating_cop_anchor_values() {
        let m = cop();
        // 0.40 · 308.15 / (16 + 30) = 2.6796
        assert!((m.heating_cop(16.0) - 0.40 * 308.15 / 46.0).abs() < 1e-12);
        assert!((m.heating_cop(45.0) - 0.40 * 308.15 / 75.0).abs() < 1e-12);
    }

    #[test]
    fn cop_falls_with_lift() {
        let m = cop();
        for i in 0..60 {
            let dt = i as f64;
            assert!(m.heating_cop(dt + 1.0) <= m.heating_cop(dt));
            assert!(m.cooling_cop(-dt - 1.0) <= m.cooling_cop(-dt));
        }
    }

    #[test]
    fn ptc_is_one() {
        let mut m = cop();
        m.heating = Heating::Ptc;
        assert_eq!(m.heating_cop(30.0), 1.0);
        assert_eq!(m.electric_power_w(5000.0, 30.0), 5000.0);
    }
}
