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
//! Speed (issue 15): the input is read in blocks of [`BLOCK_BYTES`] of
//! whole lines (`blocks`: one `read` into a reused buffer, no copy
//! per line); each block is cut at line ends into pieces of about
//! [`PIECE_BYTES`] that the `rayon` workers parse (a fast path for plain
//! decimals, else `fast-float2`), compute and format (`ryu`) into reused
//! output buffers, while this thread writes the rows of the block before
//! and reads the next one. Rows are written in input order; the first bad
//! line still stops the run with every row before it written. Memory stays
//! at two blocks and their output whatever the input's length.

mod blocks;
mod parse;

use std::io::{BufRead, BufWriter, Read, Write};

use thiserror::Error;

use crate::bounded_io::caps;
#[cfg(test)]
use crate::comfort::pmv::pmv_ppd;
use crate::comfort::pmv::{PmvInputs, pmv_ppd_pa, within_iso_ranges_pa};
use blocks::{Block, Trailer, split_pieces};
pub use parse::{INPUT_FIELDS, LineProblem};
use parse::{parse_row, plain_row};

/// Bytes read before a block is computed: 1 MiB, about 33 000 rows of
/// the usual 30 bytes, so that the fixed cost per block (a scope on the
/// workers, the first read and the last write, which do not overlap with
/// computing) is small against the block's work, and two blocks with their
/// output stay a few MB.
pub const BLOCK_BYTES: usize = 1 << 20;
/// Bytes of a block one worker takes at a time: 64 kiB, 16 pieces a block,
/// enough for the workers to balance (rows cost unequal Newton steps) and
/// few enough that spawning them costs nothing measurable.
pub const PIECE_BYTES: usize = 1 << 16;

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

/// What one worker made of a piece of a block: its output rows, how many
/// lines it went through, and the first error (after which it stopped),
/// with the 1-based number of its line within the piece. Kept from block
/// to block so that the output buffers are allocated once.
#[derive(Default)]
struct PieceOut {
    text: Vec<u8>,
    rows: usize,
    outside: usize,
    lines: usize,
    error: Option<(usize, LineProblem)>,
}

/// One input line: `Ok(None)` for a blank line, `Ok(Some(outside))` when a
/// `pmv,ppd` row was appended to `out` (`outside`: beyond the ranges of
/// ISO 7730 Clause 4).
fn compute_line(raw: &[u8], out: &mut Vec<u8>, fmt: &mut ryu::Buffer) -> Result<Option<bool>, LineProblem> {
    if raw.len() > caps::CSV_LINE_BYTES {
        return Err(LineProblem::TooLong {
            len: raw.len() as u64,
            max: caps::CSV_LINE_BYTES,
        });
    }
    let [ta, tr, vel, rh, met, clo] = match plain_row(raw) {
        Some(values) => values,
        None => {
            let text = std::str::from_utf8(raw).map_err(|_| LineProblem::NotUtf8)?;
            let text = text.trim();
            if text.is_empty() {
                return Ok(None);
            }
            parse_row(text)?
        }
    };
    let inputs = PmvInputs::without_work(ta, tr, vel, rh, met, clo);
    let (r, pa) = match pmv_ppd_pa(&inputs) {
        Ok((r, pa)) if r.pmv.is_finite() && r.ppd_pct.is_finite() => (r, pa),
        Ok((r, _)) => {
            return Err(LineProblem::NoFiniteResult {
                detail: format!("PMV = {}, PPD = {}", r.pmv, r.ppd_pct),
            });
        }
        Err(e) => return Err(LineProblem::NoFiniteResult { detail: e.to_string() }),
    };
    out.extend_from_slice(fmt.format_finite(r.pmv).as_bytes());
    out.push(b',');
    out.extend_from_slice(fmt.format_finite(r.ppd_pct).as_bytes());
    out.push(b'\n');
    Ok(Some(!within_iso_ranges_pa(&inputs, pa, r.pmv)))
}

/// Compute the whole lines `piece` into `out`.
fn compute_piece(piece: &[u8], out: &mut PieceOut) {
    out.text.clear();
    out.rows = 0;
    out.outside = 0;
    out.lines = 0;
    out.error = None;
    let mut fmt = ryu::Buffer::new();
    let mut pos = 0;
    while pos < piece.len() {
        let end = memchr::memchr(b'\n', &piece[pos..]).map_or(piece.len(), |k| pos + k);
        out.lines += 1;
        match compute_line(&piece[pos..end], &mut out.text, &mut fmt) {
            Ok(None) => {}
            Ok(Some(outside)) => {
                out.rows += 1;
                out.outside += usize::from(outside);
            }
            Err(p) => {
                out.error = Some((out.lines, p));
                return;
            }
        }
        pos = end + 1;
    }
}

/// Run the batch: rows from `input`, `pmv,ppd` rows to `output` (see the
/// module comment).
pub fn run_pmv_batch<R: BufRead, W: Write>(input: R, output: W) -> Result<BatchSummary, BatchError> {
    run_pmv_batch_blocks(input, output, BLOCK_BYTES)
}

/// [`run_pmv_batch`] with blocks of `block_bytes` (more than twice
/// `caps::CSV_LINE_BYTES`); the tests use small ones to put block
/// boundaries everywhere.
fn run_pmv_batch_blocks<R: BufRead, W: Write>(
    mut input: R,
    output: W,
    block_bytes: usize,
) -> Result<BatchSummary, BatchError> {
    let mut out = BufWriter::with_capacity(1 << 16, output);
    let mut summary = BatchSummary::default();
    let result = run_blocks(&mut input, &mut out, &mut summary, block_bytes);
    // Flush what was written, on success and on error alike.
    let flushed = out.flush().map_err(BatchError::Write);
    result?;
    flushed?;
    Ok(summary)
}

/// The lines before the first one with content, and that line (a header
/// or the first row, written to `out` at once), on this thread; the
/// bytes and lines of `lines` they took.
fn leading_lines<W: Write>(
    lines: &[u8],
    line_base: usize,
    seen_content: &mut bool,
    summary: &mut BatchSummary,
    out: &mut W,
) -> Result<(usize, usize), BatchError> {
    let mut pos = 0;
    let mut n = 0;
    while pos < lines.len() {
        let end = memchr::memchr(b'\n', &lines[pos..]).map_or(lines.len(), |k| pos + k);
        let raw = &lines[pos..end];
        pos = (end + 1).min(lines.len());
        n += 1;
        let line = line_base + n;
        let bad = |problem| BatchError::Line { line, problem };
        if raw.len() > caps::CSV_LINE_BYTES {
            return Err(bad(LineProblem::TooLong {
                len: raw.len() as u64,
                max: caps::CSV_LINE_BYTES,
            }));
        }
        let text = std::str::from_utf8(raw).map_err(|_| bad(LineProblem::NotUtf8))?;
        // The first line may carry a byte-order mark.
        let text = if line == 1 {
            text.trim_start_matches('\u{feff}')
        } else {
            text
        };
        let text = text.trim();
        if text.is_empty() {
            continue;
        }
        *seen_content = true;
        match header_kind(text) {
            Some(true) => summary.had_header = true,
            Some(false) => return Err(bad(LineProblem::BadHeader { text: text.to_string() })),
            None => {
                let mut row = Vec::new();
                if let Some(outside) = compute_line(text.as_bytes(), &mut row, &mut ryu::Buffer::new()).map_err(bad)? {
                    summary.rows += 1;
                    summary.outside_iso_ranges += usize::from(outside);
                }
                out.write_all(&row).map_err(BatchError::Write)?;
            }
        }
        break;
    }
    Ok((pos, n))
}

/// Write the rows of `outs` in order.
fn write_outs<W: Write>(out: &mut W, outs: &[PieceOut]) -> Result<(), BatchError> {
    for o in outs {
        out.write_all(&o.text).map_err(BatchError::Write)?;
    }
    Ok(())
}

fn run_blocks<R: Read, W: Write>(
    input: &mut R,
    out: &mut W,
    summary: &mut BatchSummary,
    block_bytes: usize,
) -> Result<(), BatchError> {
    writeln!(out, "pmv,ppd").map_err(BatchError::Write)?;
    let (mut cur, mut next) = (Block::new(block_bytes), Block::new(block_bytes));
    // The pieces of `cur` being computed, and those of the block before,
    // computed and checked, whose rows are written meanwhile.
    let (mut cur_outs, mut done_outs): (Vec<PieceOut>, Vec<PieceOut>) = (Vec::new(), Vec::new());
    // Lines before `cur`.
    let mut line_base = 0;
    let mut seen_content = false;
    cur.fill(&[], input);
    loop {
        let (mut start, mut lines) = (0, line_base);
        if !seen_content {
            // Only blank lines so far: nothing is waiting in `done_outs`.
            let (bytes, n) = leading_lines(cur.lines(), line_base, &mut seen_content, summary, out)?;
            start = bytes;
            lines += n;
        }
        let pieces = split_pieces(&cur.lines()[start..], PIECE_BYTES);
        cur_outs.resize_with(pieces.len(), PieceOut::default);
        let mut written = Ok(());
        {
            let (cur, next, input) = (&cur, &mut next, &mut *input);
            let (cur_outs, done_outs, out) = (&mut cur_outs[..], &done_outs[..], &mut *out);
            // The workers compute this block while this thread writes the
            // rows of the one before and reads the next: I/O and compute
            // overlap, and the output keeps the input's order.
            rayon::in_place_scope(|s| {
                for (piece, o) in pieces.iter().zip(cur_outs.iter_mut()) {
                    s.spawn(move |_| compute_piece(piece, o));
                }
                written = write_outs(out, done_outs);
                if written.is_ok() && !cur.last() {
                    next.fill(cur.carry(), input);
                }
            });
        }
        written?;
        for (i, o) in cur_outs.iter_mut().enumerate() {
            summary.rows += o.rows;
            summary.outside_iso_ranges += o.outside;
            if let Some((k, problem)) = o.error.take() {
                write_outs(out, &cur_outs[..=i])?;
                return Err(BatchError::Line {
                    line: lines + k,
                    problem,
                });
            }
            lines += o.lines;
        }
        if cur.last() {
            write_outs(out, &cur_outs)?;
            let line = lines + 1;
            return match cur.trailer.take() {
                None => Ok(()),
                Some(Trailer::TooLong { len }) => Err(BatchError::Line {
                    line,
                    problem: LineProblem::TooLong {
                        len,
                        max: caps::CSV_LINE_BYTES,
                    },
                }),
                Some(Trailer::Read(source)) => Err(BatchError::Read { line, source }),
            };
        }
        line_base = lines;
        std::mem::swap(&mut cur, &mut next);
        std::mem::swap(&mut cur_outs, &mut done_outs);
    }
}

#[cfg(test)]
mod tests;
