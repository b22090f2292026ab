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
#[path = "batch_tests.rs"]
mod tests;
