//! candump logs as `candump -L` writes them (and `canplayer` replays
//! them): one frame per line, `(seconds.micros) interface frame`, e.g.
//!
//! ```text
//! (1700000000.123456) vcan0 18FEF517#0011223344556677
//! (1700000000.123789) vcan0 123#R
//! (1700000000.124000) vcan0 20000004#000C000000000000
//! (1700000000.124100) vcan0 321##1AABBCC
//! ```
//!
//! Frame syntax (can-utils `lib.c`): 3 hex digits for an 11-bit id, 8 for
//! a 29-bit id, or 8 with `CAN_ERR_FLAG` (0x20000000) for an error frame;
//! `#`; then the data as hex byte pairs (0 to 8 bytes, `.` separators
//! allowed), or `R` plus an optional length digit for a remote frame. A
//! classic frame with 8 bytes may carry `_` and a raw DLC 9–F (`len8_dlc`);
//! it is read as the 8-byte frame it is. `##` starts a CAN FD frame (a
//! flags nibble, then up to 64 bytes): it is parsed into [`FdFrame`] so the
//! caller can count it as unsupported. A trailing direction token `R` / `T`
//! (`candump -x`) is accepted and dropped, and blank lines are skipped.
//! Anything else is a [`CandumpError`] naming the 1-based line and what is
//! wrong.
//!
//! [`CandumpReader`] streams records from any `BufRead` (a long log is
//! never loaded whole, and no line may grow past a candump line's size); [`write_record`] writes the same format back, so
//! parse → write is the identity on what candump writes.

use std::fmt::Write as _;
use std::io::{self, BufRead, Write};

use thiserror::Error;

use super::frame::{EXTENDED_ID_MAX, RawFrame, STANDARD_ID_MAX};
use crate::bounded_io::{Line, LineReader, caps};

/// `CAN_ERR_FLAG` in the 8-digit id of an error frame.
pub const CAN_ERR_FLAG: u32 = 0x2000_0000;
/// The other SocketCAN flag bits, which never appear in an id field.
const CAN_EFF_RTR_FLAGS: u32 = 0xC000_0000;

/// A log timestamp: seconds and microseconds since the Unix epoch (kept
/// as integers so a write/parse round trip is exact).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Timestamp {
    pub secs: u64,
    /// 0..=999_999.
    pub micros: u32,
}

impl Timestamp {
    /// From seconds and microseconds (micros above 999,999 carry over).
    pub const fn new(secs: u64, micros: u32) -> Timestamp {
        Timestamp {
            secs: secs + (micros / 1_000_000) as u64,
            micros: micros % 1_000_000,
        }
    }

    /// From a microsecond count since the epoch.
    pub const fn from_micros(total: u64) -> Timestamp {
        Timestamp {
            secs: total / 1_000_000,
            micros: (total % 1_000_000) as u32,
        }
    }

    /// Microseconds since the epoch.
    pub const fn as_micros(self) -> u64 {
        self.secs * 1_000_000 + self.micros as u64
    }

    /// Seconds since the epoch as a float (µs resolution is kept up to
    /// about the year 2255).
    pub fn as_secs_f64(self) -> f64 {
        self.secs as f64 + f64::from(self.micros) * 1e-6
    }
}

/// A CAN FD frame from a log (not decoded: the database is classic CAN).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FdFrame {
    pub id: u32,
    pub extended: bool,
    /// The FD flags nibble (`CANFD_BRS` 0x1, `CANFD_ESI` 0x2).
    pub flags: u8,
    /// 0..=8, 12, 16, 20, 24, 32, 48 or 64.
    pub len: u8,
    pub data: [u8; 64],
}

impl FdFrame {
    /// The data bytes carried.
    pub fn payload(&self) -> &[u8] {
        &self.data[..usize::from(self.len.min(64))]
    }
}

/// What a log line carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogFrame {
    /// A classic CAN frame (data, remote or error).
    Can(RawFrame),
    /// A CAN FD frame: parsed, but unsupported by the decoder.
    Fd(FdFrame),
}

/// One log line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CandumpRecord {
    pub timestamp: Timestamp,
    pub interface: String,
    pub frame: LogFrame,
    /// The 1-based line number in the log.
    pub line: usize,
}

/// A log line that cannot be read.
#[derive(Debug, Error)]
pub enum CandumpError {
    #[error("line {line}: {reason}")]
    Malformed { line: usize, reason: String },
    #[error("line {line}: cannot read the log: {source}")]
    Io { line: usize, source: io::Error },
}

impl CandumpError {
    /// The 1-based line the error is about.
    pub fn line(&self) -> usize {
        match self {
            CandumpError::Malformed { line, .. } | CandumpError::Io { line, .. } => *line,
        }
    }
}

/// Parse one line; `Ok(None)` for a blank line. `line_no` (1-based) goes
/// into the record and into errors.
pub fn parse_line(text: &str, line_no: usize) -> Result<Option<CandumpRecord>, CandumpError> {
    let bad = |reason: String| CandumpError::Malformed { line: line_no, reason };
    let text = text.trim_end_matches(['\n', '\r']);
    if text.trim().is_empty() {
        return Ok(None);
    }
    let mut fields = text.split_ascii_whitespace();
    let stamp = fields.next().unwrap_or_default();
    let timestamp = parse_timestamp(stamp).map_err(|r| bad(format!("{r} in `{stamp}`")))?;
    let interface = fields
        .next()
        .ok_or_else(|| bad("missing the interface name after the timestamp".into()))?;
    let frame_text = fields
        .next()
        .ok_or_else(|| bad(format!("missing the frame after the interface `{interface}`")))?;
    match fields.next() {
        None | Some("R") | Some("T") => {}
        Some(extra) => {
            return Err(bad(format!(
                "unexpected `{extra}` after the frame (only a direction R or T may follow)"
            )));
        }
    }
    if let Some(extra) = fields.next() {
        return Err(bad(format!("unexpected `{extra}` at the end of the line")));
    }
    let frame = parse_frame(frame_text).map_err(|r| bad(format!("{r} in `{frame_text}`")))?;
    Ok(Some(CandumpRecord {
        timestamp,
        interface: interface.to_owned(),
        frame,
        line: line_no,
    }))
}

fn parse_timestamp(s: &str) -> Result<Timestamp, String> {
    let inner = s
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .ok_or("expected a timestamp `(seconds.micros)`")?;
    let (secs, frac) = inner
        .split_once('.')
        .ok_or("expected a timestamp `(seconds.micros)` with a decimal point")?;
    if secs.is_empty() || !secs.bytes().all(|b| b.is_ascii_digit()) {
        return Err("the timestamp's seconds are not a decimal number".into());
    }
    if frac.is_empty() || frac.len() > 6 || !frac.bytes().all(|b| b.is_ascii_digit()) {
        return Err("the timestamp needs 1 to 6 decimal digits after the point".into());
    }
    let secs: u64 = secs
        .parse()
        .map_err(|_| "the timestamp's seconds are out of range".to_owned())?;
    let mut micros: u32 = frac.parse().map_err(|_| "bad timestamp fraction".to_owned())?;
    for _ in frac.len()..6 {
        micros *= 10;
    }
    Ok(Timestamp { secs, micros })
}

fn hex_value(s: &str) -> Option<u32> {
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    u32::from_str_radix(s, 16).ok()
}

fn nibble(b: u8) -> Option<u8> {
    (b as char).to_digit(16).map(|d| d as u8)
}

/// Hex byte pairs with optional `.` separators into `out`; the count.
fn parse_bytes(s: &str, out: &mut [u8]) -> Result<usize, String> {
    let mut n = 0;
    let bytes = s.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'.' {
            i += 1;
            continue;
        }
        let hi = nibble(bytes[i]).ok_or_else(|| format!("`{}` is not a hex digit", bytes[i] as char))?;
        let lo = bytes.get(i + 1).ok_or("odd number of hex digits in the data")?;
        let lo = nibble(*lo).ok_or_else(|| format!("`{}` is not a hex digit", *lo as char))?;
        if n >= out.len() {
            return Err(format!("more than {} data bytes", out.len()));
        }
        out[n] = hi << 4 | lo;
        n += 1;
        i += 2;
    }
    Ok(n)
}

/// The CAN FD lengths.
const FD_LENGTHS: [usize; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64];

/// Parse the frame field `ID#DATA` (see the module documentation).
pub fn parse_frame(s: &str) -> Result<LogFrame, String> {
    let (id_text, rest) = s.split_once('#').ok_or("expected `ID#DATA`")?;
    let id = hex_value(id_text).ok_or("the id is not hexadecimal")?;
    let (id, extended, error) = match id_text.len() {
        3 => {
            if id > STANDARD_ID_MAX {
                return Err(format!("11-bit id {id:03X} is above 7FF"));
            }
            (id, false, false)
        }
        8 if id & CAN_ERR_FLAG != 0 => {
            if id & CAN_EFF_RTR_FLAGS != 0 {
                return Err("an error frame id has no EFF/RTR flag bits".into());
            }
            (id & !CAN_ERR_FLAG, false, true)
        }
        8 => {
            if id > EXTENDED_ID_MAX {
                return Err(format!("29-bit id {id:08X} is above 1FFFFFFF"));
            }
            (id, true, false)
        }
        n => {
            return Err(format!(
                "the id has {n} hex digits; candump writes 3 (11-bit) or 8 (29-bit or error frame)"
            ));
        }
    };
    if let Some(fd) = rest.strip_prefix('#') {
        if error {
            return Err("an error frame cannot be a CAN FD frame".into());
        }
        if rest.starts_with("##") {
            return Err("CAN XL frames (`###`) are not supported".into());
        }
        let mut chars = fd.bytes();
        let flags = chars
            .next()
            .and_then(nibble)
            .ok_or("a CAN FD frame needs a flags digit after `##`")?;
        let mut data = [0u8; 64];
        let len = parse_bytes(&fd[1..], &mut data)?;
        if !FD_LENGTHS.contains(&len) {
            return Err(format!("{len} bytes is not a CAN FD length"));
        }
        return Ok(LogFrame::Fd(FdFrame {
            id,
            extended,
            flags,
            len: len as u8,
            data,
        }));
    }
    if let Some(dlc) = rest.strip_prefix('R') {
        if error {
            return Err("an error frame cannot be a remote frame".into());
        }
        let len = match dlc.as_bytes() {
            [] => 0,
            [d @ b'0'..=b'8'] => d - b'0',
            // A len8_dlc suffix on a remote frame: `R8_9` … `R8_F`.
            [b'8', b'_', d] if nibble(*d).is_some_and(|v| v > 8) => 8,
            _ => return Err("a remote frame is `ID#R` or `ID#R<length 0-8>`".into()),
        };
        return RawFrame::new_remote(id, extended, len)
            .map(LogFrame::Can)
            .ok_or_else(|| format!("{id:#X} is not a valid remote frame id"));
    }
    let (data_text, dlc) = match rest.split_once('_') {
        Some((d, dlc)) => (d, Some(dlc)),
        None => (rest, None),
    };
    let mut data = [0u8; 8];
    let len = parse_bytes(data_text, &mut data)?;
    if let Some(dlc) = dlc {
        let valid = len == 8 && dlc.len() == 1 && nibble(dlc.as_bytes()[0]).is_some_and(|v| v > 8);
        if !valid {
            return Err("a `_<DLC>` suffix needs 8 data bytes and a DLC digit 9-F".into());
        }
    }
    Ok(LogFrame::Can(RawFrame {
        id,
        extended,
        remote: false,
        error,
        len: len as u8,
        data,
    }))
}

/// Format the frame field as candump does (upper-case hex).
pub fn format_frame(frame: &LogFrame) -> String {
    let mut s = String::with_capacity(32);
    match frame {
        LogFrame::Can(f) => {
            if f.error {
                let _ = write!(s, "{:08X}#", f.id | CAN_ERR_FLAG);
            } else if f.extended {
                let _ = write!(s, "{:08X}#", f.id);
            } else {
                let _ = write!(s, "{:03X}#", f.id);
            }
            if f.remote {
                s.push('R');
                if f.len > 0 {
                    let _ = write!(s, "{}", f.len.min(8));
                }
            } else {
                for b in f.payload() {
                    let _ = write!(s, "{b:02X}");
                }
            }
        }
        LogFrame::Fd(f) => {
            if f.extended {
                let _ = write!(s, "{:08X}##{:X}", f.id, f.flags & 0xF);
            } else {
                let _ = write!(s, "{:03X}##{:X}", f.id, f.flags & 0xF);
            }
            for b in f.payload() {
                let _ = write!(s, "{b:02X}");
            }
        }
    }
    s
}

/// Write one record as a `candump -L` line (with the newline).
pub fn write_record<W: Write>(w: &mut W, timestamp: Timestamp, interface: &str, frame: &LogFrame) -> io::Result<()> {
    writeln!(
        w,
        "({:010}.{:06}) {} {}",
        timestamp.secs,
        timestamp.micros,
        interface,
        format_frame(frame)
    )
}

/// Streams [`CandumpRecord`]s from a log, one line at a time, with
/// bounded memory: a line longer than any candump line
/// ([`caps::CANDUMP_LINE_BYTES`]) or one that is not UTF-8 is an error for
/// that line only, and reading goes on with the next one. Only an I/O
/// error of the input ends the stream (after it is returned).
pub struct CandumpReader<R> {
    lines: LineReader<R>,
    done: bool,
}

impl<R: BufRead> CandumpReader<R> {
    pub fn new(input: R) -> CandumpReader<R> {
        CandumpReader {
            lines: LineReader::new(input, caps::CANDUMP_LINE_BYTES),
            done: false,
        }
    }

    /// The number of lines read so far.
    pub fn lines_read(&self) -> usize {
        self.lines.line_no() as usize
    }
}

impl<R: BufRead> Iterator for CandumpReader<R> {
    type Item = Result<CandumpRecord, CandumpError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            let (line_no, line) = match self.lines.next_line() {
                Ok(Some(line)) => line,
                Ok(None) => {
                    self.done = true;
                    return None;
                }
                Err(source) => {
                    // A read error of the input itself: report it and stop.
                    self.done = true;
                    let line = self.lines.line_no() as usize + 1;
                    return Some(Err(CandumpError::Io { line, source }));
                }
            };
            let line_no = line_no as usize;
            let text = match line {
                Line::Complete(bytes) => match std::str::from_utf8(bytes) {
                    Ok(text) => text,
                    Err(e) => {
                        return Some(Err(CandumpError::Malformed {
                            line: line_no,
                            reason: format!(
                                "not UTF-8 text (bad byte at column {}); a candump line is ASCII",
                                e.valid_up_to() + 1
                            ),
                        }));
                    }
                },
                Line::TooLong { len } => {
                    return Some(Err(CandumpError::Malformed {
                        line: line_no,
                        reason: format!(
                            "{len} bytes, longer than any candump line ({} at most): skipped",
                            caps::CANDUMP_LINE_BYTES
                        ),
                    }));
                }
            };
            match parse_line(text, line_no) {
                Ok(Some(record)) => return Some(Ok(record)),
                Ok(None) => continue,
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}

#[cfg(test)]
mod tests;
