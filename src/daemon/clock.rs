//! The daemon's clocks: seconds on a monotonic clock since the daemon
//! started (what the pipeline's filters, staleness and publish period run
//! on; `replay` uses a log's own clock instead), and Unix time for the
//! timestamps of published messages.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Monotonic seconds since a start instant.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    t0: Instant,
}

impl Clock {
    pub fn start() -> Clock {
        Clock { t0: Instant::now() }
    }

    /// Seconds since the start.
    pub fn now_s(&self) -> f64 {
        self.t0.elapsed().as_secs_f64()
    }

    /// The instant `t_s` seconds after the start (for timers).
    pub fn instant_at(&self, t_s: f64) -> Instant {
        self.t0 + Duration::from_secs_f64(t_s.max(0.0))
    }
}

/// Unix time in seconds (0 if the system clock is before 1970).
pub fn unix_now_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}
