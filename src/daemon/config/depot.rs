//! The daemon's `[depot]` section (issue 23): depot preconditioning while
//! the bus is plugged in. Which signal says it is plugged in (a Zenoh key,
//! or a CAN signal of the integrator's DBC: J1939 has no charging-state
//! signal every maker sends the same way), where the departure comes from
//! (a Zenoh key, or a fixed timetable on the local clock), the planner's
//! settings (`depot_file`, `bus_file`) and how often to plan again. Every
//! key has a serde default equal to the shipped value, so a `daemon.toml`
//! without the section loads (with preconditioning off). Part of `config`,
//! which re-exports these types; the behaviour is `daemon::depot`.

use std::path::PathBuf;

use chrono::NaiveTime;
use serde::Deserialize;

use crate::daemon::config::inputs::Source;
use crate::wire::Template;

/// `[depot.plugged_in]`: where "plugged in" comes from.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PluggedInConfig {
    /// "zenoh" (JSON `true`/`false` on `key`) or "can" (`signal` of
    /// `message` of the DBC, plugged in when its value is one of `values`).
    pub source: Source,
    pub key: String,
    pub message: String,
    pub signal: String,
    pub values: Vec<f64>,
}

impl Default for PluggedInConfig {
    fn default() -> Self {
        PluggedInConfig {
            source: Source::Zenoh,
            key: Template::PLUGGED_IN.as_str().into(),
            message: String::new(),
            signal: String::new(),
            values: vec![1.0],
        }
    }
}

/// `[depot]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepotDaemonConfig {
    pub enabled: bool,
    /// The planner's settings (config/depot.toml), relative to daemon.toml.
    pub depot_file: PathBuf,
    /// The bus file of the dynamic model (needs its `[dynamic]` section),
    /// relative to daemon.toml.
    pub bus_file: PathBuf,
    /// The departure, an RFC 3339 time as a JSON string.
    pub departure_key: String,
    /// Departures on the local clock ("05:10"), used while no departure
    /// was received.
    pub timetable: Vec<String>,
    /// Plan again this often while plugged in (s); at once on a new
    /// departure or on plug-in.
    pub replan_every_s: f64,
    pub plugged_in: PluggedInConfig,
}

impl Default for DepotDaemonConfig {
    /// The shipped values (off: see config/daemon.toml).
    fn default() -> Self {
        DepotDaemonConfig {
            enabled: false,
            depot_file: "depot.toml".into(),
            bus_file: "bus.toml".into(),
            departure_key: Template::DEPARTURE.as_str().into(),
            timetable: Vec::new(),
            replan_every_s: 300.0,
            plugged_in: PluggedInConfig::default(),
        }
    }
}

impl DepotDaemonConfig {
    /// The timetable's times (checked at load, so none is left out here).
    pub fn timetable_times(&self) -> Vec<NaiveTime> {
        self.timetable.iter().filter_map(|t| parse_hhmm(t).ok()).collect()
    }
}

/// "HH:MM" on the 24-hour clock.
pub fn parse_hhmm(text: &str) -> Result<NaiveTime, String> {
    NaiveTime::parse_from_str(text, "%H:%M").map_err(|e| format!("{text:?}: {e}; write HH:MM, e.g. \"05:10\""))
}

/// The checks of `[depot]` (an error message naming the key; the caller
/// adds the file).
pub(crate) fn validate(d: &DepotDaemonConfig) -> Result<(), String> {
    if !d.replan_every_s.is_finite() || d.replan_every_s < 1.0 {
        return Err(format!(
            "depot.replan_every_s = {} must be at least 1 (s)",
            d.replan_every_s
        ));
    }
    for t in &d.timetable {
        parse_hhmm(t).map_err(|e| format!("depot.timetable: {e}"))?;
    }
    if d.departure_key.is_empty() || d.departure_key.contains(['*', '$', '?', '#']) {
        return Err(format!(
            "depot.departure_key = {:?}: give one key without wildcards, e.g. {:?}",
            d.departure_key,
            Template::DEPARTURE.as_str()
        ));
    }
    let p = &d.plugged_in;
    match p.source {
        Source::Zenoh if p.key.is_empty() || p.key.contains(['*', '$', '?', '#']) => {
            return Err(format!(
                "depot.plugged_in.key = {:?}: give one key without wildcards, e.g. {:?}",
                p.key,
                Template::PLUGGED_IN.as_str()
            ));
        }
        Source::Can if d.enabled && (p.message.is_empty() || p.signal.is_empty()) => {
            return Err(
                "depot.plugged_in.source = \"can\" needs `message` and `signal`: the charging-state signal of your DBC \
                 (J1939 has none every maker sends alike)"
                    .into(),
            );
        }
        _ => {}
    }
    if p.source == Source::Can && (p.values.is_empty() || p.values.iter().any(|v| !v.is_finite())) {
        return Err("depot.plugged_in.values: give the signal's raw value(s) that mean plugged in, e.g. [1]".into());
    }
    Ok(())
}

/// Adds to `check` the keys of `[depot]` a reload cannot apply (the Zenoh
/// subscriptions, and whether there is a depot at all).
pub(crate) fn restart_only_changes(a: &DepotDaemonConfig, b: &DepotDaemonConfig, check: &mut impl FnMut(String, bool)) {
    check("depot.enabled".into(), a.enabled != b.enabled);
    check("depot.departure_key".into(), a.departure_key != b.departure_key);
    check(
        "depot.plugged_in.source".into(),
        a.plugged_in.source != b.plugged_in.source,
    );
    check("depot.plugged_in.key".into(), a.plugged_in.key != b.plugged_in.key);
}
