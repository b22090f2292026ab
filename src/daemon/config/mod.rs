//! The daemon's configuration file (`config/daemon.toml`): inputs and
//! their conditioning, the table and window served, the outputs and the
//! fallback. Strict parsing; every error names the file and the key.
//! Its `[inputs.*]` sections are [`inputs`], the sections of the bus's
//! standard interfaces (CM1, passenger counting, cabin feedback)
//! [`interfaces`], depot preconditioning [`depot`].

pub mod depot;
pub mod inputs;
pub mod interfaces;
pub mod j1939;

use std::path::{Path, PathBuf};

use serde::Deserialize;
use thiserror::Error;

use crate::wire::{self, Template};

pub use depot::{DepotDaemonConfig, PluggedInConfig};
pub use inputs::{InputSpec, Inputs, SignalHealthSpec, Source};
pub use interfaces::{
    Cm1Config, DoorCounts, FeedbackConfig, FeedbackSpec, HumidityCorrectionConfig, PassengerCountConfig,
};
pub use j1939::{Cm1Policy, J1939Config, NameConfig};

#[derive(Debug, Error)]
pub enum DaemonConfigError {
    #[error("cannot read {path}: {source}; pass an existing file with --config")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanConfig {
    pub enabled: bool,
    pub interface: String,
    pub reconnect_interval_ms: u64,
    /// The socket's receive queue, bytes (0: the kernel's default).
    #[serde(default)]
    pub receive_buffer_bytes: u64,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZenohConfig {
    pub mode: String,
    pub listen: Vec<String>,
    pub connect: Vec<String>,
    pub multicast_scouting: bool,
    #[serde(default)]
    pub config_file: Option<PathBuf>,
    /// Zenoh's `transport/unicast/accept_timeout` (ms): an incoming peer
    /// must finish the Zenoh handshake within this.
    #[serde(default = "defaults::accept_timeout_ms")]
    pub accept_timeout_ms: u64,
    /// Zenoh's `transport/unicast/accept_pending`: incoming handshakes at
    /// once; more are closed at once.
    #[serde(default = "defaults::accept_pending")]
    pub accept_pending: u64,
    /// Zenoh's `transport/unicast/max_sessions`.
    #[serde(default = "defaults::max_sessions")]
    pub max_sessions: u64,
    /// Zenoh's `transport/unicast/max_links` (per session).
    #[serde(default = "defaults::max_links")]
    pub max_links: u64,
    /// Setpoint messages the advanced publisher keeps for subscribers that
    /// join late or reconnect after a drop (history and recovery).
    #[serde(default = "defaults::cache_max_samples")]
    pub cache_max_samples: u64,
    /// Period of the advanced publisher's heartbeat (ms): the last sequence
    /// number, so that a subscriber notices a lost last message.
    #[serde(default = "defaults::heartbeat_ms")]
    pub heartbeat_ms: u64,
    #[serde(default)]
    pub guard: GuardConfig,
}

/// The daemon's own guard in front of Zenoh's TLS listeners (see
/// `daemon::io::guard`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuardConfig {
    pub enabled: bool,
    /// A connection must send its TLS ClientHello within this (ms).
    pub hello_timeout_ms: u64,
    /// Connections accepted that have not sent their ClientHello yet; a
    /// new one beyond this closes the oldest.
    pub max_pending: u64,
    /// Connections passed on to Zenoh at once; more are refused.
    pub max_connections: u64,
}

impl Default for GuardConfig {
    fn default() -> Self {
        GuardConfig {
            enabled: true,
            hello_timeout_ms: 1000,
            max_pending: 32,
            max_connections: 64,
        }
    }
}

/// Defaults of the keys added after the first release, so that an older
/// `daemon.toml` still loads (the shipped file sets them all).
mod defaults {
    use crate::wire::Template;

    pub fn setpoint_key() -> String {
        Template::SETPOINT.as_str().into()
    }
    pub fn status_key() -> String {
        Template::STATUS.as_str().into()
    }
    pub fn liveliness_key() -> String {
        Template::ALIVE.as_str().into()
    }
    pub fn accept_timeout_ms() -> u64 {
        2000
    }
    pub fn accept_pending() -> u64 {
        16
    }
    pub fn max_sessions() -> u64 {
        32
    }
    pub fn max_links() -> u64 {
        1
    }
    pub fn cache_max_samples() -> u64 {
        600
    }
    pub fn heartbeat_ms() -> u64 {
        1000
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// The wire contract's keys ([`Template::DAEMON_OUTPUTS`]): optional,
    /// and refused at load if they are anything else.
    #[serde(default = "defaults::setpoint_key")]
    pub key: String,
    #[serde(default = "defaults::status_key")]
    pub status_key: String,
    #[serde(default = "defaults::liveliness_key")]
    pub liveliness_key: String,
    pub period_ms: u64,
    pub on_change_k: f64,
    pub rate_limit_k_per_min: f64,
    /// DBC message to send the setpoint as on CAN ("" for none).
    pub can_message: String,
    /// The J1939 CM1 cab temperature command (`daemon::pipeline::cab_command`).
    #[serde(default)]
    pub cm1: Cm1Config,
}

impl OutputConfig {
    /// The configured keys, each with its dotted name and the contract's
    /// template it must equal, in [`Template::DAEMON_OUTPUTS`] order.
    pub fn contract_keys(&self) -> [(&'static str, &str, Template); 3] {
        let [(k, tk), (s, ts), (l, tl)] = Template::DAEMON_OUTPUTS;
        [
            (k, self.key.as_str(), tk),
            (s, self.status_key.as_str(), ts),
            (l, self.liveliness_key.as_str(), tl),
        ]
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FallbackConfig {
    pub grace_s: f64,
    /// [t_amb_c, heating_setpoint_c, cooling_setpoint_c] rows.
    pub curve: Vec<[f64; 3]>,
    /// [heating_setpoint_c, cooling_setpoint_c] with the ambient unknown.
    pub unknown_ambient: [f64; 2],
}

impl FallbackConfig {
    /// The conservative setpoints (heating, cooling) at an ambient
    /// temperature, linear between rows and held beyond them.
    pub fn setpoints(&self, t_amb_c: Option<f64>) -> (f64, f64) {
        let Some(t) = t_amb_c else {
            return (self.unknown_ambient[0], self.unknown_ambient[1]);
        };
        let c = &self.curve;
        let i = c.partition_point(|r| r[0] <= t);
        if i == 0 {
            return (c[0][1], c[0][2]);
        }
        if i == c.len() {
            return (c[i - 1][1], c[i - 1][2]);
        }
        let (a, b) = (c[i - 1], c[i]);
        let f = (t - a[0]) / (b[0] - a[0]);
        (a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]))
    }
}

/// The baseline whose power each message carries (`p_baseline_w`): a
/// baseline of a baselines file (`config/baselines.toml`) by name.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineConfig {
    pub file: PathBuf,
    pub name: String,
}

/// The whole file, with its paths resolved against the file's folder.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaemonConfig {
    pub vehicle: String,
    pub table: PathBuf,
    pub window: String,
    pub dbc: PathBuf,
    pub can: CanConfig,
    pub zenoh: ZenohConfig,
    pub output: OutputConfig,
    pub fallback: FallbackConfig,
    pub inputs: Inputs,
    /// Optional: without it messages carry no baseline power.
    #[serde(default)]
    pub baseline: Option<BaselineConfig>,
    #[serde(default)]
    pub passenger_count: PassengerCountConfig,
    #[serde(default)]
    pub feedback: FeedbackConfig,
    /// Optional: without it (or with `enabled = false`) no preconditioning.
    #[serde(default)]
    pub depot: DepotDaemonConfig,
    /// The daemon as a J1939 node (address claim, other commanders).
    #[serde(default)]
    pub j1939: J1939Config,
}

impl DaemonConfig {
    pub fn load(path: impl AsRef<Path>) -> Result<Self, DaemonConfigError> {
        let path = path.as_ref();
        let text = crate::bounded_io::read_text_capped(path, crate::bounded_io::caps::CONFIG_BYTES, "daemon config")
            .map_err(|source| DaemonConfigError::Read {
                path: path.to_owned(),
                source,
            })?;
        let mut cfg = Self::from_toml_str(&text, path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        cfg.table = dir.join(&cfg.table);
        cfg.dbc = dir.join(&cfg.dbc);
        if let Some(z) = &cfg.zenoh.config_file {
            cfg.zenoh.config_file = Some(dir.join(z));
        }
        if let Some(b) = &mut cfg.baseline {
            b.file = dir.join(&b.file);
        }
        cfg.depot.depot_file = dir.join(&cfg.depot.depot_file);
        cfg.depot.bus_file = dir.join(&cfg.depot.bus_file);
        Ok(cfg)
    }

    /// Parse and validate; paths stay as written.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, DaemonConfigError> {
        let invalid = |message: String| DaemonConfigError::Invalid {
            path: path.to_owned(),
            message,
        };
        let cfg: DaemonConfig = toml::from_str(text).map_err(|e| invalid(e.to_string().trim_end().to_string()))?;
        wire::keys::check_vehicle(&cfg.vehicle).map_err(|e| invalid(e.to_string()))?;
        for (name, configured, template) in cfg.output.contract_keys() {
            wire::keys::check_configured(name, configured, template).map_err(|e| invalid(e.to_string()))?;
        }
        if !matches!(cfg.zenoh.mode.as_str(), "peer" | "client") {
            return Err(invalid(format!(
                "zenoh.mode = {:?}: use \"peer\" or \"client\"",
                cfg.zenoh.mode
            )));
        }
        let o = &cfg.output;
        if o.period_ms == 0 {
            return Err(invalid("output.period_ms must be at least 1".into()));
        }
        for (k, v) in [
            ("output.on_change_k", o.on_change_k),
            ("output.rate_limit_k_per_min", o.rate_limit_k_per_min),
        ] {
            if !v.is_finite() || v <= 0.0 {
                return Err(invalid(format!("{k} = {v} must be a positive number")));
            }
        }
        let f = &cfg.fallback;
        if !f.grace_s.is_finite() || f.grace_s < 0.0 {
            return Err(invalid(format!("fallback.grace_s = {} must be 0 or more", f.grace_s)));
        }
        if f.curve.is_empty() || f.curve.windows(2).any(|w| w[1][0] <= w[0][0] || w[1][0].is_nan()) {
            return Err(invalid(
                "fallback.curve needs rows with strictly increasing t_amb_c".into(),
            ));
        }
        if f.curve
            .iter()
            .flatten()
            .chain(&f.unknown_ambient)
            .any(|v| !v.is_finite())
            || f.curve.iter().any(|r| r[1] > r[2])
            || f.unknown_ambient[0] > f.unknown_ambient[1]
        {
            return Err(invalid(
                "fallback: values must be finite with heating ≤ cooling setpoint".into(),
            ));
        }
        let z = &cfg.zenoh;
        for (k, v) in [
            ("zenoh.accept_timeout_ms", z.accept_timeout_ms),
            ("zenoh.accept_pending", z.accept_pending),
            ("zenoh.max_sessions", z.max_sessions),
            ("zenoh.max_links", z.max_links),
            ("zenoh.cache_max_samples", z.cache_max_samples),
            ("zenoh.heartbeat_ms", z.heartbeat_ms),
            ("zenoh.guard.hello_timeout_ms", z.guard.hello_timeout_ms),
            ("zenoh.guard.max_pending", z.guard.max_pending),
            ("zenoh.guard.max_connections", z.guard.max_connections),
        ] {
            if v == 0 {
                return Err(invalid(format!("{k} must be at least 1")));
            }
        }
        for (name, s) in cfg.inputs.all() {
            let key = |k: &str| format!("inputs.{name}.{k}");
            match s.source {
                Source::Can => {
                    if s.message.as_deref().is_none_or(str::is_empty) || s.signal.as_deref().is_none_or(str::is_empty) {
                        return Err(invalid(format!(
                            "{}: a CAN input needs `message` and `signal`",
                            key("source")
                        )));
                    }
                }
                Source::Zenoh => {
                    if s.key.as_deref().is_none_or(str::is_empty) {
                        return Err(invalid(format!("{}: a Zenoh input needs `key`", key("source"))));
                    }
                }
            }
            if !s.stale_after_s.is_finite() || s.stale_after_s <= 0.0 {
                return Err(invalid(format!(
                    "{} = {} must be positive",
                    key("stale_after_s"),
                    s.stale_after_s
                )));
            }
            s.health().validate(&format!("inputs.{name}")).map_err(invalid)?;
            if !s.required && s.default.is_none() {
                return Err(invalid(format!(
                    "{}: a non-required input needs a `default` to use while it is stale",
                    key("required")
                )));
            }
            if let (Some(lo), Some(hi)) = (s.min, s.max)
                && (lo > hi || lo.is_nan() || hi.is_nan())
            {
                return Err(invalid(format!("{}: min {lo} > max {hi}", key("min"))));
            }
            for (k, v) in [
                ("max_step_per_s", s.max_step_per_s),
                ("tau_s", s.tau_s),
                ("window_s", s.window_s),
            ] {
                if let Some(v) = v
                    && (!v.is_finite() || v < 0.0)
                {
                    return Err(invalid(format!("{} = {v} must be 0 or more", key(k))));
                }
            }
        }
        let d = &cfg.inputs.doors;
        if d.open_values.as_ref().is_none_or(Vec::is_empty) || d.window_s.is_none_or(|w| w <= 0.0) {
            return Err(invalid(
                "inputs.doors needs `open_values` and a positive `window_s`".into(),
            ));
        }
        if cfg.inputs.irradiance.source == Source::Can && cfg.inputs.irradiance.max_signal.is_none() {
            return Err(invalid(
                "inputs.irradiance.max_signal: a CAN irradiance input needs the sensor maximum signal (AMB2 SPN 2611)"
                    .into(),
            ));
        }
        interfaces::validate(&cfg.output.cm1, &cfg.passenger_count, &cfg.feedback).map_err(invalid)?;
        depot::validate(&cfg.depot).map_err(invalid)?;
        j1939::validate(&cfg.j1939, cfg.output.cm1.source_address).map_err(invalid)?;
        Ok(cfg)
    }

    /// The daemon's preferred J1939 source address: `j1939.address`, else
    /// `output.cm1.source_address` (files from before `[j1939]`), else 0x27.
    pub fn j1939_address(&self) -> u8 {
        self.j1939
            .address
            .or(self.output.cm1.source_address)
            .unwrap_or(j1939::DEFAULT_ADDRESS)
    }

    /// A key with `{vehicle}` replaced.
    pub fn key(&self, template: &str) -> String {
        template.replace("{vehicle}", &self.vehicle)
    }

    /// The keys whose change a reload (SIGHUP) cannot apply, because they
    /// shaped what was set up at start (the Zenoh session, its keys and
    /// subscriptions, the CAN socket): those that differ in `new`, by their
    /// dotted name. Everything else (table, window, DBC and signal names,
    /// conditioning, output period and limits, the CAN output message, the
    /// fallback, `[output.cm1]`, the CAN signals and limits of
    /// `[passenger_count]` and `[feedback]`) a reload applies; not
    /// `[j1939]` (the node's NAME and address are claimed once).
    pub fn restart_only_changes(&self, new: &DaemonConfig) -> Vec<String> {
        let mut changed = Vec::new();
        let mut check = |name: String, differs: bool| {
            if differs {
                changed.push(name);
            }
        };
        let (a, b) = (self, new);
        check("vehicle".into(), a.vehicle != b.vehicle);
        check("can.enabled".into(), a.can.enabled != b.can.enabled);
        check("can.interface".into(), a.can.interface != b.can.interface);
        check(
            "can.reconnect_interval_ms".into(),
            a.can.reconnect_interval_ms != b.can.reconnect_interval_ms,
        );
        check(
            "can.receive_buffer_bytes".into(),
            a.can.receive_buffer_bytes != b.can.receive_buffer_bytes,
        );
        let (za, zb) = (&a.zenoh, &b.zenoh);
        check("zenoh.mode".into(), za.mode != zb.mode);
        check("zenoh.listen".into(), za.listen != zb.listen);
        check("zenoh.connect".into(), za.connect != zb.connect);
        check(
            "zenoh.multicast_scouting".into(),
            za.multicast_scouting != zb.multicast_scouting,
        );
        check("zenoh.config_file".into(), za.config_file != zb.config_file);
        check(
            "zenoh.accept_timeout_ms".into(),
            za.accept_timeout_ms != zb.accept_timeout_ms,
        );
        check("zenoh.accept_pending".into(), za.accept_pending != zb.accept_pending);
        check("zenoh.max_sessions".into(), za.max_sessions != zb.max_sessions);
        check("zenoh.max_links".into(), za.max_links != zb.max_links);
        check(
            "zenoh.cache_max_samples".into(),
            za.cache_max_samples != zb.cache_max_samples,
        );
        check("zenoh.heartbeat_ms".into(), za.heartbeat_ms != zb.heartbeat_ms);
        check("zenoh.guard".into(), za.guard != zb.guard);
        check("output.key".into(), a.output.key != b.output.key);
        check("output.status_key".into(), a.output.status_key != b.output.status_key);
        check(
            "output.liveliness_key".into(),
            a.output.liveliness_key != b.output.liveliness_key,
        );
        for ((name, x), (_, y)) in a.inputs.all().into_iter().zip(b.inputs.all()) {
            check(format!("inputs.{name}.source"), x.source != y.source);
            check(
                format!("inputs.{name}.key"),
                x.source == Source::Zenoh && x.key != y.key,
            );
        }
        interfaces::restart_only_changes(
            (&a.passenger_count, &a.feedback),
            (&b.passenger_count, &b.feedback),
            &mut check,
        );
        depot::restart_only_changes(&a.depot, &b.depot, &mut check);
        // The node claims its address once, at its first frame.
        check(
            "j1939".into(),
            a.j1939 != b.j1939 || a.j1939_address() != b.j1939_address(),
        );
        changed
    }
}

/// The bundled `config/daemon.toml` with each `(from, to)` replaced;
/// panics if a `from` is not in it, so that a unit test never silently
/// tests the unedited file after a key is renamed.
#[cfg(test)]
pub(crate) fn edit_bundled(edits: &[(&str, &str)]) -> String {
    use crate::testing::Edit;
    let mut text = include_str!("../../../config/daemon.toml").to_string();
    for (from, to) in edits {
        text = text.edit(from, to);
    }
    text
}

#[cfg(test)]
mod tests;
