//! Loading a DBC file and compiling it into a [`Decoder`]: the text is
//! parsed by the maintained `can-dbc` crate (a pest grammar of the Vector
//! DBC format), then every message and signal is checked and turned into
//! the fixed shift-and-mask form the per-frame path needs.
//!
//! What is compiled: standard and extended messages of up to 8 bytes;
//! unsigned, signed and IEEE float (`SIG_VALTYPE_`) signals in Intel and
//! Motorola byte order; factor, offset, `[min|max]`, unit; `VAL_` value
//! tables; simple multiplexing (`M` / `m<n>`); comments; the J1939
//! attributes `SPN` (per signal), `VFrameFormat` (per message) and
//! `ProtocolType` (database).
//!
//! Which 29-bit messages are J1939 (matched by PGN, with the J1939-71
//! n/a / error ranges): a message whose `VFrameFormat` is set names it
//! (`J1939PG` yes, anything else no); otherwise the database's
//! `ProtocolType` decides (`"J1939"` yes, anything else no); otherwise the
//! `VFrameFormat` default, if it is `J1939PG` or `ExtendedCAN`; otherwise
//! every 29-bit message is taken as J1939 — the common case of a J1939 DBC
//! without Vector's attributes. 11-bit messages are never J1939.
//!
//! Refused, with the file and line: syntax errors, a duplicate message id
//! or name, a duplicate signal name in a message, a signal outside the
//! message or the 8 bytes, a float signal of the wrong width, a zero or
//! non-finite factor, a multiplexed signal without multiplexor, an 11-bit
//! id above 0x7FF. Skipped with a warning ([`Decoder::warnings`]): CAN FD
//! messages (more than 8 bytes, e.g. J1939 transport-protocol PGs),
//! extended multiplexing, `VAL_` for an unknown signal. The pseudo message
//! `VECTOR__INDEPENDENT_SIG_MSG` is ignored.
//!
//! Size (about 530 lines): most of it is the compiler's checks, one per
//! refusal listed above; they read as one list, so they stay in one file
//! (the per-frame decoding is `decode.rs`).

use std::path::Path;

use can_dbc::{
    AttributeDefinition, AttributeValue, AttributeValueType, ByteOrder, Dbc, MessageId, MultiplexIndicator,
    NumericValue, SignalExtendedValueType, ValueDescription, ValueType,
};
use thiserror::Error;

use super::decode::{Decoder, EXTENDED_KEY, MessageIndex, MessageInfo, SignalId, SignalInfo, ValueKind};
use super::frame::{MAX_DATA_LEN, STANDARD_ID_MAX};
use super::j1939::{self, MissingRule};
use super::layout::BitLayout;

/// A DBC file that cannot be used, with where it went wrong.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{path}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct DbcError {
    /// The file (or the name given to [`Decoder::from_dbc_str`]).
    pub path: String,
    /// 1-based line, when known.
    pub line: Option<usize>,
    pub message: String,
}

/// The id of Vector's pseudo message for signals not in any message.
const INDEPENDENT_SIGNALS_ID: u32 = 0xC000_0000;

impl Decoder {
    /// Compile DBC text; `path` names it in error messages.
    pub fn from_dbc_str(text: &str, path: &str) -> Result<Decoder, DbcError> {
        let index = LineIndex::new(text);
        index.check_standard_ids(path)?;
        let dbc = Dbc::try_from(text).map_err(|e| parse_error(path, &e))?;
        Compiler {
            path,
            index: &index,
            dbc: &dbc,
        }
        .compile()
    }

    /// Read and compile a DBC file (UTF-8, or Windows-1252 as Vector tools
    /// write it).
    pub fn from_dbc_file(path: impl AsRef<Path>) -> Result<Decoder, DbcError> {
        let path = path.as_ref();
        let shown = path.display().to_string();
        let bytes =
            crate::bounded_io::read_capped(path, crate::bounded_io::caps::DBC_BYTES, "DBC file").map_err(|e| {
                DbcError {
                    path: shown.clone(),
                    line: None,
                    message: format!("cannot read the DBC file: {e}"),
                }
            })?;
        match String::from_utf8(bytes) {
            Ok(text) => Decoder::from_dbc_str(&text, &shown),
            Err(e) => {
                let bytes = e.into_bytes();
                let text = can_dbc::decode_cp1252(&bytes).ok_or_else(|| DbcError {
                    path: shown.clone(),
                    line: None,
                    message: "the file is neither UTF-8 nor Windows-1252 text".into(),
                })?;
                Decoder::from_dbc_str(&text, &shown)
            }
        }
    }
}

/// The pest error of `can-dbc`, with its line number pulled out of the
/// " --> line:col" header of its rendering.
fn parse_error(path: &str, e: &can_dbc::DbcError) -> DbcError {
    let text = e.to_string();
    let line = text.lines().find_map(|l| {
        let rest = l.trim_start().strip_prefix("-->")?;
        rest.trim().split(':').next()?.parse::<usize>().ok()
    });
    let message = match e {
        can_dbc::DbcError::Pest(p) => {
            format!("DBC syntax error: {} (`{}`)", p.variant.message(), p.line().trim())
        }
        other => format!("DBC error: {other}"),
    };
    DbcError {
        path: path.to_owned(),
        line,
        message,
    }
}

/// Line numbers of `BO_` and `SG_` definitions, found by a plain scan of
/// the text (the parser's tree does not keep positions).
struct LineIndex {
    /// (raw DBC id, message name, line).
    messages: Vec<(u64, String, usize)>,
    /// (message line, signal name, line).
    signals: Vec<(usize, String, usize)>,
}

impl LineIndex {
    fn new(text: &str) -> LineIndex {
        let mut messages = Vec::new();
        let mut signals = Vec::new();
        let mut current: Option<usize> = None;
        for (i, line) in text.lines().enumerate() {
            let n = i + 1;
            let t = line.trim_start();
            if let Some(rest) = t.strip_prefix("BO_ ") {
                let mut parts = rest.split_whitespace();
                let id = parts.next().and_then(|s| s.parse::<u64>().ok());
                let name = parts
                    .next()
                    .map(|s| s.trim_end_matches(':').to_owned())
                    .unwrap_or_default();
                if let Some(id) = id {
                    messages.push((id, name, n));
                    current = Some(n);
                }
            } else if let Some(rest) = t.strip_prefix("SG_ ") {
                if let (Some(m), Some(name)) = (current, rest.split_whitespace().next()) {
                    signals.push((m, name.to_owned(), n));
                }
            } else if !t.is_empty() {
                current = None;
            }
        }
        LineIndex { messages, signals }
    }

    fn message_line(&self, raw_id: u32, name: &str) -> Option<usize> {
        self.messages
            .iter()
            .find(|(id, n, _)| *id == u64::from(raw_id) && n == name)
            .or_else(|| self.messages.iter().find(|(_, n, _)| n == name))
            .map(|&(_, _, l)| l)
    }

    fn signal_line(&self, raw_id: u32, message: &str, signal: &str) -> Option<usize> {
        let m = self.message_line(raw_id, message)?;
        self.signals
            .iter()
            .find(|(ml, s, _)| *ml == m && s == signal)
            .map(|&(_, _, l)| l)
            .or(Some(m))
    }

    /// `can-dbc` truncates an 11-bit id silently to 16 bits; a DBC id
    /// without bit 31 above 0x7FF is almost always a 29-bit id whose
    /// extended flag was forgotten.
    fn check_standard_ids(&self, path: &str) -> Result<(), DbcError> {
        for (id, name, line) in &self.messages {
            if id & u64::from(EXTENDED_KEY) == 0 && *id > u64::from(STANDARD_ID_MAX) {
                return Err(DbcError {
                    path: path.to_owned(),
                    line: Some(*line),
                    message: format!(
                        "message {name}: id {id} ({id:#X}) is above 0x7FF but has no extended \
                         flag; a 29-bit id is written with bit 31 set (id + 2147483648)"
                    ),
                });
            }
        }
        Ok(())
    }
}

struct Compiler<'a> {
    path: &'a str,
    index: &'a LineIndex,
    dbc: &'a Dbc,
}

impl Compiler<'_> {
    fn error(&self, line: Option<usize>, message: String) -> DbcError {
        DbcError {
            path: self.path.to_owned(),
            line,
            message,
        }
    }

    fn compile(&self) -> Result<Decoder, DbcError> {
        let mut messages: Vec<MessageInfo> = Vec::new();
        let mut signals: Vec<SignalInfo> = Vec::new();
        let mut warnings = Vec::new();
        let mut exact: Vec<(u32, u16)> = Vec::new();
        let mut by_pgn: Vec<(u32, u16)> = Vec::new();
        let j1939_default = self.j1939_default();

        for message in &self.dbc.messages {
            let raw_id = message.id.raw();
            if raw_id == INDEPENDENT_SIGNALS_ID {
                continue;
            }
            let line = self.index.message_line(raw_id, &message.name);
            let (id, extended) = match message.id {
                MessageId::Standard(id) => (u32::from(id), false),
                MessageId::Extended(id) => (id, true),
            };
            if message.size > u64::from(MAX_DATA_LEN) {
                warnings.push(format!(
                    "{}:{}: message {} ({} bytes) skipped: only classic CAN frames of up to \
                     8 bytes are decoded (CAN FD, J1939 transport protocol)",
                    self.path,
                    line.unwrap_or(0),
                    message.name,
                    message.size
                ));
                continue;
            }
            if self.dbc.extended_multiplex.iter().any(|x| x.message_id == message.id)
                || message.signals.iter().any(|s| {
                    matches!(
                        s.multiplexer_indicator,
                        MultiplexIndicator::MultiplexorAndMultiplexedSignal(_)
                    )
                })
            {
                warnings.push(format!(
                    "{}:{}: message {} skipped: extended multiplexing is not supported",
                    self.path,
                    line.unwrap_or(0),
                    message.name
                ));
                continue;
            }
            let key = if extended { id | EXTENDED_KEY } else { id };
            if let Some(&(_, other)) = exact.iter().find(|(k, _)| *k == key) {
                return Err(self.error(
                    line,
                    format!(
                        "message {}: id {raw_id} is already used by message {}",
                        message.name,
                        messages[usize::from(other)].name
                    ),
                ));
            }
            if messages.iter().any(|m| m.name == message.name) {
                return Err(self.error(line, format!("message name {} is defined twice", message.name)));
            }
            let Ok(index) = u16::try_from(messages.len()) else {
                return Err(self.error(line, "more than 65535 messages".into()));
            };
            let j1939 = extended && self.is_j1939(message.id, j1939_default);
            let pgn = j1939.then(|| j1939::pgn_of(id));

            let first = signals.len();
            let mut needed_len = 0u8;
            let mut multiplexor: Option<SignalId> = None;
            for signal in &message.signals {
                let sline = self.index.signal_line(raw_id, &message.name, &signal.name);
                let what = format!("signal {}.{}", message.name, signal.name);
                if signals[first..].iter().any(|s| s.name == signal.name) {
                    return Err(self.error(sline, format!("{what} is defined twice")));
                }
                let layout = BitLayout::new(signal.start_bit, signal.size, signal.byte_order).map_err(|e| {
                    self.error(
                        sline,
                        format!(
                            "{what} ({}|{}@{}): {e}",
                            signal.start_bit,
                            signal.size,
                            order_digit(signal.byte_order)
                        ),
                    )
                })?;
                if u64::from(layout.bytes_needed) > message.size {
                    return Err(self.error(
                        sline,
                        format!(
                            "{what} needs {} bytes but message {} is {} bytes long",
                            layout.bytes_needed, message.name, message.size
                        ),
                    ));
                }
                let kind = match self.dbc.extended_value_type_for_signal(message.id, &signal.name) {
                    Some(SignalExtendedValueType::IEEEfloat32Bit) => ValueKind::Float32,
                    Some(SignalExtendedValueType::IEEEdouble64bit) => ValueKind::Float64,
                    _ => match signal.value_type {
                        ValueType::Signed => ValueKind::Signed,
                        ValueType::Unsigned => ValueKind::Unsigned,
                    },
                };
                let width_ok = match kind {
                    ValueKind::Float32 => layout.bits == 32,
                    ValueKind::Float64 => layout.bits == 64,
                    _ => true,
                };
                if !width_ok {
                    return Err(self.error(
                        sline,
                        format!("{what}: an IEEE float signal must be 32 or 64 bits wide"),
                    ));
                }
                if !signal.factor.is_finite() || signal.factor == 0.0 {
                    return Err(self.error(
                        sline,
                        format!("{what}: factor {} must be finite and non-zero", signal.factor),
                    ));
                }
                if !signal.offset.is_finite() {
                    return Err(self.error(sline, format!("{what}: offset {} must be finite", signal.offset)));
                }
                let (min, max) = (numeric(signal.min), numeric(signal.max));
                let (min, max) = if (min == 0.0 && max == 0.0) || min > max || min.is_nan() || max.is_nan() {
                    (None, None)
                } else {
                    (Some(min), Some(max))
                };
                let (multiplex_value, is_multiplexor) = match signal.multiplexer_indicator {
                    MultiplexIndicator::Plain => (None, false),
                    MultiplexIndicator::Multiplexor => (None, true),
                    MultiplexIndicator::MultiplexedSignal(v) => (Some(v), false),
                    // Refused above (extended multiplexing).
                    MultiplexIndicator::MultiplexorAndMultiplexedSignal(v) => (Some(v), true),
                };
                let Ok(sid) = u16::try_from(signals.len()) else {
                    return Err(self.error(sline, "more than 65535 signals".into()));
                };
                if is_multiplexor {
                    if multiplexor.is_some() {
                        return Err(self.error(sline, format!("message {} has two multiplexors", message.name)));
                    }
                    multiplexor = Some(SignalId(sid));
                }
                let missing = if j1939 && kind == ValueKind::Unsigned {
                    MissingRule::for_j1939_unsigned(layout.bits)
                } else {
                    MissingRule::None
                };
                needed_len = needed_len.max(layout.bytes_needed);
                signals.push(SignalInfo {
                    name: signal.name.clone(),
                    message: MessageIndex(index),
                    layout,
                    kind,
                    factor: signal.factor,
                    offset: signal.offset,
                    min,
                    max,
                    unit: signal.unit.clone(),
                    value_table: self
                        .dbc
                        .value_descriptions_for_signal(message.id, &signal.name)
                        .map(|v| v.iter().map(|d| (d.id, d.description.clone())).collect())
                        .unwrap_or_default(),
                    spn: self.spn(message.id, &signal.name),
                    missing,
                    multiplex_value,
                    is_multiplexor,
                    comment: self.dbc.signal_comment(message.id, &signal.name).map(str::to_owned),
                });
            }
            if multiplexor.is_none()
                && let Some(s) = signals[first..].iter().find(|s| s.multiplex_value.is_some())
            {
                return Err(self.error(
                    self.index.signal_line(raw_id, &message.name, &s.name),
                    format!(
                        "signal {}.{} is multiplexed but the message has no multiplexor (M)",
                        message.name, s.name
                    ),
                ));
            }
            let (Ok(start), Ok(end)) = (u16::try_from(first), u16::try_from(signals.len())) else {
                return Err(self.error(line, "more than 65535 signals".into()));
            };
            exact.push((key, index));
            if let Some(pgn) = pgn
                && !by_pgn.iter().any(|(p, _)| *p == pgn)
            {
                by_pgn.push((pgn, index));
            }
            messages.push(MessageInfo {
                name: message.name.clone(),
                id,
                extended,
                j1939,
                pgn,
                size: message.size as u8,
                needed_len,
                signals: start..end,
                multiplexor,
                comment: self.dbc.message_comment(message.id).map(str::to_owned),
            });
        }

        for vd in &self.dbc.value_descriptions {
            if let ValueDescription::Signal { message_id, name, .. } = vd {
                let known = messages.iter().any(|m| {
                    let key = if m.extended { m.id | EXTENDED_KEY } else { m.id };
                    key == message_id.raw() && m.signal_ids().any(|s| signals[s.index()].name == *name)
                });
                if !known && message_id.raw() != INDEPENDENT_SIGNALS_ID {
                    warnings.push(format!(
                        "{}: VAL_ {} {name}: no such signal (ignored)",
                        self.path,
                        message_id.raw()
                    ));
                }
            }
        }
        exact.sort_unstable();
        by_pgn.sort_unstable();
        Ok(Decoder {
            source: self.path.to_owned(),
            messages,
            signals,
            exact,
            by_pgn,
            warnings,
        })
    }

    /// Whether 29-bit messages without their own `VFrameFormat` are J1939.
    fn j1939_default(&self) -> bool {
        let declared = |name: &str| {
            self.dbc.attribute_definitions.iter().any(|d| match d {
                AttributeDefinition::Plain(n, _) | AttributeDefinition::Message(n, _) => n == name,
                _ => false,
            })
        };
        if let Some(AttributeValue::String(p)) = self
            .dbc
            .attribute_values_database
            .iter()
            .find(|a| a.name == "ProtocolType")
            .map(|a| &a.value)
        {
            return p.eq_ignore_ascii_case("J1939");
        }
        if declared("ProtocolType") {
            // Declared with a default but no value: the default decides.
            if let Some(AttributeValue::String(p)) = self.dbc.attribute_default("ProtocolType") {
                return p.eq_ignore_ascii_case("J1939");
            }
        }
        if let Some(default) = self.dbc.attribute_default("VFrameFormat") {
            match self.frame_format_name(default).as_deref() {
                Some(f) if f.eq_ignore_ascii_case("J1939PG") => return true,
                Some(f) if f.eq_ignore_ascii_case("ExtendedCAN") => return false,
                _ => {}
            }
        }
        true
    }

    fn is_j1939(&self, id: MessageId, default: bool) -> bool {
        match self
            .dbc
            .message_attribute(id, "VFrameFormat")
            .and_then(|v| self.frame_format_name(v))
        {
            Some(name) => name.to_ascii_uppercase().contains("J1939"),
            None => default,
        }
    }

    /// The name of a `VFrameFormat` value (an enum index or a string).
    fn frame_format_name(&self, value: &AttributeValue) -> Option<String> {
        let values = self.dbc.attribute_definitions.iter().find_map(|d| match d {
            AttributeDefinition::Message(n, AttributeValueType::Enum(v)) if n == "VFrameFormat" => Some(v),
            _ => None,
        });
        let index = match value {
            AttributeValue::String(s) => return Some(s.clone()),
            AttributeValue::Uint(u) => usize::try_from(*u).ok()?,
            AttributeValue::Int(i) => usize::try_from(*i).ok()?,
            AttributeValue::Double(d) if *d >= 0.0 && d.fract() == 0.0 => *d as usize,
            AttributeValue::Double(_) => return None,
        };
        values?.get(index).cloned()
    }

    fn spn(&self, id: MessageId, signal: &str) -> Option<u32> {
        match self.dbc.signal_attribute(id, signal, "SPN")? {
            AttributeValue::Uint(u) => u32::try_from(*u).ok(),
            AttributeValue::Int(i) => u32::try_from(*i).ok(),
            AttributeValue::Double(d) if *d >= 0.0 && d.fract() == 0.0 => Some(*d as u32),
            _ => None,
        }
    }
}

fn numeric(v: NumericValue) -> f64 {
    match v {
        NumericValue::Uint(u) => u as f64,
        NumericValue::Int(i) => i as f64,
        NumericValue::Double(d) => d,
    }
}

fn order_digit(order: ByteOrder) -> char {
    match order {
        ByteOrder::LittleEndian => '1',
        ByteOrder::BigEndian => '0',
    }
}
