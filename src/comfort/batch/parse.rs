//! Reading one `pmv` input row (the batch of `mod.rs`) into its six numbers: the
//! general reader [`parse_row`], which names what is wrong with a line,
//! and in front of it [`plain_row`], one pass over the bytes for the
//! usual row of plain decimals, which gives the same six doubles or
//! declines (then `parse_row` decides). Parsing was a fifth of the batch
//! run's time before these.

use thiserror::Error;

/// The input fields, in order.
pub const INPUT_FIELDS: [&str; 6] = ["ta", "tr", "vel", "rh", "met", "clo"];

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

/// Exact powers of ten (every one up to 1e22 is a double).
const POW10: [f64; 16] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// A plain decimal `-?d+(.d+)?` of at most 15 digits, else `None`. Its
/// digits m < 10¹⁵ < 2⁵³ and 10^k (k ≤ 15) are exact doubles, so the one
/// IEEE division m/10^k is the correctly rounded value of the decimal
/// (Clinger's fast path): the same double as `fast-float2` and `str::parse`
/// give (`plain_decimals_read_as_fast_float2_reads_them` checks), without
/// their general parser, a fifth of the run's time before.
#[inline]
pub(super) fn plain_decimal(b: &[u8]) -> Option<f64> {
    let (neg, b) = match b.first() {
        Some(b'-') => (true, &b[1..]),
        _ => (false, b),
    };
    let mut m: u64 = 0;
    let mut i = 0;
    while i < b.len() && b[i].is_ascii_digit() {
        m = m.wrapping_mul(10).wrapping_add(u64::from(b[i] - b'0'));
        i += 1;
    }
    let int_digits = i;
    let mut frac = 0;
    if i < b.len() {
        if b[i] != b'.' {
            return None;
        }
        i += 1;
        let f0 = i;
        while i < b.len() && b[i].is_ascii_digit() {
            m = m.wrapping_mul(10).wrapping_add(u64::from(b[i] - b'0'));
            i += 1;
        }
        frac = i - f0;
        if frac == 0 || i != b.len() {
            return None;
        }
    }
    if int_digits == 0 || int_digits + frac > 15 {
        return None;
    }
    // m < 2⁵³: the signed conversion (one instruction) is exact too.
    let v = m as i64 as f64 / POW10[frac];
    Some(if neg { -v } else { v })
}

/// One field as a number: [`plain_decimal`], else `fast-float2` (which
/// reads what `str::parse` reads).
#[inline]
fn parse_number(raw: &str) -> Option<f64> {
    plain_decimal(raw.as_bytes()).or_else(|| fast_float2::parse(raw).ok())
}

/// ASCII blanks a [`plain_row`] allows around fields: the ones both
/// `str::trim` (the line) and `u8::is_ascii_whitespace` (each field) take
/// away in [`parse_row`].
fn blank(c: u8) -> bool {
    matches!(c, b' ' | b'\t' | b'\r')
}

/// The usual row, six [`plain_decimal`]s separated by commas with blanks
/// around them, whose values pass the checks of [`parse_row`]: the six
/// doubles that `parse_row` gives for it, in one pass over the bytes and
/// without UTF-8 or trimming passes. Anything else (other blanks, other
/// number forms, a blank line, a value `parse_row` refuses) is `None`, for
/// `parse_row` to read or to name the problem.
pub(super) fn plain_row(b: &[u8]) -> Option<[f64; 6]> {
    let mut values = [0.0; 6];
    let mut i = 0;
    for (k, slot) in values.iter_mut().enumerate() {
        while i < b.len() && blank(b[i]) {
            i += 1;
        }
        let start = i;
        while i < b.len() && matches!(b[i], b'0'..=b'9' | b'.' | b'-') {
            i += 1;
        }
        *slot = plain_decimal(&b[start..i])?;
        while i < b.len() && blank(b[i]) {
            i += 1;
        }
        if k < 5 {
            if i < b.len() && b[i] == b',' {
                i += 1;
            } else {
                return None;
            }
        }
    }
    if i != b.len() {
        return None;
    }
    let [ta, tr, vel, rh, met, clo] = values;
    let ok = ta > -273.15 && tr > -273.15 && vel >= 0.0 && met >= 0.0 && clo >= 0.0 && (0.0..=100.0).contains(&rh);
    ok.then_some(values)
}

/// Parse one data line into the six inputs.
pub(super) fn parse_row(text: &str) -> Result<[f64; 6], LineProblem> {
    let mut values = [0.0; 6];
    let mut found = 0;
    let mut field = |raw: &str| -> Result<(), LineProblem> {
        if found < 6 {
            let name = INPUT_FIELDS[found];
            let v: f64 = parse_number(raw).ok_or_else(|| LineProblem::NotANumber {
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
