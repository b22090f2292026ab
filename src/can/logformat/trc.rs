//! PEAK-System's TRC trace files (PCAN-View, PCAN-Explorer, PCAN-Basic
//! tracer), as PEAK's "PEAK CAN TRC File Format" document describes them
//! (versions 1.0 to 2.1; python-can's `TRCReader` and `TRCWriter` read and
//! write the same):
//!
//! ```text
//! ;$FILEVERSION=1.1
//! ;$STARTTIME=45244.9258564815
//! ;   Message Number
//! ;   |         Time Offset (ms)
//! ;   |         |        Type
//! ;   |         |        |        ID (hex)
//! ;   |         |        |        |     Data Length Code
//! ;   |         |        |        |     |   Data Bytes (hex) ...
//! ;---+--   ----+----  --+--  ----+---  +  -+ -- -- -- -- -- -- --
//!      1)         0.0  Rx     18FEF517  8  FF FF FF D0 22 FF FF FF
//!      2)        10.5  Rx         0123  4  RTR
//! ```
//!
//! ```text
//! ;$FILEVERSION=2.0
//! ;$STARTTIME=45244.9258564815
//! ;$COLUMNS=N,O,T,I,d,l,D
//!       1         0.000 DT 18FEF517 Rx 8  FF FF FF D0 22 FF FF FF
//!       2        10.512 RR     0123 Rx 4
//! ```
//!
//! `;$STARTTIME` is days since 1899-12-30 (an OLE date, read as UTC: the
//! file does not say its time zone); each frame is at that time plus its
//! offset in milliseconds (0 without a start time). Version 1.0 has no
//! type column, 1.1 adds `Rx`/`Tx`, 1.2 and 1.3 a bus column (and 1.3 a
//! reserved one); 2.x lines follow `;$COLUMNS` (2.0 without it: `N,O,T,I,d,l,D`):
//! types `DT` data, `RR` remote, `FD`/`FB`/`FE`/`BI` CAN FD, `ER` error;
//! status and event lines (`ST`, `EC`, `EV`, 1.x `Warng`) carry no frame.
//! An id of more than 4 hex digits is a 29-bit one. Without
//! `;$FILEVERSION`, 1.0 is assumed, or 1.1 where a line has `Rx`/`Tx`.

use super::{data_frame, fd_frame, fd_len_of_dlc, hex_bytes, scaled_micros};
use crate::can::candump::{LogFrame, Timestamp};
use crate::can::frame::RawFrame;

/// The TRC line parser: the header's version, start and columns.
#[derive(Debug, Default)]
pub struct Parser {
    /// (major, minor); None before a `;$FILEVERSION`.
    version: Option<(u8, u8)>,
    start_us: u64,
    columns: Option<Vec<char>>,
}

/// µs from 1899-12-30 to 1970-01-01 (25,569 days).
const OLE_EPOCH_US: f64 = 25_569.0 * 86_400_000_000.0;

/// Whether a line is unmistakably TRC: a `;$` header, or a frame line
/// (1.x `12)  …`, 2.x `12  0.000 DT …`).
pub fn is_trc_line(text: &str) -> bool {
    let t = text.trim_start();
    if [";$FILEVERSION", ";$STARTTIME", ";$COLUMNS"]
        .iter()
        .any(|h| t.starts_with(h))
    {
        return true;
    }
    let tokens: Vec<&str> = t.split_ascii_whitespace().take(3).collect();
    let numbered = match tokens.first() {
        // 1.x: `12)`; 2.x (its default columns): `12  0.000 DT`.
        Some(n) => match n.strip_suffix(')') {
            Some(n) => !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()),
            None => {
                n.bytes().all(|b| b.is_ascii_digit())
                    && tokens
                        .get(2)
                        .is_some_and(|k| matches!(*k, "DT" | "RR" | "FD" | "FB" | "FE" | "BI"))
            }
        },
        None => false,
    };
    numbered && matches!(Parser::default().line(text), Ok(Some(_)))
}

impl Parser {
    /// A frame, `None` for a line without one, or what is wrong.
    pub fn line(&mut self, text: &str) -> Result<Option<(Timestamp, String, LogFrame)>, String> {
        let text = text.trim_end_matches(['\n', '\r']).trim();
        if text.is_empty() {
            return Ok(None);
        }
        if let Some(header) = text.strip_prefix(';') {
            return self.header(header).map(|()| None);
        }
        let tokens: Vec<&str> = text.split_ascii_whitespace().collect();
        let v1 = tokens[0].ends_with(')');
        match (v1, self.version) {
            (true, Some((2, _))) => Err("a version 1 line `N)` in a version 2 file".into()),
            (false, Some((1, _))) => Err("a line without the `N)` message number of version 1".into()),
            (true, _) => self.v1(&tokens),
            (false, _) => self.v2(&tokens),
        }
    }

    fn header(&mut self, h: &str) -> Result<(), String> {
        if let Some(v) = h.strip_prefix("$FILEVERSION=") {
            let (major, minor) = v.trim().split_once('.').unwrap_or((v.trim(), "0"));
            let parsed = (major.parse::<u8>(), minor.parse::<u8>());
            match parsed {
                (Ok(ma @ 1..=2), Ok(mi)) => self.version = Some((ma, mi)),
                _ => return Err(format!("file version `{}` is none of 1.0 … 2.1", v.trim())),
            }
        } else if let Some(d) = h.strip_prefix("$STARTTIME=") {
            let days: f64 = d
                .trim()
                .parse()
                .map_err(|_| format!("start time `{}` is not a number of days", d.trim()))?;
            let us = days * 86_400_000_000.0 - OLE_EPOCH_US;
            if !(us.is_finite() && (0.0..=super::MAX_TIMESTAMP_S as f64 * 1e6).contains(&us)) {
                return Err(format!("start time `{}` is not between 1970 and 9999", d.trim()));
            }
            self.start_us = us.round() as u64;
        } else if let Some(c) = h.strip_prefix("$COLUMNS=") {
            let cols: Vec<char> = c.trim().split(',').filter_map(|s| s.trim().chars().next()).collect();
            for need in ['O', 'T', 'I'] {
                if !cols.contains(&need) {
                    return Err(format!("$COLUMNS={} lacks column {need}", c.trim()));
                }
            }
            self.columns = Some(cols);
        }
        Ok(())
    }

    fn at(&self, offset_ms: &str) -> Result<Timestamp, String> {
        let us = scaled_micros(offset_ms, 1000)
            .ok_or_else(|| format!("the time offset `{offset_ms}` is not a number of milliseconds"))?;
        Ok(Timestamp::from_micros(self.start_us.saturating_add(us)))
    }

    /// `N) O [B] [T] I [-] l D…` by the version (see the module doc).
    fn v1(&mut self, t: &[&str]) -> Result<Option<(Timestamp, String, LogFrame)>, String> {
        let minor = match self.version {
            Some((1, m)) => m,
            _ if t.get(2).is_some_and(|s| matches!(*s, "Rx" | "Tx" | "Warng" | "Error")) => 1,
            _ => 0,
        };
        let (bus, kind, id_at, dlc_at) = match minor {
            0 => (None, None, 2, 3),
            1 => (None, Some(2), 3, 4),
            2 => (Some(2), Some(3), 4, 5),
            _ => (Some(2), Some(3), 4, 6),
        };
        let offset = t.get(1).ok_or("missing the time offset")?;
        if let Some(k) = kind {
            match t.get(k).copied() {
                Some("Rx" | "Tx") => {}
                Some("Warng" | "Error") => return Ok(None), // status, no frame
                other => return Err(format!("expected the type Rx or Tx, found `{}`", other.unwrap_or(""))),
            }
        }
        let ts = self.at(offset)?;
        let id_text = t.get(id_at).ok_or("missing the id")?;
        let (id, extended) = parse_id(id_text)?;
        let dlc_text = t.get(dlc_at).ok_or("missing the data length")?;
        let dlc: u8 = dlc_text
            .parse()
            .ok()
            .filter(|&d| d <= 8)
            .ok_or_else(|| format!("the data length `{dlc_text}` is not 0…8"))?;
        let rest = &t[(dlc_at + 1).min(t.len())..];
        let frame = if rest.first() == Some(&"RTR") {
            super::check_id(id, extended)?;
            LogFrame::Can(RawFrame::new_remote(id, extended, dlc).ok_or("not a valid remote frame")?)
        } else {
            if rest.len() != usize::from(dlc) {
                return Err(format!("data length {dlc}, {} data bytes", rest.len()));
            }
            data_frame(id, extended, &hex_bytes(rest.iter().copied(), usize::from(dlc))?)?
        };
        let interface = bus.and_then(|b| t.get(b)).copied().unwrap_or("1");
        Ok(Some((ts, interface.to_owned(), frame)))
    }

    /// A line of the `;$COLUMNS` order.
    fn v2(&mut self, t: &[&str]) -> Result<Option<(Timestamp, String, LogFrame)>, String> {
        let default = ['N', 'O', 'T', 'I', 'd', 'l', 'D'];
        let cols: &[char] = self.columns.as_deref().unwrap_or(&default);
        let pos = |c: char| cols.iter().position(|&x| x == c);
        let get = |c: char| pos(c).and_then(|i| t.get(i).copied());
        let kind = get('T').ok_or("missing the message type (DT, RR, FD, …)")?;
        let (fd, flags, remote, error) = match kind {
            "DT" => (false, 0, false, false),
            "RR" => (false, 0, true, false),
            "FD" => (true, 0, false, false),
            "FB" => (true, 1, false, false),
            "FE" => (true, 3, false, false),
            "BI" => (true, 2, false, false),
            "ER" => (false, 0, false, true),
            "ST" | "EC" | "EV" | "ER+" => return Ok(None),
            other => {
                return Err(format!(
                    "`{other}` is no TRC message type (DT, RR, FD, FB, FE, BI, ER, ST, EC, EV)"
                ));
            }
        };
        let ts = self.at(get('O').ok_or("missing the time offset")?)?;
        let interface = get('B').unwrap_or("1").to_owned();
        if error {
            return Ok(Some((
                ts,
                interface,
                LogFrame::Can(RawFrame::new_error(0, [0; 8]).ok_or("not a valid error frame")?),
            )));
        }
        let (id, extended) = parse_id(get('I').ok_or("missing the id")?)?;
        // 'l' is the data length in bytes, 'L' the DLC (python-can reads
        // them the other way round only where they are equal: up to 8).
        let len = if let Some(l) = get('l') {
            l.parse::<usize>()
                .map_err(|_| format!("the data length `{l}` is not a number"))?
        } else if let Some(code) = get('L') {
            let code: u8 = code
                .parse()
                .ok()
                .filter(|&d| d <= 15)
                .ok_or_else(|| format!("the DLC `{code}` is not 0…15"))?;
            if fd {
                fd_len_of_dlc(code).unwrap_or(64)
            } else {
                usize::from(code.min(8))
            }
        } else {
            return Err("no data length column (l or L) in $COLUMNS".into());
        };
        let data_at = pos('D').ok_or("no data column D in $COLUMNS")?;
        let data = t.get(data_at..).unwrap_or(&[]);
        let frame = if remote {
            super::check_id(id, extended)?;
            LogFrame::Can(RawFrame::new_remote(id, extended, len.min(8) as u8).ok_or("not a valid remote frame")?)
        } else {
            if data.len() != len {
                return Err(format!("data length {len}, {} data bytes", data.len()));
            }
            let bytes = hex_bytes(data.iter().copied(), len)?;
            if fd {
                fd_frame(id, extended, flags, &bytes)?
            } else {
                data_frame(id, extended, &bytes)?
            }
        };
        Ok(Some((ts, interface, frame)))
    }
}

/// A hex id; more than 4 digits is a 29-bit one.
fn parse_id(s: &str) -> Result<(u32, bool), String> {
    if s.is_empty() || s.len() > 8 || !s.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(format!("the id `{s}` is not 1 to 8 hex digits"));
    }
    let id = u32::from_str_radix(s, 16).map_err(|_| format!("bad id `{s}`"))?;
    Ok((id, s.len() > 4))
}
