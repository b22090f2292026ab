//! Tests of the batch PMV kernel and its CSV path (`mod.rs`).

use super::parse::plain_decimal;
use super::*;

fn run(input: &str) -> (Result<BatchSummary, BatchError>, String) {
    let mut out = Vec::new();
    let r = run_pmv_batch(input.as_bytes(), &mut out);
    (r, String::from_utf8(out).unwrap())
}

#[test]
fn header_blank_lines_and_whitespace() {
    let (r, out) = run("\u{feff}ta, tr ,vel,rh,met,clo\r\n\n  22, 22, 0.1, 60, 1.2, 0.5 \r\n\n27,27,0.1,60,1.2,0.5");
    let s = r.unwrap();
    assert_eq!(s.rows, 2);
    assert!(s.had_header);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(lines[0], "pmv,ppd");
    let row: Vec<f64> = lines[1].split(',').map(|f| f.parse().unwrap()).collect();
    assert!((row[0] + 0.75).abs() < 0.01 && (row[1] - 17.0).abs() < 0.5);
    // Unrounded, and shortest round trip.
    let r1 = pmv_ppd(&PmvInputs::without_work(22.0, 22.0, 0.1, 60.0, 1.2, 0.5)).unwrap();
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
    // Rows of at least 20 bytes: more than two blocks' worth.
    let n = 2 * BLOCK_BYTES / 20 + 1000;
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
        let want = pmv_ppd(&PmvInputs::without_work(
            15.0 + (i % 17) as f64,
            20.0 + (i % 13) as f64 * 0.5,
            0.1,
            50.0,
            1.2,
            0.6,
        ))
        .unwrap();
        let got: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
        assert_eq!(got, [want.pmv, want.ppd_pct], "row {i}");
    }
}

/// The batch as it was before blocks: line by line through
/// `bounded_io::LineReader`, each line read by [`parse_row`] alone and
/// computed by [`pmv_ppd`] and [`within_iso_ranges`]. The oracle for the
/// block reader, the pieces and [`plain_row`]: output bytes, summary and
/// error message must all be the same.
fn reference<R: BufRead>(input: R) -> (Result<BatchSummary, String>, Vec<u8>) {
    use crate::bounded_io::{Line, LineReader};
    use crate::comfort::pmv::within_iso_ranges;
    let mut out = b"pmv,ppd\n".to_vec();
    let mut s = BatchSummary::default();
    let mut lines = LineReader::new(input, caps::CSV_LINE_BYTES);
    let mut seen = false;
    let mut fmt = ryu::Buffer::new();
    loop {
        let next_no = lines.line_no() as usize + 1;
        let (n, line) = match lines.next_line() {
            Ok(Some((n, l))) => (n as usize, l),
            Ok(None) => return (Ok(s), out),
            Err(source) => return (Err(BatchError::Read { line: next_no, source }.to_string()), out),
        };
        let err = |problem| Err(BatchError::Line { line: n, problem }.to_string());
        let mut raw = match line {
            Line::Complete(b) => b.to_vec(),
            Line::TooLong { len } => {
                return (
                    err(LineProblem::TooLong {
                        len,
                        max: caps::CSV_LINE_BYTES,
                    }),
                    out,
                );
            }
        };
        if !seen {
            let Ok(text) = std::str::from_utf8(&raw) else {
                return (err(LineProblem::NotUtf8), out);
            };
            let text = if n == 1 {
                text.trim_start_matches('\u{feff}')
            } else {
                text
            };
            let text = text.trim();
            if text.is_empty() {
                continue;
            }
            seen = true;
            match header_kind(text) {
                Some(true) => {
                    s.had_header = true;
                    continue;
                }
                Some(false) => return (err(LineProblem::BadHeader { text: text.to_string() }), out),
                None => raw = text.as_bytes().to_vec(),
            }
        }
        let Ok(text) = std::str::from_utf8(&raw) else {
            return (err(LineProblem::NotUtf8), out);
        };
        let text = text.trim();
        if text.is_empty() {
            continue;
        }
        let [ta, tr, vel, rh, met, clo] = match parse_row(text) {
            Ok(v) => v,
            Err(p) => return (err(p), out),
        };
        let inputs = PmvInputs::without_work(ta, tr, vel, rh, met, clo);
        let r = pmv_ppd(&inputs).unwrap();
        assert!(r.pmv.is_finite() && r.ppd_pct.is_finite(), "{inputs:?}");
        if !within_iso_ranges(&inputs, r.pmv) {
            s.outside_iso_ranges += 1;
        }
        out.extend_from_slice(format!("{},{}\n", fmt.format(r.pmv), ryu::Buffer::new().format(r.ppd_pct)).as_bytes());
        s.rows += 1;
    }
}

/// Input in reads of varying size (as a pipe gives them), now and then
/// interrupted, and failing after `fail_at` bytes when that is set.
struct Choppy<'a> {
    data: &'a [u8],
    pos: usize,
    step: usize,
    fail_at: Option<usize>,
}

impl std::io::Read for Choppy<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.step = (self.step * 7 + 3) % 5003;
        if self.step.is_multiple_of(11) {
            return Err(std::io::ErrorKind::Interrupted.into());
        }
        let end = self.fail_at.unwrap_or(self.data.len());
        if self.pos >= end && self.fail_at.is_some() {
            return Err(std::io::Error::other("the disk fell off"));
        }
        let n = buf.len().min(1 + self.step).min(end - self.pos);
        buf[..n].copy_from_slice(&self.data[self.pos..self.pos + n]);
        self.pos += n;
        Ok(n)
    }
}

/// A messy input: good rows of every form, blank lines, over-long lines
/// (some longer than a small block), perhaps a header, BOM and CRLF, and
/// sometimes one bad line somewhere.
fn messy_input(rng: &mut rand_chacha::ChaCha8Rng) -> Vec<u8> {
    use rand::Rng;
    let mut v = Vec::new();
    if rng.gen_bool(0.3) {
        v.extend_from_slice("\u{feff}".as_bytes());
    }
    if rng.gen_bool(0.5) {
        v.extend_from_slice(b" ta,tr,vel,rh,met,clo\r\n");
    }
    let lines = rng.gen_range(0..400);
    let bad_at = rng.gen_bool(0.5).then(|| rng.gen_range(0..lines.max(1)));
    for i in 0..lines {
        let row = match rng.gen_range(0..120) {
            0 => String::new(),
            1 => " \t \r".to_string(),
            2 => format!(
                " {:.1} , {:.2},0.1 ,60,1.2,0.5 \r",
                rng.gen_range(10.0..35.0),
                rng.gen_range(5.0..45.0)
            ),
            3 => "+22.5,.5e2,1e-1,5.,1.2,-0".to_string(),
            4 => format!(
                "{},{},0.{},{},1.{},{}",
                rng.gen_range(-20..50),
                rng.gen_range(0..60),
                rng.gen_range(0..99),
                rng.gen_range(0..=100),
                rng.gen_range(0..30),
                rng.gen_range(0..3)
            ),
            5 if rng.gen_bool(0.3) => format!(
                "22,22,0.1,60,1.2,0.5{}",
                " ".repeat(caps::CSV_LINE_BYTES - 20 + rng.gen_range(0..2))
            ),
            6 if rng.gen_bool(0.1) => "9".repeat(rng.gen_range(4000..20000)),
            _ => format!(
                "{:.1},{:.2},{:.2},{:.1},{:.2},{:.2}",
                rng.gen_range(10.0..35.0),
                rng.gen_range(10.0..45.0),
                rng.gen_range(0.0..1.2),
                rng.gen_range(10.0..90.0),
                rng.gen_range(0.8..4.0),
                rng.gen_range(0.0..2.0)
            ),
        };
        v.extend_from_slice(row.as_bytes());
        if bad_at == Some(i) {
            let bad: &[u8] = [
                &b"22,22,0.1,60,1.2"[..],
                b"22,x,0.1,60,1.2,0.5",
                b"\xff\xfe",
                b"22,22,0.1,101,1.2,0.5",
                b"\x0b22,22,0.1,60,1.2,0.5",
            ][rng.gen_range(0..5)];
            v.extend_from_slice(b"\n");
            v.extend_from_slice(bad);
        }
        if i + 1 < lines || rng.gen_bool(0.5) {
            v.extend_from_slice(if rng.gen_bool(0.2) { b"\r\n" } else { b"\n" });
        }
    }
    v
}

#[test]
fn blocks_give_what_line_by_line_reading_gave() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(15);
    let min = 2 * caps::CSV_LINE_BYTES + 1;
    // What the cases went through: rows, and runs that stopped at a read
    // error, an over-long line, another bad line.
    let (mut rows, mut read, mut long, mut bad) = (0, 0, 0, 0);
    for case in 0..300 {
        let input = messy_input(&mut rng);
        let fail_at = rng.gen_bool(0.2).then(|| rng.gen_range(0..=input.len()));
        let reader = |step| {
            std::io::BufReader::with_capacity(
                64,
                Choppy {
                    data: &input,
                    pos: 0,
                    step,
                    fail_at,
                },
            )
        };
        let (want, want_out) = reference(reader(1));
        match &want {
            Ok(s) => rows += s.rows,
            Err(e) if e.starts_with("reading") => read += 1,
            Err(e) if e.contains("bytes long") => long += 1,
            Err(_) => bad += 1,
        }
        for block in [min, min + 13, 3 * min + 7, BLOCK_BYTES] {
            let mut out = Vec::new();
            let got = run_pmv_batch_blocks(reader(case), &mut out, block).map_err(|e| e.to_string());
            assert_eq!(got, want, "case {case}, block {block}");
            assert!(out == want_out, "case {case}, block {block}: output differs");
        }
    }
    assert!(
        rows > 10_000 && read > 20 && long > 20 && bad > 20,
        "{rows} {read} {long} {bad}"
    );
}

#[test]
fn plain_decimals_read_as_fast_float2_reads_them() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7730);
    let mut taken = 0;
    for i in 0..200_000 {
        let digits: String = (0..rng.gen_range(0..19))
            .map(|_| char::from(b'0' + rng.gen_range(0..10)))
            .collect();
        let mut s = if rng.gen_bool(0.3) {
            format!("-{digits}")
        } else {
            digits.clone()
        };
        if i % 3 != 0 && !digits.is_empty() {
            let at = rng.gen_range(0..=s.len());
            s.insert(at, '.');
        }
        let ours = plain_decimal(s.as_bytes());
        let ff = fast_float2::parse::<f64, _>(&s).ok();
        if let Some(v) = ours {
            taken += 1;
            assert_eq!(Some(v.to_bits()), ff.map(f64::to_bits), "{s:?}");
            assert_eq!(Some(v.to_bits()), s.parse::<f64>().ok().map(f64::to_bits), "{s:?}");
        }
    }
    assert!(taken > 50_000, "{taken}");
    for s in [
        "999999999999999",
        "0.00000000000001",
        "-0",
        "-0.0",
        "123456789012345",
        "9.99999999999999",
    ] {
        assert_eq!(
            plain_decimal(s.as_bytes()).map(f64::to_bits),
            s.parse::<f64>().ok().map(f64::to_bits),
            "{s}"
        );
    }
    for s in [
        "1234567890123456",
        "0.000000000000001",
        "1.",
        ".5",
        "+1",
        "1e5",
        "",
        "-",
        "1.2.3",
        "--1",
        "1-2",
    ] {
        assert_eq!(plain_decimal(s.as_bytes()), None, "{s}");
    }
    // A plain row is read as the general reader reads it, or declined.
    for line in ["22,22,0.1,60,1.2,0.5", " 22 ,\t22, 0.1 ,60,1.2,0.5\r"] {
        assert_eq!(
            plain_row(line.as_bytes()).ok_or(()),
            parse_row(line.trim()).map_err(|_| ()),
            "{line:?}"
        );
    }
    for line in [
        "22,22,0.1,60,1.2",
        "22,22,0.1,101,1.2,0.5",
        "-300,22,0.1,60,1.2,0.5",
        "22,22,0.1,60,1.2,0.5,",
        "\x0b22,22,0.1,60,1.2,0.5",
        "",
        "1e1,22,0.1,60,1.2,0.5",
    ] {
        assert_eq!(plain_row(line.as_bytes()), None, "{line:?}");
    }
}
