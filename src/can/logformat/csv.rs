//! CAN logs as CSV with a header line, in the two shapes tools write:
//!
//! - python-can's `CSVWriter` (python-can documentation, "Listeners":
//!   CSVWriter/CSVReader): `timestamp,arbitration_id,extended,remote,error,dlc,data`,
//!   the time in seconds since the epoch, the id as `0x…` hex, the flags
//!   `0`/`1`, the data base64-encoded;
//!   ```text
//!   timestamp,arbitration_id,extended,remote,error,dlc,data
//!   1700000000.010000,0x18fef517,1,0,0,8,////0CL///8=
//!   ```
//! - SavvyCAN's GVRET export (SavvyCAN's "File formats" page, the
//!   "GVRET / SavvyCAN native CSV"): `Time Stamp,ID,Extended,Dir,Bus,LEN,D1,…,D8`,
//!   the time in microseconds, the id in hex without `0x`, `true`/`false`,
//!   one hex byte per column.
//!   ```text
//!   Time Stamp,ID,Extended,Dir,Bus,LEN,D1,D2,D3,D4,D5,D6,D7,D8
//!   1700000000010000,18FEF517,true,Rx,0,8,FF,FF,FF,D0,22,FF,FF,FF
//!   ```
//!
//! The columns are found by their header names (case-insensitive), so
//! their order does not matter and extra columns are ignored; the header
//! must come first. Fields are not quoted by either tool; surrounding
//! double quotes are stripped all the same.

use super::{data_frame, fd_frame, hex_byte, scaled_micros};
use crate::can::candump::{LogFrame, Timestamp};
use crate::can::frame::RawFrame;

/// Which shape, and where its columns are.
#[derive(Debug, Clone)]
enum Shape {
    /// python-can: timestamp (s), arbitration_id, extended, remote, error, dlc, data (base64).
    PythonCan {
        time: usize,
        id: usize,
        extended: Option<usize>,
        remote: Option<usize>,
        error: Option<usize>,
        dlc: usize,
        data: usize,
    },
    /// SavvyCAN: Time Stamp (µs), ID, Extended, Bus, LEN, D1…D64.
    Savvy {
        time: usize,
        id: usize,
        extended: Option<usize>,
        bus: Option<usize>,
        len: usize,
        data: Vec<usize>,
    },
}

/// The CSV line parser: the header's columns once read.
#[derive(Debug, Default)]
pub struct Parser {
    shape: Option<Shape>,
}

fn fields(text: &str) -> Vec<&str> {
    text.split(',').map(|f| f.trim().trim_matches('"')).collect()
}

fn shape_of(header: &str) -> Option<Shape> {
    let names: Vec<String> = fields(header).iter().map(|f| f.to_ascii_lowercase()).collect();
    let at = |n: &str| names.iter().position(|x| x == n);
    if let (Some(time), Some(id), Some(dlc), Some(data)) =
        (at("timestamp"), at("arbitration_id"), at("dlc"), at("data"))
    {
        return Some(Shape::PythonCan {
            time,
            id,
            extended: at("extended"),
            remote: at("remote"),
            error: at("error"),
            dlc,
            data,
        });
    }
    if let (Some(time), Some(id), Some(len)) = (at("time stamp"), at("id"), at("len")) {
        let data: Vec<usize> = (1..=64).map_while(|k| at(&format!("d{k}"))).collect();
        return Some(Shape::Savvy {
            time,
            id,
            extended: at("extended"),
            bus: at("bus"),
            len,
            data,
        });
    }
    None
}

/// Whether a line is a CSV header of one of the shapes.
pub fn is_header(text: &str) -> bool {
    text.contains(',') && shape_of(text.trim_end_matches(['\n', '\r'])).is_some()
}

fn flag(s: &str) -> Result<bool, String> {
    match s.to_ascii_lowercase().as_str() {
        "1" | "true" => Ok(true),
        "0" | "false" | "" => Ok(false),
        other => Err(format!("`{other}` is not a flag (0/1, true/false)")),
    }
}

fn hex_id(s: &str) -> Result<u32, String> {
    let digits = s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")).unwrap_or(s);
    if digits.is_empty() || digits.len() > 8 || !digits.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(format!("the id `{s}` is not hexadecimal"));
    }
    u32::from_str_radix(digits, 16).map_err(|_| format!("bad id `{s}`"))
}

/// Standard base64 (RFC 4648, with or without padding).
fn base64(s: &str) -> Result<Vec<u8>, String> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let body = s.trim_end_matches('=');
    if body.len() > 88 {
        return Err("more than 64 data bytes".into());
    }
    let mut out = Vec::with_capacity(body.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in body.bytes() {
        let v = val(c).ok_or_else(|| format!("`{}` is not base64", c as char))?;
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    if body.len() % 4 == 1 {
        return Err("the base64 data is cut short".into());
    }
    Ok(out)
}

impl Parser {
    /// A frame, `None` for the header or a blank line, or what is wrong.
    pub fn line(&mut self, text: &str) -> Result<Option<(Timestamp, String, LogFrame)>, String> {
        let text = text.trim_end_matches(['\n', '\r']);
        if text.trim().is_empty() {
            return Ok(None);
        }
        let Some(shape) = &self.shape else {
            self.shape = Some(shape_of(text).ok_or(
                "the first line is no CSV header: expected python-can's \
                 `timestamp,arbitration_id,extended,remote,error,dlc,data` or SavvyCAN's \
                 `Time Stamp,ID,Extended,Dir,Bus,LEN,D1,…`",
            )?);
            return Ok(None);
        };
        let f = fields(text);
        let get = |i: usize| {
            f.get(i)
                .copied()
                .ok_or_else(|| format!("{} fields, column {} missing", f.len(), i + 1))
        };
        match shape {
            Shape::PythonCan {
                time,
                id,
                extended,
                remote,
                error,
                dlc,
                data,
            } => {
                let t = get(*time)?;
                let ts = scaled_micros(t, 1_000_000)
                    .ok_or_else(|| format!("the timestamp `{t}` is not a number of seconds"))?;
                let id = hex_id(get(*id)?)?;
                let opt = |c: &Option<usize>| c.map(|i| get(i).and_then(flag)).transpose().map(|v| v.unwrap_or(false));
                let (ext, rtr, err) = (opt(extended)?, opt(remote)?, opt(error)?);
                let dlc_text = get(*dlc)?;
                let dlc: usize = dlc_text
                    .parse()
                    .ok()
                    .filter(|&d| d <= 64)
                    .ok_or_else(|| format!("the dlc `{dlc_text}` is not 0…64"))?;
                let bytes = base64(get(*data)?)?;
                let frame = if err {
                    let mut d = [0u8; 8];
                    let n = bytes.len().min(8);
                    d[..n].copy_from_slice(&bytes[..n]);
                    LogFrame::Can(RawFrame::new_error(id & 0x1FFF_FFFF, d).ok_or("not a valid error frame")?)
                } else if rtr {
                    super::check_id(id, ext)?;
                    LogFrame::Can(RawFrame::new_remote(id, ext, dlc.min(8) as u8).ok_or("not a valid remote frame")?)
                } else {
                    if bytes.len() != dlc {
                        return Err(format!("dlc {dlc}, {} data bytes", bytes.len()));
                    }
                    if dlc > 8 {
                        fd_frame(id, ext, 0, &bytes)?
                    } else {
                        data_frame(id, ext, &bytes)?
                    }
                };
                Ok(Some((Timestamp::from_micros(ts), "1".to_owned(), frame)))
            }
            Shape::Savvy {
                time,
                id,
                extended,
                bus,
                len,
                data,
            } => {
                let t = get(*time)?;
                let ts = scaled_micros(t, 1)
                    .ok_or_else(|| format!("the time stamp `{t}` is not a number of microseconds"))?;
                let id = hex_id(get(*id)?)?;
                let ext = match extended {
                    Some(i) => flag(get(*i)?)?,
                    None => id > 0x7FF,
                };
                let len_text = get(*len)?;
                let n: usize = len_text
                    .parse()
                    .ok()
                    .filter(|&n| n <= data.len())
                    .ok_or_else(|| format!("LEN `{len_text}` is not 0…{}", data.len()))?;
                let mut bytes = Vec::with_capacity(n);
                for &col in &data[..n] {
                    let b = get(col)?;
                    bytes.push(hex_byte(b).ok_or_else(|| format!("`{b}` is not a hex data byte"))?);
                }
                let frame = if n > 8 {
                    fd_frame(id, ext, 0, &bytes)?
                } else {
                    data_frame(id, ext, &bytes)?
                };
                let interface = bus.and_then(|b| f.get(b).copied()).unwrap_or("0").to_owned();
                Ok(Some((Timestamp::from_micros(ts), interface, frame)))
            }
        }
    }
}
