//! The daemon's counters: every CAN frame lands in exactly one frame
//! bucket, every input sample in one sample bucket. Shared between the CAN
//! reader, the Zenoh callbacks and the pipeline (atomics, no locks), and
//! answered by the status queryable.

use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

use serde::Serialize;

macro_rules! counters {
    ($($name:ident: $doc:literal),* $(,)?) => {
        /// Live counters (atomics).
        #[derive(Debug, Default)]
        pub struct Counters { $(#[doc = $doc] pub $name: AtomicU64,)* }

        /// A copy of the counters at one moment.
        #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
        pub struct CounterSnapshot { $(#[doc = $doc] pub $name: u64,)* }

        impl Counters {
            pub fn snapshot(&self) -> CounterSnapshot {
                CounterSnapshot { $($name: self.$name.load(Relaxed),)* }
            }
        }
    };
}

counters! {
    frames: "CAN frames received (the sum of the six frame buckets below).",
    frames_decoded: "Frames of a known message, decoded.",
    frames_unknown_id: "Frames whose id/PGN is in no DBC message.",
    frames_bad_dlc: "Frames of a known message too short for its signals.",
    frames_error: "CAN error frames.",
    frames_remote: "Remote (RTR) frames.",
    frames_unsupported: "Frames the decoder does not handle (e.g. CAN FD).",
    stdin_lines_malformed: "Lines on standard input (interface \"-\") that are no candump frame (too long, not UTF-8, bad syntax): skipped, not in `frames`.",
    signals_not_available: "Decoded signals that carried J1939 'error' or 'not available'.",
    samples_accepted: "Input samples accepted by conditioning.",
    samples_clamped: "Input samples accepted after clamping to their range.",
    samples_rejected: "Input samples rejected as implausible (NaN, inf, a jump faster than max_step_per_s, outside the plausibility band).",
    samples_implausible: "Input and feedback samples outside their plausibility band (`plausible`), also in samples_rejected.",
    signals_stuck: "Times a signal's value stayed unchanged to the bit for longer than its stuck_after_s while the bus was in service.",
    readings_other_source: "CAN readings not used because another source address is the signal's (its preferred_source_address, or the first to send a valid value).",
    zenoh_samples: "Zenoh input samples received.",
    zenoh_bad_payload: "Zenoh input samples whose payload was not a number.",
    zenoh_queue_full: "Zenoh input samples dropped because the pipeline's queue was full (a flood).",
    stale_events: "Times an input went stale.",
    passenger_counts_on_board: "Passenger counts of the absolute number on board (PGN 64960 type 0, or the Zenoh passengers input): the occupancy re-anchored.",
    passenger_counts_boarding: "Passenger counts of boardings (PGN 64960 type 1, or a Zenoh door's in counter), integrated.",
    passenger_counts_exiting: "Passenger counts of exitings (PGN 64960 type 2, or a Zenoh door's out counter), integrated.",
    passenger_counts_unknown_type: "PGN 64960 frames whose Type of Passenger Count (SPN 3043) is none of 0 on board, 1 boarding, 2 exiting (another type, error or not available): the count is not used.",
    passenger_door_counter_resets: "Zenoh door counters (passenger_count.door_counts = \"totals\") whose running total went down: taken as a counter restarted, counted from 0 again.",
    publishes: "Setpoints published.",
    publish_errors: "Setpoints Zenoh refused to publish.",
    can_kernel_drops: "CAN frames the kernel dropped before the daemon read them (its socket's receive queue was full); not in `frames`.",
    can_reconnects: "Times the CAN socket was (re)opened, or its interface came back up after going down.",
    can_out_frames: "Frames the daemon sent on CAN: setpoint frames (output.can_message) and CM1 commands (output.cm1).",
    can_out_cm1_frames: "CM1 cab temperature commands sent on CAN (output.cm1), also in can_out_frames.",
    can_out_dropped: "Frames not sent on CAN (setpoint or CM1): the writer's queue was full, or the write failed.",
    can_out_open_errors: "Times the CAN writer could not open its interface.",
    can_out_not_claimed: "Frames not sent on CAN (setpoint or CM1) because the daemon held no J1939 address: it could not claim one (j1939.claim = cannot_claim).",
    can_out_cm1_yielded: "CM1 commands not sent because another commander sent CM1 or HVAC_SETPOINT within j1939.cm1_yield_s (j1939.cm1_policy = \"yield\").",
    j1939_claims_sent: "J1939 Address Claimed frames the daemon sent (claims, answers to requests, defences of its address, Cannot Claim).",
    j1939_requests_answered: "J1939 requests (PGN 59904) the daemon answered: for Address Claimed (60928) with its claim or Cannot Claim, for a PGN it sends (CM1, its setpoint frame) with its latest frame of it.",
    j1939_nacks_sent: "J1939 NACKs (Acknowledgement, PGN 59392, control 1) the daemon sent: answers to requests addressed to it for a PGN it does not send (J1939-21).",
    j1939_addresses_lost: "Times the daemon gave up its J1939 address to a node with a lower NAME.",
    j1939_malformed: "J1939 Address Claimed or Request frames with a wrong length: ignored.",
    j1939_address_conflicts: "Frames from the daemon's own J1939 address sent by another node (an address conflict).",
    commander_frames: "CM1 or HVAC_SETPOINT frames from other nodes (the other commanders, by source in the status's commanders_seen).",
    reloads_ok: "SIGHUP reloads that took effect.",
    reloads_failed: "SIGHUP reloads refused (the old configuration kept serving).",
    task_restarts: "Daemon tasks (CAN reader or writer, status queryable, stdin reader) that ended unexpectedly and were restarted.",
    guard_accepted: "TCP connections the TLS guard accepted.",
    guard_passed: "Connections the guard passed on to Zenoh's TLS listener (a ClientHello arrived in time).",
    guard_hello_timeouts: "Connections closed for sending no ClientHello within zenoh.guard.hello_timeout_ms.",
    guard_not_tls: "Connections closed because their first bytes were no TLS handshake.",
    guard_evicted: "Pending connections closed to make room for a newer one (zenoh.guard.max_pending).",
    guard_refused: "Connections closed at once: zenoh.guard.max_connections were open.",
    guard_accept_errors: "Failed accepts (e.g. out of file descriptors), each answered by closing one waiting connection.",
    depot_bad_payload: "Depot samples (departure, plugged in) that were no RFC 3339 time / no JSON bool: logged, not used.",
    depot_past_departures: "Departures received that were already in the past: logged, ignored.",
    depot_plans: "Depot preconditioning plans computed.",
    depot_plan_errors: "Depot plans the planner could not make (state infeasible, the table's setpoints kept).",
    depot_publishes: "Plan messages published on the precondition key.",
}

impl CounterSnapshot {
    /// The daemon's stop line: every counter a field of its own, like every
    /// other log line, in two events (an event takes at most 32 fields):
    /// what came in, then what went out and what the daemon did.
    pub fn log_stopped(&self) {
        tracing::info!(
            frames = self.frames,
            frames_decoded = self.frames_decoded,
            frames_unknown_id = self.frames_unknown_id,
            frames_bad_dlc = self.frames_bad_dlc,
            frames_error = self.frames_error,
            frames_remote = self.frames_remote,
            frames_unsupported = self.frames_unsupported,
            stdin_lines_malformed = self.stdin_lines_malformed,
            signals_not_available = self.signals_not_available,
            samples_accepted = self.samples_accepted,
            samples_clamped = self.samples_clamped,
            samples_rejected = self.samples_rejected,
            samples_implausible = self.samples_implausible,
            signals_stuck = self.signals_stuck,
            readings_other_source = self.readings_other_source,
            zenoh_samples = self.zenoh_samples,
            zenoh_bad_payload = self.zenoh_bad_payload,
            zenoh_queue_full = self.zenoh_queue_full,
            stale_events = self.stale_events,
            passenger_counts_on_board = self.passenger_counts_on_board,
            passenger_counts_boarding = self.passenger_counts_boarding,
            passenger_counts_exiting = self.passenger_counts_exiting,
            passenger_counts_unknown_type = self.passenger_counts_unknown_type,
            passenger_door_counter_resets = self.passenger_door_counter_resets,
            "stopped: inputs"
        );
        tracing::info!(
            publishes = self.publishes,
            publish_errors = self.publish_errors,
            can_kernel_drops = self.can_kernel_drops,
            can_reconnects = self.can_reconnects,
            can_out_frames = self.can_out_frames,
            can_out_cm1_frames = self.can_out_cm1_frames,
            can_out_dropped = self.can_out_dropped,
            can_out_open_errors = self.can_out_open_errors,
            can_out_not_claimed = self.can_out_not_claimed,
            can_out_cm1_yielded = self.can_out_cm1_yielded,
            j1939_claims_sent = self.j1939_claims_sent,
            j1939_requests_answered = self.j1939_requests_answered,
            j1939_nacks_sent = self.j1939_nacks_sent,
            j1939_addresses_lost = self.j1939_addresses_lost,
            j1939_malformed = self.j1939_malformed,
            j1939_address_conflicts = self.j1939_address_conflicts,
            commander_frames = self.commander_frames,
            reloads_ok = self.reloads_ok,
            reloads_failed = self.reloads_failed,
            task_restarts = self.task_restarts,
            guard_accepted = self.guard_accepted,
            guard_passed = self.guard_passed,
            guard_hello_timeouts = self.guard_hello_timeouts,
            guard_not_tls = self.guard_not_tls,
            guard_evicted = self.guard_evicted,
            guard_refused = self.guard_refused,
            guard_accept_errors = self.guard_accept_errors,
            depot_bad_payload = self.depot_bad_payload,
            depot_past_departures = self.depot_past_departures,
            depot_plans = self.depot_plans,
            depot_plan_errors = self.depot_plan_errors,
            depot_publishes = self.depot_publishes,
            "stopped: outputs"
        );
    }
}

impl Counters {
    pub fn add(counter: &AtomicU64, n: u64) {
        counter.fetch_add(n, Relaxed);
    }

    pub fn inc(counter: &AtomicU64) {
        counter.fetch_add(1, Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Captured;

    #[test]
    fn the_stop_line_logs_every_counter_as_a_field() {
        let c = Counters::default();
        Counters::add(&c.frames, 7);
        Counters::add(&c.guard_accept_errors, 3);
        let snap = c.snapshot();
        let out = Captured::default();
        let w = out.clone();
        let sub = tracing_subscriber::fmt()
            .with_writer(move || w.clone())
            .with_ansi(false)
            .finish();
        tracing::subscriber::with_default(sub, || snap.log_stopped());
        let text = out.text();
        assert!(!text.contains("CounterSnapshot"), "a debug dump: {text}");
        let serde_json::Value::Object(fields) = serde_json::to_value(snap).unwrap() else {
            panic!()
        };
        assert!(fields.len() > 30);
        for (name, v) in fields {
            assert!(text.contains(&format!(" {name}={v}")), "{name} is not a field: {text}");
        }
    }
}
