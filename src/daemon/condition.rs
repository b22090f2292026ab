//! Signal conditioning: turning raw vehicle signals into the quasi-steady
//! inputs the steady-state model assumes (paper Sec. 1.3: the bus's thermal
//! time constant is tens of minutes, disturbances last seconds or hours).
//!
//! - [`ScalarInput`]: a measured value (ambient temperature, irradiance,
//!   passenger count). Implausible samples are rejected and counted: not
//!   finite; a change against the last accepted sample faster than
//!   `max_step_per_s` over the time between them (however long ago that
//!   was: after a gap the allowed change grows with the gap, it is never
//!   waived); or outside its plausibility band `[plausible_min,
//!   plausible_max]` (a sensor fault or a field the sender does not fill,
//!   not a hot day; unconfigured, the band is `[min, max]` widened by the
//!   range's own width on each side). Samples outside `[min, max]` but
//!   inside the band are clamped and flagged; accepted samples pass a
//!   first-order low-pass filter with time constant `tau_s` (0: none, i.e.
//!   hold the last value).
//! - Stuck-at: an accepted raw value unchanged to the bit for longer than
//!   `stuck_after_s` (0: never) is flagged ([`ScalarInput::stuck_for_s`]);
//!   the value is still used, the caller degrades the status. Time the
//!   bus is out of service does not count ([`ScalarInput::out_of_service`]).
//! - [`DoorInput`]: door open/closed events, turned into the fraction of
//!   time open over a sliding window (eq. 6's ζ_door).
//!
//! Time is a plain `f64` in seconds on any monotonic clock (the daemon's
//! clock, or a log's own clock in replay), so the same code runs both.

use std::cell::Cell;
use std::collections::VecDeque;

/// What happened to a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleOutcome {
    Accepted,
    /// Accepted after clamping into [min, max].
    Clamped,
    /// Rejected as implausible (not finite, or too fast a change).
    Rejected,
}

/// Limits and filtering of one scalar input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarSpec {
    pub min: f64,
    pub max: f64,
    /// The plausibility band: a sample outside is rejected (see
    /// [`ScalarSpec::default_band`] for the band when none is configured).
    pub plausible_min: f64,
    pub plausible_max: f64,
    pub max_step_per_s: f64,
    pub tau_s: f64,
    pub stale_after_s: f64,
    /// A raw value unchanged for longer than this (s) is flagged as stuck
    /// (0 or less: never).
    pub stuck_after_s: f64,
}

impl ScalarSpec {
    /// The band of a range `[min, max]` when none is configured: the range
    /// widened by its own width on each side (a value that far out is a
    /// sensor fault, not a hot day); unbounded for an unbounded range.
    pub fn default_band(min: f64, max: f64) -> (f64, f64) {
        let span = max - min;
        if span.is_finite() {
            (min - span, max + span)
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        }
    }
}

/// Why the last rejected sample was rejected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rejection {
    /// Not finite (or at a time that is not).
    NotFinite,
    /// Outside the plausibility band: the raw value.
    OutOfBand(f64),
    /// A change faster than `max_step_per_s`.
    Step,
}

/// The state of one conditioned scalar input.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarInput {
    pub spec: ScalarSpec,
    /// Filtered value and when the last accepted sample arrived.
    filtered: Option<f64>,
    last_raw: Option<(f64, f64)>,
    last_sample_s: f64,
    /// The last accepted sample was clamped.
    pub clamped: bool,
    /// When the last sample was rejected as implausible (−∞: never).
    pub last_rejected_s: f64,
    /// Why it was.
    pub last_rejection: Option<Rejection>,
    /// Samples rejected for being outside the plausibility band.
    pub out_of_band: u64,
    /// Since when the accepted raw value has been the same to the bit (the
    /// first accepted sample of that value, or the bus's return to
    /// service, whichever is later).
    unchanged_since_s: f64,
}

impl ScalarInput {
    pub fn new(spec: ScalarSpec) -> Self {
        ScalarInput {
            spec,
            filtered: None,
            last_raw: None,
            last_sample_s: f64::NEG_INFINITY,
            clamped: false,
            last_rejected_s: f64::NEG_INFINITY,
            last_rejection: None,
            out_of_band: 0,
            unchanged_since_s: f64::NEG_INFINITY,
        }
    }

    /// Feed one sample taken at `t_s`.
    pub fn sample(&mut self, t_s: f64, raw: f64) -> SampleOutcome {
        self.sample_checked(t_s, raw, true)
    }

    /// Feed a sample that an integration made (the passengers from
    /// boardings and exitings): exempt from `max_step_per_s`, since one
    /// stop moves many passengers at once; the other checks apply.
    pub fn sample_integrated(&mut self, t_s: f64, raw: f64) -> SampleOutcome {
        self.sample_checked(t_s, raw, false)
    }

    fn sample_checked(&mut self, t_s: f64, raw: f64, check_step: bool) -> SampleOutcome {
        if let Some(why) = self.implausible(t_s, raw, check_step) {
            if t_s.is_finite() {
                self.last_rejected_s = t_s;
            }
            if let Rejection::OutOfBand(_) = why {
                self.out_of_band += 1;
            }
            self.last_rejection = Some(why);
            return SampleOutcome::Rejected;
        }
        let clamped = raw < self.spec.min || raw > self.spec.max;
        let x = raw.clamp(self.spec.min, self.spec.max);
        self.filtered = Some(match self.filtered {
            Some(y) if self.spec.tau_s > 0.0 && t_s - self.last_sample_s < self.spec.stale_after_s => {
                // Exact discretisation of dy/dt = (x − y)/τ for a held input.
                let dt = (t_s - self.last_sample_s).max(0.0);
                let a = 1.0 - (-dt / self.spec.tau_s).exp();
                y + a * (x - y)
            }
            // First sample, after a gap, or no filter: take it as it is.
            _ => x,
        });
        if self.last_raw.is_none_or(|(_, x0)| x0.to_bits() != raw.to_bits()) {
            self.unchanged_since_s = t_s;
        }
        self.last_raw = Some((t_s, raw));
        self.last_sample_s = t_s;
        self.clamped = clamped;
        if clamped {
            SampleOutcome::Clamped
        } else {
            SampleOutcome::Accepted
        }
    }

    /// Why a sample is implausible, if it is: not finite, outside the
    /// plausibility band, or beyond `max_step_per_s` of the last accepted
    /// sample over the time since it (at least 0.1 s, so that two samples
    /// in the same instant can still differ a little).
    fn implausible(&self, t_s: f64, raw: f64, check_step: bool) -> Option<Rejection> {
        if !raw.is_finite() || !t_s.is_finite() {
            return Some(Rejection::NotFinite);
        }
        // (A NaN bound rejects nothing; the config refuses one.)
        if raw < self.spec.plausible_min || raw > self.spec.plausible_max {
            return Some(Rejection::OutOfBand(raw));
        }
        match self.last_raw {
            Some((t0, x0)) if check_step && (raw - x0).abs() > self.spec.max_step_per_s * (t_s - t0).max(0.1) => {
                Some(Rejection::Step)
            }
            _ => None,
        }
    }

    /// The last rejection was at most `within_s` before `now_s` and for
    /// being outside the band: the raw value rejected.
    pub fn out_of_band_within(&self, now_s: f64, within_s: f64) -> Option<f64> {
        match self.last_rejection {
            Some(Rejection::OutOfBand(raw)) if self.rejected_within(now_s, within_s) => Some(raw),
            _ => None,
        }
    }

    /// How long the accepted raw value has been the same to the bit, when
    /// that is longer than `stuck_after_s` (None: not stuck, stuck-at off,
    /// or stale: a silent sensor is stale, not stuck).
    pub fn stuck_for_s(&self, now_s: f64) -> Option<f64> {
        let after = self.spec.stuck_after_s;
        if after.is_nan() || after <= 0.0 || self.is_stale(now_s) {
            return None;
        }
        let unchanged = self.last_sample_s - self.unchanged_since_s;
        (unchanged > after).then_some(unchanged)
    }

    /// The raw value last accepted.
    pub fn last_raw(&self) -> Option<f64> {
        self.last_raw.map(|(_, x)| x)
    }

    /// The bus is out of service at `now_s` (parked, plugged in at the
    /// depot): an unchanged value is normal then, so the stuck-at clock
    /// starts again from here.
    pub fn out_of_service(&mut self, now_s: f64) {
        if now_s.is_finite() && now_s > self.unchanged_since_s {
            self.unchanged_since_s = now_s;
        }
    }

    /// The sample rejected last was at most `within_s` before `now_s`.
    pub fn rejected_within(&self, now_s: f64, within_s: f64) -> bool {
        now_s - self.last_rejected_s <= within_s
    }

    /// The conditioned value, if any sample was ever accepted.
    pub fn value(&self) -> Option<f64> {
        self.filtered
    }

    /// Seconds since the last accepted sample (∞ if none).
    pub fn age_s(&self, now_s: f64) -> f64 {
        now_s - self.last_sample_s
    }

    pub fn is_stale(&self, now_s: f64) -> bool {
        self.filtered.is_none() || self.age_s(now_s) > self.spec.stale_after_s
    }
}

/// Door events → open fraction over a sliding window.
#[derive(Debug, Clone)]
pub struct DoorInput {
    pub window_s: f64,
    pub stale_after_s: f64,
    /// State changes, oldest first; the first entry is the state at the
    /// start of the kept history.
    changes: VecDeque<DoorChange>,
    first_s: f64,
    last_sample_s: f64,
    /// Steps of work done so far (a change kept or dropped, a probe of the
    /// history's search), for tests that the cost per sample stays bounded.
    work_steps: Cell<u64>,
}

/// A door state change, and the open time before it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct DoorChange {
    t_s: f64,
    open: bool,
    /// Seconds open from the start of the history to `t_s`: the open time
    /// over any interval is a difference of two of these, so an evaluation
    /// costs a binary search, not a walk over every change in the window.
    open_before_s: f64,
}

/// Equal histories and settings (the work counter is no part of the state).
impl PartialEq for DoorInput {
    fn eq(&self, other: &Self) -> bool {
        self.window_s == other.window_s
            && self.stale_after_s == other.stale_after_s
            && self.changes == other.changes
            && self.first_s.to_bits() == other.first_s.to_bits()
            && self.last_sample_s == other.last_sample_s
    }
}

impl DoorInput {
    pub fn new(window_s: f64, stale_after_s: f64) -> Self {
        DoorInput {
            window_s,
            stale_after_s,
            changes: VecDeque::new(),
            first_s: f64::NAN,
            last_sample_s: f64::NEG_INFINITY,
            work_steps: Cell::new(0),
        }
    }

    fn work(&self, steps: u64) {
        self.work_steps.set(self.work_steps.get() + steps);
    }

    /// Feed one door state report at `t_s` (reports may repeat the state).
    pub fn sample(&mut self, t_s: f64, open: bool) -> SampleOutcome {
        if !t_s.is_finite() || t_s < self.last_sample_s {
            return SampleOutcome::Rejected;
        }
        if self.changes.is_empty() {
            self.first_s = t_s;
        }
        self.work(1);
        match self.changes.back() {
            None => self.changes.push_back(DoorChange {
                t_s,
                open,
                open_before_s: 0.0,
            }),
            Some(last) if last.open != open => {
                let open_before_s = last.open_before_s + if last.open { t_s - last.t_s } else { 0.0 };
                self.changes.push_back(DoorChange {
                    t_s,
                    open,
                    open_before_s,
                });
            }
            Some(_) => {}
        }
        self.last_sample_s = t_s;
        // Forget changes that ended before the window, keeping the state
        // that held at the window's start.
        let start = t_s - self.window_s;
        while self.changes.len() >= 2 && self.changes[1].t_s <= start {
            self.work(1);
            self.changes.pop_front();
        }
        SampleOutcome::Accepted
    }

    /// Seconds open from the history's start to `t_s`.
    fn open_until(&self, t_s: f64) -> f64 {
        // The last change at or before `t_s` (binary search: O(log n)).
        let n = self.changes.len();
        self.work(u64::from(usize::BITS - n.leading_zeros()) + 1);
        let i = self.changes.partition_point(|c| c.t_s <= t_s);
        match i.checked_sub(1).and_then(|i| self.changes.get(i)) {
            Some(c) => c.open_before_s + if c.open { t_s - c.t_s } else { 0.0 },
            None => self.changes.front().map_or(0.0, |c| c.open_before_s),
        }
    }

    /// Fraction of the window (or of the history, while it is shorter) in
    /// which a door was open, at `now_s`.
    pub fn open_fraction(&self, now_s: f64) -> Option<f64> {
        if self.changes.is_empty() {
            return None;
        }
        let start = (now_s - self.window_s).max(self.first_s);
        let span = now_s - start;
        if span <= 0.0 {
            return Some(if self.changes.back().is_some_and(|c| c.open) {
                1.0
            } else {
                0.0
            });
        }
        let open_s = self.open_until(now_s) - self.open_until(start);
        Some((open_s / span).clamp(0.0, 1.0))
    }

    /// The kept changes visited so far: a measure of the work done (it
    /// grows by a bounded amount per call whatever the history's length).
    pub fn work_steps(&self) -> u64 {
        self.work_steps.get()
    }

    pub fn age_s(&self, now_s: f64) -> f64 {
        now_s - self.last_sample_s
    }

    pub fn is_stale(&self, now_s: f64) -> bool {
        self.changes.is_empty() || self.age_s(now_s) > self.stale_after_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> ScalarSpec {
        let (plausible_min, plausible_max) = ScalarSpec::default_band(-40.0, 60.0);
        ScalarSpec {
            min: -40.0,
            max: 60.0,
            plausible_min,
            plausible_max,
            max_step_per_s: 5.0,
            tau_s: 60.0,
            stale_after_s: 10.0,
            stuck_after_s: 0.0,
        }
    }

    #[test]
    fn low_pass_approaches_a_step() {
        let mut s = ScalarInput::new(spec());
        s.sample(0.0, 0.0);
        // A ramp within the plausibility limit, then hold at 4 °C.
        s.sample(1.0, 4.0);
        let mut t = 1.0;
        while t < 300.0 {
            t += 1.0;
            s.sample(t, 4.0);
        }
        // After 5 τ the filter is within 1 % of the step.
        assert!((s.value().unwrap() - 4.0).abs() < 0.04, "{:?}", s.value());
        // One second after the step it had moved 1 − e^(−1/60) of the way.
        let mut s2 = ScalarInput::new(spec());
        s2.sample(0.0, 0.0);
        s2.sample(1.0, 4.0);
        assert!((s2.value().unwrap() - 4.0 * (1.0 - (-1.0f64 / 60.0).exp())).abs() < 1e-12);
    }

    #[test]
    fn implausible_jumps_and_garbage_are_rejected() {
        let mut s = ScalarInput::new(spec());
        assert_eq!(s.sample(0.0, 5.0), SampleOutcome::Accepted);
        assert_eq!(s.sample(1.0, 35.0), SampleOutcome::Rejected); // 30 K in 1 s
        assert_eq!(s.sample(1.0, f64::NAN), SampleOutcome::Rejected);
        assert_eq!(s.sample(1.0, f64::INFINITY), SampleOutcome::Rejected);
        assert_eq!(s.value(), Some(5.0));
        assert!(s.rejected_within(1.0, 0.0) && !s.rejected_within(12.0, 10.0));
        // After a long gap a large change is plausible …
        assert_eq!(s.sample(100.0, 35.0), SampleOutcome::Accepted);
        // … but never an absurd value, not even after staleness (10 s) …
        assert_eq!(s.sample(1000.0, 1e308), SampleOutcome::Rejected);
        assert_eq!(s.sample(2000.0, -1e6), SampleOutcome::Rejected);
        // … nor as the very first sample.
        let mut fresh = ScalarInput::new(spec());
        assert_eq!(fresh.sample(0.0, 1e308), SampleOutcome::Rejected);
        assert_eq!(fresh.value(), None);
        // Just beyond the range is a hot sensor: clamped, not rejected.
        assert_eq!(fresh.sample(1.0, 70.0), SampleOutcome::Clamped);
        assert_eq!(s.value(), Some(35.0));
    }

    #[test]
    fn out_of_range_is_clamped_and_flagged() {
        let mut s = ScalarInput::new(ScalarSpec {
            tau_s: 0.0,
            max_step_per_s: 1e9,
            ..spec()
        });
        assert_eq!(s.sample(0.0, 80.0), SampleOutcome::Clamped);
        assert_eq!(s.value(), Some(60.0));
        assert!(s.clamped);
    }

    #[test]
    fn a_configured_band_rejects_outside_and_counts() {
        let mut s = ScalarInput::new(ScalarSpec {
            plausible_min: -40.0,
            plausible_max: 70.0,
            tau_s: 0.0,
            ..spec()
        });
        // Raw 0x0000 of SPN 170: −273 °C, every second.
        for t in 0..3 {
            assert_eq!(s.sample(f64::from(t), -273.0), SampleOutcome::Rejected);
        }
        assert_eq!(s.out_of_band, 3);
        assert_eq!(s.last_rejection, Some(Rejection::OutOfBand(-273.0)));
        assert_eq!(s.value(), None, "never used");
        assert_eq!(s.out_of_band_within(2.0, 10.0), Some(-273.0));
        assert_eq!(s.out_of_band_within(12.5, 10.0), None);
        // Inside the band but beyond [min, max] (max 60): clamped.
        assert_eq!(s.sample(3.0, 65.0), SampleOutcome::Clamped);
        assert_eq!(s.value(), Some(60.0));
        // A step rejection is no band rejection.
        assert_eq!(s.sample(4.0, 0.0), SampleOutcome::Rejected);
        assert_eq!((s.last_rejection, s.out_of_band), (Some(Rejection::Step), 3));
        assert_eq!(s.out_of_band_within(4.0, 10.0), None);
        // Just outside: rejected, where the default band would clamp it.
        assert_eq!(s.sample(100.0, 70.5), SampleOutcome::Rejected);
        assert_eq!(s.out_of_band, 4);
        assert_eq!(s.value(), Some(60.0));
    }

    #[test]
    fn the_default_band_is_the_range_widened_by_its_width() {
        assert_eq!(ScalarSpec::default_band(-40.0, 60.0), (-140.0, 160.0));
        let (lo, hi) = ScalarSpec::default_band(f64::NEG_INFINITY, 60.0);
        assert!(lo == f64::NEG_INFINITY && hi == f64::INFINITY);
        let mut s = ScalarInput::new(spec());
        assert_eq!(s.sample(0.0, 159.0), SampleOutcome::Clamped);
        assert_eq!(s.sample(1000.0, 161.0), SampleOutcome::Rejected);
    }

    #[test]
    fn a_value_unchanged_to_the_bit_is_stuck_after_the_configured_time() {
        let mut s = ScalarInput::new(ScalarSpec {
            stuck_after_s: 60.0,
            ..spec()
        });
        for t in 0..=60 {
            s.sample(f64::from(t), 12.5);
        }
        assert_eq!(s.stuck_for_s(60.0), None, "60 s is not longer than 60 s");
        s.sample(61.0, 12.5);
        assert_eq!(s.stuck_for_s(61.0), Some(61.0));
        // Stale (silent for 10 s): not stuck, stale.
        assert_eq!(s.stuck_for_s(72.0), None);
        // The least change of the raw value restarts the clock.
        s.sample(72.0, 12.5 + f64::EPSILON * 16.0);
        assert_eq!(s.stuck_for_s(72.0), None);
        for t in 73..=140 {
            s.sample(f64::from(t), 12.5 + f64::EPSILON * 16.0);
        }
        assert_eq!(s.stuck_for_s(140.0), Some(68.0));
        // Out of service the clock starts again.
        s.out_of_service(140.0);
        s.sample(141.0, 12.5 + f64::EPSILON * 16.0);
        assert_eq!(s.stuck_for_s(141.0), None);
        // Off (0): never.
        let mut off = ScalarInput::new(spec());
        for t in 0..1000 {
            off.sample(f64::from(t), 1.0);
        }
        assert_eq!(off.stuck_for_s(999.0), None);
    }

    #[test]
    fn staleness() {
        let mut s = ScalarInput::new(spec());
        assert!(s.is_stale(0.0));
        s.sample(0.0, 1.0);
        assert!(!s.is_stale(10.0) && s.is_stale(10.5));
    }

    #[test]
    fn door_fraction_over_the_window() {
        let mut d = DoorInput::new(100.0, 30.0);
        d.sample(0.0, false);
        d.sample(10.0, true);
        d.sample(30.0, false); // open 20 s
        d.sample(50.0, false);
        assert!((d.open_fraction(50.0).unwrap() - 20.0 / 50.0).abs() < 1e-12);
        d.sample(150.0, false);
        // Window [50, 150]: closed all the time.
        assert_eq!(d.open_fraction(150.0), Some(0.0));
        d.sample(160.0, true);
        d.sample(170.0, true);
        assert!((d.open_fraction(170.0).unwrap() - 10.0 / 100.0).abs() < 1e-12);
    }
}
