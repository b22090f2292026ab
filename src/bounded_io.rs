//! Reading untrusted input within bounds. Every file the project reads
//! into memory (configs, DBC, weather years, tables) and every line-based
//! stream it parses (candump logs and stdin) goes through here, so that
//! no input, however large or broken, can make a process grow without
//! limit (`pmv` rows are cut into lines in blocks by
//! `comfort::batch::blocks`, for speed, under the same cap
//! [`caps::CSV_LINE_BYTES`]):
//!
//! - [`read_capped`] and [`read_text_capped`] read a whole file only up to
//!   a size cap and refuse anything larger (`/dev/zero` included) with the
//!   cap named;
//! - [`LineReader`] splits a byte stream into lines of at most a given
//!   length without ever holding more than that: a longer line is reported
//!   as [`Line::TooLong`] (its length counted, its bytes dropped) and
//!   reading goes on at the next newline. Lines are bytes, not `String`:
//!   invalid UTF-8 is the caller's to report for that one line, never a
//!   reason to stop reading.
//!
//! Written here because the standard `BufRead::read_line`/`lines` grow
//! their buffer to the longest line and stop at the first invalid UTF-8
//! byte, and no crate of the field offers a capped line splitter over
//! `BufRead`.

use std::io::{self, BufRead, Read};
use std::path::Path;

/// Size caps of the files the project reads whole (bytes).
pub mod caps {
    /// TOML configs (bus, grid, study, daemon, baselines): the largest
    /// shipped one is about 10 kB.
    pub const CONFIG_BYTES: u64 = 1 << 20;
    /// DBC files: a whole-vehicle J1939 database is well under 1 MB.
    pub const DBC_BYTES: u64 = 8 << 20;
    /// Setpoint tables: the default one is 10.5 MB (the target is
    /// ≤ 20 MB); 256 MB leaves room for finer grids.
    pub const TABLE_BYTES: u64 = 256 << 20;
    /// Weather years: an hourly typical year is 0.3–2 MB.
    pub const WEATHER_BYTES: u64 = 64 << 20;
    /// A candump line: classic frames take < 60 bytes, CAN FD ones < 200
    /// (`(1700000000.123456) can0 1FFFFFFF##F` + 128 hex digits).
    pub const CANDUMP_LINE_BYTES: usize = 512;
    /// A `pmv` CSV row (six numbers).
    pub const CSV_LINE_BYTES: usize = 4096;
}

/// Read `path` whole, refusing more than `cap` bytes with an
/// `InvalidData` error that names the cap; `what` names the kind of file
/// ("setpoint table", "config"). The error does not repeat the path:
/// callers put it in front, as for any other I/O error.
pub fn read_capped(path: &Path, cap: u64, what: &str) -> io::Result<Vec<u8>> {
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    file.take(cap + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > cap {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "larger than the {:.0} MB this program reads for a {what}; is it the right file?",
                cap as f64 / (1 << 20) as f64
            ),
        ));
    }
    Ok(bytes)
}

/// [`read_capped`] for a text file (UTF-8; the error gives the offset of
/// the first bad byte).
pub fn read_text_capped(path: &Path, cap: u64, what: &str) -> io::Result<String> {
    let bytes = read_capped(path, cap, what)?;
    String::from_utf8(bytes).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (bad byte at offset {}); a {what} must be text",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// One line from a [`LineReader`].
#[derive(Debug, PartialEq, Eq)]
pub enum Line<'a> {
    /// The line's bytes without the `\n` (a `\r` before it is kept).
    Complete(&'a [u8]),
    /// A line longer than the cap: `len` bytes were dropped.
    TooLong { len: u64 },
}

/// Splits a `BufRead` into lines of at most `max_len` bytes (see the
/// module comment). Memory use: the reader's buffer plus `max_len`.
pub struct LineReader<R> {
    input: R,
    max_len: usize,
    line: Vec<u8>,
    line_no: u64,
}

impl<R: BufRead> LineReader<R> {
    pub fn new(input: R, max_len: usize) -> Self {
        LineReader {
            input,
            max_len,
            line: Vec::with_capacity(max_len.min(4096)),
            line_no: 0,
        }
    }

    /// The 1-based number of the line last returned.
    pub fn line_no(&self) -> u64 {
        self.line_no
    }

    /// The next line and its 1-based number, `Ok(None)` at the end of the
    /// input. A last line without a newline is returned as a line. An I/O
    /// error is returned as it is (the caller decides whether to go on).
    pub fn next_line(&mut self) -> io::Result<Option<(u64, Line<'_>)>> {
        self.line.clear();
        let mut dropped: u64 = 0;
        let mut saw_any = false;
        loop {
            let buf = match self.input.fill_buf() {
                Ok(b) => b,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if buf.is_empty() {
                if !saw_any {
                    return Ok(None);
                }
                break;
            }
            saw_any = true;
            let (chunk, found_newline) = match buf.iter().position(|&b| b == b'\n') {
                Some(i) => (&buf[..i], true),
                None => (buf, false),
            };
            let n = chunk.len();
            if dropped == 0 && self.line.len() + n <= self.max_len {
                self.line.extend_from_slice(chunk);
            } else {
                // Over the cap: count, keep nothing more.
                dropped += (self.line.len() + n) as u64;
                self.line.clear();
            }
            self.input.consume(n + usize::from(found_newline));
            if found_newline {
                break;
            }
        }
        self.line_no += 1;
        let line = if dropped > 0 {
            Line::TooLong { len: dropped }
        } else {
            Line::Complete(&self.line)
        };
        Ok(Some((self.line_no, line)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(input: &[u8], max: usize, buf: usize) -> Vec<String> {
        let mut r = LineReader::new(io::BufReader::with_capacity(buf, input), max);
        let mut out = Vec::new();
        while let Some((_, l)) = r.next_line().unwrap() {
            out.push(match l {
                Line::Complete(b) => String::from_utf8_lossy(b).into_owned(),
                Line::TooLong { len } => format!("<{len}>"),
            });
        }
        out
    }

    #[test]
    fn splits_caps_and_goes_on() {
        for buf in [1, 3, 8, 1024] {
            assert_eq!(lines(b"ab\ncd\n", 5, buf), ["ab", "cd"]);
            assert_eq!(lines(b"ab\n0123456789\ncd", 5, buf), ["ab", "<10>", "cd"]);
            assert_eq!(lines(b"\n\nx", 5, buf), ["", "", "x"]);
            assert_eq!(lines(b"abcde\nabcdef\n", 5, buf), ["abcde", "<6>"]);
            assert_eq!(lines(b"\xff\xfe\nok\n", 5, buf), ["\u{fffd}\u{fffd}", "ok"]);
        }
        assert!(lines(b"", 5, 8).is_empty());
    }

    #[test]
    fn a_huge_line_costs_no_memory() {
        // 50 MB without a newline through a 64 kB buffer: the line vector
        // never grows past the cap.
        struct Zeros(u64);
        impl Read for Zeros {
            fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
                let n = (buf.len() as u64).min(self.0) as usize;
                buf[..n].fill(b'0');
                self.0 -= n as u64;
                Ok(n)
            }
        }
        let input = io::BufReader::with_capacity(65536, Zeros(50_000_000).chain(&b"\nlast\n"[..]));
        let mut r = LineReader::new(input, 512);
        assert_eq!(r.next_line().unwrap(), Some((1, Line::TooLong { len: 50_000_000 })));
        assert!(r.line.capacity() <= 4096);
        assert_eq!(r.next_line().unwrap(), Some((2, Line::Complete(b"last"))));
        assert_eq!(r.line_no(), 2);
        assert_eq!(r.next_line().unwrap(), None);
    }

    #[test]
    fn files_over_the_cap_are_refused() {
        let e = read_capped(Path::new("/dev/zero"), 1 << 20, "setpoint table").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        assert!(
            e.to_string().contains("1 MB") && e.to_string().contains("setpoint table"),
            "{e}"
        );
        let dir = std::env::temp_dir().join(format!("bounded-io-{}", std::process::id()));
        std::fs::write(&dir, b"ok \xff").unwrap();
        let e = read_text_capped(&dir, 1 << 20, "config").unwrap_err();
        std::fs::remove_file(&dir).unwrap();
        assert!(e.to_string().contains("offset 3"), "{e}");
    }
}
