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
    signals_not_available: "Decoded signals that carried J1939 'error' or 'not available'.",
    samples_accepted: "Input samples accepted by conditioning.",
    samples_clamped: "Input samples accepted after clamping to their range.",
    samples_rejected: "Input samples rejected as implausible (NaN, inf, jumps).",
    zenoh_samples: "Zenoh input samples received.",
    zenoh_bad_payload: "Zenoh input samples whose payload was not a number.",
    stale_events: "Times an input went stale.",
    publishes: "Setpoints published.",
    can_kernel_drops: "CAN frames the kernel dropped before the daemon read them (its socket's receive queue was full); not in `frames`.",
    can_reconnects: "Times the CAN socket was (re)opened, or its interface came back up after going down.",
    reloads_ok: "SIGHUP reloads that took effect.",
    reloads_failed: "SIGHUP reloads refused (the old configuration kept serving).",
}

impl Counters {
    pub fn add(counter: &AtomicU64, n: u64) {
        counter.fetch_add(n, Relaxed);
    }

    pub fn inc(counter: &AtomicU64) {
        counter.fetch_add(1, Relaxed);
    }
}
