//! Depot preconditioning in the daemon, pure (no I/O, driven by unix time
//! and inputs, so it is tested without Zenoh): whether the bus is plugged
//! in, the next departure (received on the departure key, else the next
//! of `depot.timetable` on the local clock), when to ask the planner
//! (`crate::dynamic::precondition::plan`, run by the daemon off its loop)
//! for a plan, and from the plan's start until departure the setpoint that
//! replaces the table's. The daemon publishes [`Depot::message`] on the
//! precondition key and gives [`Depot::override_at`] to the pipeline.
//!
//! When it plans: at plug-in, on a new departure, when the next departure
//! changes (a received one passed and the timetable gives the next), and
//! every `depot.replan_every_s` while waiting; never during the
//! preconditioning itself (the start it chose stands: a later plan could
//! otherwise move the start past now and back). A departure more than
//! 24 h ahead waits (the planner plans a day at most); one in the past is
//! ignored. A planner error makes the state `infeasible` and the table's
//! setpoints stay. At departure, or at unplugging, the plan is dropped.

pub mod planner;

use chrono::{DateTime, Days, FixedOffset, Local, NaiveTime, TimeZone, Utc};

use crate::daemon::config::DepotDaemonConfig;
use crate::wire::precondition::{DepartureSource, PreconditionMessage, PreconditionState, PreconditionUsed};
use crate::wire::schema::PRECONDITION_SCHEMA;

/// The longest the planner looks ahead (min): `plan` refuses more.
pub const MAX_AHEAD_MIN: f64 = 24.0 * 60.0;
/// How soon a plan that could not be asked for (no ambient temperature
/// yet) is asked for again (s).
pub const RETRY_S: f64 = 10.0;

/// Which clock the timetable's times are on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LocalClock {
    /// The system's local time zone (the daemon).
    System,
    /// A fixed offset (tests).
    Fixed(FixedOffset),
}

/// Why a departure sample was not taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DepartureError {
    #[error(
        "departure payload {payload:?}: {why}; send an RFC 3339 time as a JSON string, e.g. \"2026-12-24T05:10:00+01:00\""
    )]
    Payload { payload: String, why: String },
    #[error("departure {departure} is {ago_s:.0} s in the past: ignored")]
    Past { departure: String, ago_s: f64 },
}

/// A departure payload: an RFC 3339 time (with an offset or Z), as a JSON
/// string or bare text → unix seconds.
pub fn parse_departure(bytes: &[u8]) -> Result<f64, DepartureError> {
    let shown = || String::from_utf8_lossy(&bytes[..bytes.len().min(80)]).into_owned();
    let bad = |why: String| DepartureError::Payload { payload: shown(), why };
    let text = std::str::from_utf8(bytes).map_err(|_| bad("not UTF-8".into()))?.trim();
    let text = if text.starts_with('"') {
        serde_json::from_str::<String>(text).map_err(|e| bad(format!("not a JSON string: {e}")))?
    } else {
        text.to_owned()
    };
    let t = DateTime::parse_from_rfc3339(text.trim()).map_err(|e| bad(format!("not an RFC 3339 time: {e}")))?;
    Ok(t.timestamp_millis() as f64 / 1000.0)
}

/// A plugged-in payload: JSON `true` or `false`.
pub fn parse_plugged_in(bytes: &[u8]) -> Option<bool> {
    match serde_json::from_slice::<serde_json::Value>(bytes).ok()? {
        serde_json::Value::Bool(b) => Some(b),
        _ => None,
    }
}

/// Unix seconds as RFC 3339 (UTC, to the second).
pub fn rfc3339(unix_s: f64) -> Option<String> {
    DateTime::<Utc>::from_timestamp(unix_s.floor() as i64, 0)
        .map(|t| t.to_rfc3339_opts(chrono::SecondsFormat::Secs, true))
}

/// The next timetable departure after `unix_s` (today's or tomorrow's).
pub fn next_in_timetable(unix_s: f64, times: &[NaiveTime], clock: LocalClock) -> Option<f64> {
    fn next<Tz: TimeZone>(unix_s: f64, times: &[NaiveTime], tz: &Tz) -> Option<f64> {
        let now = DateTime::<Utc>::from_timestamp(unix_s.floor() as i64, 0)?.with_timezone(tz);
        let today = now.date_naive();
        [Some(today), today.checked_add_days(Days::new(1))]
            .into_iter()
            .flatten()
            .flat_map(|d| times.iter().map(move |t| d.and_time(*t)))
            .filter_map(|local| tz.from_local_datetime(&local).earliest())
            .map(|t| t.timestamp() as f64)
            .filter(|&t| t > unix_s)
            .min_by(f64::total_cmp)
    }
    match clock {
        LocalClock::System => next(unix_s, times, &Local),
        LocalClock::Fixed(o) => next(unix_s, times, &o),
    }
}

/// What the daemon asks the planner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanRequest {
    pub departure_unix_s: f64,
    pub departure_in_min: f64,
}

/// A plan as the daemon holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepotPlan {
    pub departure_unix_s: f64,
    pub planned_unix_s: f64,
    pub start_before_departure_min: f64,
    /// Held from start to departure (°C).
    pub setpoint_c: f64,
    /// Preheat (the heating setpoint) or precool (the cooling setpoint).
    pub heating: bool,
    pub grid_kwh: f64,
    pub battery_kwh_saved: f64,
    pub pmv_at_departure: f64,
    pub in_window: bool,
    pub t_amb_c: f64,
    pub ghi_w_m2: f64,
    pub service_heat_c: f64,
    pub service_cool_c: f64,
}

impl DepotPlan {
    pub fn start_unix_s(&self) -> f64 {
        self.departure_unix_s - self.start_before_departure_min * 60.0
    }
}

/// The depot state machine.
#[derive(Debug, Clone)]
pub struct Depot {
    replan_every_s: f64,
    timetable: Vec<NaiveTime>,
    clock: LocalClock,
    plugged_in: bool,
    /// The last departure received (unix s), until it passes.
    received: Option<f64>,
    plan: Option<DepotPlan>,
    /// Why there is no plan (planner error, no ambient yet).
    error: Option<String>,
    /// The departure of a plan asked for and not back yet.
    in_flight: Option<f64>,
    replan_now: bool,
    last_request_unix_s: f64,
    /// The departure that just passed, until the next plan.
    departed: Option<f64>,
    /// The state of the last [`Depot::message`], and whether anything
    /// changed since.
    published: Option<PreconditionState>,
    changed: bool,
}

impl Depot {
    pub fn new(cfg: &DepotDaemonConfig, clock: LocalClock) -> Depot {
        Depot {
            replan_every_s: cfg.replan_every_s,
            timetable: cfg.timetable_times(),
            clock,
            plugged_in: false,
            received: None,
            plan: None,
            error: None,
            in_flight: None,
            replan_now: false,
            last_request_unix_s: f64::NEG_INFINITY,
            departed: None,
            published: None,
            changed: true,
        }
    }

    /// A reload: the timetable and the replan period (the next poll plans
    /// again).
    pub fn reconfigure(&mut self, cfg: &DepotDaemonConfig) {
        self.replan_every_s = cfg.replan_every_s;
        self.timetable = cfg.timetable_times();
        self.replan_now = true;
    }

    pub fn plugged_in(&self) -> bool {
        self.plugged_in
    }

    /// A plugged-in sample. Plug-in plans at once; unplugging drops the
    /// plan (the table's setpoints resume).
    pub fn on_plugged_in(&mut self, plugged_in: bool) {
        if plugged_in == self.plugged_in {
            return;
        }
        self.plugged_in = plugged_in;
        self.changed = true;
        if plugged_in {
            self.replan_now = true;
            self.departed = None;
        } else {
            self.plan = None;
            self.error = None;
        }
    }

    /// A departure sample at `unix_s`: taken if it is in the future (a new
    /// one plans at once); a bad payload or a past time changes nothing.
    pub fn on_departure_payload(&mut self, unix_s: f64, bytes: &[u8]) -> Result<f64, DepartureError> {
        let dep = parse_departure(bytes)?;
        if dep <= unix_s {
            return Err(DepartureError::Past {
                departure: rfc3339(dep).unwrap_or_else(|| dep.to_string()),
                ago_s: unix_s - dep,
            });
        }
        if self.received != Some(dep) {
            self.received = Some(dep);
            self.replan_now = true;
            self.changed = true;
            // The old plan was for another departure: not held meanwhile.
            if self.plan.is_some_and(|p| p.departure_unix_s != dep) {
                self.plan = None;
            }
            self.error = None;
        }
        Ok(dep)
    }

    /// The next departure after `unix_s`, and where it came from.
    pub fn next_departure(&self, unix_s: f64) -> Option<(f64, DepartureSource)> {
        match self.received.filter(|&d| d > unix_s) {
            Some(d) => Some((d, DepartureSource::Received)),
            None => next_in_timetable(unix_s, &self.timetable, self.clock).map(|d| (d, DepartureSource::Timetable)),
        }
    }

    /// Advance to `unix_s`: a departure reached ends its plan; returns a
    /// plan to ask for, if one is due (the caller answers with
    /// [`Depot::on_plan`] or [`Depot::cannot_plan`]).
    pub fn poll(&mut self, unix_s: f64) -> Option<PlanRequest> {
        if let Some(p) = self.plan.filter(|p| p.departure_unix_s <= unix_s) {
            self.departed = Some(p.departure_unix_s);
            self.plan = None;
            self.changed = true;
        }
        if self.received.is_some_and(|d| d <= unix_s) {
            self.received = None;
        }
        if !self.plugged_in || self.in_flight.is_some() {
            return None;
        }
        let (dep, _) = self.next_departure(unix_s)?;
        let departure_in_min = (dep - unix_s) / 60.0;
        if departure_in_min > MAX_AHEAD_MIN {
            return None;
        }
        if self.state(unix_s) == PreconditionState::Preconditioning && !self.replan_now {
            return None;
        }
        let other_departure = self.plan.is_none_or(|p| p.departure_unix_s != dep) && self.error.is_none();
        let periodic = unix_s >= self.last_request_unix_s + self.replan_every_s;
        if !(self.replan_now || other_departure || periodic) {
            return None;
        }
        self.replan_now = false;
        self.last_request_unix_s = unix_s;
        self.in_flight = Some(dep);
        Some(PlanRequest {
            departure_unix_s: dep,
            departure_in_min,
        })
    }

    /// The planner's answer for the departure it was asked about: kept if
    /// that is still the next departure and the bus still plugged in.
    pub fn on_plan(&mut self, unix_s: f64, departure_unix_s: f64, result: Result<DepotPlan, String>) {
        self.in_flight = None;
        let current = self.next_departure(unix_s).map(|(d, _)| d);
        if !self.plugged_in || current != Some(departure_unix_s) {
            return;
        }
        self.changed = true;
        match result {
            Ok(p) => {
                self.plan = Some(p);
                self.error = None;
                self.departed = None;
            }
            Err(e) => {
                self.plan = None;
                self.error = Some(e);
            }
        }
    }

    /// A plan that could not be asked for (`why`, e.g. no ambient
    /// temperature yet): asked for again in [`RETRY_S`].
    pub fn cannot_plan(&mut self, unix_s: f64, why: String) {
        self.in_flight = None;
        if self.error.as_deref() != Some(why.as_str()) {
            self.changed = true;
        }
        self.plan = None;
        self.error = Some(why);
        self.last_request_unix_s = unix_s - self.replan_every_s + RETRY_S;
    }

    pub fn state(&self, unix_s: f64) -> PreconditionState {
        if !self.plugged_in {
            return PreconditionState::Unplugged;
        }
        match (&self.plan, &self.error) {
            (Some(p), _) if p.start_unix_s() <= unix_s && unix_s < p.departure_unix_s => {
                PreconditionState::Preconditioning
            }
            (Some(_), _) => PreconditionState::Waiting,
            (None, Some(_)) => PreconditionState::Infeasible,
            (None, None) if self.departed.is_some() => PreconditionState::Departed,
            (None, None) => PreconditionState::Waiting,
        }
    }

    pub fn plan(&self) -> Option<&DepotPlan> {
        self.plan.as_ref()
    }

    /// The setpoint the pipeline holds instead of the table's, while
    /// preconditioning.
    pub fn override_at(&self, unix_s: f64) -> Option<PreconditionUsed> {
        let p = self.plan.as_ref()?;
        (self.state(unix_s) == PreconditionState::Preconditioning).then_some(PreconditionUsed {
            state: PreconditionState::Preconditioning,
            setpoint_c: p.setpoint_c,
            heating: p.heating,
            departure_unix_s: p.departure_unix_s,
        })
    }

    /// Whether a plan message is due: something changed (an input, a plan,
    /// the state) since the last [`Depot::message`].
    pub fn message_due(&self, unix_s: f64) -> bool {
        self.changed || self.published != Some(self.state(unix_s))
    }

    /// The plan message at `unix_s` (and the change flag cleared).
    pub fn message(&mut self, unix_s: f64, vehicle: &str, seq: u64) -> PreconditionMessage {
        let state = self.state(unix_s);
        self.published = Some(state);
        self.changed = false;
        let next = self.next_departure(unix_s);
        let p = self.plan.filter(|_| self.plugged_in);
        let departure_unix_s = match (&p, state) {
            (Some(p), _) => Some(p.departure_unix_s),
            (None, PreconditionState::Departed) => self.departed,
            (None, _) => next.map(|(d, _)| d),
        };
        // (A departure that has passed is no longer the next one: its
        // source is not kept, and reported as null.)
        let departure_source = next.filter(|(d, _)| Some(*d) == departure_unix_s).map(|(_, s)| s);
        PreconditionMessage {
            schema: PRECONDITION_SCHEMA.into(),
            vehicle: vehicle.to_owned(),
            seq,
            time_unix_s: unix_s,
            state,
            plugged_in: self.plugged_in,
            departure_unix_s,
            departure: departure_unix_s.and_then(rfc3339),
            departure_source: departure_source.filter(|_| departure_unix_s.is_some()),
            start_unix_s: p.map(|p| p.start_unix_s()),
            start: p.and_then(|p| rfc3339(p.start_unix_s())),
            start_before_departure_min: p.map(|p| p.start_before_departure_min),
            setpoint_c: p.map(|p| p.setpoint_c),
            heating: p.map(|p| p.heating),
            grid_kwh: p.map(|p| p.grid_kwh),
            battery_kwh_saved: p.map(|p| p.battery_kwh_saved),
            pmv_at_departure: p.map(|p| p.pmv_at_departure),
            in_window: p.map(|p| p.in_window),
            t_amb_c: p.map(|p| p.t_amb_c),
            ghi_w_m2: p.map(|p| p.ghi_w_m2),
            service_heat_c: p.map(|p| p.service_heat_c),
            service_cool_c: p.map(|p| p.service_cool_c),
            planned_unix_s: p.map(|p| p.planned_unix_s),
            error: self.error.clone().filter(|_| self.plugged_in),
        }
    }
}

#[cfg(test)]
mod tests;
