//! The defects of issue 10 ("hardened for years unattended"), each
//! reproduced against the real binary as a user or an attacker would: a
//! table with a valid checksum over bad numbers, bad bytes and endless
//! lines on the stdin CAN source, SIGTERM behind a quiet pipe, a log with
//! broken timestamps, a reload that changes a restart-only key, a flood of
//! warnings, the publish period, a closed output pipe, and `table build`
//! on a bad target. Every test here failed on the code before its fix
//! (run them against another build with `HVAC_SETPOINT_BIN=...`).

mod common;

use hvac_setpoint::wire::Template;
use std::io::{Read, Write};
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{Daemon, ROOT, TempDir, bin, counter, edit, peak_rss_kb, shipped_config, zenoh_inputs};
use hvac_setpoint::table::file;
use hvac_setpoint::testing::Edit;
use zenoh::Wait;

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(bin()).current_dir(ROOT).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The default table with its data changed by `edit`, checksum recomputed.
fn doctored_table(dir: &Path, name: &str, edit: impl FnOnce(&mut Vec<f32>, &file::TableHeader)) -> PathBuf {
    let bytes = std::fs::read(format!("{ROOT}/lookup/default.table")).unwrap();
    let (mut t, _) = file::decode(&bytes).unwrap();
    edit(&mut t.data, &t.header);
    let path = dir.join(name);
    std::fs::write(&path, file::encode(&t)).unwrap();
    path
}

// 2. A table whose data are NaN (or zero, or out of order) with a valid
// checksum: refused with the field and grid point named, never a panic.
#[test]
fn table_data_are_checked_against_physics() {
    let dir = TempDir::new("table-data");
    let nan = doctored_table(&dir.0, "nan.table", |d, _| d.fill(f32::from_bits(0xFFFF_FFFF)));
    let zero = doctored_table(&dir.0, "zero.table", |d, _| d.fill(0.0));
    // Windows A (Ψ_min −0.2) and B (−0.5): swap B's heating setpoint at one
    // point for a value above A's.
    let swapped = doctored_table(&dir.0, "order.table", |d, h| {
        let record = h.fields.len();
        let points = d.len() / record / h.windows.len();
        let (a, b) = (3, points * record + 3); // window 0 and 1, point 0, branch off
        d[b] = d[a] + 0.5;
    });
    let q = ["--ambient", "20", "--ghi", "500", "--passengers", "40", "--door", "0.1"];
    for (path, needles) in [
        (
            &nan,
            [
                "not a finite number",
                "field off.passive_t_cab_c, window A, at grid point 0",
            ],
        ),
        (&zero, ["outside the band of comfort setpoints", "heating_setpoint_c"]),
        (&swapped, ["must rise with its PMV bound", "window A, at grid point 0"]),
    ] {
        let p = path.to_str().unwrap();
        let mut args = vec!["table", "query", "--table", p];
        args.extend(q);
        for args in [args, vec!["table", "inspect", p]] {
            let (code, out, err) = run(&args);
            assert_eq!(code, 2, "{args:?}: exit {code}\n{out}\n{err}");
            assert!(!err.contains("panicked"), "{err}");
            for n in needles {
                assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
            }
            assert!(err.contains("t_amb_c = "), "the grid point's coordinates: {err}");
        }
    }
}

/// A daemon with every input on Zenoh, its own table copy, and `edits`.
fn zenoh_daemon(tag: &str, edits: &[common::Edit]) -> Daemon {
    let mut all = zenoh_inputs();
    all.extend_from_slice(edits);
    Daemon::spawn(
        tag,
        "hard-bus",
        |dir, port| {
            std::fs::copy(format!("{ROOT}/lookup/default.table"), dir.join("default.table")).unwrap();
            let mut e = all.clone();
            e.push(edit("table", dir.join("default.table").display().to_string()));
            shipped_config("hard-bus", port, &e)
        },
        |_, _| {},
    )
}

fn put(s: &zenoh::Session, key: &str, v: &str) {
    s.put(format!("bus/hard-bus/in/{key}"), v.to_string()).wait().unwrap();
}

fn feed(s: &zenoh::Session, ambient: &str) {
    put(s, "ambient", ambient);
    put(s, "ghi", "200");
    put(s, "passengers", "40");
    put(s, "doors", "1");
}

/// Feed every 100 ms until the daemon's status satisfies `pred` (a new
/// peer learns of the daemon's subscribers a moment after it connects;
/// samples put before that reach nobody).
fn feed_until(
    d: &mut Daemon,
    s: &zenoh::Session,
    ambient: &str,
    what: &str,
    pred: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        feed(s, ambient);
        let st = d.status(s);
        if pred(&st) {
            return st;
        }
        d.assert_running();
        assert!(
            t0.elapsed() < common::SLOW,
            "no status where {what}: {}\n{}",
            st["counters"],
            d.log()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

// 2 (served): a NaN table on SIGHUP is refused; the old one keeps serving.
// 7: a reload that changes a restart-only key is refused and names it; a
// reload of live keys applies them (the new period).
#[test]
fn reloads_are_all_or_nothing() {
    let mut d = zenoh_daemon("reload", &[edit("output.period_ms", 1000)]);
    let s = d.session();
    let sub = s.declare_subscriber(Template::SETPOINT.key("hard-bus")).wait().unwrap();
    let st = feed_until(&mut d, &s, "5.0", "an ok setpoint", |v| v["latest"]["status"] == "ok");
    let identity = st["latest"]["table"]["identity"].clone();
    let good_config = std::fs::read_to_string(&d.config).unwrap();

    // NaN data with a valid checksum.
    let table = d.dir.0.join("default.table");
    doctored_table(&d.dir.0, "default.table", |data, _| data.fill(f32::NAN));
    d.signal("HUP");
    let st = d.wait_status(&s, "the NaN table refused", common::SLOW, |v| {
        counter(v, "reloads_failed") == 1
    });
    std::fs::copy(format!("{ROOT}/lookup/default.table"), &table).unwrap();
    feed(&s, "5.0");
    std::thread::sleep(Duration::from_millis(300));
    d.assert_running();
    let st2 = d.status(&s);
    assert_eq!(st2["latest"]["table"]["identity"], identity, "{st}");
    assert!(st2["latest"]["heating_setpoint_c"].as_f64().unwrap() > 10.0);

    // A restart-only key: refused, named in the log; the vehicle stays.
    std::fs::write(
        &d.config,
        good_config.edit("vehicle = \"hard-bus\"", "vehicle = \"other-bus\""),
    )
    .unwrap();
    d.signal("HUP");
    d.wait_status(&s, "the vehicle change refused", common::SLOW, |v| {
        counter(v, "reloads_failed") == 2
    });
    let log = std::fs::read_to_string(&d.log).unwrap();
    assert!(
        log.contains("a reload cannot change vehicle"),
        "the refused key is named:\n{}",
        d.log()
    );
    feed(&s, "5.0");
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(d.status(&s)["latest"]["vehicle"], "hard-bus");

    // Live keys apply: the period drops to 200 ms.
    std::fs::write(&d.config, good_config.edit("period_ms = 1000", "period_ms = 200")).unwrap();
    d.signal("HUP");
    d.wait_status(&s, "the period change applied", common::SLOW, |v| {
        counter(v, "reloads_ok") == 1
    });
    while sub.try_recv().ok().flatten().is_some() {}
    let t0 = Instant::now();
    let mut n = 0;
    while t0.elapsed() < Duration::from_secs(2) {
        if sub.recv_timeout(Duration::from_millis(100)).ok().flatten().is_some() {
            n += 1;
        }
    }
    assert!(n >= 8, "{n} messages in 2 s at period_ms = 200\n{}", d.log());
    d.terminate();
}

// 9: at least one message every period, also when on-change messages come
// in between (the deadline restarts at every message).
#[test]
fn the_publish_period_is_kept() {
    let mut d = zenoh_daemon(
        "period",
        &[
            edit("output.period_ms", 1000),
            edit("output.rate_limit_k_per_min", 1e6),
            edit("inputs.ambient.tau_s", 0.0),
            edit("inputs.ambient.max_step_per_s", 1000.0),
        ],
    );
    let s = d.session();
    let sub = s.declare_subscriber(Template::SETPOINT.key("hard-bus")).wait().unwrap();
    feed_until(&mut d, &s, "0.0", "an ok setpoint", |v| v["latest"]["status"] == "ok");
    while sub.try_recv().ok().flatten().is_some() {}
    // An ambient step every 1.3 s: an on-change message, then the next
    // periodic one is due 1 s after it.
    let t0 = Instant::now();
    let mut stamps = Vec::new();
    let mut next_step = Instant::now();
    let mut amb = 0.0;
    while t0.elapsed() < Duration::from_secs(8) {
        if Instant::now() >= next_step {
            amb = if amb == 0.0 { 10.0 } else { 0.0 };
            feed(&s, &format!("{amb}"));
            next_step += Duration::from_millis(1300);
        }
        // No other input in between: the periodic messages come from the
        // daemon's own deadline, not from the arrival of inputs.
        if let Ok(Some(_)) = sub.recv_timeout(Duration::from_millis(20)) {
            stamps.push(t0.elapsed().as_secs_f64());
        }
    }
    let max_gap = stamps.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    assert!(stamps.len() >= 8, "{stamps:?}");
    assert!(
        max_gap <= 1.1,
        "largest gap between messages {max_gap:.3} s at period 1 s: {stamps:?}"
    );
    d.terminate();
}

/// A daemon reading candump lines on its stdin (`interface = "-"`).
fn stdin_daemon(tag: &str) -> (Daemon, std::process::ChildStdin) {
    let mut d = Daemon::spawn(
        tag,
        "stdin-bus",
        |_, port| shipped_config("stdin-bus", port, &[edit("can.interface", "-")]),
        |_, cmd| {
            cmd.stdin(Stdio::piped());
        },
    );
    let stdin = d.child.stdin.take().unwrap();
    (d, stdin)
}

/// An AMB frame (ambient −3 °C) as a candump line.
const AMB_LINE: &[u8] = b"(1700000000.000000) vcan0 18FEF517#FFFFFFD022FFFFFF\n";

// 3 and 4: invalid UTF-8 and a 300 MB line on the stdin source are counted
// and skipped; the frames after them are read; memory stays bounded.
#[test]
fn stdin_survives_bad_bytes_and_endless_lines() {
    let (mut d, mut stdin) = stdin_daemon("stdin-bytes");
    let s = d.session();
    let frames = |d: &mut Daemon, n: u64, what: &str| {
        d.wait_status(&s, what, common::SLOW, |v| counter(v, "frames") >= n);
    };
    stdin.write_all(AMB_LINE).unwrap();
    frames(&mut d, 1, "the first frame");
    stdin.write_all(b"\xff\n").unwrap();
    stdin.write_all(AMB_LINE).unwrap();
    frames(&mut d, 2, "a frame after an invalid UTF-8 line");
    // 300 MB without a newline, then a frame.
    let chunk = vec![b'0'; 1 << 20];
    for _ in 0..300 {
        stdin.write_all(&chunk).unwrap();
    }
    stdin.write_all(b"\n").unwrap();
    stdin.write_all(AMB_LINE).unwrap();
    // `frames` counts a frame on arrival, its bucket after the decode: a
    // status reply can fall between the two, so wait for the bucket.
    let st = d.wait_status(&s, "a frame after a 300 MB line", common::SLOW, |v| {
        counter(v, "frames") >= 3 && counter(v, "frames_decoded") >= 3
    });
    assert_eq!(counter(&st, "stdin_lines_malformed"), 2, "{}", st["counters"]);
    assert_eq!(counter(&st, "frames_decoded"), 3);
    let rss_mb = peak_rss_kb(d.child.id()) / 1024;
    assert!(rss_mb < 100, "peak RSS {rss_mb} MB after a 300 MB line");
    drop(stdin);
    d.terminate();
}

// 5: SIGTERM stops a daemon whose stdin pipe stays open and quiet.
#[test]
fn sigterm_stops_the_stdin_source_within_a_second() {
    let (mut d, mut stdin) = stdin_daemon("stdin-term");
    let s = d.session();
    stdin.write_all(AMB_LINE).unwrap();
    d.wait_status(&s, "the first frame", common::SLOW, |v| counter(v, "frames") >= 1);
    drop(s);
    let t0 = Instant::now();
    d.signal("TERM");
    while d.child.try_wait().unwrap().is_none() {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "no stop 5 s after SIGTERM with stdin open\n{}",
            d.log()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let took = t0.elapsed();
    let code = d.child.wait().unwrap();
    assert!(code.success(), "{code}");
    assert!(took < Duration::from_secs(1), "stopped after {took:?}");
    drop(stdin); // kept open until here
}

// 8: 2,000 bad lines make a handful of warnings and one summary with the
// count; no colour codes in a log file.
#[test]
fn warnings_are_rate_limited_and_logs_plain() {
    let (mut d, mut stdin) = stdin_daemon("stdin-flood");
    let s = d.session();
    for i in 0..2000 {
        writeln!(stdin, "garbage line {i}").unwrap();
    }
    d.wait_status(&s, "2000 bad lines counted", common::SLOW, |v| {
        counter(v, "stdin_lines_malformed") == 2000
    });
    // The summary comes at the end of the rate limit's 10 s interval.
    let t0 = Instant::now();
    let log = loop {
        let log = std::fs::read_to_string(&d.log).unwrap();
        if log.contains("held back") || t0.elapsed() > Duration::from_secs(15) {
            break log;
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let warnings = log.lines().filter(|l| l.contains("not a candump line")).count();
    assert!(
        warnings <= 5,
        "{warnings} warning lines for 2000 bad lines:\n{}",
        d.log()
    );
    assert!(
        log.contains("1995 more WARN messages"),
        "a summary with the count:\n{}",
        d.log()
    );
    assert!(!log.contains('\u{1b}'), "ANSI escape codes in a log file:\n{}", d.log());
    drop(stdin);
    d.terminate();
}

/// The binary with `args` from the repository folder, stdout and stderr
/// piped.
fn spawn_piped(args: &[&str]) -> std::process::Child {
    Command::new(bin())
        .current_dir(ROOT)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Run the binary with a deadline; kill it if it runs over. Returns exit
/// code, stdout length, stderr, peak RSS (kB) and whether it ran over.
fn run_bounded(args: &[&str], limit: Duration) -> (Option<i32>, usize, String, u64, bool) {
    let mut child = spawn_piped(args);
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut n = 0;
        let mut buf = vec![0u8; 1 << 16];
        while let Ok(k) = stdout.read(&mut buf) {
            if k == 0 {
                break;
            }
            n += k;
        }
        n
    });
    let mut stderr = child.stderr.take().unwrap();
    let err_reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let t0 = Instant::now();
    let mut peak = 0;
    let mut over = false;
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        peak = peak.max(peak_rss_kb(child.id()));
        if t0.elapsed() > limit {
            over = true;
            let _ = child.kill();
            break child.wait().unwrap().code();
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (code, reader.join().unwrap(), err_reader.join().unwrap(), peak, over)
}

// 6: one absurd timestamp, and timestamps going back.
#[test]
fn replay_reports_and_bounds_broken_timestamps() {
    let dir = TempDir::new("replay-time");
    let jump = dir.0.join("jump.log");
    std::fs::write(
        &jump,
        b"(1700000000.000000) vcan0 18FEF517#FFFFFFD022FFFFFF\n(9999999999.000000) vcan0 18FEF517#FFFFFFD022FFFFFF\n",
    )
    .unwrap();
    let (code, out_bytes, err, _, over) = run_bounded(&["replay", jump.to_str().unwrap()], Duration::from_secs(20));
    assert!(!over, "replay of a two-line log ran for 20 s ({out_bytes} bytes out)");
    assert_eq!(code, Some(0), "{err}");
    assert!(out_bytes < 10_000, "{out_bytes} bytes of timeline for two frames");
    assert!(err.contains("line 2: a gap of"), "{err}");

    let back = dir.0.join("back.log");
    std::fs::write(
        &back,
        b"(1700000010.000000) vcan0 18FEF517#FFFFFFD022FFFFFF\n(1700000005.000000) vcan0 18FEF517#FFFFFFD022FFFFFF\n(1700000001.000000) vcan0 18FEF517#FFFFFFD022FFFFFF\n",
    )
    .unwrap();
    let (code, _, err, _, over) = run_bounded(&["replay", back.to_str().unwrap()], Duration::from_secs(20));
    assert!(!over);
    assert_eq!(code, Some(1), "timestamps going back are a problem of the log: {err}");
    assert!(
        err.contains("line 2: the timestamp goes back 5.000000 s") && err.contains("line 3: the timestamp goes back 9"),
        "{err}"
    );
}

// 4: files and lines too large for memory are refused or skipped.
#[test]
fn replay_and_inspect_stay_within_memory() {
    let dir = TempDir::new("replay-mem");
    let log = dir.0.join("long.log");
    {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&log).unwrap());
        f.write_all(AMB_LINE).unwrap();
        let chunk = vec![b'7'; 1 << 20];
        for _ in 0..300 {
            f.write_all(&chunk).unwrap();
        }
        f.write_all(b"\n").unwrap();
        f.write_all(AMB_LINE).unwrap();
    }
    let (code, _, err, peak_kb, over) = run_bounded(&["replay", log.to_str().unwrap()], Duration::from_secs(60));
    assert!(!over);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("line 2: 314572800 bytes, longer than any candump line"),
        "{err}"
    );
    assert!(err.contains("2 frames"), "{err}");
    assert!(peak_kb / 1024 < 100, "replay peaked at {} MB", peak_kb / 1024);
    let (code, _, err, peak_kb, over) = run_bounded(&["table", "inspect", "/dev/zero"], Duration::from_secs(20));
    assert!(!over, "table inspect /dev/zero ran for 20 s");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("larger than the 256 MB"), "{err}");
    assert!(
        peak_kb / 1024 < 400,
        "table inspect /dev/zero peaked at {} MB",
        peak_kb / 1024
    );
}

// 10: a closed output pipe ends a command quietly, exit status 0.
#[test]
fn a_closed_output_pipe_is_no_crash() {
    for args in [
        &["solve", "--json", "--ambient", "-5"][..],
        &["table", "query", "--ambient", "20", "--ghi", "500", "--json"],
        &["table", "inspect"],
    ] {
        let mut child = spawn_piped(args);
        drop(child.stdout.take()); // `| true`
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{args:?}: {err}"
        );
        assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
    }
}

// 11: `table build --out` refuses non-regular targets and missing folders,
// and leaves no temporary file behind.
#[test]
fn table_build_writes_safely() {
    let dir = TempDir::new("build-out");
    // A small grid over the shipped bus.
    let grid = std::fs::read_to_string(format!("{ROOT}/config/grid.toml"))
        .unwrap()
        .edit("bus = \"bus.toml\"", &format!("bus = \"{ROOT}/config/bus.toml\""));
    let small = grid
        .lines()
        .map(|l| {
            if l.starts_with("breakpoints = [-25.0") {
                "breakpoints = [-10.0, 10.0]"
            } else if l.starts_with("breakpoints = [0.0, 25.0") {
                "breakpoints = [0.0, 500.0]"
            } else if l.starts_with("breakpoints = [0.0, 5.0") {
                "breakpoints = [0.0, 50.0]"
            } else if l.starts_with("breakpoints = [0.0, 0.03") {
                "breakpoints = [0.0, 0.2]"
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert_eq!(small.matches("breakpoints = [").count(), 4);
    assert!(!small.contains("-22.5"), "the grid was made small");
    let grid_path = dir.0.join("grid.toml");
    std::fs::write(&grid_path, small).unwrap();
    let g = grid_path.to_str().unwrap();

    let fifo = dir.0.join("fifo.table");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let (code, _, err) = run(&["table", "build", "--grid", g, "--out", fifo.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is not a regular file"), "{err}");
    assert!(
        std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(),
        "still a FIFO"
    );

    let missing = dir.0.join("no/such/dir/x.table");
    let (code, _, err) = run(&["table", "build", "--grid", g, "--out", missing.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("does not exist"), "{err}");
    assert!(!dir.0.join("no").exists(), "no folder created");

    let out = dir.0.join("small.table");
    std::fs::write(&out, b"old").unwrap();
    let (code, _, err) = run(&["table", "build", "--grid", g, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(&["table", "inspect", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let left: Vec<_> = std::fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("partial"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}
