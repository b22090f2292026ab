//! Vector ASC, the text log of CANalyzer and CANoe (Vector's "ASC file
//! format" description in the CANoe/CANalyzer help; the same shape as
//! can-utils `log2asc` and python-can's `ASCWriter` and `ASCReader`
//! write and read it):
//!
//! ```text
//! date Tue Nov 14 22:13:20.123 2023
//! base hex  timestamps absolute
//! internal events logged
//! // version 9.0.0
//! Begin Triggerblock Tue Nov 14 22:13:20.123 2023
//!    0.000000 Start of measurement
//!    0.010000 1  18FEF517x       Rx   d 8 FF FF FF D0 22 FF FF FF
//!    0.020000 1  123             Tx   r 4
//!    0.030000 1  ErrorFrame
//!    0.040000 CANFD   1 Rx   18FF5027  0 0 9 12 00 11 22 33 44 55 66 77 88 99 AA BB ...
//! End TriggerBlock
//! ```
//!
//! The header's `base` says whether ids and bytes are hex or decimal, and
//! whether the timestamps are `absolute` (seconds since the measurement
//! started, the default) or `relative` (since the previous line); `date`
//! is the measurement's start, a local time read as UTC (the file does not
//! say its time zone; English and German month names), and every frame's
//! time is that date plus its offset (0 without a `date` line); a
//! `Begin Triggerblock` with a date starts the offsets again from that
//! date, as python-can's `ASCReader` reads it. An id
//! ending in `x` is a 29-bit one. Comments (`//`), events (`Start of
//! measurement`, statistics, status lines) and the trigger block lines
//! carry no frame and are skipped.

use super::{data_frame, fd_frame, fd_len_of_dlc, scaled_micros};
use crate::can::candump::{LogFrame, Timestamp};
use crate::can::frame::RawFrame;

/// The ASC line parser: the header's settings.
#[derive(Debug, Default)]
pub struct Parser {
    decimal: bool,
    relative: bool,
    start_us: u64,
    clock_us: u64,
}

/// Whether a line is unmistakably ASC (a header line, or a frame line:
/// `<seconds> <channel> <id> Rx d …`).
pub fn is_asc_line(text: &str) -> bool {
    let mut t = text.split_ascii_whitespace();
    match t.next() {
        Some(w) if w.eq_ignore_ascii_case("date") => parse_date(t).is_some(),
        Some(w) if w.eq_ignore_ascii_case("base") => t
            .next()
            .is_some_and(|b| b.eq_ignore_ascii_case("hex") || b.eq_ignore_ascii_case("dec")),
        Some(w) if w.eq_ignore_ascii_case("begin") => t.next().is_some_and(|b| b.eq_ignore_ascii_case("triggerblock")),
        // A frame line of a snippet without its header.
        Some(w) if w.bytes().next().is_some_and(|b| b.is_ascii_digit()) => {
            matches!(Parser::default().line(text), Ok(Some(_)))
        }
        _ => false,
    }
}

/// `Tue Nov 14 22:13:20.123 2023` (also `10:13:20.123 pm`), the words
/// after `date` or `Begin Triggerblock`, as µs since the epoch, read as UTC.
fn parse_date<'a>(mut t: impl Iterator<Item = &'a str>) -> Option<u64> {
    t.next()?; // the weekday
    let month = t.next()?;
    let months = [
        ["jan", "jan"],
        ["feb", "feb"],
        ["mar", "mär"],
        ["apr", "apr"],
        ["may", "mai"],
        ["jun", "jun"],
        ["jul", "jul"],
        ["aug", "aug"],
        ["sep", "sep"],
        ["oct", "okt"],
        ["nov", "nov"],
        ["dec", "dez"],
    ];
    let m = month.to_lowercase();
    let month = months.iter().position(|names| names.iter().any(|n| m.starts_with(n)))? + 1;
    let rest: Vec<&str> = t.collect();
    let joined = format!("{month} {}", rest.join(" "));
    let formats = [
        "%m %d %I:%M:%S%.f %p %Y",
        "%m %d %H:%M:%S%.f %Y",
        "%m %d %I:%M:%S %p %Y",
        "%m %d %H:%M:%S %Y",
    ];
    let dt = formats
        .iter()
        .find_map(|f| chrono::NaiveDateTime::parse_from_str(&joined, f).ok())?;
    u64::try_from(dt.and_utc().timestamp_micros()).ok()
}

impl Parser {
    /// A frame, `None` for a line without one, or what is wrong.
    pub fn line(&mut self, text: &str) -> Result<Option<(Timestamp, String, LogFrame)>, String> {
        let text = text.trim_end_matches(['\n', '\r']);
        let trimmed = text.trim();
        if trimmed.is_empty() || trimmed.starts_with("//") {
            return Ok(None);
        }
        let tokens: Vec<&str> = trimmed.split_ascii_whitespace().collect();
        let first = tokens[0];
        if first.eq_ignore_ascii_case("date") {
            self.start_us = parse_date(tokens[1..].iter().copied())
                .ok_or("a `date` line that is not `date Tue Nov 14 22:13:20.123 2023`")?;
            return Ok(None);
        }
        if first.eq_ignore_ascii_case("begin") && tokens.get(1).is_some_and(|t| t.eq_ignore_ascii_case("triggerblock"))
        {
            // A trigger block's offsets count from its own start (as
            // python-can reads them); one without a date keeps the header's.
            if let Some(start) = parse_date(tokens[2..].iter().copied()) {
                self.start_us = start;
                self.clock_us = 0;
            }
            return Ok(None);
        }
        if first.eq_ignore_ascii_case("base") {
            match tokens.get(1).map(|b| b.to_ascii_lowercase()).as_deref() {
                Some("hex") => self.decimal = false,
                Some("dec") => self.decimal = true,
                _ => return Err("a `base` line names `hex` or `dec`".into()),
            }
            if let (Some(ts), Some(kind)) = (tokens.get(2), tokens.get(3))
                && ts.eq_ignore_ascii_case("timestamps")
            {
                self.relative = kind.eq_ignore_ascii_case("relative");
            }
            return Ok(None);
        }
        let lower = first.to_ascii_lowercase();
        if matches!(lower.as_str(), "begin" | "end" | "internal" | "no") {
            return Ok(None);
        }
        if !first.bytes().next().is_some_and(|b| b.is_ascii_digit()) {
            return Err(format!(
                "`{first}…` is no ASC line: expected a header (date, base), a `// comment` or \
                 `<seconds> <channel> <id> Rx d <length> <data>`"
            ));
        }
        let offset_us = scaled_micros(first, 1_000_000)
            .ok_or_else(|| format!("the timestamp `{first}` is not a number of seconds"))?;
        let Some(&second) = tokens.get(1) else {
            return Ok(None);
        };
        let frame = if second.eq_ignore_ascii_case("CANFD") {
            self.fd_line(&tokens[2..])?
        } else if second.bytes().all(|b| b.is_ascii_digit()) {
            match tokens.get(2) {
                Some(t) if t.eq_ignore_ascii_case("ErrorFrame") => Some(LogFrame::Can(
                    RawFrame::new_error(0, [0; 8]).ok_or("not a valid error frame")?,
                )),
                Some(&id) => self.classic(id, &tokens[3..])?,
                None => None,
            }
        } else {
            None // an event: "Start of measurement", "SV:", …
        };
        let Some(frame) = frame else {
            return Ok(None);
        };
        let t_us = if self.relative {
            self.clock_us = self.clock_us.saturating_add(offset_us);
            self.clock_us
        } else {
            offset_us
        };
        let interface = match second.eq_ignore_ascii_case("CANFD") {
            true => tokens.get(2).copied().unwrap_or("1"),
            false => second,
        };
        Ok(Some((
            Timestamp::from_micros(self.start_us.saturating_add(t_us)),
            interface.to_owned(),
            frame,
        )))
    }

    fn number(&self, s: &str) -> Option<u32> {
        if self.decimal {
            s.parse().ok()
        } else {
            u32::from_str_radix(s, 16).ok()
        }
    }

    /// `<id>[x]` for a frame, None for another token (an event).
    fn id(&self, s: &str) -> Option<(u32, bool)> {
        let (digits, extended) = match s.strip_suffix(['x', 'X']) {
            Some(d) => (d, true),
            None => (s, false),
        };
        if digits.is_empty() || digits.len() > 10 {
            return None;
        }
        let id = self.number(digits)?;
        Some((id, extended || id > 0x7FF))
    }

    fn byte(&self, s: &str) -> Result<u8, String> {
        let v = self
            .number(s)
            .filter(|&v| v <= 0xFF && s.len() <= 3)
            .ok_or_else(|| format!("`{s}` is not a data byte"))?;
        Ok(v as u8)
    }

    /// `<id> <dir> d <dlc> <data…>` or `<id> <dir> r [<dlc>]`.
    fn classic(&self, id_text: &str, rest: &[&str]) -> Result<Option<LogFrame>, String> {
        let Some((id, extended)) = self.id(id_text) else {
            return Ok(None); // "1 Statistic: …", "1 Status: …"
        };
        let dir = rest.first().ok_or("missing the direction (Rx/Tx) after the id")?;
        if !matches!(dir.to_ascii_lowercase().as_str(), "rx" | "tx" | "txrq") {
            return Err(format!("expected the direction Rx or Tx after the id, found `{dir}`"));
        }
        match rest.get(1).copied() {
            Some("r" | "R") => {
                let dlc = match rest.get(2) {
                    Some(d) => u8::from_str_radix(d, 16).ok().filter(|&d| d <= 15).unwrap_or(0),
                    None => 0,
                };
                super::check_id(id, extended)?;
                Ok(Some(LogFrame::Can(
                    RawFrame::new_remote(id, extended, dlc.min(8)).ok_or("not a valid remote frame")?,
                )))
            }
            Some("d" | "D") => {
                let dlc_text = rest.get(2).ok_or("missing the length after `d`")?;
                let dlc = u8::from_str_radix(dlc_text, 16)
                    .ok()
                    .filter(|&d| d <= 15)
                    .ok_or_else(|| format!("the length `{dlc_text}` is not 0…F"))?;
                let n = usize::from(dlc.min(8));
                let mut data = Vec::with_capacity(n);
                for i in 0..n {
                    let t = rest
                        .get(3 + i)
                        .ok_or_else(|| format!("length {dlc} announces {n} data bytes, {i} found"))?;
                    data.push(self.byte(t)?);
                }
                data_frame(id, extended, &data).map(Some)
            }
            other => Err(format!(
                "expected `d` (data) or `r` (remote) after the direction, found `{}`",
                other.unwrap_or("the end of the line")
            )),
        }
    }

    /// `CANFD <channel> <dir> <id> [<name>] <brs> <esi> <dlc> <len> <data…> …`.
    fn fd_line(&self, t: &[&str]) -> Result<Option<LogFrame>, String> {
        let id_text = t.get(2).ok_or("a CANFD line without its id")?;
        let Some((id, extended)) = self.id(id_text) else {
            return Ok(None); // a CAN FD error or status event
        };
        let mut i = 3;
        // An optional symbolic name before the BRS and ESI flags.
        if t.get(i).is_some_and(|s| !matches!(*s, "0" | "1")) {
            i += 1;
        }
        let flag = |k: usize| match t.get(k).copied() {
            Some("0") => Ok(0u8),
            Some("1") => Ok(1u8),
            other => Err(format!(
                "expected the BRS/ESI flag 0 or 1, found `{}`",
                other.unwrap_or("")
            )),
        };
        let (brs, esi) = (flag(i)?, flag(i + 1)?);
        let dlc = t
            .get(i + 2)
            .and_then(|d| u8::from_str_radix(d, 16).ok())
            .filter(|&d| d <= 15)
            .ok_or("a CANFD line's DLC is 0…F")?;
        let len: usize = t
            .get(i + 3)
            .and_then(|l| l.parse().ok())
            .ok_or("a CANFD line's data length is a decimal number")?;
        if fd_len_of_dlc(dlc) != Some(len) && !(dlc <= 8 && usize::from(dlc) == len) {
            return Err(format!("DLC {dlc:X} does not give {len} bytes"));
        }
        let mut data = Vec::with_capacity(len);
        for k in 0..len {
            let tok = t
                .get(i + 4 + k)
                .ok_or_else(|| format!("{len} data bytes announced, {k} found"))?;
            data.push(self.byte(tok)?);
        }
        fd_frame(id, extended, brs | (esi << 1), &data).map(Some)
    }
}
