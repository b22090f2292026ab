//! The `hvac-setpoint pmv` batch tool: PMV and PPD after EN ISO 7730:2005
//! (Clause 4 and Annex D, via [`pmv_ppd`]) for CSV rows of
//! `ta,tr,vel,rh,met,clo` (air temperature °C, mean radiant temperature °C,
//! relative air velocity m/s, relative humidity %, metabolic rate met,
//! clothing insulation clo), with no external work (W = 0).
//!
//! Output is a header `pmv,ppd` and one `pmv,ppd` row per input row,
//! unrounded (Rust's shortest round-trip formatting of `f64`). One optional
//! header line naming the six fields, blank lines and whitespace around
//! fields are accepted. Points outside the standard's ranges are computed
//! anyway and counted in the summary. The first malformed line stops the
//! run with an error naming its 1-based line number; the rows before it
//! have been written and flushed.

use std::io::{BufRead, BufWriter, Write};

use thiserror::Error;

use super::pmv::{PmvInputs, pmv_ppd, within_iso_ranges};
use crate::bounded_io::{Line, LineReader, caps};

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
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    if fields.len() != INPUT_FIELDS.len() {
        return Err(LineProblem::FieldCount { found: fields.len() });
    }
    let mut values = [0.0; 6];
    for ((value, field), name) in values.iter_mut().zip(&fields).zip(INPUT_FIELDS) {
        let v: f64 = field.parse().map_err(|_| LineProblem::NotANumber {
            field: name,
            text: (*field).to_string(),
        })?;
        if !v.is_finite() {
            return Err(LineProblem::NotFinite {
                field: name,
                text: (*field).to_string(),
            });
        }
        *value = v;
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

/// Read CSV rows `ta,tr,vel,rh,met,clo` from `input`, write `pmv,ppd` rows
/// to `output` (see the module doc). Returns how many rows were processed.
pub fn run_pmv_batch<R: BufRead, W: Write>(input: R, output: W) -> Result<BatchSummary, BatchError> {
    let mut out = BufWriter::new(output);
    let mut summary = BatchSummary::default();
    let mut lines = LineReader::new(input, caps::CSV_LINE_BYTES);
    let result = (|| {
        writeln!(out, "pmv,ppd").map_err(BatchError::Write)?;
        let mut seen_content = false;
        loop {
            let line_no = lines.line_no() as usize + 1;
            let next = lines
                .next_line()
                .map_err(|source| BatchError::Read { line: line_no, source })?;
            let Some((line_no, line)) = next else {
                break;
            };
            let line_no = line_no as usize;
            let bad = |problem| BatchError::Line { line: line_no, problem };
            let bytes = match line {
                Line::Complete(b) => b,
                Line::TooLong { len } => {
                    return Err(bad(LineProblem::TooLong {
                        len,
                        max: caps::CSV_LINE_BYTES,
                    }));
                }
            };
            let text = std::str::from_utf8(bytes).map_err(|_| bad(LineProblem::NotUtf8))?;
            let text = if line_no == 1 {
                text.trim_start_matches('\u{feff}')
            } else {
                text
            };
            let text = text.trim();
            if text.is_empty() {
                continue;
            }
            if !seen_content {
                seen_content = true;
                match header_kind(text) {
                    Some(true) => {
                        summary.had_header = true;
                        continue;
                    }
                    Some(false) => {
                        return Err(bad(LineProblem::BadHeader { text: text.to_string() }));
                    }
                    None => {}
                }
            }
            let [ta, tr, vel, rh, met, clo] = parse_row(text).map_err(bad)?;
            let inputs = PmvInputs {
                ta_c: ta,
                tr_c: tr,
                vel_m_s: vel,
                rh_pct: rh,
                met,
                clo,
                wme_met: 0.0,
            };
            let r = pmv_ppd(&inputs).map_err(|e| bad(LineProblem::NoFiniteResult { detail: e.to_string() }))?;
            if !(r.pmv.is_finite() && r.ppd_pct.is_finite()) {
                return Err(bad(LineProblem::NoFiniteResult {
                    detail: format!("PMV = {}, PPD = {}", r.pmv, r.ppd_pct),
                }));
            }
            if !within_iso_ranges(&inputs, r.pmv) {
                summary.outside_iso_ranges += 1;
            }
            writeln!(out, "{},{}", r.pmv, r.ppd_pct).map_err(BatchError::Write)?;
            summary.rows += 1;
        }
        Ok(())
    })();
    // Flush what was written, on success and on error alike.
    let flushed = out.flush().map_err(BatchError::Write);
    result?;
    flushed?;
    Ok(summary)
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
        assert_eq!(lines[1], format!("{},{}", r1.pmv, r1.ppd_pct));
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
}
