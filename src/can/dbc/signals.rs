//! The signals of one message: each checked (one check per refusal about
//! a signal in the parent module's list) and turned into its decoding
//! form, and the message's multiplexing checked.

use can_dbc::{
    ByteOrder, Message, MessageId, MultiplexIndicator, NumericValue, Signal, SignalExtendedValueType, ValueType,
};

use super::{Compiler, DbcError, Tables};
use crate::can::decode::{MessageIndex, SignalId, SignalInfo, ValueKind};
use crate::can::j1939::MissingRule;
use crate::can::layout::BitLayout;

impl Compiler<'_> {
    /// The signals of one message, appended to the tables in DBC order;
    /// returns the bytes the message's signals need and its multiplexor.
    pub(super) fn compile_signals(
        &self,
        message: &Message,
        index: MessageIndex,
        j1939: bool,
        tables: &mut Tables,
    ) -> Result<(u8, Option<SignalId>), DbcError> {
        let first = tables.signals.len();
        let mut needed_len = 0u8;
        let mut multiplexor: Option<SignalId> = None;
        for signal in &message.signals {
            let sline = self.index.signal_line(message.id.raw(), &message.name, &signal.name);
            let info = self.compile_signal(message, signal, sline, index, j1939, &tables.signals[first..])?;
            let Ok(sid) = u16::try_from(tables.signals.len()) else {
                return Err(self.error(sline, "more than 65535 signals".into()));
            };
            if info.is_multiplexor {
                if multiplexor.is_some() {
                    return Err(self.error(sline, format!("message {} has two multiplexors", message.name)));
                }
                multiplexor = Some(SignalId(sid));
            }
            needed_len = needed_len.max(info.layout.bytes_needed);
            tables.signals.push(info);
        }
        Ok((needed_len, multiplexor))
    }

    /// One signal, checked (unique name among `siblings`, the signals of
    /// the message compiled so far; bits inside the message; float width;
    /// factor and offset) and turned into its decoding form.
    fn compile_signal(
        &self,
        message: &Message,
        signal: &Signal,
        sline: Option<usize>,
        index: MessageIndex,
        j1939: bool,
        siblings: &[SignalInfo],
    ) -> Result<SignalInfo, DbcError> {
        let what = format!("signal {}.{}", message.name, signal.name);
        if siblings.iter().any(|s| s.name == signal.name) {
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
        let kind = self.value_kind(message.id, signal);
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
        let (min, max) = declared_range(signal);
        let (multiplex_value, is_multiplexor) = match signal.multiplexer_indicator {
            MultiplexIndicator::Plain => (None, false),
            MultiplexIndicator::Multiplexor => (None, true),
            MultiplexIndicator::MultiplexedSignal(v) => (Some(v), false),
            // Skipped before compiling (extended multiplexing).
            MultiplexIndicator::MultiplexorAndMultiplexedSignal(v) => (Some(v), true),
        };
        let missing = if j1939 && kind == ValueKind::Unsigned {
            MissingRule::for_j1939_unsigned(layout.bits)
        } else {
            MissingRule::None
        };
        Ok(SignalInfo {
            name: signal.name.clone(),
            message: index,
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
        })
    }

    /// How a signal's raw bits are read: IEEE float if `SIG_VALTYPE_` says
    /// so, otherwise the signed or unsigned integer of its definition.
    fn value_kind(&self, id: MessageId, signal: &Signal) -> ValueKind {
        match self.dbc.extended_value_type_for_signal(id, &signal.name) {
            Some(SignalExtendedValueType::IEEEfloat32Bit) => ValueKind::Float32,
            Some(SignalExtendedValueType::IEEEdouble64bit) => ValueKind::Float64,
            _ => match signal.value_type {
                ValueType::Signed => ValueKind::Signed,
                ValueType::Unsigned => ValueKind::Unsigned,
            },
        }
    }

    /// Refuse a message without multiplexor that has multiplexed signals
    /// (`signals`, the message's compiled signals).
    pub(super) fn check_no_orphan_multiplexed(
        &self,
        message: &Message,
        signals: &[SignalInfo],
    ) -> Result<(), DbcError> {
        if let Some(s) = signals.iter().find(|s| s.multiplex_value.is_some()) {
            return Err(self.error(
                self.index.signal_line(message.id.raw(), &message.name, &s.name),
                format!(
                    "signal {}.{} is multiplexed but the message has no multiplexor (M)",
                    message.name, s.name
                ),
            ));
        }
        Ok(())
    }
}

/// A signal's `[min|max]`, or none when the DBC leaves it open (`[0|0]`)
/// or gives an empty or undefined range.
fn declared_range(signal: &Signal) -> (Option<f64>, Option<f64>) {
    let (min, max) = (numeric(signal.min), numeric(signal.max));
    if (min == 0.0 && max == 0.0) || min > max || min.is_nan() || max.is_nan() {
        (None, None)
    } else {
        (Some(min), Some(max))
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
