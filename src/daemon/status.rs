//! What the daemon's status queryable ([`Template::STATUS`]) answers: the
//! latest setpoint message, the energy counted since start against the
//! configured baseline, the daemon's counters, and each conditioned
//! signal's health (its CAN sources, plausibility rejections, stuck-at
//! state; `daemon::pipeline::health`).

use serde::Serialize;

use crate::daemon::counters::CounterSnapshot;
use crate::daemon::pipeline::health::SignalHealth;
use crate::wire::SetpointMessage;
#[cfg(doc)]
use crate::wire::Template;

/// Energy since start: the optimal setpoints' and the baseline's, over the
/// same intervals (each message's powers held until the next message;
/// intervals where either is unknown are left out of both).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct EnergyTally {
    pub e_optimal_wh: f64,
    pub e_baseline_wh: f64,
    /// Time the two sums cover (s).
    pub covered_s: f64,
}

impl EnergyTally {
    /// Add an interval of `dt_s` at these powers (W), if both are known.
    pub fn add(&mut self, dt_s: f64, p_optimal_w: Option<f64>, p_baseline_w: Option<f64>) {
        if let (Some(o), Some(b)) = (p_optimal_w, p_baseline_w)
            && dt_s > 0.0
            && dt_s.is_finite()
        {
            self.e_optimal_wh += o * dt_s / 3600.0;
            self.e_baseline_wh += b * dt_s / 3600.0;
            self.covered_s += dt_s;
        }
    }

    /// The saving against the baseline (%), if any energy was counted.
    pub fn saving_pct(&self) -> Option<f64> {
        (self.e_baseline_wh > 0.0).then(|| 100.0 * (1.0 - self.e_optimal_wh / self.e_baseline_wh))
    }
}

/// What the status queryable answers.
#[derive(Debug, Clone, Serialize)]
pub struct StatusReply<'a> {
    pub schema: &'static str,
    pub latest: Option<&'a SetpointMessage>,
    pub energy: EnergyTally,
    pub counters: CounterSnapshot,
    /// Each conditioned signal's health, as of the latest message.
    pub signals: &'a [SignalHealth],
    pub uptime_s: f64,
    pub config: String,
}
