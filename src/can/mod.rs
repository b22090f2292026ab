//! Vehicle signals over CAN: classic CAN frames, a DBC-driven signal
//! decoder and encoder with J1939 semantics, candump logs, and a synthetic
//! service-day log for tests and the README's first command.
//!
//! The module is pure computation over frames: nothing here opens a
//! socket, so all of it is testable on a kernel without SocketCAN. The
//! daemon reads frames with `socketcan` (converted to [`RawFrame`] at the
//! edge, see [`frame`]) or from a candump log ([`candump`]), hands each one
//! to [`Decoder::decode`], and counts the [`DecodeOutcome`].
//!
//! - [`frame`]: [`RawFrame`], the classic CAN frame as decoded here, and
//!   its conversions to and from `socketcan::CanFrame`.
//! - [`address_claim`]: the J1939-81 NAME and address claim procedure,
//!   a pure state machine.
//! - [`j1939`]: 29-bit identifiers (priority, PGN, source address) and
//!   the SAE J1939-71 "error" / "not available" ranges.
//! - [`layout`]: where a signal's bits sit in the 8 data bytes (Intel and
//!   Motorola byte order, DBC's sawtooth bit numbering).
//! - [`dbc`]: loading a DBC file (`can-dbc` parser) and compiling it into a
//!   [`Decoder`].
//! - [`decode`]: the per-frame, allocation-free decoding path.
//! - [`encode`]: physical values to frames (logs, the CAN setpoint output).
//! - [`candump`]: reading and writing `candump -L` logs, streaming.
//! - [`logformat`]: the other text logs (candump's screen format, Vector
//!   ASC, PCAN TRC, CSV), detected from the content, read into the same
//!   records.
//!
//! The synthetic service day that `data/service-day.log` holds is made by
//! [`crate::sim::service_day`], beside this module: it is test and
//! demonstration data, not part of the CAN path.
//!
//! The default database is `config/bus.dbc` (J1939 / Bus-FMS messages AMB,
//! AMB2, DC1, DC2, the passenger counter, and the proprietary
//! `HVAC_SETPOINT` output); [`DEFAULT_DBC`] holds its text.

pub mod address_claim;
pub mod candump;
pub mod dbc;
pub mod decode;
pub mod encode;
pub mod frame;
pub mod j1939;
pub mod layout;
pub mod logformat;

pub use candump::{CandumpError, CandumpReader, CandumpRecord, FdFrame, LogFrame, Timestamp};
pub use dbc::DbcError;
pub use decode::{DecodeOutcome, Decoder, MessageIndex, MessageInfo, SignalId, SignalInfo, SignalReading};
pub use encode::{EncodeError, EncodedValue, MessageEncoder};
pub use frame::{FrameError, RawFrame};
pub use logformat::{LogFormat, LogReader};

/// The text of the default CAN database, `config/bus.dbc`, built into the
/// binary so that tests, the fuzz targets and the service-day generator
/// need no file path.
pub const DEFAULT_DBC: &str = include_str!("../../config/bus.dbc");

/// The file name [`DEFAULT_DBC`] came from, for error messages.
pub const DEFAULT_DBC_PATH: &str = "config/bus.dbc";
