//! The controller's single target: a stock HVAC controller takes one cab
//! temperature command (J1939 CM1 SPN 1691), not a heating and a cooling
//! setpoint. The rule, from a published setpoint:
//!
//! - heating mode: the heating setpoint (heat up to the lower comfort
//!   bound, no further);
//! - cooling mode: the cooling setpoint;
//! - passive mode: the table's passive cabin temperature (where the cabin
//!   settles with the HVAC idle), clamped into [heating, cooling];
//! - no mode (the fallback curve, or no table yet): the middle of the
//!   band [heating, cooling].
//!
//! Both setpoints are the rate-limited ones of the message, so the command
//! moves as smoothly as they do. Pure.

use crate::solver::Mode;

/// The target (°C) for a heating and cooling setpoint, the table's mode
/// and its passive cabin temperature.
pub fn target_c(heating_c: f64, cooling_c: f64, mode: Option<Mode>, t_cab_c: Option<f64>) -> f64 {
    let middle = heating_c + (cooling_c - heating_c) / 2.0;
    match mode {
        Some(Mode::Heating) => heating_c,
        Some(Mode::Cooling) => cooling_c,
        // (max then min, not clamp: never a panic, whatever the band.)
        Some(Mode::Passive) => t_cab_c.map_or(middle, |t| t.max(heating_c).min(cooling_c)),
        None => middle,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_target_per_mode() {
        assert_eq!(target_c(20.0, 26.0, Some(Mode::Heating), Some(12.0)), 20.0);
        assert_eq!(target_c(20.0, 26.0, Some(Mode::Cooling), Some(30.0)), 26.0);
        assert_eq!(target_c(20.0, 26.0, Some(Mode::Passive), Some(23.5)), 23.5);
        // The passive temperature is clamped into the band …
        assert_eq!(target_c(20.0, 26.0, Some(Mode::Passive), Some(19.0)), 20.0);
        assert_eq!(target_c(20.0, 26.0, Some(Mode::Passive), Some(27.0)), 26.0);
        // … and without a mode (fallback) the band's middle.
        assert_eq!(target_c(19.0, 26.0, None, None), 22.5);
        assert_eq!(target_c(19.0, 26.0, Some(Mode::Passive), None), 22.5);
        // A NaN or inverted band gives a number or NaN, never a panic.
        let _ = target_c(26.0, 20.0, Some(Mode::Passive), Some(f64::NAN));
    }
}
