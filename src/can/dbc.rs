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
//! The compiler runs message by message: a message is skipped or checked
//! against those before it, its signals are compiled and checked
//! (`dbc/signals.rs`, one check per refusal about a signal), and it joins
//! the lookup indices; the per-frame decoding is `decode.rs`.

use std::path::Path;

use can_dbc::{
    AttributeDefinition, AttributeValue, AttributeValueType, Dbc, Message, MessageId, MultiplexIndicator,
    ValueDescription,
};
use thiserror::Error;

use super::decode::{Decoder, EXTENDED_KEY, MessageIndex, MessageInfo, SignalInfo};
use super::frame::{MAX_DATA_LEN, STANDARD_ID_MAX};
use super::j1939;

mod signals;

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

/// What the compiler has built so far, message by message: the tables
/// and lookup indices of the [`Decoder`], and the warnings.
#[derive(Default)]
struct Tables {
    messages: Vec<MessageInfo>,
    signals: Vec<SignalInfo>,
    /// (id with the extended flag, message), in DBC order until sorted.
    exact: Vec<(u32, u16)>,
    /// (PGN, first J1939 message with it), in DBC order until sorted.
    by_pgn: Vec<(u32, u16)>,
    warnings: Vec<String>,
}

impl Tables {
    /// The finished decoder: the lookup indices sorted for binary search.
    fn into_decoder(mut self, source: &str) -> Decoder {
        self.exact.sort_unstable();
        self.by_pgn.sort_unstable();
        Decoder {
            source: source.to_owned(),
            messages: self.messages,
            signals: self.signals,
            exact: self.exact,
            by_pgn: self.by_pgn,
            warnings: self.warnings,
        }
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

    /// Compile the database: each message in turn (skipped with a warning,
    /// refused, or added with its signals), then the `VAL_` tables that
    /// name no compiled signal, then the sorted lookup indices.
    fn compile(&self) -> Result<Decoder, DbcError> {
        let mut tables = Tables::default();
        let j1939_default = self.j1939_default();
        for message in &self.dbc.messages {
            let raw_id = message.id.raw();
            if raw_id == INDEPENDENT_SIGNALS_ID {
                continue;
            }
            let line = self.index.message_line(raw_id, &message.name);
            if let Some(warning) = self.unsupported(message, line) {
                tables.warnings.push(warning);
                continue;
            }
            self.compile_message(message, line, j1939_default, &mut tables)?;
        }
        let orphans = self.orphan_value_tables(&tables);
        tables.warnings.extend(orphans);
        Ok(tables.into_decoder(self.path))
    }

    /// Why a message is skipped rather than compiled (CAN FD size, extended
    /// multiplexing), as the warning to keep; `None` if it is compiled.
    fn unsupported(&self, message: &Message, line: Option<usize>) -> Option<String> {
        if message.size > u64::from(MAX_DATA_LEN) {
            return Some(format!(
                "{}:{}: message {} ({} bytes) skipped: only classic CAN frames of up to \
                 8 bytes are decoded (CAN FD, J1939 transport protocol)",
                self.path,
                line.unwrap_or(0),
                message.name,
                message.size
            ));
        }
        if self.dbc.extended_multiplex.iter().any(|x| x.message_id == message.id)
            || message.signals.iter().any(|s| {
                matches!(
                    s.multiplexer_indicator,
                    MultiplexIndicator::MultiplexorAndMultiplexedSignal(_)
                )
            })
        {
            return Some(format!(
                "{}:{}: message {} skipped: extended multiplexing is not supported",
                self.path,
                line.unwrap_or(0),
                message.name
            ));
        }
        None
    }

    /// One message: its identity checked against those compiled before, its
    /// signals compiled, its multiplexing checked, and the message added to
    /// the tables and the lookup indices.
    fn compile_message(
        &self,
        message: &Message,
        line: Option<usize>,
        j1939_default: bool,
        tables: &mut Tables,
    ) -> Result<(), DbcError> {
        let (id, extended) = match message.id {
            MessageId::Standard(id) => (u32::from(id), false),
            MessageId::Extended(id) => (id, true),
        };
        let key = if extended { id | EXTENDED_KEY } else { id };
        self.check_identity(message, key, line, tables)?;
        let Ok(index) = u16::try_from(tables.messages.len()) else {
            return Err(self.error(line, "more than 65535 messages".into()));
        };
        let j1939 = extended && self.is_j1939(message.id, j1939_default);
        let pgn = j1939.then(|| j1939::pgn_of(id));

        let first = tables.signals.len();
        let (needed_len, multiplexor) = self.compile_signals(message, MessageIndex(index), j1939, tables)?;
        if multiplexor.is_none() {
            self.check_no_orphan_multiplexed(message, &tables.signals[first..])?;
        }
        let (Ok(start), Ok(end)) = (u16::try_from(first), u16::try_from(tables.signals.len())) else {
            return Err(self.error(line, "more than 65535 signals".into()));
        };
        tables.exact.push((key, index));
        if let Some(pgn) = pgn
            && !tables.by_pgn.iter().any(|(p, _)| *p == pgn)
        {
            tables.by_pgn.push((pgn, index));
        }
        tables.messages.push(MessageInfo {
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
        Ok(())
    }

    /// Refuse a message whose id (`key`, with the extended flag) or name is
    /// already taken by a compiled message.
    fn check_identity(
        &self,
        message: &Message,
        key: u32,
        line: Option<usize>,
        tables: &Tables,
    ) -> Result<(), DbcError> {
        if let Some(&(_, other)) = tables.exact.iter().find(|(k, _)| *k == key) {
            return Err(self.error(
                line,
                format!(
                    "message {}: id {} is already used by message {}",
                    message.name,
                    message.id.raw(),
                    tables.messages[usize::from(other)].name
                ),
            ));
        }
        if tables.messages.iter().any(|m| m.name == message.name) {
            return Err(self.error(line, format!("message name {} is defined twice", message.name)));
        }
        Ok(())
    }

    /// The warnings for `VAL_` tables that name no compiled signal (those
    /// of the pseudo message for independent signals aside).
    fn orphan_value_tables(&self, tables: &Tables) -> Vec<String> {
        let mut warnings = Vec::new();
        for vd in &self.dbc.value_descriptions {
            if let ValueDescription::Signal { message_id, name, .. } = vd {
                let known = tables.messages.iter().any(|m| {
                    let key = if m.extended { m.id | EXTENDED_KEY } else { m.id };
                    key == message_id.raw() && m.signal_ids().any(|s| tables.signals[s.index()].name == *name)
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
        warnings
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
