//! Passenger counts of every kind turned into one occupancy, the value
//! the table gets for its passengers axis. A count says what it counts
//! (PGN 64960's SPN 3043 on CAN; the Zenoh input by its key):
//!
//! - an absolute count of the passengers on board is used as it is, and
//!   re-anchors the integration: the difference between the integrated
//!   occupancy and the count (the drift the integration had gathered) is
//!   reported as `last_drift`;
//! - boardings and exitings (CAN types 1 and 2, or a door's in and out
//!   counters over Zenoh) are integrated from the last absolute count: the
//!   occupancy moves by each, clamped at 0 and the bus's capacity (what the
//!   clamping removed is reported). Before any absolute count the
//!   integration starts from an empty bus (as at the depot). Each movement
//!   counted adds `drift_per_movement` to a bound on the drift gathered
//!   since the last absolute count (a counter misses or double-counts a few
//!   per cent of the passengers); past `max_drift` the pipeline says so in
//!   the status. An absolute count resets the bound;
//! - a door's running totals (`door_counts = "totals"`) are differenced per
//!   door and direction; a total that goes down means the counter
//!   restarted, and counts from 0 again.
//!
//! A count that is not finite, or a boarding or exiting count that is
//! negative or more than a full bus at once, is rejected; an absolute count
//! beyond [0, capacity] anchors at the nearer end. Pure: no clock, no I/O.

use crate::daemon::condition::{SampleOutcome, ScalarInput};
use crate::daemon::config::{DaemonConfig, DoorCounts};
use crate::daemon::counters::Counters;
use crate::daemon::event::PassengerCount;
use crate::wire::setpoint::{CountBasis, PassengerCountUsed};

/// What the counter made of a report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CountOutcome {
    /// An absolute count: the occupancy is this (before any clamping).
    Absolute(f64),
    /// Integrated: the occupancy is now this (clamped).
    Integrated(f64),
    /// A running total's first value, or a total that did not move: the
    /// occupancy is unchanged (None: still unknown).
    Unchanged(Option<f64>),
    /// A running total went down (the counter restarted): counted from 0.
    Restarted(f64),
    Rejected,
}

/// Limits of the integration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CountSpec {
    /// The bus's capacity (`inputs.passengers.max`).
    pub capacity: f64,
    pub drift_per_movement: f64,
    pub max_drift: f64,
    pub door_counts: DoorCounts,
}

/// The integrator's state.
#[derive(Debug, Clone, PartialEq)]
pub struct PassengerCounter {
    pub spec: CountSpec,
    on_board: Option<f64>,
    /// An absolute count has been seen.
    anchored: bool,
    /// The last report was an absolute count.
    last_absolute: bool,
    boarded: f64,
    exited: f64,
    clamped: f64,
    last_drift: Option<f64>,
    /// Running totals per (door, in?), for `DoorCounts::Totals`.
    totals: Vec<((u8, bool), f64)>,
}

impl PassengerCounter {
    pub fn new(spec: CountSpec) -> Self {
        PassengerCounter {
            spec,
            on_board: None,
            anchored: false,
            last_absolute: false,
            boarded: 0.0,
            exited: 0.0,
            clamped: 0.0,
            last_drift: None,
            totals: Vec::new(),
        }
    }

    /// The occupancy now (None before any count).
    pub fn on_board(&self) -> Option<f64> {
        self.on_board
    }

    /// The bound on the drift gathered since the last absolute count.
    pub fn drift_bound(&self) -> f64 {
        self.spec.drift_per_movement * (self.boarded + self.exited)
    }

    /// The bound is beyond `max_drift`.
    pub fn drift_exceeded(&self) -> bool {
        self.drift_bound() > self.spec.max_drift
    }

    /// Take one report of `kind` saying `n`.
    pub fn report(&mut self, kind: PassengerCount, n: f64) -> CountOutcome {
        if !n.is_finite() {
            return CountOutcome::Rejected;
        }
        match kind {
            PassengerCount::OnBoard => self.absolute(n),
            _ if n < 0.0 => CountOutcome::Rejected,
            PassengerCount::Boarded => self.movement(n, true),
            PassengerCount::Exited => self.movement(n, false),
            PassengerCount::DoorIn(door) | PassengerCount::DoorOut(door) => {
                let boarding = matches!(kind, PassengerCount::DoorIn(_));
                match self.spec.door_counts {
                    DoorCounts::Increments => self.movement(n, boarding),
                    DoorCounts::Totals => self.total(door, boarding, n),
                }
            }
        }
    }

    fn absolute(&mut self, n: f64) -> CountOutcome {
        let anchor = n.max(0.0).min(self.spec.capacity);
        if let Some(estimate) = self.on_board
            && !self.last_absolute
        {
            self.last_drift = Some(estimate - anchor);
        }
        self.on_board = Some(anchor);
        self.anchored = true;
        self.last_absolute = true;
        self.boarded = 0.0;
        self.exited = 0.0;
        self.clamped = 0.0;
        CountOutcome::Absolute(n)
    }

    fn movement(&mut self, n: f64, boarding: bool) -> CountOutcome {
        if n > self.spec.capacity {
            return CountOutcome::Rejected;
        }
        let before = self.on_board.unwrap_or(0.0);
        let moved = if boarding { before + n } else { before - n };
        let after = moved.max(0.0).min(self.spec.capacity);
        self.clamped += (moved - after).abs();
        if boarding {
            self.boarded += n;
        } else {
            self.exited += n;
        }
        self.on_board = Some(after);
        self.last_absolute = false;
        CountOutcome::Integrated(after)
    }

    fn total(&mut self, door: u8, boarding: bool, total: f64) -> CountOutcome {
        let slot = self.totals.iter_mut().find(|(k, _)| *k == (door, boarding));
        let (delta, restarted) = match slot {
            None => {
                self.totals.push(((door, boarding), total));
                return CountOutcome::Unchanged(self.on_board);
            }
            Some((_, last)) => {
                let before = std::mem::replace(last, total);
                if total < before {
                    (total, true)
                } else {
                    (total - before, false)
                }
            }
        };
        if delta == 0.0 {
            return CountOutcome::Unchanged(self.on_board);
        }
        match self.movement(delta, boarding) {
            CountOutcome::Integrated(x) if restarted => CountOutcome::Restarted(x),
            other => other,
        }
    }

    /// What the published message says about the count.
    pub fn used(&self) -> PassengerCountUsed {
        let basis = match (self.on_board, self.last_absolute, self.anchored) {
            (None, _, _) => None,
            (Some(_), true, _) => Some(CountBasis::Absolute),
            (Some(_), false, true) => Some(CountBasis::Integrated),
            (Some(_), false, false) => Some(CountBasis::IntegratedFromEmpty),
        };
        PassengerCountUsed {
            basis,
            boarded_since_absolute: self.boarded,
            exited_since_absolute: self.exited,
            clamped_since_absolute: self.clamped,
            drift_bound: self.drift_bound(),
            last_drift: self.last_drift,
        }
    }
}

/// The integrator's limits: the bus's capacity is `inputs.passengers.max`.
pub fn count_spec(cfg: &DaemonConfig) -> CountSpec {
    let p = &cfg.passenger_count;
    CountSpec {
        capacity: cfg.inputs.passengers.max.unwrap_or(f64::INFINITY),
        drift_per_movement: p.drift_per_movement,
        max_drift: p.max_drift,
        door_counts: p.door_counts,
    }
}

/// Feed one passenger count to the pipeline's passengers input: an
/// absolute count as a sample of the input (and the integration's new
/// anchor, if the input takes it as plausible); boardings and exitings
/// through the integrator, whose occupancy is the sample (exempt from
/// `max_step_per_s`: a stop moves many at once). Counted by kind.
pub fn feed(
    counter: &mut PassengerCounter,
    input: &mut ScalarInput,
    counters: &Counters,
    t_s: f64,
    kind: PassengerCount,
    v: f64,
) -> SampleOutcome {
    Counters::inc(match kind {
        PassengerCount::OnBoard => &counters.passenger_counts_on_board,
        PassengerCount::Boarded | PassengerCount::DoorIn(_) => &counters.passenger_counts_boarding,
        PassengerCount::Exited | PassengerCount::DoorOut(_) => &counters.passenger_counts_exiting,
    });
    if kind == PassengerCount::OnBoard {
        let outcome = input.sample(t_s, v);
        if outcome != SampleOutcome::Rejected {
            counter.report(kind, v);
        }
        return outcome;
    }
    match counter.report(kind, v) {
        CountOutcome::Absolute(x) | CountOutcome::Integrated(x) | CountOutcome::Unchanged(Some(x)) => {
            input.sample_integrated(t_s, x)
        }
        CountOutcome::Restarted(x) => {
            Counters::inc(&counters.passenger_door_counter_resets);
            input.sample_integrated(t_s, x)
        }
        CountOutcome::Unchanged(None) => SampleOutcome::Accepted,
        CountOutcome::Rejected => {
            input.last_rejected_s = t_s;
            SampleOutcome::Rejected
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counter(door_counts: DoorCounts) -> PassengerCounter {
        PassengerCounter::new(CountSpec {
            capacity: 160.0,
            drift_per_movement: 0.02,
            max_drift: 1.0,
            door_counts,
        })
    }

    #[test]
    fn absolute_counts_anchor_and_boardings_exitings_integrate() {
        let mut c = counter(DoorCounts::Increments);
        assert_eq!(c.report(PassengerCount::OnBoard, 40.0), CountOutcome::Absolute(40.0));
        assert_eq!(c.used().basis, Some(CountBasis::Absolute));
        // A boarding of 3 is not an occupancy of 3.
        assert_eq!(c.report(PassengerCount::Boarded, 3.0), CountOutcome::Integrated(43.0));
        assert_eq!(c.report(PassengerCount::Exited, 10.0), CountOutcome::Integrated(33.0));
        let u = c.used();
        assert_eq!(u.basis, Some(CountBasis::Integrated));
        assert_eq!((u.boarded_since_absolute, u.exited_since_absolute), (3.0, 10.0));
        assert!((u.drift_bound - 0.26).abs() < 1e-12, "{}", u.drift_bound);
        assert_eq!(u.last_drift, None);
        // The next absolute count re-anchors; the integration was 2 high.
        assert_eq!(c.report(PassengerCount::OnBoard, 31.0), CountOutcome::Absolute(31.0));
        let u = c.used();
        assert_eq!(u.last_drift, Some(2.0));
        assert_eq!((u.boarded_since_absolute, u.drift_bound), (0.0, 0.0));
        assert_eq!(c.on_board(), Some(31.0));
        // Two absolute counts in a row: no drift measured between them.
        c.report(PassengerCount::OnBoard, 35.0);
        assert_eq!(c.used().last_drift, Some(2.0));
    }

    #[test]
    fn integration_is_clamped_at_empty_and_full_and_reports_what_it_removed() {
        let mut c = counter(DoorCounts::Increments);
        // No absolute count yet: from an empty bus.
        assert_eq!(c.report(PassengerCount::Boarded, 5.0), CountOutcome::Integrated(5.0));
        assert_eq!(c.used().basis, Some(CountBasis::IntegratedFromEmpty));
        assert_eq!(c.report(PassengerCount::Exited, 8.0), CountOutcome::Integrated(0.0));
        assert_eq!(c.used().clamped_since_absolute, 3.0);
        c.report(PassengerCount::OnBoard, 150.0);
        assert_eq!(c.report(PassengerCount::Boarded, 20.0), CountOutcome::Integrated(160.0));
        assert_eq!(c.used().clamped_since_absolute, 10.0);
        // More than a full bus at once, negative, NaN: rejected, no change.
        for n in [161.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(c.report(PassengerCount::Boarded, n), CountOutcome::Rejected, "{n}");
        }
        assert_eq!(c.on_board(), Some(160.0));
    }

    #[test]
    fn the_drift_bound_grows_with_each_movement_and_an_absolute_count_resets_it() {
        let mut c = counter(DoorCounts::Increments);
        c.report(PassengerCount::OnBoard, 20.0);
        for _ in 0..5 {
            c.report(PassengerCount::Boarded, 5.0);
            c.report(PassengerCount::Exited, 5.0);
        }
        // 50 movements × 0.02 = 1.0: at the bound, not beyond it.
        assert!(!c.drift_exceeded() && (c.drift_bound() - 1.0).abs() < 1e-12);
        c.report(PassengerCount::Boarded, 1.0);
        assert!(c.drift_exceeded());
        c.report(PassengerCount::OnBoard, 21.0);
        assert!(!c.drift_exceeded());
        assert_eq!(c.used().last_drift, Some(0.0));
    }

    #[test]
    fn door_totals_are_differenced_per_door_and_a_restart_counts_from_zero() {
        let mut c = counter(DoorCounts::Totals);
        c.report(PassengerCount::OnBoard, 10.0);
        // First totals: baselines, nothing moves.
        assert_eq!(
            c.report(PassengerCount::DoorIn(1), 1000.0),
            CountOutcome::Unchanged(Some(10.0))
        );
        assert_eq!(
            c.report(PassengerCount::DoorOut(1), 900.0),
            CountOutcome::Unchanged(Some(10.0))
        );
        assert_eq!(
            c.report(PassengerCount::DoorIn(2), 50.0),
            CountOutcome::Unchanged(Some(10.0))
        );
        assert_eq!(
            c.report(PassengerCount::DoorIn(1), 1004.0),
            CountOutcome::Integrated(14.0)
        );
        assert_eq!(
            c.report(PassengerCount::DoorIn(2), 52.0),
            CountOutcome::Integrated(16.0)
        );
        assert_eq!(
            c.report(PassengerCount::DoorOut(1), 903.0),
            CountOutcome::Integrated(13.0)
        );
        assert_eq!(
            c.report(PassengerCount::DoorOut(1), 903.0),
            CountOutcome::Unchanged(Some(13.0))
        );
        // Door 2's counter restarted: its new total, 3, is 3 boardings.
        assert_eq!(c.report(PassengerCount::DoorIn(2), 3.0), CountOutcome::Restarted(16.0));
        // A jump of more than a full bus is rejected, and the total becomes
        // the new baseline.
        assert_eq!(c.report(PassengerCount::DoorIn(1), 5000.0), CountOutcome::Rejected);
        assert_eq!(
            c.report(PassengerCount::DoorIn(1), 5001.0),
            CountOutcome::Integrated(17.0)
        );
        let u = c.used();
        assert_eq!((u.boarded_since_absolute, u.exited_since_absolute), (10.0, 3.0));
    }

    #[test]
    fn door_increments_are_boardings_and_exitings() {
        let mut c = counter(DoorCounts::Increments);
        c.report(PassengerCount::OnBoard, 10.0);
        assert_eq!(c.report(PassengerCount::DoorIn(1), 4.0), CountOutcome::Integrated(14.0));
        assert_eq!(c.report(PassengerCount::DoorIn(3), 4.0), CountOutcome::Integrated(18.0));
        assert_eq!(
            c.report(PassengerCount::DoorOut(2), 7.0),
            CountOutcome::Integrated(11.0)
        );
    }
}
