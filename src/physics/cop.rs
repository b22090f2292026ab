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
    ///
    /// The bundled bus's heat pump, 0.40 · 308.15 K / (ΔT + 30 K): 2.68 at
    /// a 16 K lift, 1.64 at 45 K; PTC heating is 1 whatever the lift.
    ///
    /// ```
    /// use hvac_setpoint::physics::config::Heating;
    /// use hvac_setpoint::physics::model::BusModel;
    ///
    /// let mut cop = BusModel::bundled().cop;
    /// assert_eq!(cop.heating, Heating::Hp);
    /// assert!((cop.heating_cop(16.0) - 0.40 * 308.15 / 46.0).abs() < 1e-12);
    /// assert!((cop.heating_cop(45.0) - 1.64).abs() < 0.005);
    /// cop.heating = Heating::Ptc;
    /// assert_eq!(cop.heating_cop(16.0), 1.0);
    /// ```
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
    ///
    /// 35 °C outside and 25 °C inside (ΔT = −10 K): 0.35 · 283.15 K / 40 K
    /// = 2.48 for the bundled bus; the COP falls as the lift grows.
    ///
    /// ```
    /// use hvac_setpoint::physics::model::BusModel;
    ///
    /// let cop = BusModel::bundled().cop;
    /// assert!((cop.cooling_cop(-10.0) - 2.4776).abs() < 1e-4);
    /// assert!(cop.cooling_cop(-20.0) < cop.cooling_cop(-10.0));
    /// ```
    #[inline]
    pub fn cooling_cop(&self, dt_k: f64) -> f64 {
        let c = &self.air_conditioner;
        let lift = (-dt_k + c.approach_k).max(1e-9);
        (c.eta * c.t_evap_ref_k / lift).clamp(c.cop_min, c.cop_max)
    }

    /// Electric power (W) for HVAC heat `q_hvac_w` (positive heats), eq. (15)
    /// with γ chosen by the sign of the heat, i.e. eq. (22) with one of
    /// Q_hp, Q_ac zero.
    ///
    /// ```
    /// use hvac_setpoint::physics::model::BusModel;
    ///
    /// let cop = BusModel::bundled().cop;
    /// // 5 kW of heat at a 16 K lift, 5 kW of cooling at −10 K.
    /// assert!((cop.electric_power_w(5000.0, 16.0) - 5000.0 / cop.heating_cop(16.0)).abs() < 1e-9);
    /// assert!((cop.electric_power_w(-5000.0, -10.0) - 2018.1).abs() < 0.1);
    /// assert_eq!(cop.electric_power_w(0.0, 16.0), 0.0);
    /// ```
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
