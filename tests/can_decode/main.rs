//! The CAN decoding path without a socket: hand-computed frames for every
//! signal of the default DBC (`config/bus.dbc`), Intel and Motorola
//! signals at odd start bits from a small test DBC, J1939 PGN matching,
//! every outcome bucket, the candump parser and writer, the encoder, and
//! the committed synthetic service-day log (regenerated and compared byte
//! for byte; `UPDATE_SERVICE_DAY=1` rewrites it).
//!
//! Hand computations are in the comments next to each frame: byte n is
//! `data[n - 1]`, DBC bit b is bit b % 8 of byte b / 8 (0-based).

use std::path::PathBuf;

use hvac_setpoint::can::candump::{self, parse_line};
use hvac_setpoint::can::{
    CandumpReader, DEFAULT_DBC, DEFAULT_DBC_PATH, DecodeOutcome, Decoder, LogFrame, RawFrame, SignalId, SignalReading,
    Timestamp,
};
use hvac_setpoint::sim::service_day::{self, Expected, ServiceDayConfig};
use proptest::prelude::*;

mod candump_log;
mod default_dbc;
mod properties;
mod service_day_log;
mod test_dbc;

fn default_decoder() -> Decoder {
    Decoder::from_dbc_str(DEFAULT_DBC, DEFAULT_DBC_PATH).expect("the default DBC compiles")
}

fn ext(id: u32, data: &[u8]) -> RawFrame {
    RawFrame::new_extended(id, data).expect("valid frame")
}

/// Decode a frame into (qualified signal name, reading) pairs.
fn decode_all(dec: &Decoder, frame: &RawFrame) -> (DecodeOutcome, Vec<(String, SignalReading)>) {
    let mut got = Vec::new();
    let outcome = dec.decode(frame, |id, r| got.push((dec.qualified_name(id), r)));
    (outcome, got)
}

fn reading(dec: &Decoder, frame: &RawFrame, name: &str) -> SignalReading {
    let (outcome, got) = decode_all(dec, frame);
    assert!(
        matches!(outcome, DecodeOutcome::Decoded { .. }),
        "{frame:?}: {outcome:?}"
    );
    got.into_iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("{name} not decoded from {frame:?}"))
        .1
}

fn assert_value(r: SignalReading, want: f64, what: &str) {
    match r {
        SignalReading::Value(v) => assert!((v - want).abs() < 1e-9, "{what}: decoded {v}, expected {want}"),
        other => panic!("{what}: decoded {other:?}, expected {want}"),
    }
}
