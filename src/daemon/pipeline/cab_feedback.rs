//! Cabin feedback: the cabin's measured air temperature (J1939 SPN 170,
//! AMB bytes 2–3) and relative humidity (SPN 354), conditioned like an
//! input (plausibility, clamping, low-pass, staleness; see `condition`),
//! reported with each setpoint with the tracking error against the
//! controller's target, and watched: a cabin more than `margin_k` off its
//! target for longer than `after_s` is a status reason (the HVAC unit is
//! not reaching it: undersized, faulty, or a door stuck open). The
//! humidity moves the setpoints where it is not the table's
//! (`super::humidity`).
//! Beside them the air sensors, conditioned the same way: the cabin's CO2
//! (the fresh-air command's correction, `super::fresh_air`) and the
//! outdoor air's relative humidity (a cabin-air table's `rh_amb_pct`).
//! Pure, on an injected clock.

use crate::daemon::condition::{SampleOutcome, ScalarInput};
use crate::daemon::config::FeedbackConfig;
use crate::table::Table;

/// The relative humidity (%) the table's comfort model was built at: the
/// bus file's `comfort.phi_cab_pct`, kept in the table's header.
pub fn table_rh_pct(table: &Table) -> Option<f64> {
    table.comfort_rh_pct()
}

/// A signal's value at `now_s` when it is on and fresh.
fn fresh(now_s: f64, on: bool, s: &ScalarInput) -> Option<f64> {
    if on && !s.is_stale(now_s) { s.value() } else { None }
}

/// What the feedback says at one evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct CabAssessment {
    pub t_cab_measured_c: Option<f64>,
    pub rh_measured_pct: Option<f64>,
    pub co2_measured_ppm: Option<f64>,
    pub rh_amb_measured_pct: Option<f64>,
    /// Measured minus target (K).
    pub t_cab_error_k: Option<f64>,
    /// How long it has been more than the margin off (s).
    pub t_cab_off_target_s: Option<f64>,
    /// Set when it has been off for longer than `after_s`.
    pub reason: Option<String>,
}

/// The feedback's state.
#[derive(Debug, Clone, PartialEq)]
pub struct CabFeedback {
    pub temperature: ScalarInput,
    pub humidity: ScalarInput,
    pub co2: ScalarInput,
    pub rh_amb: ScalarInput,
    temperature_on: bool,
    humidity_on: bool,
    co2_on: bool,
    rh_amb_on: bool,
    margin_k: f64,
    after_s: f64,
    /// Since when the cabin has been more than the margin off.
    off_since_s: Option<f64>,
}

impl CabFeedback {
    pub fn new(cfg: &FeedbackConfig) -> Self {
        let mut f = CabFeedback {
            temperature: ScalarInput::new(cfg.cabin_temperature.scalar_spec()),
            humidity: ScalarInput::new(cfg.cabin_humidity.scalar_spec()),
            co2: ScalarInput::new(cfg.cabin_co2.scalar_spec()),
            rh_amb: ScalarInput::new(cfg.ambient_humidity.scalar_spec()),
            temperature_on: false,
            humidity_on: false,
            co2_on: false,
            rh_amb_on: false,
            margin_k: 0.0,
            after_s: 0.0,
            off_since_s: None,
        };
        f.reconfigure(cfg);
        f
    }

    /// A reload: new limits, the measurements kept.
    pub fn reconfigure(&mut self, cfg: &FeedbackConfig) {
        self.temperature.spec = cfg.cabin_temperature.scalar_spec();
        self.humidity.spec = cfg.cabin_humidity.scalar_spec();
        self.temperature_on = cfg.cabin_temperature.enabled;
        self.humidity_on = cfg.cabin_humidity.enabled;
        self.co2.spec = cfg.cabin_co2.scalar_spec();
        self.rh_amb.spec = cfg.ambient_humidity.scalar_spec();
        self.co2_on = cfg.cabin_co2.enabled;
        self.rh_amb_on = cfg.ambient_humidity.enabled;
        self.margin_k = cfg.margin_k;
        self.after_s = cfg.after_s;
    }

    pub fn sample_temperature(&mut self, t_s: f64, v: f64) -> SampleOutcome {
        self.temperature.sample(t_s, v)
    }

    pub fn sample_humidity(&mut self, t_s: f64, v: f64) -> SampleOutcome {
        self.humidity.sample(t_s, v)
    }

    pub fn sample_co2(&mut self, t_s: f64, v: f64) -> SampleOutcome {
        self.co2.sample(t_s, v)
    }

    pub fn sample_rh_amb(&mut self, t_s: f64, v: f64) -> SampleOutcome {
        self.rh_amb.sample(t_s, v)
    }

    /// The cabin's CO2 at `now_s` (ppm): None when off, stale or never received.
    pub fn co2_ppm(&self, now_s: f64) -> Option<f64> {
        fresh(now_s, self.co2_on, &self.co2)
    }

    /// The cabin's relative humidity at `now_s` (%), likewise.
    pub fn rh_cab_pct(&self, now_s: f64) -> Option<f64> {
        fresh(now_s, self.humidity_on, &self.humidity)
    }

    /// The outdoor air's relative humidity at `now_s` (%), likewise.
    pub fn rh_amb_pct(&self, now_s: f64) -> Option<f64> {
        fresh(now_s, self.rh_amb_on, &self.rh_amb)
    }

    /// The feedback at `now_s` against the target `target_c`; keeps the
    /// off-target timer (call it at every evaluation).
    pub fn assess(&mut self, now_s: f64, target_c: f64) -> CabAssessment {
        let measured = fresh(now_s, self.temperature_on, &self.temperature);
        let rh = fresh(now_s, self.humidity_on, &self.humidity);
        let error = measured.map(|m| m - target_c).filter(|e| e.is_finite());
        let off = error.filter(|e| e.abs() > self.margin_k);
        self.off_since_s = off.map(|_| self.off_since_s.unwrap_or(now_s));
        let off_s = self.off_since_s.map(|since| (now_s - since).max(0.0));
        let reason = match (error, off_s) {
            (Some(e), Some(s)) if s > self.after_s => Some(format!(
                "cabin {:.1} K {} its target {target_c:.1} °C for {s:.0} s (margin {} K): the HVAC unit is not \
                 reaching it (undersized, faulty, or a door stuck open)",
                e.abs(),
                if e > 0.0 { "above" } else { "below" },
                self.margin_k,
            )),
            _ => None,
        };
        CabAssessment {
            t_cab_measured_c: measured,
            rh_measured_pct: rh,
            co2_measured_ppm: self.co2_ppm(now_s),
            rh_amb_measured_pct: self.rh_amb_pct(now_s),
            t_cab_error_k: error,
            t_cab_off_target_s: off_s,
            reason,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feedback() -> CabFeedback {
        let mut cfg = FeedbackConfig::default();
        cfg.cabin_temperature.tau_s = Some(0.0);
        cfg.margin_k = 2.0;
        cfg.after_s = 60.0;
        CabFeedback::new(&cfg)
    }

    #[test]
    fn error_and_the_not_reaching_reason_after_the_configured_time() {
        let mut f = feedback();
        // Nothing measured: nothing reported, no reason.
        assert_eq!(f.assess(0.0, 20.0).t_cab_measured_c, None);
        f.sample_temperature(0.0, 17.5);
        f.sample_humidity(0.0, 44.0);
        let a = f.assess(0.0, 20.0);
        assert_eq!((a.t_cab_measured_c, a.rh_measured_pct), (Some(17.5), Some(44.0)));
        assert_eq!(a.t_cab_error_k, Some(-2.5));
        assert_eq!((a.t_cab_off_target_s, a.reason.as_ref()), (Some(0.0), None));
        // 2.5 K below for 60 s: not yet longer than after_s …
        for t in 1..=60 {
            f.sample_temperature(f64::from(t), 17.5);
        }
        assert_eq!(f.assess(60.0, 20.0).reason, None);
        // … 61 s is.
        f.sample_temperature(61.0, 17.5);
        let a = f.assess(61.0, 20.0);
        let r = a.reason.expect("a reason after 61 s off");
        assert!(r.starts_with("cabin 2.5 K below its target 20.0 °C for 61 s"), "{r}");
        assert!(r.contains("not reaching"), "{r}");
        // Back within the margin: the timer restarts.
        f.sample_temperature(62.0, 18.5);
        let a = f.assess(62.0, 20.0);
        assert_eq!((a.t_cab_off_target_s, a.reason), (None, None));
        f.sample_temperature(63.0, 17.0);
        assert_eq!(f.assess(63.0, 20.0).t_cab_off_target_s, Some(0.0));
    }

    #[test]
    fn a_stale_sensor_reports_nothing_and_stops_the_timer() {
        let mut f = feedback();
        f.sample_temperature(0.0, 30.0);
        assert_eq!(f.assess(0.0, 25.0).t_cab_off_target_s, Some(0.0));
        // stale_after_s = 10.
        let a = f.assess(11.0, 25.0);
        assert_eq!(
            (a.t_cab_measured_c, a.t_cab_error_k, a.t_cab_off_target_s),
            (None, None, None)
        );
        // An implausible jump is rejected: the last value stays.
        f.sample_temperature(12.0, 30.0);
        assert_eq!(f.sample_temperature(12.5, 60.0), SampleOutcome::Rejected);
        assert_eq!(f.assess(12.5, 25.0).t_cab_measured_c, Some(30.0));
    }
}
