//! The per-frame decoding path: a compiled CAN database ([`Decoder`], built
//! from a DBC file by [`super::dbc`]) turns one [`RawFrame`] into its
//! signals' physical values, without allocating.
//!
//! Every frame lands in exactly one [`DecodeOutcome`] bucket: error frame,
//! remote frame, invalid (not a classic CAN frame), unknown identifier,
//! wrong DLC (shorter than the message's signals need), or decoded. A
//! decoded signal is a [`SignalReading`]: a physical value (raw × factor +
//! offset), or — for J1939 parameters — "not available" or "error", which
//! are never numbers (see [`super::j1939`]).
//!
//! Matching: first the exact identifier (11-bit, or 29-bit with priority
//! and source address as in the DBC); then, for a 29-bit frame, the PGN of
//! the J1939 messages, whatever the priority, source address and PDU1
//! destination. When two J1939 messages of the database share a PGN (the
//! same PG from two senders), a frame from a third sender takes the first
//! one in file order.

use super::frame::{MAX_DATA_LEN, RawFrame};
use super::j1939::{self, MissingRule, RawClass};
use super::layout::BitLayout;

/// A signal of the database (index into [`Decoder::signals`]). Valid only
/// for the [`Decoder`] that issued it: after loading a new DBC, look the
/// signals up again.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SignalId(pub(crate) u16);

/// A message of the database (index into [`Decoder::messages`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MessageIndex(pub(crate) u16);

impl SignalId {
    /// The position of the signal in [`Decoder::signals`], for per-signal
    /// tables on the caller's side.
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

impl MessageIndex {
    /// The position of the message in [`Decoder::messages`].
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

/// One decoded signal value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SignalReading {
    /// The physical value: raw × factor + offset, in the signal's unit.
    Value(f64),
    /// J1939 "not available" (all ones): the sender has no value.
    NotAvailable,
    /// J1939 "error" indicator (or a reserved / parameter-specific code),
    /// or a non-finite IEEE float signal: the sender's value is unusable.
    Error,
}

impl SignalReading {
    /// The physical value, if there is one.
    pub const fn value(self) -> Option<f64> {
        match self {
            SignalReading::Value(v) => Some(v),
            _ => None,
        }
    }
}

/// What [`Decoder::decode`] did with a frame: exactly one bucket per frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecodeOutcome {
    /// The frame matched `message`; `signals` signals were reported to the
    /// callback (fewer than the message has when it is multiplexed).
    Decoded { message: MessageIndex, signals: u16 },
    /// No message of the database has this identifier (or PGN).
    UnknownId,
    /// The frame matched `message` but carries fewer bytes than its signals
    /// need; nothing was reported.
    WrongDlc {
        message: MessageIndex,
        needed_len: u8,
        got_len: u8,
    },
    /// An error frame (controller/driver status, not a message).
    ErrorFrame,
    /// A remote transmission request.
    RemoteFrame,
    /// Not a valid classic CAN frame (identifier too wide, length above 8).
    Invalid,
}

/// How a signal's raw bits become a number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValueKind {
    Unsigned,
    Signed,
    /// IEEE 754 binary32 (`SIG_VALTYPE_ … : 1`), 32 bits.
    Float32,
    /// IEEE 754 binary64 (`SIG_VALTYPE_ … : 2`), 64 bits.
    Float64,
}

/// Everything known about one signal.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalInfo {
    pub name: String,
    pub message: MessageIndex,
    pub layout: BitLayout,
    pub kind: ValueKind,
    pub factor: f64,
    pub offset: f64,
    /// The DBC's physical range `[min|max]`; `None` when the DBC leaves it
    /// open (`[0|0]`).
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub unit: String,
    /// `VAL_` descriptions: raw value → label.
    pub value_table: Vec<(i64, String)>,
    /// The J1939 SPN from the DBC attribute `SPN`, if any.
    pub spn: Option<u32>,
    /// How J1939 "error" / "not available" raw values are recognised.
    pub missing: MissingRule,
    /// Multiplexed signal: decoded only when the message's multiplexor has
    /// this raw value.
    pub multiplex_value: Option<u64>,
    /// The signal is the message's multiplexor (`M`).
    pub is_multiplexor: bool,
    /// The DBC comment (`CM_ SG_`), if any.
    pub comment: Option<String>,
}

/// Everything known about one message.
#[derive(Clone, Debug, PartialEq)]
pub struct MessageInfo {
    pub name: String,
    /// The identifier as in the DBC, without flag bits.
    pub id: u32,
    pub extended: bool,
    /// Matched by PGN, and its unsigned signals follow the J1939 ranges.
    pub j1939: bool,
    /// The PGN, for a J1939 message.
    pub pgn: Option<u32>,
    /// The DBC's message length in bytes.
    pub size: u8,
    /// The frame length the signals need (≤ `size`).
    pub needed_len: u8,
    /// The message's signals: `signals.start .. signals.end` in
    /// [`Decoder::signals`].
    pub signals: std::ops::Range<u16>,
    pub multiplexor: Option<SignalId>,
    /// The DBC comment (`CM_ BO_`), if any.
    pub comment: Option<String>,
}

impl MessageInfo {
    /// The ids of the message's signals, in DBC order.
    pub fn signal_ids(&self) -> impl Iterator<Item = SignalId> + '_ {
        self.signals.clone().map(SignalId)
    }
}

/// A compiled CAN database. Build it with [`Decoder::from_dbc_str`] or
/// [`Decoder::from_dbc_file`]; it is immutable and `Send + Sync`.
#[derive(Clone, Debug)]
pub struct Decoder {
    pub(crate) source: String,
    pub(crate) messages: Vec<MessageInfo>,
    pub(crate) signals: Vec<SignalInfo>,
    /// Sorted (key, message): key = id, with bit 31 set for 29-bit ids.
    pub(crate) exact: Vec<(u32, u16)>,
    /// Sorted (PGN, message) of the J1939 messages, first in file order
    /// per PGN.
    pub(crate) by_pgn: Vec<(u32, u16)>,
    pub(crate) warnings: Vec<String>,
}

/// Bit 31 marks a 29-bit id in the lookup keys (as in DBC files).
pub(crate) const EXTENDED_KEY: u32 = 1 << 31;

impl Decoder {
    /// Decode one frame: `on_signal` is called once per decoded signal,
    /// in DBC order (a multiplexed message: the multiplexor and the signals
    /// of its current value). Never panics, never allocates.
    ///
    /// J1939 AMB (PGN 65269) with the ambient air temperature (SPN 171) at
    /// −3 °C: raw (−3 + 273)/0.03125 = 8640 = 0x21C0 in bytes 4–5, Intel
    /// order; the other signals all ones, "not available":
    ///
    /// ```
    /// use hvac_setpoint::can::{DEFAULT_DBC, DEFAULT_DBC_PATH, DecodeOutcome, Decoder, RawFrame, SignalReading};
    ///
    /// let dec = Decoder::from_dbc_str(DEFAULT_DBC, DEFAULT_DBC_PATH)?;
    /// let ambient = dec.signal("AMB", "AmbientAirTemp").unwrap();
    /// let frame = RawFrame::new_extended(0x18FE_F517, &[0xFF, 0xFF, 0xFF, 0xC0, 0x21, 0xFF, 0xFF, 0xFF]).unwrap();
    /// let mut got = None;
    /// let outcome = dec.decode(&frame, |id, r| {
    ///     if id == ambient {
    ///         got = Some(r);
    ///     }
    /// });
    /// assert!(matches!(outcome, DecodeOutcome::Decoded { .. }));
    /// assert_eq!(got, Some(SignalReading::Value(-3.0)));
    /// # Ok::<(), hvac_setpoint::can::DbcError>(())
    /// ```
    pub fn decode<F>(&self, frame: &RawFrame, mut on_signal: F) -> DecodeOutcome
    where
        F: FnMut(SignalId, SignalReading),
    {
        if frame.error {
            return DecodeOutcome::ErrorFrame;
        }
        if frame.remote {
            return DecodeOutcome::RemoteFrame;
        }
        if frame.validate().is_err() {
            return DecodeOutcome::Invalid;
        }
        let Some(message_index) = self.match_frame(frame) else {
            return DecodeOutcome::UnknownId;
        };
        let Some(message) = self.messages.get(usize::from(message_index.0)) else {
            return DecodeOutcome::UnknownId;
        };
        let len = frame.len.min(MAX_DATA_LEN);
        if len < message.needed_len {
            return DecodeOutcome::WrongDlc {
                message: message_index,
                needed_len: message.needed_len,
                got_len: len,
            };
        }
        let data = &frame.data;
        let mux_value = message
            .multiplexor
            .and_then(|id| self.signals.get(id.index()))
            .map(|s| s.layout.extract(data));
        let mut count = 0u16;
        let first = usize::from(message.signals.start);
        let last = usize::from(message.signals.end);
        let signals = self.signals.get(first..last).unwrap_or_default();
        for (offset, signal) in signals.iter().enumerate() {
            if let Some(wanted) = signal.multiplex_value
                && mux_value != Some(wanted)
            {
                continue;
            }
            let id = SignalId((first + offset) as u16);
            on_signal(id, signal.read(data));
            count += 1;
        }
        DecodeOutcome::Decoded {
            message: message_index,
            signals: count,
        }
    }

    /// The message a frame belongs to (exact id first, then J1939 PGN).
    pub fn match_frame(&self, frame: &RawFrame) -> Option<MessageIndex> {
        let key = if frame.extended {
            frame.id | EXTENDED_KEY
        } else {
            frame.id
        };
        if let Ok(i) = self.exact.binary_search_by_key(&key, |&(k, _)| k) {
            return Some(MessageIndex(self.exact[i].1));
        }
        if frame.extended {
            let pgn = j1939::pgn_of(frame.id);
            if let Ok(i) = self.by_pgn.binary_search_by_key(&pgn, |&(p, _)| p) {
                return Some(MessageIndex(self.by_pgn[i].1));
            }
        }
        None
    }

    /// A signal by message name and signal name.
    pub fn signal(&self, message: &str, signal: &str) -> Option<SignalId> {
        let m = self.message(message)?;
        self.signal_in(m, signal)
    }

    /// A signal by the PGN of its (J1939) message and its name.
    pub fn signal_by_pgn(&self, pgn: u32, signal: &str) -> Option<SignalId> {
        let m = self.message_by_pgn(pgn)?;
        self.signal_in(m, signal)
    }

    /// A signal by its J1939 SPN (DBC attribute `SPN`); the first in file
    /// order if several messages carry it.
    pub fn signal_by_spn(&self, spn: u32) -> Option<SignalId> {
        self.signals
            .iter()
            .position(|s| s.spn == Some(spn))
            .map(|i| SignalId(i as u16))
    }

    /// A signal of a message, by name.
    pub fn signal_in(&self, message: MessageIndex, signal: &str) -> Option<SignalId> {
        let m = self.messages.get(message.index())?;
        m.signal_ids().find(|id| self.signals[id.index()].name == signal)
    }

    /// A message by name.
    pub fn message(&self, name: &str) -> Option<MessageIndex> {
        self.messages
            .iter()
            .position(|m| m.name == name)
            .map(|i| MessageIndex(i as u16))
    }

    /// The J1939 message a PGN selects (as a frame with that PGN would).
    pub fn message_by_pgn(&self, pgn: u32) -> Option<MessageIndex> {
        self.by_pgn
            .binary_search_by_key(&pgn, |&(p, _)| p)
            .ok()
            .map(|i| MessageIndex(self.by_pgn[i].1))
    }

    /// All signals; [`SignalId::index`] is the position here.
    pub fn signals(&self) -> &[SignalInfo] {
        &self.signals
    }

    /// All messages; [`MessageIndex::index`] is the position here.
    pub fn messages(&self) -> &[MessageInfo] {
        &self.messages
    }

    /// One signal's description.
    pub fn signal_info(&self, id: SignalId) -> &SignalInfo {
        &self.signals[id.index()]
    }

    /// One message's description.
    pub fn message_info(&self, id: MessageIndex) -> &MessageInfo {
        &self.messages[id.index()]
    }

    /// "MESSAGE.SIGNAL", for logs.
    pub fn qualified_name(&self, id: SignalId) -> String {
        let s = self.signal_info(id);
        format!("{}.{}", self.messages[s.message.index()].name, s.name)
    }

    /// The `VAL_` label of a physical value of a signal (the raw value is
    /// recovered through factor and offset), if the table has one.
    pub fn label(&self, id: SignalId, physical: f64) -> Option<&str> {
        let s = self.signals.get(id.index())?;
        let raw = ((physical - s.offset) / s.factor).round();
        if !raw.is_finite() {
            return None;
        }
        let raw = raw as i64;
        s.value_table
            .iter()
            .find(|(v, _)| *v == raw)
            .map(|(_, label)| label.as_str())
    }

    /// Where the database came from (file path or the name given to
    /// [`Decoder::from_dbc_str`]).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// What the compiler skipped or found doubtful (a CAN FD message, an
    /// extended-multiplexed message, a value table for an unknown signal):
    /// one line each, for the daemon's log.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }
}

impl SignalInfo {
    /// The reading of this signal in 8 data bytes.
    #[inline]
    pub fn read(&self, data: &[u8; 8]) -> SignalReading {
        let number = match self.kind {
            ValueKind::Unsigned => {
                let raw = self.layout.extract(data);
                match self.missing.classify(raw) {
                    RawClass::Valid => raw as f64,
                    RawClass::Error => return SignalReading::Error,
                    RawClass::NotAvailable => return SignalReading::NotAvailable,
                }
            }
            ValueKind::Signed => self.layout.extract_signed(data) as f64,
            ValueKind::Float32 => {
                let v = f64::from(f32::from_bits(self.layout.extract(data) as u32));
                if !v.is_finite() {
                    return SignalReading::Error;
                }
                v
            }
            ValueKind::Float64 => {
                let v = f64::from_bits(self.layout.extract(data));
                if !v.is_finite() {
                    return SignalReading::Error;
                }
                v
            }
        };
        let physical = number * self.factor + self.offset;
        if physical.is_finite() {
            SignalReading::Value(physical)
        } else {
            SignalReading::Error
        }
    }

    /// One least significant bit in physical units (|factor|).
    pub fn resolution(&self) -> f64 {
        self.factor.abs()
    }
}
