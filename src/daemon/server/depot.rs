//! Depot preconditioning wired into [`Daemon`]: the depot's Zenoh samples
//! (departure, plugged in) and a CAN plugged-in signal into the state
//! machine of `daemon::depot`, the plans it asks for made on a blocking
//! thread (a plan takes up to about 0.6 s of CPU, and the publish deadline
//! must not wait for it), the plan published on the precondition key,
//! and the plan's setpoint handed to the pipeline while it is held.

use tracing::{info, warn};

use super::Daemon;
use crate::daemon::clock::unix_now_s;
use crate::daemon::counters::Counters;
use crate::daemon::depot::{DepartureError, DepotPlan, parse_plugged_in};
use crate::daemon::event::{Event, InputId, Reading};
use crate::daemon::io::zenoh_io::{DepotKey, DepotSample};

/// A plan being made: its departure, and the thread making it.
pub(super) type Planning = (f64, tokio::task::JoinHandle<Result<DepotPlan, String>>);

impl Daemon {
    /// A sample on a depot key.
    pub async fn on_depot_sample(&mut self, s: DepotSample) {
        let now = unix_now_s();
        let Some(depot) = &mut self.depot else { return };
        match s.key {
            DepotKey::PluggedIn => match parse_plugged_in(&s.payload) {
                Some(p) => {
                    if p != depot.plugged_in() {
                        info!(plugged_in = p, "depot: plugged in changed");
                    }
                    depot.on_plugged_in(p);
                }
                None => {
                    Counters::inc(&self.counters.depot_bad_payload);
                    warn!(
                        key = s.key.config_name(),
                        payload = %String::from_utf8_lossy(&s.payload),
                        "depot: plugged-in payload is no JSON true/false: not used (depot_bad_payload)"
                    );
                }
            },
            DepotKey::Departure => match depot.on_departure_payload(now, &s.payload) {
                Ok(dep) => info!(departure_unix_s = dep, "depot: departure"),
                Err(e @ DepartureError::Past { .. }) => {
                    Counters::inc(&self.counters.depot_past_departures);
                    warn!(key = s.key.config_name(), error = %e, "depot: departure ignored (depot_past_departures)");
                }
                Err(e) => {
                    Counters::inc(&self.counters.depot_bad_payload);
                    warn!(key = s.key.config_name(), error = %e, "depot: departure not used (depot_bad_payload)");
                }
            },
        }
        self.depot_step().await;
    }

    /// The CAN plugged-in signal of an arrival, if it has one.
    pub(super) fn depot_readings(&mut self, ev: &Event) {
        let Some(depot) = &mut self.depot else { return };
        for &(input, reading) in ev.readings() {
            if let (InputId::PluggedIn, Reading::Value(v)) = (input, reading) {
                let p = self.loaded.cfg.depot.plugged_in.values.contains(&v);
                if p != depot.plugged_in() {
                    info!(plugged_in = p, raw = v, "depot: plugged in changed (CAN)");
                }
                depot.on_plugged_in(p);
            }
        }
    }

    /// The depot at this moment: a plan asked for if one is due, the
    /// plan's setpoint to the pipeline (or none), the plan message if
    /// something changed.
    pub(super) async fn depot_step(&mut self) {
        let now = unix_now_s();
        let Some(depot) = &mut self.depot else { return };
        // Plugged in at the depot is out of service: no stuck-at flags.
        self.pipeline.set_in_service(!depot.plugged_in());
        if let Some(req) = depot.poll(now) {
            let ambient = self.pipeline.latest().map(|m| m.inputs.t_amb_c).filter(|a| !a.stale);
            match (ambient.and_then(|a| a.value), &self.loaded.depot) {
                (Some(t_amb_c), Some(assets)) => {
                    let ghi = self
                        .pipeline
                        .latest()
                        .and_then(|m| m.inputs.ghi_w_m2.value)
                        .filter(|g| g.is_finite() && *g >= 0.0)
                        .unwrap_or(0.0);
                    let (assets, table) = (assets.clone(), self.loaded.table.clone());
                    let window = table.window_index(&self.loaded.cfg.window).unwrap_or(0);
                    let job = tokio::task::spawn_blocking(move || assets.plan(&table, window, req, t_amb_c, ghi, now));
                    self.planning = Some((req.departure_unix_s, job));
                }
                _ => depot.cannot_plan(
                    now,
                    "no ambient temperature yet (inputs.ambient stale or never received): planned when it comes".into(),
                ),
            }
        }
        self.pipeline.set_precondition(depot.override_at(now));
        if depot.message_due(now) {
            self.depot_seq += 1;
            let msg = depot.message(now, &self.loaded.cfg.vehicle, self.depot_seq);
            info!(state = %msg.state, setpoint_c = ?msg.setpoint_c, start = ?msg.start, departure = ?msg.departure, "depot plan");
            if let Some(p) = &self.depot_publisher {
                let body = serde_json::to_string(&msg).unwrap_or_default();
                match p.put(body).timestamp(self.session.new_timestamp()).await {
                    Ok(()) => Counters::inc(&self.counters.depot_publishes),
                    Err(e) => {
                        Counters::inc(&self.counters.publish_errors);
                        warn!(error = %e, "depot plan: publish failed (publish_errors)");
                    }
                }
            }
        }
    }

    /// A plan is back (or its thread failed).
    pub async fn on_plan_done(
        &mut self,
        departure_unix_s: f64,
        result: Result<Result<DepotPlan, String>, tokio::task::JoinError>,
    ) {
        let now = unix_now_s();
        let result = result.unwrap_or_else(|e| Err(format!("the planner's thread failed: {e}")));
        match &result {
            Ok(p) => {
                Counters::inc(&self.counters.depot_plans);
                info!(
                    start_before_departure_min = p.start_before_departure_min,
                    setpoint_c = p.setpoint_c,
                    heating = p.heating,
                    in_window = p.in_window,
                    took_s = now - p.planned_unix_s,
                    "depot: planned"
                );
            }
            Err(e) => {
                Counters::inc(&self.counters.depot_plan_errors);
                warn!(error = %e, "depot: no plan, the table's setpoints stay (depot_plan_errors)");
            }
        }
        if let Some(depot) = &mut self.depot {
            depot.on_plan(now, departure_unix_s, result);
        }
        self.depot_step().await;
    }
}
