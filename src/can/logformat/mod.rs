//! The text formats CAN logs come in, read into the same records as a
//! `candump -L` log ([`CandumpRecord`]), the format detected from the
//! content or forced by name:
//!
//! | name | format | module |
//! | --- | --- | --- |
//! | `candump-l` | `candump -L` / `canplayer` log | [`crate::can::candump`] |
//! | `candump` | candump's screen format, with `-ta`, `-tA`, `-tz` or no timestamps | [`screen`] |
//! | `candump-delta` | the screen format with `-td` (time since the previous frame) | [`screen`] |
//! | `asc` | Vector ASC (CANalyzer / CANoe, can-utils `log2asc`, python-can `ASCWriter`) | [`asc`] |
//! | `trc` | PEAK PCAN-View / PCAN-Explorer TRC, versions 1.0, 1.1, 2.0, 2.1 | [`trc`] |
//! | `csv` | CSV with a header: python-can's `CSVWriter`, SavvyCAN's GVRET export | [`csv`] |
//!
//! Detection ([`detect_line`]) looks at the first lines, one at a time,
//! until one is unmistakably of one format (a `candump -L` frame, a TRC
//! `;$FILEVERSION` or frame line, an ASC `date` or `base` header or frame
//! line, a CSV header, a screen-format frame), at most [`DETECT_LINES`]
//! lines; a log none of
//! whose first lines tells is read as `candump -L`, the daemon's own
//! format, so its errors say what a candump line looks like. Relative
//! screen-format timestamps (`(000.000000)`) are `-tz` unless one of the
//! first [`DETECT_LINES`] goes back, which only `-td` does; force
//! `candump-delta` for a short `-td` log. Every error names the format
//! and the 1-based line.
//!
//! The binary formats (Vector BLF, ASAM MDF4 from CANedge and other
//! loggers) are not read here: convert them to ASC or candump first
//! (docs/daemon.md, "Log formats").

pub mod asc;
pub mod csv;
pub mod screen;
pub mod trc;

use std::collections::VecDeque;
use std::io::BufRead;

use super::candump::{self, CandumpError, CandumpRecord, LogFrame};
use super::frame::{EXTENDED_ID_MAX, RawFrame, STANDARD_ID_MAX};
use crate::bounded_io::{Line, LineReader, caps};

/// How many first lines detection reads before it settles on `candump -L`.
pub const DETECT_LINES: usize = 64;

/// The longest line of any of these formats (a CAN FD frame of 64 bytes
/// in ASC, with its trailing bit timing fields, is under 500 bytes; a
/// `candump -L` line has its own, smaller cap).
pub const LOG_LINE_BYTES: usize = 2048;

/// A CAN log format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LogFormat {
    CandumpL,
    Screen,
    ScreenDelta,
    Asc,
    Trc,
    Csv,
}

impl LogFormat {
    pub const ALL: [LogFormat; 6] = [
        LogFormat::CandumpL,
        LogFormat::Screen,
        LogFormat::ScreenDelta,
        LogFormat::Asc,
        LogFormat::Trc,
        LogFormat::Csv,
    ];

    /// The name `--format` takes.
    pub const fn name(self) -> &'static str {
        match self {
            LogFormat::CandumpL => "candump-l",
            LogFormat::Screen => "candump",
            LogFormat::ScreenDelta => "candump-delta",
            LogFormat::Asc => "asc",
            LogFormat::Trc => "trc",
            LogFormat::Csv => "csv",
        }
    }

    /// What the format is, for messages.
    pub const fn title(self) -> &'static str {
        match self {
            LogFormat::CandumpL => "candump -L",
            LogFormat::Screen => "candump screen format",
            LogFormat::ScreenDelta => "candump screen format (-td)",
            LogFormat::Asc => "Vector ASC",
            LogFormat::Trc => "PCAN TRC",
            LogFormat::Csv => "CSV",
        }
    }
}

impl std::fmt::Display for LogFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A `--format` that names no format.
#[derive(Debug, thiserror::Error)]
#[error("unknown log format {0:?}: give one of candump-l, candump, candump-delta, asc, trc, csv")]
pub struct UnknownFormat(String);

impl std::str::FromStr for LogFormat {
    type Err = UnknownFormat;
    fn from_str(s: &str) -> Result<Self, UnknownFormat> {
        LogFormat::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| UnknownFormat(s.to_owned()))
    }
}

/// The format a single line shows unmistakably, if any (blank lines,
/// comments and lines several formats share tell nothing).
pub fn detect_line(text: &str) -> Option<LogFormat> {
    let text = text.trim_end_matches(['\n', '\r']);
    if text.trim().is_empty() {
        return None;
    }
    if matches!(candump::parse_line(text, 1), Ok(Some(_))) {
        return Some(LogFormat::CandumpL);
    }
    if trc::is_trc_line(text) {
        return Some(LogFormat::Trc);
    }
    if asc::is_asc_line(text) {
        return Some(LogFormat::Asc);
    }
    if csv::is_header(text) {
        return Some(LogFormat::Csv);
    }
    if matches!(screen::Parser::new(false).line(text), Ok(Some(_))) {
        return Some(LogFormat::Screen);
    }
    None
}

/// One format's line parser, with the state the format keeps (header
/// fields, a delta clock).
enum Parser {
    CandumpL,
    Screen(screen::Parser),
    Asc(asc::Parser),
    Trc(trc::Parser),
    Csv(csv::Parser),
}

impl Parser {
    fn new(format: LogFormat) -> Parser {
        match format {
            LogFormat::CandumpL => Parser::CandumpL,
            LogFormat::Screen => Parser::Screen(screen::Parser::new(false)),
            LogFormat::ScreenDelta => Parser::Screen(screen::Parser::new(true)),
            LogFormat::Asc => Parser::Asc(asc::Parser::default()),
            LogFormat::Trc => Parser::Trc(trc::Parser::default()),
            LogFormat::Csv => Parser::Csv(csv::Parser::default()),
        }
    }

    /// A record, `None` for a line that carries no frame (header, comment,
    /// event), or what is wrong.
    fn line(&mut self, text: &str, line_no: usize) -> Result<Option<CandumpRecord>, String> {
        let parsed = match self {
            Parser::CandumpL => {
                return candump::parse_line(text, line_no).map_err(|e| match e {
                    CandumpError::Malformed { reason, .. } => reason,
                    CandumpError::Io { source, .. } => source.to_string(),
                });
            }
            Parser::Screen(p) => p.line(text),
            Parser::Asc(p) => p.line(text),
            Parser::Trc(p) => p.line(text),
            Parser::Csv(p) => p.line(text),
        }?;
        Ok(parsed.map(|(timestamp, interface, frame)| CandumpRecord {
            timestamp,
            interface,
            frame,
            line: line_no,
        }))
    }

    /// Whether the lines carry timestamps (false for candump's screen
    /// format without `-t`, known once a frame was read).
    fn timed(&self) -> bool {
        match self {
            Parser::Screen(p) => p.timed(),
            _ => true,
        }
    }
}

/// A line read, before it is parsed.
enum RawLine {
    Text(String),
    /// Longer than [`LOG_LINE_BYTES`]: its length.
    TooLong(usize),
    /// Not UTF-8: the 1-based column of the first bad byte.
    NotUtf8(usize),
}

/// Streams [`CandumpRecord`]s from a log of any of these formats, one line
/// at a time with bounded memory (at most [`DETECT_LINES`] lines are held
/// while the format is detected). A bad line is an error for that line
/// only, naming the format; only an I/O error ends the stream.
pub struct LogReader<R> {
    lines: LineReader<R>,
    format: Option<LogFormat>,
    parser: Option<Parser>,
    held: VecDeque<(usize, RawLine)>,
    /// Whether to read ahead to tell `-td` from `-tz` (not for a live
    /// stream, whose timestamps are not used).
    lookahead: bool,
    eof: bool,
    done: bool,
}

impl<R: BufRead> LogReader<R> {
    /// A reader that detects the format (`None`) or reads `format`.
    pub fn new(input: R, format: Option<LogFormat>) -> LogReader<R> {
        LogReader {
            lines: LineReader::new(input, LOG_LINE_BYTES),
            format,
            parser: format.map(Parser::new),
            held: VecDeque::new(),
            lookahead: true,
            eof: false,
            done: false,
        }
    }

    /// A reader for a live stream (standard input): the frames, not their
    /// timestamps, are used, so detection never waits for more lines than
    /// the first that tells the format.
    pub fn live(input: R) -> LogReader<R> {
        LogReader {
            lookahead: false,
            ..LogReader::new(input, None)
        }
    }

    /// The format read (forced, or detected: known after the first record
    /// or error).
    pub fn format(&self) -> Option<LogFormat> {
        self.format
    }

    /// Whether the log's lines carry timestamps (false for candump's
    /// screen format recorded without `-t`).
    pub fn timed(&self) -> bool {
        self.parser.as_ref().is_none_or(Parser::timed)
    }

    /// The next line, or `None` at the end; an I/O error ends the input.
    fn read_line(&mut self) -> Option<Result<(usize, RawLine), CandumpError>> {
        if self.eof {
            return None;
        }
        match self.lines.next_line() {
            Ok(Some((no, line))) => {
                let no = no as usize;
                let raw = match line {
                    Line::Complete(bytes) => match std::str::from_utf8(bytes) {
                        // A byte order mark (CSV and ASC saved on Windows).
                        Ok(t) if no == 1 => RawLine::Text(t.trim_start_matches('\u{feff}').to_owned()),
                        Ok(t) => RawLine::Text(t.to_owned()),
                        Err(e) => RawLine::NotUtf8(e.valid_up_to() + 1),
                    },
                    Line::TooLong { len } => RawLine::TooLong(usize::try_from(len).unwrap_or(usize::MAX)),
                };
                Some(Ok((no, raw)))
            }
            Ok(None) => {
                self.eof = true;
                None
            }
            Err(source) => {
                self.eof = true;
                let line = self.lines.line_no() as usize + 1;
                Some(Err(CandumpError::Io { line, source }))
            }
        }
    }

    /// Hold up to [`DETECT_LINES`] lines until one tells the format.
    fn detect(&mut self) -> Result<(), CandumpError> {
        let mut found = None;
        while found.is_none() && self.held.len() < DETECT_LINES {
            match self.read_line() {
                None => break,
                Some(Err(e)) => {
                    self.settle(LogFormat::CandumpL);
                    return Err(e);
                }
                Some(Ok((no, raw))) => {
                    if let RawLine::Text(t) = &raw {
                        found = detect_line(t);
                    }
                    self.held.push_back((no, raw));
                }
            }
        }
        let mut format = found.unwrap_or(LogFormat::CandumpL);
        if format == LogFormat::Screen && self.lookahead {
            // -td or -tz: read on within the window for a step back.
            while self.held.len() < DETECT_LINES {
                match self.read_line() {
                    None => break,
                    Some(Err(e)) => {
                        self.settle(format);
                        return Err(e);
                    }
                    Some(Ok(l)) => self.held.push_back(l),
                }
            }
            let texts = self.held.iter().filter_map(|(_, l)| match l {
                RawLine::Text(t) => Some(t.as_str()),
                RawLine::TooLong(_) | RawLine::NotUtf8(_) => None,
            });
            if screen::looks_delta(texts) {
                format = LogFormat::ScreenDelta;
            }
        }
        self.settle(format);
        Ok(())
    }

    fn settle(&mut self, format: LogFormat) {
        self.format = Some(format);
        self.parser = Some(Parser::new(format));
    }

    fn parse(&mut self, no: usize, raw: RawLine) -> Option<Result<CandumpRecord, CandumpError>> {
        let format = self.format.unwrap_or(LogFormat::CandumpL);
        let bad = |reason: String| {
            Some(Err(CandumpError::Malformed {
                line: no,
                reason: format!("{}: {reason}", format.title()),
            }))
        };
        // A line too long says which format's lines it is longer than.
        let too_long = |len: usize| {
            let cap = if format == LogFormat::CandumpL {
                caps::CANDUMP_LINE_BYTES
            } else {
                LOG_LINE_BYTES
            };
            Some(Err(CandumpError::Malformed {
                line: no,
                reason: too_long(len, cap, format),
            }))
        };
        let text = match raw {
            RawLine::Text(t) => t,
            RawLine::TooLong(len) => return too_long(len),
            RawLine::NotUtf8(col) => {
                return bad(format!(
                    "not UTF-8 text (bad byte at column {col}); a CAN log line is ASCII"
                ));
            }
        };
        if format == LogFormat::CandumpL && text.len() > caps::CANDUMP_LINE_BYTES {
            return too_long(text.len());
        }
        let parser = self.parser.get_or_insert_with(|| Parser::new(format));
        match parser.line(&text, no) {
            Ok(Some(r)) => Some(Ok(r)),
            Ok(None) => None,
            Err(reason) => bad(reason),
        }
    }
}

fn too_long(len: usize, cap: usize, format: LogFormat) -> String {
    match format {
        LogFormat::CandumpL => format!("{len} bytes, longer than any candump line ({cap} at most): skipped"),
        f => format!(
            "{len} bytes, longer than any {} line ({cap} at most): skipped",
            f.title()
        ),
    }
}

impl<R: BufRead> Iterator for LogReader<R> {
    type Item = Result<CandumpRecord, CandumpError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        if self.parser.is_none()
            && let Err(e) = self.detect()
        {
            return Some(Err(e));
        }
        loop {
            let (no, raw) = match self.held.pop_front() {
                Some(l) => l,
                None => match self.read_line() {
                    Some(Ok(l)) => l,
                    Some(Err(e)) => return Some(Err(e)),
                    None => {
                        self.done = true;
                        return None;
                    }
                },
            };
            if let Some(r) = self.parse(no, raw) {
                return Some(r);
            }
        }
    }
}

// Shared field parsers of the text formats.

/// The largest timestamp accepted (the end of the year 9999), seconds.
pub const MAX_TIMESTAMP_S: u64 = 253_402_300_799;

/// A non-negative decimal `s` times `scale` (µs per unit: 1,000,000 for
/// seconds, 1,000 for milliseconds), rounded to whole µs.
pub(crate) fn scaled_micros(s: &str, scale: u64) -> Option<u64> {
    let s = s.trim();
    if s.is_empty() || s.len() > 40 {
        return None;
    }
    let exact = || -> Option<u64> {
        let (int, frac) = s.split_once('.').unwrap_or((s, ""));
        if int.is_empty() && frac.is_empty() {
            return None;
        }
        if !int.bytes().all(|b| b.is_ascii_digit()) || !frac.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        let int: u64 = if int.is_empty() { 0 } else { int.parse().ok()? };
        let digits = scale.ilog10() as usize;
        let mut f: u64 = 0;
        for (i, b) in frac.bytes().enumerate() {
            if i < digits {
                f = f * 10 + u64::from(b - b'0');
            } else {
                if i == digits && b >= b'5' {
                    f += 1;
                }
                break;
            }
        }
        for _ in frac.len()..digits {
            f *= 10;
        }
        int.checked_mul(scale)?.checked_add(f)
    };
    let micros = match exact() {
        Some(m) => m,
        None => {
            let v: f64 = s.parse().ok()?;
            let m = v * scale as f64;
            if !(m.is_finite() && (0.0..1e19).contains(&m)) {
                return None;
            }
            m.round() as u64
        }
    };
    (micros / 1_000_000 <= MAX_TIMESTAMP_S).then_some(micros)
}

/// A hex byte (`1F`, one or two digits).
pub(crate) fn hex_byte(s: &str) -> Option<u8> {
    (1..=2).contains(&s.len()).then_some(())?;
    u8::from_str_radix(s, 16).ok()
}

/// An identifier with its width: standard if `extended` is false (at most
/// 0x7FF), else 29-bit.
pub(crate) fn check_id(id: u32, extended: bool) -> Result<u32, String> {
    let max = if extended { EXTENDED_ID_MAX } else { STANDARD_ID_MAX };
    if id > max {
        return Err(format!(
            "id {id:X} is above {max:X}, the largest {} id",
            if extended { "29-bit" } else { "11-bit" }
        ));
    }
    Ok(id)
}

/// A classic data frame, or a CAN FD one for more than 8 bytes.
pub(crate) fn data_frame(id: u32, extended: bool, data: &[u8]) -> Result<LogFrame, String> {
    let id = check_id(id, extended)?;
    if data.len() <= 8 {
        return RawFrame::new_data(id, extended, data)
            .map(LogFrame::Can)
            .ok_or_else(|| format!("{id:X}: not a valid frame"));
    }
    fd_frame(id, extended, 0, data)
}

/// A CAN FD frame.
pub(crate) fn fd_frame(id: u32, extended: bool, flags: u8, data: &[u8]) -> Result<LogFrame, String> {
    const FD_LENGTHS: [usize; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64];
    let id = check_id(id, extended)?;
    if !FD_LENGTHS.contains(&data.len()) {
        return Err(format!("{} bytes is not a CAN FD length", data.len()));
    }
    let mut buf = [0u8; 64];
    buf[..data.len()].copy_from_slice(data);
    Ok(LogFrame::Fd(candump::FdFrame {
        id,
        extended,
        flags,
        len: data.len() as u8,
        data: buf,
    }))
}

/// A CAN FD length from its DLC (0–15).
pub(crate) fn fd_len_of_dlc(dlc: u8) -> Option<usize> {
    const FD_LENGTHS: [usize; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64];
    FD_LENGTHS.get(usize::from(dlc)).copied()
}

/// Hex byte tokens into a buffer of at most 64.
pub(crate) fn hex_bytes<'a>(tokens: impl Iterator<Item = &'a str>, n: usize) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(n);
    let mut tokens = tokens;
    for i in 0..n {
        let t = tokens
            .next()
            .ok_or_else(|| format!("{n} data bytes announced, {i} found"))?;
        out.push(hex_byte(t).ok_or_else(|| format!("`{t}` is not a hex data byte"))?);
    }
    Ok(out)
}
