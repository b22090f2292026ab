//! The rooftop unit's controller and the panels' thermostat, as digital
//! PI controllers sampled every `dynamic.controller.sample_s`, the way
//! bus HVAC units control the cabin air today.
//!
//! The unit tracks the heating setpoint while it heats and the cooling
//! setpoint while it cools; between them (the dead band) it idles once
//! its output has come down to zero. It changes mode only with its
//! output at zero and the cabin air beyond the other setpoint, with a
//! dead band of at least `changeover_k` between the modes: setpoints
//! closer than that (a fixed setpoint has none) are moved apart about
//! their middle. The output is clamped to the unit's capacity at the
//! ambient temperature; the integral is clamped to the same limits
//! (integrator clamping, the usual anti-windup). With constant
//! inputs the integral settles on the steady state's heat, so a closed
//! loop converges on the state the solver computes.

use crate::physics::dynamics::Controller;

/// Heating or cooling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum UnitMode {
    Heating,
    Cooling,
}

/// One PI loop with a clamped output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pi {
    pub kp: f64,
    pub ti_s: f64,
    /// The integral part of the output (the output's unit).
    pub integral: f64,
}

impl Pi {
    /// The output for error `e` (setpoint − measurement) over a sample of
    /// `dt_s`, clamped to `[lo, hi]`. The integral is clamped to the same
    /// limits (integrator clamping): it cannot wind up beyond what the
    /// output can deliver, and it unwinds as soon as the error reverses.
    pub fn update(&mut self, e: f64, dt_s: f64, lo: f64, hi: f64) -> f64 {
        self.integral = (self.integral + self.kp * dt_s / self.ti_s * e).clamp(lo, hi);
        (self.kp * e + self.integral).clamp(lo, hi)
    }
}

/// The unit's outdoor-air damper under demand control (`[cabin_air]
/// fresh_air = "demand"`): a PI on the cabin's measured CO2 above its
/// setpoint, `co2_limit_ppm − co2_margin_ppm`, whose output is the
/// outdoor air above the floor the passengers on board ask for
/// (`fresh_air_demand_min_m3_h_per_passenger` each, at least
/// `fresh_air_min_m3_h`), up to the unit's most (`fresh_air_max_m3_h`).
/// The integral is clamped to the same range (no wind-up): with few
/// passengers the floor alone holds the CO2 and the loop rests at it.
/// This is demand-controlled ventilation as ASHRAE 62.1's ventilation
/// rate procedure writes it (a per-person floor) with a CO2 reset above
/// it, the form of ASHRAE Guideline 36's DCV loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreshAirController {
    pub pi: Pi,
    pub setpoint_ppm: f64,
}

impl FreshAirController {
    pub fn new(cfg: &Controller, co2_limit_ppm: f64) -> Self {
        FreshAirController {
            pi: Pi {
                kp: cfg.co2_kp_m3_h_per_ppm,
                ti_s: cfg.co2_ti_s,
                integral: 0.0,
            },
            setpoint_ppm: co2_limit_ppm - cfg.co2_margin_ppm,
        }
    }

    /// The outdoor air (m³/h) for the measured CO2 `co2_ppm` over a sample
    /// of `dt_s`, between `floor_m3_h` and `max_m3_h`.
    pub fn update(&mut self, co2_ppm: f64, dt_s: f64, floor_m3_h: f64, max_m3_h: f64) -> f64 {
        let room = (max_m3_h - floor_m3_h).max(0.0);
        floor_m3_h.min(max_m3_h) + self.pi.update(co2_ppm - self.setpoint_ppm, dt_s, 0.0, room)
    }
}

/// The unit's controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitController {
    pub mode: UnitMode,
    pub pi: Pi,
    pub changeover_k: f64,
}

impl UnitController {
    /// A controller starting in the mode the cabin needs: heating below the
    /// dead band's middle, cooling above.
    pub fn new(cfg: &Controller, t_cab_c: f64, heat_sp_c: f64, cool_sp_c: f64) -> Self {
        let mode = if t_cab_c <= 0.5 * (heat_sp_c + cool_sp_c) {
            UnitMode::Heating
        } else {
            UnitMode::Cooling
        };
        UnitController {
            mode,
            pi: Pi {
                kp: cfg.kp_w_per_k,
                ti_s: cfg.ti_s,
                integral: 0.0,
            },
            changeover_k: cfg.changeover_k,
        }
    }

    /// The HVAC heat (W, negative cools) for the next sample, given the
    /// measured cabin air and the most the unit can heat and cool now.
    pub fn update(
        &mut self,
        t_cab_c: f64,
        heat_sp_c: f64,
        cool_sp_c: f64,
        dt_s: f64,
        max_heat_w: f64,
        max_cool_w: f64,
    ) -> f64 {
        // Changeover: only from an idle output, and beyond a dead band of
        // at least `changeover_k` (a narrower band between the setpoints
        // is widened about its middle).
        let idle = self.pi.integral == 0.0;
        let widen_k = (0.5 * (self.changeover_k - (cool_sp_c - heat_sp_c))).max(0.0);
        match self.mode {
            UnitMode::Heating if idle && t_cab_c > cool_sp_c + widen_k => {
                self.mode = UnitMode::Cooling;
            }
            UnitMode::Cooling if idle && t_cab_c < heat_sp_c - widen_k => {
                self.mode = UnitMode::Heating;
            }
            _ => {}
        }
        match self.mode {
            UnitMode::Heating => self.pi.update(heat_sp_c - t_cab_c, dt_s, 0.0, max_heat_w.max(0.0)),
            UnitMode::Cooling => self.pi.update(cool_sp_c - t_cab_c, dt_s, -max_cool_w.max(0.0), 0.0),
        }
    }
}

/// The panels' thermostat: P_rh to hold the panels at their target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PanelController {
    pub pi: Pi,
    pub p_max_w: f64,
}

impl PanelController {
    pub fn new(cfg: &Controller) -> Self {
        PanelController {
            pi: Pi {
                kp: cfg.panel_kp_w_per_k,
                ti_s: cfg.panel_ti_s,
                integral: 0.0,
            },
            p_max_w: cfg.p_rh_max_w,
        }
    }

    pub fn update(&mut self, t_rh_c: f64, target_c: f64, dt_s: f64) -> f64 {
        self.pi.update(target_c - t_rh_c, dt_s, 0.0, self.p_max_w)
    }

    /// Panels switched off: the next switch-on starts from zero.
    pub fn reset(&mut self) {
        self.pi.integral = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_integral_cannot_wind_up_beyond_the_output_limit() {
        let mut pi = Pi {
            kp: 1000.0,
            ti_s: 100.0,
            integral: 0.0,
        };
        // A large error saturates the output at once: the integral must not
        // wind up beyond the limit while it does.
        for _ in 0..1000 {
            assert_eq!(pi.update(20.0, 1.0, 0.0, 5000.0), 5000.0);
        }
        assert!(pi.integral <= 5000.0);
        // The error reverses: the output leaves the limit within a sample.
        let u = pi.update(-0.5, 1.0, 0.0, 5000.0);
        assert!(u < 5000.0, "{u}");
    }

    #[test]
    fn the_unit_changes_mode_only_from_idle_and_beyond_the_dead_band() {
        let cfg = Controller {
            sample_s: 1.0,
            kp_w_per_k: 2000.0,
            ti_s: 300.0,
            changeover_k: 1.0,
            panel_kp_w_per_k: 500.0,
            panel_ti_s: 120.0,
            p_rh_max_w: 4000.0,
            co2_kp_m3_h_per_ppm: 2.0,
            co2_ti_s: 300.0,
            co2_margin_ppm: 100.0,
        };
        // Setpoints 0.4 K apart: the unit widens the band to 1 K about its
        // middle, i.e. changes over at 19.7 and 20.7 °C.
        let (h, cl) = (20.0, 20.4);
        let mut c = UnitController::new(&cfg, 15.0, h, cl);
        assert_eq!(c.mode, UnitMode::Heating);
        assert!(c.update(15.0, h, cl, 1.0, 30e3, 30e3) > 0.0);
        // Warm but within the widened band: heating idles at 0.
        for _ in 0..2000 {
            assert_eq!(c.update(20.6, h, cl, 1.0, 30e3, 30e3), 0.0);
        }
        assert_eq!(c.mode, UnitMode::Heating);
        // Beyond it: cooling.
        assert!(c.update(20.8, h, cl, 1.0, 30e3, 30e3) < 0.0);
        assert_eq!(c.mode, UnitMode::Cooling);
        // Back below the heating setpoint less the widening: heating, once idle.
        for _ in 0..2000 {
            c.update(19.75, h, cl, 1.0, 30e3, 30e3);
        }
        assert_eq!(c.mode, UnitMode::Cooling);
        assert!(c.update(19.6, h, cl, 1.0, 30e3, 30e3) > 0.0);
        assert_eq!(c.mode, UnitMode::Heating);
        // Setpoints wider apart than the changeover: modes change at the
        // setpoints themselves.
        let mut c = UnitController::new(&cfg, 22.0, 20.0, 24.0);
        assert_eq!(c.update(22.0, 20.0, 24.0, 1.0, 30e3, 30e3), 0.0);
        assert!(c.update(24.1, 20.0, 24.0, 1.0, 30e3, 30e3) < 0.0);
        assert_eq!(c.mode, UnitMode::Cooling);
    }
}
