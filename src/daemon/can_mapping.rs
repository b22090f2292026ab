//! The CAN mapping, pure (no I/O): the configured DBC signals mapped to
//! model inputs, every received frame decoded and counted in exactly one
//! frame bucket, and the optional setpoint output message encoded. The
//! socket and stdin readers (`can_socket`, `stdin_source`) and `replay`
//! all go through [`CanMapping::on_frame`], so a frame counts the same
//! wherever it came from.

use std::sync::{Arc, RwLock};

use thiserror::Error;
use tokio::sync::mpsc;

use super::config::{DaemonConfig, Source};
use super::counters::Counters;
use super::event::{Event, InputId, InputName, MAX_READINGS_PER_FRAME, Reading};
use super::message::{SetpointMessage, Status};
use crate::can::{DbcError, DecodeOutcome, Decoder, MessageIndex, RawFrame, SignalId, SignalReading};
use crate::solver::Mode;

/// Why a mapping cannot be built.
#[derive(Debug, Error)]
pub enum MappingError {
    #[error(transparent)]
    Dbc(#[from] DbcError),
    /// A configured message or signal the DBC does not have.
    #[error("{0}")]
    Signal(String),
}

impl From<String> for MappingError {
    fn from(message: String) -> Self {
        MappingError::Signal(message)
    }
}

/// The signals of the optional CAN setpoint output (`output.can_message`,
/// e.g. HVAC_SETPOINT of config/bus.dbc).
struct SetpointOutput {
    message: MessageIndex,
    /// HeatingSetpoint, CoolingSetpoint, Mode, RadiantPanels, Status,
    /// ExpectedPower.
    signals: [SignalId; 6],
}

/// The decoder, which of its signals feed which input, and the optional
/// setpoint output message.
pub struct CanMapping {
    pub decoder: Option<Decoder>,
    map: Vec<(SignalId, InputId)>,
    output: Option<SetpointOutput>,
}

impl CanMapping {
    /// Load the DBC (when CAN is used) and resolve the configured signals;
    /// an unknown message or signal is an error naming it.
    pub fn new(cfg: &DaemonConfig) -> Result<Self, MappingError> {
        let uses_can = cfg.inputs.all().iter().any(|(_, s)| s.source == Source::Can);
        if !cfg.can.enabled && !uses_can {
            return Ok(CanMapping {
                decoder: None,
                map: Vec::new(),
                output: None,
            });
        }
        let decoder = Decoder::from_dbc_file(&cfg.dbc)?;
        let dbc = cfg.dbc.display();
        let mut map = Vec::new();
        let mut add =
            |name: &str, message: &Option<String>, signal: &Option<String>, input| -> Result<(), MappingError> {
                let (m, s) = (
                    message.as_deref().unwrap_or_default(),
                    signal.as_deref().unwrap_or_default(),
                );
                let id = decoder.signal(m, s).ok_or_else(|| {
                    format!("inputs.{name}: no signal {s:?} in message {m:?} of {dbc}; check the DBC or the config")
                })?;
                map.push((id, input));
                Ok(())
            };
        for (name, spec) in cfg.inputs.all() {
            if spec.source == Source::Can {
                add(name.as_str(), &spec.message, &spec.signal, InputId::of(name))?;
                if name == InputName::Irradiance {
                    add(name.as_str(), &spec.message, &spec.max_signal, InputId::IrradianceMax)?;
                }
            }
        }
        let name = cfg.output.can_message.as_str();
        let output =
            if name.is_empty() {
                None
            } else {
                let message = decoder
                    .message(name)
                    .ok_or_else(|| format!("output.can_message: no message {name:?} in {dbc}"))?;
                let mut signals = Vec::new();
                for sig in [
                    "HeatingSetpoint",
                    "CoolingSetpoint",
                    "Mode",
                    "RadiantPanels",
                    "Status",
                    "ExpectedPower",
                ] {
                    signals.push(decoder.signal_in(message, sig).ok_or_else(|| {
                        format!("output.can_message: message {name:?} of {dbc} has no signal {sig:?}")
                    })?);
                }
                let signals: [SignalId; 6] = signals
                    .try_into()
                    .map_err(|_| "output.can_message: six signals expected".to_string())?;
                Some(SetpointOutput { message, signals })
            };
        Ok(CanMapping {
            decoder: Some(decoder),
            map,
            output,
        })
    }

    /// The setpoint as the configured output frame (None without one).
    /// Unknown quantities (fallback) go out as J1939 "not available".
    pub fn setpoint_frame(&self, m: &SetpointMessage) -> Option<RawFrame> {
        let (decoder, out) = (self.decoder.as_ref()?, self.output.as_ref()?);
        let mut enc = decoder.encoder(out.message);
        let [heat, cool, mode, rh, status, power] = out.signals;
        let mode_raw = m.mode.map(|x| match x {
            Mode::Passive => 0.0,
            Mode::Heating => 1.0,
            Mode::Cooling => 2.0,
        });
        let status_raw = match m.status {
            Status::Ok => 0.0,
            Status::Degraded => 1.0,
            Status::Fallback => 2.0,
            // (15 is J1939's "not available", which the encoder keeps for
            // that: a stopped daemon says so with a value of its own.)
            Status::Stopped => 3.0,
        };
        for (id, v) in [
            (heat, Some(m.heating_setpoint_c)),
            (cool, Some(m.cooling_setpoint_c)),
            (mode, mode_raw),
            (rh, m.rh_on.map(|b| if b { 1.0 } else { 0.0 })),
            (status, Some(status_raw)),
            (power, m.p_tot_w),
        ] {
            let ok = match v {
                Some(v) if v.is_finite() => enc.set(id, v).is_ok(),
                _ => enc.set_not_available(id).is_ok(),
            };
            if !ok {
                return None;
            }
        }
        Some(enc.frame())
    }

    /// Decode a frame, count it in its one frame bucket, and hand each
    /// mapped signal to `emit` (at most [`MAX_READINGS_PER_FRAME`]).
    pub fn on_frame(&self, frame: &RawFrame, counters: &Counters, mut emit: impl FnMut(InputId, Reading)) {
        Counters::inc(&counters.frames);
        let Some(decoder) = &self.decoder else {
            Counters::inc(&counters.frames_unknown_id);
            return;
        };
        let mut n = 0;
        let outcome = decoder.decode(frame, |id, reading| {
            if let Some(&(_, input)) = self.map.iter().find(|(s, _)| *s == id)
                && n < MAX_READINGS_PER_FRAME
            {
                n += 1;
                emit(
                    input,
                    match reading {
                        SignalReading::Value(v) => Reading::Value(v),
                        SignalReading::NotAvailable | SignalReading::Error => Reading::Missing,
                    },
                );
            }
        });
        Counters::inc(match outcome {
            DecodeOutcome::Decoded { .. } => &counters.frames_decoded,
            DecodeOutcome::UnknownId => &counters.frames_unknown_id,
            DecodeOutcome::WrongDlc { .. } => &counters.frames_bad_dlc,
            DecodeOutcome::ErrorFrame => &counters.frames_error,
            DecodeOutcome::RemoteFrame => &counters.frames_remote,
            DecodeOutcome::Invalid => &counters.frames_unsupported,
        });
    }

    /// Count a frame the decoder cannot take at all (CAN FD).
    pub fn on_unsupported_frame(counters: &Counters) {
        Counters::inc(&counters.frames);
        Counters::inc(&counters.frames_unsupported);
    }
}

/// The mapping a reload may swap while the readers use it.
pub type SharedMapping = Arc<RwLock<Arc<CanMapping>>>;

/// The mapping in force now.
pub fn current(mapping: &SharedMapping) -> Arc<CanMapping> {
    mapping.read().unwrap_or_else(|p| p.into_inner()).clone()
}

/// Decode one frame received at `t_s` and queue its readings for the
/// pipeline, waiting while the queue is full (the kernel's socket queue
/// holds the frames meanwhile, and counts what it drops). False when the
/// pipeline is gone (stopping).
pub async fn forward(
    raw: &RawFrame,
    t_s: f64,
    mapping: &SharedMapping,
    tx: &mpsc::Sender<Event>,
    counters: &Counters,
) -> bool {
    let m = current(mapping);
    let mut events = [None; MAX_READINGS_PER_FRAME];
    let mut n = 0;
    m.on_frame(raw, counters, |input, reading| {
        events[n] = Some(Event { t_s, input, reading });
        n += 1;
    });
    for ev in events.into_iter().flatten() {
        if tx.send(ev).await.is_err() {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::pipeline::Pipeline;
    use crate::table::Table;
    use std::path::Path;
    use std::sync::Arc;

    #[test]
    fn setpoint_frame_round_trips_through_the_dbc() {
        let text = crate::daemon::config::edit_bundled(&[
            (
                "dbc = \"bus.dbc\"",
                concat!("dbc = \"", env!("CARGO_MANIFEST_DIR"), "/config/bus.dbc\""),
            ),
            ("can_message = \"\"", "can_message = \"HVAC_SETPOINT\""),
        ]);
        let cfg = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml")).unwrap();
        let mapping = CanMapping::new(&cfg).unwrap();
        let table = Table::load(concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table")).unwrap();
        let counters = Arc::new(Counters::default());
        let mut p = Pipeline::new(Arc::new(cfg), Arc::new(table), counters, 0.0).unwrap();
        p.on_reading(0.0, InputId::Ambient, Reading::Value(-3.0));
        let m = p.poll(0.0, 0.0).unwrap();
        let frame = mapping.setpoint_frame(&m).unwrap();
        let decoder = mapping.decoder.as_ref().unwrap();
        let mut got = Vec::new();
        decoder.decode(&frame, |id, r| got.push((decoder.qualified_name(id), r)));
        let value = |name: &str| got.iter().find(|(n, _)| n.ends_with(name)).unwrap().1;
        let heat = value("HeatingSetpoint").value().unwrap();
        assert!(
            (heat - m.heating_setpoint_c).abs() <= 0.03125 / 2.0 + 1e-9,
            "{heat} vs {}",
            m.heating_setpoint_c
        );
        assert_eq!(value("Mode"), SignalReading::Value(1.0)); // heating
        assert_eq!(value("Status"), SignalReading::Value(1.0)); // degraded: optional inputs missing
        assert!(matches!(value("ExpectedPower"), SignalReading::Value(_)));
    }
}
