//! The CAN mapping, pure (no I/O): the configured DBC signals mapped to
//! model inputs and the cabin feedback, every received frame decoded and
//! counted in exactly one frame bucket, a passenger count read by its type
//! (PGN 64960 SPN 3043: on board, boarding, exiting; any other type counted
//! and not used), and the output frames encoded (the optional
//! HVAC_SETPOINT message and the J1939 CM1 command, see `cm1_frame`). The
//! socket and stdin readers (`can_socket`, `stdin_source`) and `replay`
//! all go through [`CanMapping::on_frame`], so a frame counts the same
//! wherever it came from.

use std::sync::{Arc, RwLock};

use thiserror::Error;
use tokio::sync::mpsc;

use crate::can::{DbcError, DecodeOutcome, Decoder, MessageIndex, RawFrame, SignalId, SignalReading};
use crate::daemon::config::{Cm1Config, DaemonConfig, Source};
use crate::daemon::counters::Counters;
use crate::daemon::event::{Event, InputId, InputName, MAX_READINGS_PER_FRAME, PassengerCount, Reading};
use crate::solver::Mode;
use crate::wire::setpoint::{SetpointMessage, Status};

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

/// The signals of the CM1 command (`output.cm1.message`).
struct Cm1Output {
    message: MessageIndex,
    /// CabInteriorTempCommand (SPN 1691), RequestedPercentFanSpeed (SPN 986).
    temperature: SignalId,
    fan: SignalId,
}

/// The passenger counter's type and count signals (PGN 64960 SPN 3043,
/// SPN 3047).
#[derive(Clone, Copy)]
struct CountSignals {
    kind: SignalId,
    count: SignalId,
}

/// The decoder, which of its signals feed which input, and the optional
/// output messages.
pub struct CanMapping {
    pub decoder: Option<Decoder>,
    map: Vec<(SignalId, InputId)>,
    /// The passenger count's type signal, when the count has one.
    count: Option<CountSignals>,
    output: Option<SetpointOutput>,
    cm1: Option<Cm1Output>,
}

impl CanMapping {
    /// Load the DBC (when CAN is used) and resolve the configured signals;
    /// an unknown message or signal is an error naming it.
    pub fn new(cfg: &DaemonConfig) -> Result<Self, MappingError> {
        let uses_can = cfg.inputs.all().iter().any(|(_, s)| s.source == Source::Can)
            || cfg
                .feedback
                .all()
                .iter()
                .any(|(_, s)| s.enabled && s.source == Source::Can)
            || (cfg.depot.enabled && cfg.depot.plugged_in.source == Source::Can);
        if !cfg.can.enabled && !uses_can {
            return Ok(CanMapping {
                decoder: None,
                map: Vec::new(),
                count: None,
                output: None,
                cm1: None,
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
                    format!("{name}: no signal {s:?} in message {m:?} of {dbc}; check the DBC or the config")
                })?;
                map.push((id, input));
                Ok(())
            };
        for (name, spec) in cfg.inputs.all() {
            if spec.source == Source::Can {
                add(
                    &format!("inputs.{name}"),
                    &spec.message,
                    &spec.signal,
                    InputId::of(name),
                )?;
                if name == InputName::Irradiance {
                    add(
                        &format!("inputs.{name}"),
                        &spec.message,
                        &spec.max_signal,
                        InputId::IrradianceMax,
                    )?;
                }
            }
        }
        for ((name, spec), input) in cfg
            .feedback
            .all()
            .into_iter()
            .zip(crate::daemon::config::FeedbackConfig::INPUTS)
        {
            if spec.enabled && spec.source == Source::Can {
                add(&format!("feedback.{name}"), &spec.message, &spec.signal, input)?;
            }
        }
        let plugged = &cfg.depot.plugged_in;
        if cfg.depot.enabled && plugged.source == Source::Can {
            add(
                "depot.plugged_in",
                &Some(plugged.message.clone()),
                &Some(plugged.signal.clone()),
                InputId::PluggedIn,
            )?;
        }
        let p = &cfg.inputs.passengers;
        let type_signal = cfg.passenger_count.type_signal.as_str();
        let count = match (p.source, type_signal) {
            (Source::Can, t) if !t.is_empty() => {
                let m = p.message.as_deref().unwrap_or_default();
                let s = p.signal.as_deref().unwrap_or_default();
                let kind = decoder.signal(m, t).ok_or_else(|| {
                    format!(
                        "passenger_count.type_signal: no signal {t:?} in message {m:?} of {dbc} (the Type of \
                         Passenger Count, SPN 3043; \"\" for a counter that sends the count on board only)"
                    )
                })?;
                let count = decoder
                    .signal(m, s)
                    .ok_or_else(|| format!("inputs.passengers: no signal {s:?} in message {m:?} of {dbc}"))?;
                Some(CountSignals { kind, count })
            }
            _ => None,
        };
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
        let c = &cfg.output.cm1;
        let cm1 = if c.enabled {
            let name = c.message.as_str();
            let message = decoder
                .message(name)
                .ok_or_else(|| format!("output.cm1.message: no message {name:?} in {dbc}"))?;
            let sig = |s: &str| {
                decoder
                    .signal_in(message, s)
                    .ok_or_else(|| format!("output.cm1.message: message {name:?} of {dbc} has no signal {s:?}"))
            };
            Some(Cm1Output {
                message,
                temperature: sig("CabInteriorTempCommand")?,
                fan: sig("RequestedPercentFanSpeed")?,
            })
        } else {
            None
        };
        Ok(CanMapping {
            decoder: Some(decoder),
            map,
            count,
            output,
            cm1,
        })
    }

    /// The CM1 command for a target (°C), from `source_address` (the
    /// writer puts the claimed one in) to `cfg`'s destination; `None`
    /// as the target sends "not available" (the daemon's last frame). The
    /// fan speed is always "not requested" (0xFF): the controller's own fan
    /// control runs. None without a CM1 output (or a DBC whose CM1 is no
    /// J1939 message).
    pub fn cm1_frame(&self, target_c: Option<f64>, cfg: &Cm1Config, source_address: u8) -> Option<RawFrame> {
        let (decoder, out) = (self.decoder.as_ref()?, self.cm1.as_ref()?);
        let mut enc = decoder.encoder(out.message);
        enc.source_address(source_address)
            .ok()?
            .destination(cfg.destination_address)
            .ok()?;
        match target_c {
            Some(t) if t.is_finite() => {
                enc.set(out.temperature, t).ok()?;
            }
            _ => enc.set_not_available(out.temperature).ok()?,
        }
        enc.set_not_available(out.fan).ok()?;
        Some(enc.frame())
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
        let reading = |r: SignalReading| match r {
            SignalReading::Value(v) => Reading::Value(v),
            SignalReading::NotAvailable | SignalReading::Error => Reading::Missing,
        };
        let mut n = 0;
        // The passenger count and its type, read together after the frame.
        let (mut count_type, mut count) = (None, None);
        let outcome = decoder.decode(frame, |id, r| {
            if let Some(c) = self.count {
                if id == c.kind {
                    count_type = Some(r);
                    return;
                }
                if id == c.count {
                    count = Some(r);
                    return;
                }
            }
            if let Some(&(_, input)) = self.map.iter().find(|(s, _)| *s == id)
                && n < MAX_READINGS_PER_FRAME
            {
                n += 1;
                emit(input, reading(r));
            }
        });
        if let Some(r) = count
            && n < MAX_READINGS_PER_FRAME
        {
            match count_type.and_then(SignalReading::value).and_then(count_kind) {
                Some(kind) => emit(InputId::Passengers(kind), reading(r)),
                None => Counters::inc(&counters.passenger_counts_unknown_type),
            }
        }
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

/// What a PGN 64960 count counts, by its Type of Passenger Count (SPN
/// 3043): 0 on board, 1 boarding, 2 exiting; None for any other type.
fn count_kind(raw: f64) -> Option<PassengerCount> {
    [PassengerCount::OnBoard, PassengerCount::Boarded, PassengerCount::Exited]
        .into_iter()
        .zip([0.0, 1.0, 2.0])
        .find(|&(_, v)| v == raw)
        .map(|(k, _)| k)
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
    let ev = arrival(raw, t_s, &current(mapping), counters);
    ev.is_empty() || tx.send(ev).await.is_ok()
}

/// A frame's readings as one arrival (decoded and counted).
pub fn arrival(raw: &RawFrame, t_s: f64, mapping: &CanMapping, counters: &Counters) -> Event {
    let mut ev = Event::at(t_s);
    ev.source_address = raw.extended.then_some((raw.id & 0xFF) as u8);
    mapping.on_frame(raw, counters, |input, reading| {
        ev.push(input, reading);
    });
    ev
}

#[cfg(test)]
mod tests;
