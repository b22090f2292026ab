//! candump's default screen format (can-utils `candump.c` and
//! `snprintf_long_canframe` in `lib.c`, https://github.com/linux-can/can-utils):
//! an optional timestamp, the interface, the id (3 hex digits for 11 bits,
//! 8 for 29 bits or an error frame), the length in brackets, then the data
//! bytes or `remote request`:
//!
//! ```text
//!  (1700000000.123456)  can0  18FEF517   [8]  FF FF FF D0 22 FF FF FF     -ta
//!  (2023-11-14 22:13:20.123456)  can0  123   [2]  11 22                   -tA
//!  (000.010000)  can0  123   [0]  remote request                          -tz, -td
//!   can0  0C0   [4]  01 02 03 04                                          no -t
//!   can0  RX - -  123   [1]  01                                           -x
//!   can0  123  [12]  00 11 22 33 44 55 66 77 88 99 AA BB                  CAN FD
//! ```
//!
//! `-ta` timestamps are seconds since the epoch, `-tA` a local date and
//! time (read as UTC: the log does not say its time zone), `-tz` seconds
//! since the first frame, `-td` seconds since the previous frame (summed
//! here into a clock from 0). Trailing ASCII (`-a`, `'..."'`) and candump
//! `-e`'s error descriptions (a tab-indented line after an error frame)
//! are skipped. A log without timestamps has no clock: the stdin source
//! stamps frames as they arrive; `replay` refuses it.

use super::{check_id, data_frame, fd_frame, hex_bytes};
use crate::can::candump::{CAN_ERR_FLAG, LogFrame, Timestamp};
use crate::can::frame::RawFrame;

/// The screen-format line parser.
#[derive(Debug)]
pub struct Parser {
    /// `-td`: each timestamp is the step since the previous frame.
    delta: bool,
    clock_us: u64,
    /// Whether the lines carry timestamps (None before the first frame).
    timed: Option<bool>,
}

impl Parser {
    pub fn new(delta: bool) -> Parser {
        Parser {
            delta,
            clock_us: 0,
            timed: None,
        }
    }

    /// Whether the frames read so far carried timestamps.
    pub fn timed(&self) -> bool {
        self.timed != Some(false)
    }

    /// A frame, `None` for a blank line or an error description, or what
    /// is wrong.
    pub fn line(&mut self, text: &str) -> Result<Option<(Timestamp, String, LogFrame)>, String> {
        let text = text.trim_end_matches(['\n', '\r']);
        if text.trim().is_empty() || text.starts_with('\t') {
            return Ok(None);
        }
        // The ASCII column of -a may hold any character: cut it off.
        let body = match text.find('\'') {
            Some(i) => &text[..i],
            None => text,
        };
        let mut tokens = body.split_ascii_whitespace().peekable();
        let mut stamp = None;
        if tokens.peek().is_some_and(|t| t.starts_with('(')) {
            let first = tokens.next().unwrap_or_default();
            let inner = if first.ends_with(')') {
                first.to_owned()
            } else {
                // -tA: `(2023-11-14 22:13:20.123456)`, two tokens.
                let second = tokens.next().ok_or("a timestamp `(…)` without its closing bracket")?;
                format!("{first} {second}")
            };
            stamp = Some(parse_stamp(&inner)?);
        }
        let interface = tokens.next().ok_or("missing the interface")?;
        let mut id_text = tokens.next().ok_or("missing the id after the interface")?;
        if matches!(id_text, "RX" | "TX") {
            // -x: direction, then the BRS and ESI flags (`- -`, `B E`).
            for _ in 0..2 {
                match tokens.next() {
                    Some("-" | "B" | "E") => {}
                    _ => return Err("after RX/TX (candump -x) two flags `-`, `B` or `E` are expected".into()),
                }
            }
            id_text = tokens.next().ok_or("missing the id")?;
        }
        let len_text = tokens.next().ok_or("missing the length `[n]` after the id")?;
        let len_inner = len_text
            .strip_prefix('[')
            .and_then(|s| s.strip_suffix(']'))
            .ok_or_else(|| format!("expected the length `[n]` after the id, found `{len_text}`"))?;
        if len_inner.is_empty() || len_inner.len() > 2 || !len_inner.bytes().all(|b| b.is_ascii_digit()) {
            return Err(format!(
                "the length `{len_text}` is not [0]…[8] (CAN) or [00]…[64] (CAN FD)"
            ));
        }
        let len: usize = len_inner.parse().map_err(|_| "bad length")?;
        let fd = len_inner.len() == 2;
        if !id_text.bytes().all(|b| b.is_ascii_hexdigit()) || id_text.is_empty() {
            return Err(format!("the id `{id_text}` is not hexadecimal"));
        }
        let id = u32::from_str_radix(id_text, 16).map_err(|_| format!("the id `{id_text}` is too long"))?;
        let (extended, error) = match id_text.len() {
            1..=3 => (false, false),
            8 if id & CAN_ERR_FLAG != 0 && !fd => (false, true),
            8 => (true, false),
            n => {
                return Err(format!(
                    "the id `{id_text}` has {n} hex digits; candump writes 3 (11-bit) or 8 (29-bit)"
                ));
            }
        };
        let rest: Vec<&str> = tokens.collect();
        let frame = if rest.first() == Some(&"remote") {
            if rest.get(1) != Some(&"request") || rest.len() > 2 || fd || len > 8 {
                return Err("a remote frame is `[n]  remote request` with n at most 8".into());
            }
            let id = check_id(id, extended)?;
            LogFrame::Can(RawFrame::new_remote(id, extended, len as u8).ok_or("not a valid remote frame")?)
        } else if error {
            if len > 8 || rest.len() < len {
                return Err(format!("an error frame of {len} bytes with {} data bytes", rest.len()));
            }
            let bytes = hex_bytes(rest.iter().copied(), len)?;
            let mut data = [0u8; 8];
            data[..len].copy_from_slice(&bytes);
            LogFrame::Can(RawFrame::new_error(id & !CAN_ERR_FLAG, data).ok_or("not a valid error frame")?)
        } else {
            if !fd && len > 8 {
                return Err(format!("[{len}]: a classic CAN frame carries at most 8 bytes"));
            }
            // CAN FD may show its BRS/ESI flags (`B-`, `-E`, `BE`, `--`)
            // before the data.
            let mut data_tokens = rest.as_slice();
            let mut flags = 0;
            if fd && data_tokens.len() == len + 1 {
                let f = data_tokens[0];
                flags = u8::from(f.contains('B')) | (u8::from(f.contains('E')) << 1);
                data_tokens = &data_tokens[1..];
            }
            if data_tokens.len() != len {
                return Err(format!(
                    "[{len}] announces {len} data bytes, the line has {}",
                    data_tokens.len()
                ));
            }
            let bytes = hex_bytes(data_tokens.iter().copied(), len)?;
            if fd {
                fd_frame(id, extended, flags, &bytes)?
            } else {
                data_frame(id, extended, &bytes)?
            }
        };
        let timed = stamp.is_some();
        match self.timed {
            None => self.timed = Some(timed),
            Some(t) if t != timed => {
                return Err(if t {
                    "a frame without a timestamp in a log with timestamps".into()
                } else {
                    "a frame with a timestamp in a log without timestamps".into()
                });
            }
            Some(_) => {}
        }
        let ts = match stamp {
            None => Timestamp::default(),
            Some(us) if self.delta => {
                self.clock_us = self.clock_us.saturating_add(us);
                Timestamp::from_micros(self.clock_us)
            }
            Some(us) => Timestamp::from_micros(us),
        };
        Ok(Some((ts, interface.to_owned(), frame)))
    }
}

/// `(seconds.micros)` or `(YYYY-MM-DD hh:mm:ss.micros)` as µs.
fn parse_stamp(s: &str) -> Result<u64, String> {
    let inner = s
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .ok_or_else(|| format!("the timestamp `{s}` is not `(seconds.micros)`"))?;
    if let Some((date, time)) = inner.split_once(' ') {
        let dt = chrono::NaiveDateTime::parse_from_str(&format!("{date} {time}"), "%Y-%m-%d %H:%M:%S%.f")
            .map_err(|_| format!("the timestamp `{s}` is not `(YYYY-MM-DD hh:mm:ss.micros)`"))?;
        let us = dt.and_utc().timestamp_micros();
        return u64::try_from(us).map_err(|_| format!("the timestamp `{s}` is before 1970"));
    }
    if !inner.contains('.') {
        return Err(format!("the timestamp `{s}` has no decimal point"));
    }
    super::scaled_micros(inner, 1_000_000).ok_or_else(|| format!("the timestamp `{s}` is not `(seconds.micros)`"))
}

/// Whether relative timestamps in these first lines step back (only `-td`
/// does: each is the time since the previous frame).
pub fn looks_delta<'a>(lines: impl Iterator<Item = &'a str>) -> bool {
    let mut p = Parser::new(false);
    let mut prev: Option<Timestamp> = None;
    for l in lines {
        if let Ok(Some((t, _, _))) = p.line(l) {
            if !p.timed() || t.secs >= 100_000_000 {
                return false; // none, or -ta/-tA: since the epoch
            }
            if prev.is_some_and(|p| t < p) {
                return true;
            }
            prev = Some(t);
        }
    }
    false
}
