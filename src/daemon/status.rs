//! What the daemon's status queryable ([`Template::STATUS`]) answers: the
//! latest setpoint message, the energy counted since start against the
//! configured baseline, the daemon's counters, and each conditioned
//! signal's health (its CAN sources, plausibility rejections, stuck-at
//! state; `daemon::pipeline::health`).

use serde::Serialize;

use crate::daemon::commanders::CommanderSeen;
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

/// The daemon as a J1939 node (`daemon::io::j1939_node`), as the status
/// lists it.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct J1939Status {
    /// The NAME, 16 hex digits.
    pub name: String,
    /// The address the daemon holds now (None: none).
    pub address: Option<u8>,
    pub preferred_address: u8,
    /// "unclaimed" (nothing sent on CAN yet, so nothing claimed),
    /// "claiming" (the 250 ms after Address Claimed), "claimed", "lost" (the
    /// address lost to a lower NAME, another being claimed), "cannot_claim"
    /// (no address: nothing is sent on CAN).
    pub claim: &'static str,
    /// Why the daemon does not hold its preferred address (None: it does).
    pub reason: Option<String>,
    /// "yield" or "warn".
    pub cm1_policy: &'static str,
    /// Under "yield": the commander the daemon's CM1 is held back for.
    pub cm1_yielding_to: Option<u8>,
    /// Frames from the daemon's address by another node, and the last.
    pub address_conflicts: u64,
    pub last_conflict: Option<String>,
}

impl J1939Status {
    /// The reason that makes the status degraded (no address: nothing on
    /// CAN).
    pub fn degraded_reason(&self) -> Option<String> {
        (self.claim == "cannot_claim").then(|| {
            format!(
                "J1939: no source address ({}): not transmitting on CAN",
                self.reason.as_deref().unwrap_or("cannot claim")
            )
        })
    }
}

/// The J1939 node's status and the other commanders, shared by the node's
/// task, the daemon's loop and the status queryable.
#[derive(Debug, Clone, Default)]
pub struct NodeShared {
    pub j1939: J1939Status,
    pub commanders_seen: Vec<CommanderSeen>,
}

pub type SharedNode = std::sync::Arc<std::sync::Mutex<NodeShared>>;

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
    /// The daemon as a J1939 node: its address and claim.
    pub j1939: J1939Status,
    /// Other nodes that sent CM1 or HVAC_SETPOINT, by source address.
    pub commanders_seen: Vec<CommanderSeen>,
}
