//! Logs of the long-running commands (`serve`): `tracing` to stderr, with
//! colour only when stderr is a terminal (never into a file, a pipe or
//! journald; `NO_COLOR` turns it off too), no timestamps under journald
//! (which adds its own), `RUST_LOG` for the level (default `info`), and a
//! rate limit per call site.
//!
//! The rate limit: each place in the code that logs (a call site, ours or
//! Zenoh's) may log [`BURST`] events per [`INTERVAL`]; further ones are
//! counted, not written, and [`flush_suppressed`] (called by the daemon
//! every interval) writes one line per call site with the count it held
//! back. Written here rather than with `tracing-throttle`, which keys its
//! limit on the message text and field values: a warning that embeds a
//! changing value (Zenoh's own accept errors carry the peer address, which
//! the daemon cannot change) would never be limited at all.

use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use tracing::callsite::Identifier;
use tracing::{Metadata, Subscriber};
use tracing_subscriber::Layer;
use tracing_subscriber::layer::{Context, Filter, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;

/// Events one call site may log per [`INTERVAL`].
pub const BURST: u32 = 5;
/// The rate limit's interval.
pub const INTERVAL: Duration = Duration::from_secs(10);
/// The target of the summary lines (never limited).
const SUMMARY_TARGET: &str = "hvac_setpoint::log";

struct Slot {
    window_start: Instant,
    passed: u32,
    suppressed: u64,
    meta: &'static Metadata<'static>,
}

#[derive(Default)]
struct State {
    slots: HashMap<Identifier, Slot>,
}

fn state() -> &'static Mutex<State> {
    static STATE: OnceLock<Mutex<State>> = OnceLock::new();
    STATE.get_or_init(Mutex::default)
}

/// The per-call-site limit as a `tracing_subscriber` filter.
pub struct RateLimit;

impl RateLimit {
    /// Whether an event of `meta` at `now` may be written (and count it).
    fn admit(meta: &'static Metadata<'static>, now: Instant) -> bool {
        if meta.target() == SUMMARY_TARGET {
            return true;
        }
        let mut st = state().lock().unwrap_or_else(|p| p.into_inner());
        let slot = st.slots.entry(meta.callsite()).or_insert(Slot {
            window_start: now,
            passed: 0,
            suppressed: 0,
            meta,
        });
        if now.duration_since(slot.window_start) >= INTERVAL && slot.suppressed == 0 {
            slot.window_start = now;
            slot.passed = 0;
        }
        if slot.passed < BURST {
            slot.passed += 1;
            true
        } else {
            slot.suppressed += 1;
            false
        }
    }
}

impl<S: Subscriber> Filter<S> for RateLimit {
    fn enabled(&self, _meta: &Metadata<'_>, _cx: &Context<'_, S>) -> bool {
        true
    }

    fn event_enabled(&self, event: &tracing::Event<'_>, _cx: &Context<'_, S>) -> bool {
        Self::admit(event.metadata(), Instant::now())
    }
}

/// Write one line for each call site whose interval is over and that held
/// events back, and start its next interval. Returns the number held back.
pub fn flush_suppressed() -> u64 {
    flush_suppressed_at(Instant::now())
}

fn flush_suppressed_at(now: Instant) -> u64 {
    let mut due = Vec::new();
    {
        let mut st = state().lock().unwrap_or_else(|p| p.into_inner());
        for slot in st.slots.values_mut() {
            if slot.suppressed > 0 && now.duration_since(slot.window_start) >= INTERVAL {
                due.push((slot.meta, slot.suppressed, now.duration_since(slot.window_start)));
                slot.suppressed = 0;
                slot.passed = 0;
                slot.window_start = now;
            }
        }
    }
    let mut total = 0;
    for (meta, n, over) in due {
        total += n;
        tracing::warn!(
            target: SUMMARY_TARGET,
            suppressed = n,
            over_s = over.as_secs(),
            from = meta.target(),
            at = format!("{}:{}", meta.file().unwrap_or("?"), meta.line().unwrap_or(0)),
            "{n} more {} messages like {:?} held back (at most {BURST} per {} s per place in the code)",
            meta.level(),
            meta.name(),
            INTERVAL.as_secs()
        );
    }
    total
}

/// Whether to colour the logs: only on a terminal, and not with NO_COLOR.
pub fn use_colour() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
}

/// Install the logger (once; later calls do nothing).
pub fn init() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let fmt = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(use_colour());
    let journald = std::env::var_os("JOURNAL_STREAM").is_some();
    let fmt = if journald {
        fmt.without_time().boxed()
    } else {
        fmt.boxed()
    };
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(fmt.with_filter(RateLimit))
        .try_init();
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testing::Captured as Buf;

    #[test]
    fn each_call_site_gets_its_burst_per_interval_then_one_summary() {
        let buf = Buf::default();
        let w = buf.clone();
        let subscriber = tracing_subscriber::registry().with(
            tracing_subscriber::fmt::layer()
                .with_writer(move || w.clone())
                .with_ansi(false)
                .with_filter(RateLimit),
        );
        tracing::subscriber::with_default(subscriber, || {
            for i in 0..100 {
                tracing::warn!(line = i, "first place");
            }
            for i in 0..3 {
                tracing::warn!(line = i, "second place");
            }
            // Not due yet: nothing written.
            assert_eq!(flush_suppressed(), 0);
            // An interval later: one summary for the first place.
            assert_eq!(flush_suppressed_at(Instant::now() + INTERVAL), 95);
        });
        let text = String::from_utf8(buf.0.lock().unwrap().clone()).unwrap();
        assert_eq!(text.matches("first place").count(), BURST as usize, "{text}");
        assert_eq!(text.matches("second place").count(), 3, "{text}");
        assert_eq!(text.matches("95 more WARN messages").count(), 1, "{text}");
        assert!(!text.contains('\x1b'), "no colour codes into a buffer: {text:?}");
    }
}
