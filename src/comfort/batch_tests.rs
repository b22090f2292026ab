//! Tests of the batch PMV kernel and its CSV path (`batch.rs`).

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
