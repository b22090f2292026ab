//! What the pipeline's inputs are worth at an evaluation: each input's
//! value for the table (conditioned, or its default when stale), its age
//! and flags for the published `inputs` object, and the reasons they give
//! for a degraded status or a fallback: a required input stale (and since
//! when), an optional one on its default, an implausible sample rejected,
//! a passenger count that may have drifted. The setpoint itself is
//! decided in `mod.rs` from this.

use super::Pipeline;
use crate::daemon::config::InputSpec;
use crate::daemon::counters::Counters;
use crate::daemon::event::InputName;
use crate::wire::setpoint::InputUsed;

/// One input's state at an evaluation.
#[derive(Debug, Clone, Copy)]
pub(super) struct InputState {
    pub(super) used: InputUsed,
    /// The value given to the table (conditioned, or the default).
    pub(super) value: Option<f64>,
    pub(super) age_s: f64,
}

/// The inputs at one evaluation, in [`InputName::ALL`] order, and what
/// they say about the status.
pub(super) struct Assessed {
    pub(super) states: [InputState; 4],
    pub(super) reasons: Vec<String>,
    /// When the earliest required input went stale (none: all fresh).
    pub(super) required_stale_since: Option<f64>,
    /// A required input's value is suspect (a sample rejected lately).
    pub(super) suspect: bool,
}

impl Pipeline {
    /// The state of one input at `now_s`.
    fn input_state(&self, name: InputName, now_s: f64) -> InputState {
        let spec: &InputSpec = self.cfg.inputs.get(name);
        let (value, age_s, stale, clamped, rejected) = match name {
            InputName::Doors => (
                self.doors.open_fraction(now_s),
                self.doors.age_s(now_s),
                self.doors.is_stale(now_s),
                false,
                false,
            ),
            _ => {
                let s = match name {
                    InputName::Ambient => &self.ambient,
                    InputName::Irradiance => &self.irradiance,
                    _ => &self.passengers,
                };
                (
                    s.value(),
                    s.age_s(now_s),
                    s.is_stale(now_s),
                    s.clamped,
                    s.rejected_within(now_s, spec.stale_after_s),
                )
            }
        };
        let defaulted = stale && spec.default.is_some();
        let value = if stale { spec.default } else { value };
        InputState {
            used: InputUsed {
                value,
                age_s: age_s.is_finite().then_some(age_s),
                stale,
                clamped,
                defaulted,
                outside_grid: false,
                rejected_recently: rejected,
            },
            value,
            age_s,
        }
    }

    /// Every input at `now_s`, counting the inputs that went stale since
    /// the last evaluation.
    pub(super) fn assess_inputs(&mut self, now_s: f64) -> Assessed {
        let states = InputName::ALL.map(|n| self.input_state(n, now_s));
        for (was, st) in self.stale_before.iter_mut().zip(&states) {
            if st.used.stale && !*was {
                Counters::inc(&self.counters.stale_events);
            }
            *was = st.used.stale;
        }
        let mut reasons = Vec::new();
        let mut required_stale_since: Option<f64> = None;
        let mut suspect = false;
        for (name, st) in InputName::ALL.into_iter().zip(&states) {
            let spec = self.cfg.inputs.get(name);
            // A required input's rejected sample makes its value suspect
            // for its stale_after_s (an optional one's only shows in its
            // `rejected_recently` flag).
            // (A sample outside the band is named, with its value, by the
            // signal's health: `health_reasons`.)
            if st.used.rejected_recently && spec.required {
                let out_of_band = match name {
                    InputName::Ambient => &self.ambient,
                    InputName::Irradiance => &self.irradiance,
                    _ => &self.passengers,
                }
                .out_of_band_within(now_s, spec.stale_after_s);
                if out_of_band.is_none() {
                    reasons.push(format!(
                        "{name}: implausible sample rejected (the last plausible value is used)"
                    ));
                }
                suspect = true;
            }
            if name == InputName::Passengers && !st.used.stale && self.counter.drift_exceeded() {
                reasons.push(format!(
                    "passengers: the count integrated since the last absolute count may have drifted by up to {:.1} \
                     (passenger_count.max_drift {})",
                    self.counter.drift_bound(),
                    self.cfg.passenger_count.max_drift
                ));
            }
            if !st.used.stale {
                continue;
            }
            if spec.required {
                // Stale since its last sample aged out, or since start.
                let since = if st.age_s.is_finite() {
                    now_s - st.age_s + spec.stale_after_s
                } else {
                    self.started_s
                };
                required_stale_since = Some(required_stale_since.map_or(since, |s| s.min(since)));
                reasons.push(format!("{name} stale (required)"));
            } else {
                reasons.push(format!(
                    "{name} stale: default {} used",
                    spec.default.unwrap_or(f64::NAN)
                ));
            }
        }
        Assessed {
            states,
            reasons,
            required_stale_since,
            suspect,
        }
    }
}
