//! The fresh-air command's correction from the cabin's measured CO2.
//!
//! The table's command holds the CO2 at the limit for the passengers the
//! counter reports, at the bus file's CO2 per passenger (its `[cabin_air]`
//! `co2_l_h_per_passenger`). What it cannot know: passengers the counter
//! missed, heavier activity, a damper that delivers less than commanded.
//! A CO2 sensor sees all of them, so under demand control the daemon adds
//! to the table's command an integral correction on the CO2's excess over
//! the limit, as demand-controlled ventilation runs on a CO2 sensor
//! (ASHRAE 62.1 Sec. 6.2.7; [ASHRAE62.1]):
//!
//! `dV_corr/dt = k_i · (C_measured − C_limit)`, held in `[0, V_max − V_table]`,
//!
//! so that it rises while the cabin is above the limit and falls back to
//! the table's command (never below it) once the cabin is below. Integral
//! only: the cabin's CO2 is a first-order lag of the outdoor air (its time
//! constant V_cab / V_out, minutes), the loop's gain `k_i` is the
//! configured `feedback.co2_integral_m3_h_per_ppm_s` (its reasons in
//! config/daemon.toml). A stale or absent CO2 reading leaves the
//! correction where it was for the sensor's `stale_after_s`, then the
//! correction is dropped (the table's command alone, as without a sensor).
//! Pure, on an injected clock.

use crate::physics::cabin_air_config::{CabinAirConfig, FreshAir};
use crate::table::air::AirSetpoint;

/// The correction's state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Co2Correction {
    /// The flow added to the table's command (m³/h).
    extra_m3_h: f64,
    /// When it was last updated (s).
    last_s: Option<f64>,
}

impl Co2Correction {
    /// `air` (the table's) corrected at `now_s` by the measured CO2
    /// (`None`: no fresh reading, the correction dropped) with gain
    /// `k_m3_h_per_ppm_s`. Only under demand control; a fixed damper's
    /// flow is the bus file's, whatever the sensor says.
    pub fn apply(
        &mut self,
        now_s: f64,
        co2_measured_ppm: Option<f64>,
        k_m3_h_per_ppm_s: f64,
        air: &AirSetpoint,
        cfg: &CabinAirConfig,
    ) -> AirSetpoint {
        let Some(c_ppm) = co2_measured_ppm.filter(|c| c.is_finite() && cfg.fresh_air == FreshAir::Demand) else {
            *self = Co2Correction::default();
            return *air;
        };
        let dt_s = self.last_s.map_or(0.0, |t| (now_s - t).clamp(0.0, 60.0));
        self.last_s = Some(now_s);
        let room_m3_h = (cfg.fresh_air_max_m3_h - air.v_fresh_m3_h).max(0.0);
        self.extra_m3_h =
            (self.extra_m3_h + k_m3_h_per_ppm_s * (c_ppm - cfg.co2_limit_ppm) * dt_s).clamp(0.0, room_m3_h);
        if self.extra_m3_h <= 0.0 {
            return *air;
        }
        AirSetpoint {
            v_fresh_co2_m3_h: Some(self.extra_m3_h),
            ..air.with_unit_flow(air.v_fresh_m3_h + self.extra_m3_h, cfg)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(fresh_air: FreshAir) -> CabinAirConfig {
        let bus = crate::physics::config::BusConfig::bundled();
        let mut c = bus.cabin_air.unwrap();
        c.fresh_air = fresh_air;
        c
    }

    fn table_air(c: &CabinAirConfig) -> AirSetpoint {
        AirSetpoint {
            v_fresh_m3_h: 600.0,
            fresh_air_m3_h: 600.0 + c.leakage_m3_h,
            door_air_m3_h: 100.0,
            rh_cab_pct: 35.0,
            co2_ppm: Some(1400.0),
            co2_limit_ppm: c.co2_limit_ppm,
            rh_amb_pct: 80.0,
            v_fresh_co2_m3_h: None,
        }
    }

    #[test]
    fn above_the_limit_it_integrates_and_below_it_returns_to_the_tables_command() {
        let c = cfg(FreshAir::Demand);
        let air = table_air(&c);
        let k = 0.005;
        let mut corr = Co2Correction::default();
        // First reading: no time has passed, nothing added.
        assert_eq!(corr.apply(0.0, Some(c.co2_limit_ppm + 200.0), k, &air, &c), air);
        // 200 ppm over for 60 s (1 s steps): + k·200·60 = 60 m³/h.
        let mut out = air;
        for t in 1..=60 {
            out = corr.apply(f64::from(t), Some(c.co2_limit_ppm + 200.0), k, &air, &c);
        }
        let extra = out.v_fresh_co2_m3_h.unwrap();
        assert!((extra - 60.0).abs() < 1e-9, "{extra}");
        assert!((out.v_fresh_m3_h - 660.0).abs() < 1e-9);
        assert!((out.fresh_air_m3_h - (660.0 + c.leakage_m3_h)).abs() < 1e-9);
        // The model's CO2 at the raised flow: the same generation, more air.
        let excess = (1400.0 - c.co2_outdoor_ppm) * (air.fresh_air_m3_h + 100.0);
        let want = c.co2_outdoor_ppm + excess / (out.fresh_air_m3_h + 100.0);
        assert!((out.co2_ppm.unwrap() - want).abs() < 1e-9 && want < 1400.0);
        // 100 ppm under for 120 s: −60 m³/h, back at the table's exactly,
        // and not below it however long it stays under.
        for t in 61..=400 {
            out = corr.apply(f64::from(t), Some(c.co2_limit_ppm - 100.0), k, &air, &c);
        }
        assert_eq!(out, air);
        // Never past the unit's maximum.
        for t in 401..=100_000 {
            out = corr.apply(f64::from(t), Some(5000.0), k, &air, &c);
        }
        assert!((out.v_fresh_m3_h - c.fresh_air_max_m3_h).abs() < 1e-9, "{out:?}");
        // A stale sensor drops the correction.
        assert_eq!(corr.apply(100_001.0, None, k, &air, &c), air);
        assert_eq!(corr.apply(100_002.0, Some(5000.0), k, &air, &c), air);
    }

    #[test]
    fn a_fixed_damper_is_not_corrected() {
        let c = cfg(FreshAir::Fixed);
        let air = table_air(&c);
        let mut corr = Co2Correction::default();
        for t in 0..100 {
            assert_eq!(corr.apply(f64::from(t), Some(3000.0), 0.005, &air, &c), air);
        }
    }
}
