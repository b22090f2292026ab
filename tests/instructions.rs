//! Instruction counts of the hot kernels: each kernel of
//! `hvac-setpoint bench` is run under `valgrind --tool=callgrind`, counting
//! only inside its loop (`--toggle-collect`), for n and for 2n iterations;
//! the difference over n is the instructions per call, free of the one-off
//! start (the first call's allocations, the table's load). Unlike a time it
//! repeats exactly for the same binary and input whatever else the machine
//! runs, so it can be held against a committed reference: more than 3 %
//! above `benches/instructions.toml` fails as a regression, more than 10 %
//! below fails too, asking for the reference to be brought down to the
//! faster code (`HVAC_INSTRUCTIONS_UPDATE=1 cargo test --release --test
//! instructions` writes the measured counts into it).
//!
//! The counts belong to the release build of this toolchain on this
//! platform (glibc picks its `exp`/`pow` by the CPU's features): a new
//! toolchain or machine kind is a reason to re-measure, and the file says
//! which the counts are of. In a debug build the test is ignored (it
//! would measure the wrong code): run it with `cargo test --release`, as
//! `tests/run.sh` does.

mod common;

use std::process::Command;

const REFERENCE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/instructions.toml");
/// Kernels and their n (2n iterations are run too).
const KERNELS: [(&str, u64); 5] = [
    ("solve-rh-off", 100),
    ("solve-rh-on", 20),
    ("solve-humid", 50),
    ("table-query", 2000),
    ("pmv", 2000),
];
const SLOWER_FAILS: f64 = 1.03;
const FASTER_FAILS: f64 = 0.90;

/// Instructions callgrind collected inside `run_kernel` for `n` iterations.
fn collected(kernel: &str, n: u64) -> u64 {
    let out = Command::new("valgrind")
        .args([
            "--tool=callgrind",
            "--callgrind-out-file=/dev/null",
            "--toggle-collect=*run_kernel*",
        ])
        .arg(common::bin())
        .args(["bench", kernel, "--iterations", &n.to_string()])
        .current_dir(common::ROOT)
        .output()
        .expect("valgrind runs (Debian package valgrind)");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "valgrind … bench {kernel}: {err}");
    err.lines()
        .find_map(|l| l.split_once("Collected :").map(|(_, v)| v.trim().to_owned()))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no `Collected :` line from callgrind: {err}"))
}

fn per_call(kernel: &str, n: u64) -> u64 {
    let (one, two) = (collected(kernel, n), collected(kernel, 2 * n));
    assert!(
        two > one,
        "{kernel}: {two} instructions for {} calls, {one} for {n}",
        2 * n
    );
    (two - one + n / 2) / n
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "instruction counts are of the release build: run cargo test --release"
)]
fn the_kernels_run_no_more_instructions_than_their_reference() {
    let text = std::fs::read_to_string(REFERENCE).expect("benches/instructions.toml");
    let reference: toml::Table = text.parse().expect("benches/instructions.toml is TOML");
    let mut measured = Vec::new();
    for (kernel, n) in KERNELS {
        let got = per_call(kernel, n);
        let want = reference
            .get(kernel)
            .and_then(|k| k.get("instructions"))
            .and_then(toml::Value::as_integer)
            .unwrap_or_else(|| panic!("benches/instructions.toml has no [{kernel}] instructions"));
        let ratio = got as f64 / want as f64;
        eprintln!(
            "instructions: {kernel}: {got} per call, reference {want} ({:+.1} %)",
            100.0 * (ratio - 1.0)
        );
        measured.push((kernel, got, ratio));
    }
    if std::env::var_os("HVAC_INSTRUCTIONS_UPDATE").is_some() {
        // The file line by line, the counts replaced under their [kernel].
        let (mut out, mut section) = (String::new(), String::new());
        for line in text.lines() {
            if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                section = name.to_owned();
            }
            match measured.iter().find(|(k, ..)| *k == section) {
                Some((_, got, _)) if line.starts_with("instructions =") => {
                    out.push_str(&format!("instructions = {got}\n"));
                }
                _ => out.push_str(&format!("{line}\n")),
            }
        }
        std::fs::write(REFERENCE, out).unwrap();
        eprintln!("instructions: wrote the measured counts into {REFERENCE}");
        return;
    }
    for (kernel, got, ratio) in measured {
        assert!(
            ratio <= SLOWER_FAILS,
            "{kernel}: {got} instructions per call, {:.1} % above the reference in benches/instructions.toml",
            100.0 * (ratio - 1.0)
        );
        assert!(
            ratio >= FASTER_FAILS,
            "{kernel}: {got} instructions per call, {:.1} % below the reference: bring the reference down \
             (HVAC_INSTRUCTIONS_UPDATE=1 cargo test --release --test instructions)",
            100.0 * (1.0 - ratio)
        );
    }
}
