//! The `hvac-setpoint pmv` batch tool: PMV and PPD after EN ISO 7730:2005
//! (Clause 4 and Annex D, via [`pmv_ppd`]) for CSV rows of
//! `ta,tr,vel,rh,met,clo` (air temperature °C, mean radiant temperature °C,
//! relative air velocity m/s, relative humidity %, metabolic rate met,
//! clothing insulation clo), with no external work (W = 0).
//!
//! Output is a header `pmv,ppd` and one `pmv,ppd` row per input row,
//! unrounded (the shortest decimal that reads back as the same `f64`, by
//! `ryu`). One optional header line naming the six fields, blank lines and
//! whitespace around fields are accepted. Points outside the standard's
//! ranges are computed anyway and counted in the summary. The first
//! malformed line stops the run with an error naming its 1-based line
//! number; the rows before it have been written and flushed.
//!
//! Speed: lines are read in blocks of [`BLOCK_LINES`] (one bounded line at a
//! time, see `bounded_io`), and each block is parsed (`fast-float2`),
//! computed and formatted (`ryu`) on all cores (`rayon`), then written in
//! order; memory stays at a few blocks whatever the input's length.

use std::io::{BufRead, BufWriter, Write};

use rayon::prelude::*;
use thiserror::Error;

use super::pmv::{PmvInputs, pmv_ppd, within_iso_ranges};
use crate::bounded_io::{Line, LineReader, caps};

/// Lines read before a block is computed.
pub const BLOCK_LINES: usize = 1 << 15;
/// Lines one worker takes from a block at a time.
const CHUNK_LINES: usize = 1 << 11;

/// The input fields, in order.
pub const INPUT_FIELDS: [&str; 6] = ["ta", "tr", "vel", "rh", "met", "clo"];

/// What a batch run did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BatchSummary {
    /// Data rows read and written.
    pub rows: usize,
    /// Rows with an input or the PMV outside the ranges of ISO 7730 Clause 4
    /// (computed all the same).
    pub outside_iso_ranges: usize,
    /// Whether a header line was present.
    pub had_header: bool,
}

/// What is wrong with one input line.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LineProblem {
    #[error(
        "expected 6 comma-separated fields ta,tr,vel,rh,met,clo but found {found}; \
         write one row of six numbers per line"
    )]
    FieldCount { found: usize },
    #[error(
        "field {field} is {text:?}, which is not a number; write a decimal number \
         such as 22.5 (a header line is only allowed first, as ta,tr,vel,rh,met,clo)"
    )]
    NotANumber { field: &'static str, text: String },
    #[error("field {field} is {text:?}, which is not a finite number; give a finite value")]
    NotFinite { field: &'static str, text: String },
    #[error("field {field} = {value} is negative; {field} must be ≥ 0")]
    Negative { field: &'static str, value: f64 },
    #[error("field rh = {value} is outside 0…100; give the relative humidity in percent")]
    Humidity { value: f64 },
    #[error("field {field} = {value} °C is below absolute zero; give the temperature in °C")]
    BelowAbsoluteZero { field: &'static str, value: f64 },
    #[error(
        "the header {text:?} does not name the fields ta,tr,vel,rh,met,clo in that order; \
         use exactly that header or none"
    )]
    BadHeader { text: String },
    #[error("the line is not valid UTF-8 text; save the file as plain UTF-8/ASCII CSV")]
    NotUtf8,
    #[error("the line is {len} bytes long, more than a row of six numbers can be ({max} at most)")]
    TooLong { len: u64, max: usize },
    #[error(
        "the PMV model gives no finite result for these inputs ({detail}); check units \
         (°C, °C, m/s, %, met, clo)"
    )]
    NoFiniteResult { detail: String },
}

/// Errors of [`run_pmv_batch`].
#[derive(Debug, Error)]
pub enum BatchError {
    #[error("input line {line}: {problem}")]
    Line { line: usize, problem: LineProblem },
    #[error("reading input line {line}: {source}")]
    Read {
        line: usize,
        #[source]
        source: std::io::Error,
    },
    #[error("writing output: {0}")]
    Write(#[source] std::io::Error),
}

impl BatchError {
    /// The 1-based input line the error is about, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            BatchError::Line { line, .. } | BatchError::Read { line, .. } => Some(*line),
            BatchError::Write(_) => None,
        }
    }
}

/// Parse one data line into the six inputs.
fn parse_row(text: &str) -> Result<[f64; 6], LineProblem> {
    let mut values = [0.0; 6];
    let mut found = 0;
    let mut field = |raw: &str| -> Result<(), LineProblem> {
        if found < 6 {
            let name = INPUT_FIELDS[found];
            let v: f64 = fast_float2::parse(raw).map_err(|_| LineProblem::NotANumber {
                field: name,
                text: raw.to_string(),
            })?;
            if !v.is_finite() {
                return Err(LineProblem::NotFinite {
                    field: name,
                    text: raw.to_string(),
                });
            }
            values[found] = v;
        }
        found += 1;
        Ok(())
    };
    if text.is_ascii() {
        // The common case, byte by byte: split at commas, trim ASCII
        // whitespace (what `str::trim` trims in ASCII text).
        let b = text.as_bytes();
        let mut start = 0;
        loop {
            let end = b[start..]
                .iter()
                .position(|&c| c == b',')
                .map_or(b.len(), |k| start + k);
            let (mut s0, mut e0) = (start, end);
            while s0 < e0 && b[s0].is_ascii_whitespace() {
                s0 += 1;
            }
            while e0 > s0 && b[e0 - 1].is_ascii_whitespace() {
                e0 -= 1;
            }
            field(&text[s0..e0])?;
            if end == b.len() {
                break;
            }
            start = end + 1;
        }
    } else {
        for raw in text.split(',') {
            field(raw.trim())?;
        }
    }
    if found != INPUT_FIELDS.len() {
        return Err(LineProblem::FieldCount { found });
    }
    let [ta, tr, vel, rh, met, clo] = values;
    for (name, t) in [("ta", ta), ("tr", tr)] {
        if t <= -273.15 {
            return Err(LineProblem::BelowAbsoluteZero { field: name, value: t });
        }
    }
    for (name, v) in [("vel", vel), ("met", met), ("clo", clo)] {
        if v < 0.0 {
            return Err(LineProblem::Negative { field: name, value: v });
        }
    }
    if !(0.0..=100.0).contains(&rh) {
        return Err(LineProblem::Humidity { value: rh });
    }
    Ok(values)
}

/// True when `text` is a header line: every field is one of the names, or
/// none parses as a number (a header in the wrong form).
fn header_kind(text: &str) -> Option<bool> {
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    let exact =
        fields.len() == INPUT_FIELDS.len() && fields.iter().zip(INPUT_FIELDS).all(|(f, n)| f.eq_ignore_ascii_case(n));
    if exact {
        return Some(true);
    }
    let all_words = fields
        .iter()
        .all(|f| !f.is_empty() && f.parse::<f64>().is_err() && f.chars().any(char::is_alphabetic));
    all_words.then_some(false)
}

/// What one worker made of a run of lines: their output rows, and the
/// first error (after which it stopped).
#[derive(Default)]
struct ChunkOut {
    text: String,
    rows: usize,
    outside: usize,
    error: Option<BatchError>,
}

/// Compute the lines `spans` (line number, start, end in `bytes`).
fn compute(spans: &[(usize, usize, usize)], bytes: &[u8]) -> ChunkOut {
    let mut out = ChunkOut {
        text: String::with_capacity(spans.len() * 40),
        ..ChunkOut::default()
    };
    let mut fmt = ryu::Buffer::new();
    for &(line, start, end) in spans {
        let bad = |problem| Some(BatchError::Line { line, problem });
        let Ok(text) = std::str::from_utf8(&bytes[start..end]) else {
            out.error = bad(LineProblem::NotUtf8);
            return out;
        };
        let text = text.trim();
        if text.is_empty() {
            continue;
        }
        let [ta, tr, vel, rh, met, clo] = match parse_row(text) {
            Ok(v) => v,
            Err(p) => {
                out.error = bad(p);
                return out;
            }
        };
        let inputs = PmvInputs {
            ta_c: ta,
            tr_c: tr,
            vel_m_s: vel,
            rh_pct: rh,
            met,
            clo,
            wme_met: 0.0,
        };
        let r = match pmv_ppd(&inputs) {
            Ok(r) if r.pmv.is_finite() && r.ppd_pct.is_finite() => r,
            Ok(r) => {
                out.error = bad(LineProblem::NoFiniteResult {
                    detail: format!("PMV = {}, PPD = {}", r.pmv, r.ppd_pct),
                });
                return out;
            }
            Err(e) => {
                out.error = bad(LineProblem::NoFiniteResult { detail: e.to_string() });
                return out;
            }
        };
        if !within_iso_ranges(&inputs, r.pmv) {
            out.outside += 1;
        }
        out.text.push_str(fmt.format_finite(r.pmv));
        out.text.push(',');
        out.text.push_str(fmt.format_finite(r.ppd_pct));
        out.text.push('\n');
        out.rows += 1;
    }
    out
}

/// Run the batch: rows from `input`, `pmv,ppd` rows to `output` (see the
/// module comment).
pub fn run_pmv_batch<R: BufRead, W: Write>(input: R, output: W) -> Result<BatchSummary, BatchError> {
    let mut out = BufWriter::with_capacity(1 << 16, output);
    let mut summary = BatchSummary::default();
    let result = run_blocks(input, &mut out, &mut summary);
    // Flush what was written, on success and on error alike.
    let flushed = out.flush().map_err(BatchError::Write);
    result?;
    flushed?;
    Ok(summary)
}

fn run_blocks<R: BufRead, W: Write>(input: R, out: &mut W, summary: &mut BatchSummary) -> Result<(), BatchError> {
    writeln!(out, "pmv,ppd").map_err(BatchError::Write)?;
    let mut lines = LineReader::new(input, caps::CSV_LINE_BYTES);
    let mut seen_content = false;
    let mut bytes: Vec<u8> = Vec::with_capacity(BLOCK_LINES * 40);
    let mut spans: Vec<(usize, usize, usize)> = Vec::with_capacity(BLOCK_LINES);
    loop {
        bytes.clear();
        spans.clear();
        let mut stop: Option<BatchError> = None;
        let mut eof = false;
        while spans.len() < BLOCK_LINES {
            let next_no = lines.line_no() as usize + 1;
            let (line_no, line) = match lines.next_line() {
                Ok(Some((n, l))) => (n as usize, l),
                Ok(None) => {
                    eof = true;
                    break;
                }
                Err(source) => {
                    stop = Some(BatchError::Read { line: next_no, source });
                    break;
                }
            };
            let raw = match line {
                Line::Complete(b) => b,
                Line::TooLong { len } => {
                    stop = Some(BatchError::Line {
                        line: line_no,
                        problem: LineProblem::TooLong {
                            len,
                            max: caps::CSV_LINE_BYTES,
                        },
                    });
                    break;
                }
            };
            if !seen_content {
                // The first non-blank line may be the header (and carry a
                // byte-order mark).
                let Ok(text) = std::str::from_utf8(raw) else {
                    stop = Some(BatchError::Line {
                        line: line_no,
                        problem: LineProblem::NotUtf8,
                    });
                    break;
                };
                let text = if line_no == 1 {
                    text.trim_start_matches('\u{feff}')
                } else {
                    text
                };
                let text = text.trim();
                if text.is_empty() {
                    continue;
                }
                seen_content = true;
                match header_kind(text) {
                    Some(true) => {
                        summary.had_header = true;
                        continue;
                    }
                    Some(false) => {
                        stop = Some(BatchError::Line {
                            line: line_no,
                            problem: LineProblem::BadHeader { text: text.to_string() },
                        });
                        break;
                    }
                    None => {
                        let start = bytes.len();
                        bytes.extend_from_slice(text.as_bytes());
                        spans.push((line_no, start, bytes.len()));
                        continue;
                    }
                }
            }
            let start = bytes.len();
            bytes.extend_from_slice(raw);
            spans.push((line_no, start, bytes.len()));
        }
        let outs: Vec<ChunkOut> = spans.par_chunks(CHUNK_LINES).map(|c| compute(c, &bytes)).collect();
        for o in outs {
            out.write_all(o.text.as_bytes()).map_err(BatchError::Write)?;
            summary.rows += o.rows;
            summary.outside_iso_ranges += o.outside;
            if let Some(e) = o.error {
                return Err(e);
            }
        }
        if let Some(e) = stop {
            return Err(e);
        }
        if eof {
            return Ok(());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(input: &str) -> (Result<BatchSummary, BatchError>, String) {
        let mut out = Vec::new();
        let r = run_pmv_batch(input.as_bytes(), &mut out);
        (r, String::from_utf8(out).unwrap())
    }

    #[test]
    fn header_blank_lines_and_whitespace() {
        let (r, out) =
            run("\u{feff}ta, tr ,vel,rh,met,clo\r\n\n  22, 22, 0.1, 60, 1.2, 0.5 \r\n\n27,27,0.1,60,1.2,0.5");
        let s = r.unwrap();
        assert_eq!(s.rows, 2);
        assert!(s.had_header);
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0], "pmv,ppd");
        let row: Vec<f64> = lines[1].split(',').map(|f| f.parse().unwrap()).collect();
        assert!((row[0] + 0.75).abs() < 0.01 && (row[1] - 17.0).abs() < 0.5);
        // Unrounded, and shortest round trip.
        let r1 = pmv_ppd(&PmvInputs {
            ta_c: 22.0,
            tr_c: 22.0,
            vel_m_s: 0.1,
            rh_pct: 60.0,
            met: 1.2,
            clo: 0.5,
            wme_met: 0.0,
        })
        .unwrap();
        let back: Vec<f64> = lines[1].split(',').map(|f| f.parse().unwrap()).collect();
        assert_eq!(back, [r1.pmv, r1.ppd_pct], "the exact doubles, read back");
        assert_eq!(
            lines[1],
            format!(
                "{},{}",
                ryu::Buffer::new().format(r1.pmv),
                ryu::Buffer::new().format(r1.ppd_pct)
            )
        );
    }

    #[test]
    fn empty_input_gives_header_only() {
        let (r, out) = run("");
        assert_eq!(r.unwrap().rows, 0);
        assert_eq!(out, "pmv,ppd\n");
    }

    #[test]
    fn malformed_lines_name_their_number_and_keep_earlier_rows() {
        let cases: [(&str, usize, &str); 9] = [
            ("22,22,0.1,60,1.2\n", 1, "found 5"),
            (
                "ta,tr,vel,rh,met,clo\n22,22,0.1,60,1.2,0.5\n\n22,x,0.1,60,1.2,0.5\n",
                4,
                "\"x\"",
            ),
            ("22,22,NaN,60,1.2,0.5\n", 1, "not a finite"),
            ("22,22,0.1,60,1.2,inf\n", 1, "not a finite"),
            ("22,22,1e999,60,1.2,0.5\n", 1, "not a finite"),
            ("22,22,0.1,60,-1.2,0.5\n", 1, "met = -1.2 is negative"),
            ("22,22,0.1,101,1.2,0.5\n", 1, "outside 0…100"),
            ("temp,mrt,v,rh,m,i\n", 1, "header"),
            ("22,22,0.1,60,1.2,0.5\nta,tr,vel,rh,met,clo\n", 2, "not a number"),
        ];
        for (input, line, needle) in cases {
            let (r, out) = run(input);
            let e = r.unwrap_err();
            assert_eq!(e.line(), Some(line), "{input:?}: {e}");
            let msg = e.to_string();
            assert!(msg.contains(&format!("line {line}")), "{msg}");
            assert!(msg.contains(needle), "{msg}");
            assert!(out.starts_with("pmv,ppd\n"));
        }
        let (_, out) = run("22,22,0.1,60,1.2,0.5\n27,27,0.1,60,1.2,0.5\n1,2,3\n");
        assert_eq!(out.lines().count(), 3, "{out}");
    }

    #[test]
    fn counts_points_outside_iso_ranges() {
        let (r, _) = run("22,22,0.1,60,1.2,0.5\n5,5,0.1,60,1.2,0.5\n");
        let s = r.unwrap();
        assert_eq!((s.rows, s.outside_iso_ranges), (2, 1));
    }

    #[test]
    fn non_utf8_line_is_an_error() {
        let mut out = Vec::new();
        let e = run_pmv_batch(&b"22,22,0.1,60,1.2,0.5\n\xff\xfe\n"[..], &mut out).unwrap_err();
        assert_eq!(e.line(), Some(2));
    }

    #[test]
    fn numbers_read_as_rust_reads_them() {
        // fast-float2 must accept and reject exactly what str::parse does.
        for text in [
            "22",
            "22.5",
            "+22.5",
            "-0",
            ".5",
            "5.",
            "1e3",
            "1E-3",
            "1e+3",
            "inf",
            "-Infinity",
            "NaN",
            "nan",
            "1e999",
            "1e-999",
            "0x10",
            "1e",
            "e5",
            "",
            ".",
            "+",
            "1.2.3",
            "1,5",
            "٣",
            " 1",
            "1 ",
            "1_000",
            "infinit",
        ] {
            let ours = fast_float2::parse::<f64, _>(text).ok();
            let std = text.parse::<f64>().ok();
            assert_eq!(
                ours.map(f64::to_bits),
                std.map(f64::to_bits),
                "{text:?}: fast-float2 {ours:?}, std {std:?}"
            );
        }
    }

    #[test]
    fn blocks_in_parallel_give_the_rows_in_order_and_the_first_error() {
        // More than two blocks, an error late in the third: every row
        // before it written, in order, each the kernel's exact value.
        let n = 2 * BLOCK_LINES + 1000;
        let mut input = String::from("ta,tr,vel,rh,met,clo\n");
        let row = |i: usize| {
            format!(
                "{},{},0.1,50,1.2,0.6\n",
                15.0 + (i % 17) as f64,
                20.0 + (i % 13) as f64 * 0.5
            )
        };
        for i in 0..n {
            input.push_str(&row(i));
        }
        input.push_str("22,22,0.1,50,1.2\n");
        input.push_str(&row(0));
        let (r, out) = run(&input);
        let e = r.unwrap_err();
        assert_eq!(e.line(), Some(n + 2), "{e}");
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines.len(), n + 1);
        for (i, l) in lines[1..].iter().enumerate().step_by(997) {
            let want = pmv_ppd(&PmvInputs {
                ta_c: 15.0 + (i % 17) as f64,
                tr_c: 20.0 + (i % 13) as f64 * 0.5,
                vel_m_s: 0.1,
                rh_pct: 50.0,
                met: 1.2,
                clo: 0.6,
                wme_met: 0.0,
            })
            .unwrap();
            let got: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
            assert_eq!(got, [want.pmv, want.ppd_pct], "row {i}");
        }
    }
}
