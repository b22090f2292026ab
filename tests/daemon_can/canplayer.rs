//! canplayer end to end: daemon vs offline replay, Rust vs Python.

use super::*;
use hvac_setpoint::wire::Template;

/// Log seconds of data/service-day.log replayed: the first stop (doors open
/// 64.5–88.7 s, closed at 91.2 s, passenger count at 92.1 s) and 4 s after.
const WINDOW_S: f64 = 96.0;
/// From here on (log seconds) the timeline is steady: doors closed,
/// passengers counted, only the ambient and sun signals moving.
const STEADY_FROM_S: f64 = 92.5;

/// The log's first `WINDOW_S` seconds, on the test interface; returns the
/// file, the lines' timestamps and the frames.
fn write_window(dir: &Path) -> (PathBuf, Vec<f64>, Vec<RawFrame>) {
    let text = std::fs::read_to_string(format!("{ROOT}/data/service-day.log")).unwrap();
    let iface = iface();
    let mut out = String::new();
    let mut times = Vec::new();
    let mut frames = Vec::new();
    for line in text.lines() {
        let rec = hvac_setpoint::can::candump::parse_line(line, 1).unwrap().unwrap();
        let t = rec.timestamp.as_secs_f64();
        if times.first().is_some_and(|&t0| t - t0 >= WINDOW_S) {
            break;
        }
        let hvac_setpoint::can::LogFrame::Can(raw) = rec.frame else {
            panic!("CAN FD in the service-day log: {line}");
        };
        let mut fields = line.splitn(3, ' ');
        let (stamp, _, frame) = (fields.next().unwrap(), fields.next().unwrap(), fields.next().unwrap());
        out.push_str(&format!("{stamp} {iface} {frame}\n"));
        times.push(t);
        frames.push(raw);
    }
    let path = dir.join("window.log");
    std::fs::write(&path, out).unwrap();
    (path, times, frames)
}

/// Start the Python subscriber (an independent Zenoh client) and wait
/// until it has subscribed and heard a first setpoint; returns it and the
/// seconds that took.
fn start_python_subscriber(python: &Path, port: u16) -> (Collected, f64) {
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let key = Template::SETPOINT.key(VEHICLE);
    let mut py = Collected::spawn(
        Command::new(python)
            .arg(format!("{ROOT}/tests/python/subscribe_setpoints.py"))
            .args([endpoint.as_str(), key.as_str(), "1000000", "600"]),
    )
    .unwrap_or_else(|e| panic!("cannot run the Python subscriber with {}: {e}", python.display()));
    let t0 = Instant::now();
    while !py.stderr().contains("# subscribed") {
        if let Some(code) = py.child.try_wait().unwrap() {
            panic!(
                "the Python subscriber ({}) exited ({code}) before subscribing:\n{}",
                python.display(),
                py.stderr()
            );
        }
        assert!(
            t0.elapsed() < SLOW,
            "the Python subscriber did not subscribe:\n{}",
            py.stderr()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    // Its declaration reaches the daemon a moment after it returns: wait
    // for its first setpoint (the daemon publishes every period).
    while py.lines.lock().unwrap().is_empty() {
        assert!(
            t0.elapsed() < SLOW,
            "the Python subscriber received nothing:\n{}",
            py.stderr()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let py_ready_s = t0.elapsed().as_secs_f64();
    (py, py_ready_s)
}

/// canplayer's run: how long it took, the log → unix clock offset and the
/// arrival jitter.
struct Played {
    play_s: f64,
    offset: f64,
    jitter_p99: f64,
    jitter_max: f64,
}

/// Play the window with canplayer while our own receiver stamps each
/// frame's arrival; check every frame arrived unchanged and in order, and
/// measure the clock offset and canplayer's jitter.
fn play_window(window: &Path, times: &[f64], frames: &[RawFrame]) -> Played {
    let n = frames.len();
    // Our own receiver: when each frame arrived, for the clock offset
    // between the log and this machine, and for canplayer's jitter.
    let rx_sock = open_can(&iface());
    rx_sock.set_read_timeout(Duration::from_secs(5)).unwrap();
    let arrivals = std::thread::spawn(move || {
        let mut at = Vec::with_capacity(n);
        while at.len() < n {
            match rx_sock.read_frame() {
                Ok(fr) => at.push((unix_now(), RawFrame::from(fr))),
                Err(_) => break, // 5 s of silence: canplayer is done
            }
        }
        at
    });

    let play = Instant::now();
    let player = Command::new("canplayer")
        .arg("-I")
        .arg(window)
        .output()
        .unwrap_or_else(|e| panic!("cannot run canplayer: {e} (Debian package can-utils)"));
    let play_s = play.elapsed().as_secs_f64();
    assert!(
        player.status.success(),
        "canplayer failed ({}): {}",
        player.status,
        String::from_utf8_lossy(&player.stderr)
    );
    let arrivals = arrivals.join().unwrap();
    assert_eq!(
        arrivals.len(),
        n,
        "our receiver got {} of the {n} frames replayed",
        arrivals.len()
    );
    for (i, ((_, got), want)) in arrivals.iter().zip(frames).enumerate() {
        assert_eq!(got, want, "frame {i} arrived out of order or changed");
    }
    // Log time → unix time: the smallest delay is the offset; the spread
    // above it is canplayer's (and the kernel's) jitter.
    let lag: Vec<f64> = arrivals.iter().zip(times).map(|((w, _), t)| w - t).collect();
    let offset = lag.iter().copied().fold(f64::INFINITY, f64::min);
    let mut late: Vec<f64> = lag.iter().map(|l| l - offset).collect();
    late.sort_by(f64::total_cmp);
    let jitter_p99 = late[late.len() * 99 / 100];
    let jitter_max = late[late.len() - 1];
    Played {
        play_s,
        offset,
        jitter_p99,
        jitter_max,
    }
}

/// Wait until every frame reached the daemon and decoded; returns the
/// status with those counters.
fn wait_frames_counted(d: &mut Daemon, s: &zenoh::Session, n: usize) -> Value {
    // Every frame reached the daemon and decoded.
    let st = d.wait_status(s, &format!("frames = {n}"), Duration::from_secs(20), |st| {
        counter(st, "frames") >= n as u64 && counter(st, "frames_decoded") >= n as u64
    });
    assert_eq!(counter(&st, "frames"), n as u64, "{}", st["counters"]);
    assert_eq!(counter(&st, "frames_decoded"), n as u64, "{}", st["counters"]);
    st
}

/// The daemon's timeline as the Rust subscriber got it: on until the
/// ambient goes stale after the log's end, then SIGTERM, up to "stopped".
fn collect_rust_to_stopped(d: &mut Daemon, rx: &mpsc::Receiver<Msg>) -> Vec<Msg> {
    // The daemon's timeline as the Rust subscriber got it: on until the
    // ambient goes stale after the log's end (so that the last inputs are
    // in a published ok setpoint: the period is 1 s, the stale time 2 s),
    // then SIGTERM, up to "stopped".
    let mut rust: Vec<Msg> = Vec::new();
    let t0 = Instant::now();
    let ambient_stale = |v: &Value| {
        v["status"] == "degraded"
            && v["reasons"].as_array().is_some_and(|r| {
                r.iter()
                    .any(|r| r.as_str().is_some_and(|r| r.starts_with("ambient stale")))
            })
    };
    while !rust.last().is_some_and(|m| ambient_stale(&m.v)) {
        match rx.recv_timeout(Duration::from_secs(1)) {
            Ok(m) => rust.push(m),
            Err(_) => assert!(t0.elapsed() < SLOW, "the ambient did not go stale after the log's end"),
        }
    }
    d.terminate();
    let t0 = Instant::now();
    while !rust.last().is_some_and(|m| m.v["status"] == "stopped") {
        match rx.recv_timeout(Duration::from_secs(1)) {
            Ok(m) => rust.push(m),
            Err(_) => assert!(t0.elapsed() < SLOW, "no 'stopped' setpoint at the Rust subscriber"),
        }
    }
    rust
}

/// The same timeline as the Python subscriber got it, up to "stopped".
fn collect_python_to_stopped(py: &Collected) -> Vec<String> {
    // … and as the Python subscriber got it.
    let t0 = Instant::now();
    loop {
        let lines = py.lines.lock().unwrap().clone();
        if lines.iter().any(|l| l.contains("\"status\":\"stopped\"")) {
            break lines;
        }
        assert!(
            t0.elapsed() < SLOW,
            "no 'stopped' setpoint at the Python subscriber ({} lines):\n{}",
            lines.len(),
            py.stderr()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Both subscribers' messages by seq, and the seqs both got.
struct Agreement {
    rust_by_seq: BTreeMap<u64, String>,
    py_by_seq: BTreeMap<u64, String>,
    py_first: u64,
    overlap: Vec<u64>,
}

/// Python and Rust got the same messages, byte for byte, in order, both
/// to the 'stopped' one, and Python was there before the first frame.
fn subscribers_agree(rust: &[Msg], py_lines: &[String], first_frame_unix: f64) -> Agreement {
    let rust_by_seq: BTreeMap<u64, String> = rust
        .iter()
        .map(|m| (m.v["seq"].as_u64().unwrap(), m.text.clone()))
        .collect();
    let py_by_seq: BTreeMap<u64, String> = py_lines
        .iter()
        .map(|l| {
            let v: Value = serde_json::from_str(l).expect("the Python subscriber prints JSON");
            (v["seq"].as_u64().unwrap(), l.clone())
        })
        .collect();
    assert_eq!(rust_by_seq.len(), rust.len(), "the Rust subscriber got a seq twice");
    assert_eq!(py_by_seq.len(), py_lines.len(), "the Python subscriber got a seq twice");
    let contiguous = |m: &BTreeMap<u64, String>| {
        let (a, b) = (m.keys().next().unwrap(), m.keys().next_back().unwrap());
        b - a + 1 == m.len() as u64
    };
    assert!(contiguous(&rust_by_seq), "the Rust subscriber missed messages");
    assert!(contiguous(&py_by_seq), "the Python subscriber missed messages");
    let py_first = *py_by_seq.keys().next().unwrap();
    let overlap: Vec<u64> = py_by_seq
        .keys()
        .filter(|k| rust_by_seq.contains_key(k))
        .copied()
        .collect();
    for k in &overlap {
        assert_eq!(py_by_seq[k], rust_by_seq[k], "seq {k}: Python and Rust payloads differ");
    }
    assert_eq!(
        py_by_seq.keys().next_back(),
        rust_by_seq.keys().next_back(),
        "both end at the 'stopped' message"
    );
    // The Python subscriber was there before canplayer started.
    let py_first_t = f(&serde_json::from_str(&py_by_seq[&py_first]).unwrap(), &["time_unix_s"]);
    assert!(
        py_first_t < first_frame_unix,
        "the Python subscriber came too late: its first setpoint at {py_first_t}, the first frame at {first_frame_unix}"
    );
    Agreement {
        rust_by_seq,
        py_by_seq,
        py_first,
        overlap,
    }
}

/// Run `hvac-setpoint replay` of the same file on the daemon's config;
/// returns its setpoints.
fn run_offline_replay(window: &Path, config: &Path) -> Vec<Value> {
    let out = Command::new(BIN)
        .arg("replay")
        .arg(window)
        .args(["--json", "--config"])
        .arg(config)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "replay failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Log seconds of a message: the replay stamps the log's clock, the
/// daemon its own (unix time, mapped through the offset).
struct LogClock {
    log0: f64,
    offset: f64,
}

impl LogClock {
    /// Log seconds of a replay setpoint.
    fn t_replay(&self, v: &Value) -> f64 {
        f(v, &["time_unix_s"]) - self.log0
    }

    /// Log seconds of a daemon setpoint.
    fn t_daemon(&self, v: &Value) -> f64 {
        f(v, &["time_unix_s"]) - self.offset - self.log0
    }
}

/// The same ambient, sun and passengers in two setpoints.
fn same_inputs(a: &Value, b: &Value) -> bool {
    ["t_amb_c", "ghi_w_m2", "passengers"]
        .iter()
        .all(|k| a["inputs"][*k]["value"] == b["inputs"][*k]["value"])
}

/// The daemon's last fresh setpoint has the last frames' inputs (the
/// passengers counted from the window's raw passenger counts).
fn check_last_inputs(dbc: &Dbc, frames: &[RawFrame], daemon_ok: &[&Value]) {
    // The daemon's last fresh setpoint has the last frames' inputs.
    let last = *daemon_ok.last().expect("the daemon published ok setpoints");
    let last_of = |msg: &str| {
        frames
            .iter()
            .rev()
            .find(|fr| dbc.0.match_frame(fr) == dbc.0.message(msg))
            .unwrap()
    };
    // The passengers on board the window's counts mean, read from their
    // raw bytes (PGN 64960: byte 1 the type, byte 2 the count): the count
    // on board (type 0), plus boardings (1), minus exitings (2).
    let pc = dbc.0.message("PC");
    let mut on_board = None;
    for fr in frames.iter().filter(|fr| dbc.0.match_frame(fr) == pc) {
        let n = f64::from(fr.data[1]);
        on_board = Some(match (fr.data[0], on_board) {
            (0, _) => n,
            (1, Some(x)) => x + n,
            (2, Some(x)) => f64::max(x - n, 0.0),
            other => panic!("passenger count {other:?} in the window"),
        });
    }
    let want_last = [
        dbc.value(last_of("AMB"), "AMB", "AmbientAirTemp"),
        dbc.value(last_of("AMB2"), "AMB2", "SolarIntensity") / 100.0
            * (dbc.value(last_of("AMB2"), "AMB2", "SolarSensorMax") * 10.0),
        on_board.expect("passenger counts in the window"),
    ];
    for (k, w) in ["t_amb_c", "ghi_w_m2", "passengers"].iter().zip(want_last) {
        assert_eq!(f(last, &["inputs", k, "value"]), w, "the daemon's last {k}");
    }
}

/// The door-open time a setpoint's door fraction implies at log time `t`.
fn open_s(v: &Value, t: f64, t_dc1: f64) -> f64 {
    f(v, &["inputs", "door_open_frac", "value"]) * (t - t_dc1)
}

/// The daemon's ok setpoint from the same inputs nearest in log time to a
/// replay setpoint (within 1.5 s).
fn nearest<'a>(clock: &LogClock, daemon_ok: &[&'a Value], r: &Value) -> Option<&'a Value> {
    let tr = clock.t_replay(r);
    daemon_ok
        .iter()
        .copied()
        .filter(|v| same_inputs(v, r) && (clock.t_daemon(v) - tr).abs() <= 1.5)
        .min_by(|a, b| {
            (clock.t_daemon(a) - tr)
                .abs()
                .total_cmp(&(clock.t_daemon(b) - tr).abs())
        })
}

/// The steady end's comparison, daemon vs replay, and the same over the
/// whole timeline.
struct Compared<'a> {
    t_dc1: f64,
    steady: Vec<&'a Value>,
    compared: usize,
    unmatched: usize,
    d_heat: f64,
    d_cool: f64,
    d_open: f64,
    d_t: f64,
    last_pair: Option<(&'a Value, &'a Value)>,
    all_n: usize,
    all_heat: f64,
    all_cool: f64,
}

/// The steady end: each replay setpoint from log `STEADY_FROM_S` on
/// against the daemon's nearest from the same inputs (the same mode; the
/// largest differences), then the same over the whole timeline.
fn compare_steady_end<'a>(
    dbc: &Dbc,
    times: &[f64],
    frames: &[RawFrame],
    clock: &LogClock,
    replay: &'a [Value],
    daemon_ok: &[&'a Value],
) -> Compared<'a> {
    // The steady end: each replay setpoint from log STEADY_FROM_S on,
    // against the daemon's setpoint from the same ambient, sun and
    // passengers (the same frames' values, so equal) nearest in log time.
    // The door-open fraction there is the doors' open time over the time
    // since the first door report (doors closed since 91.2 s), so it
    // depends on the instant: compare the open time it implies, fraction ×
    // (t − first DC1), the same 24.2 s in both up to the arrival times of
    // the two door events the daemon stamped (each late by at most the
    // jitter measured above, 10–50 ms): allowed 0.25 s. The setpoints
    // hardly depend on the door fraction (the comfort window sets them; the
    // doors move the power: ≈ 2e-4 K per 0.01 on the cooling setpoint
    // here), and the other inputs are equal, so the setpoints must agree
    // to the table's f32 resolution: allowed 1e-3 K.
    let dc1 = dbc.0.message("DC1");
    let t_dc1 = times[frames.iter().position(|fr| dbc.0.match_frame(fr) == dc1).unwrap()] - clock.log0;
    let mut compared = 0;
    let mut unmatched = 0;
    let (mut d_heat, mut d_cool, mut d_open, mut d_t) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut last_pair = None;
    let steady: Vec<&Value> = replay
        .iter()
        .filter(|v| v["status"] == "ok" && clock.t_replay(v) >= STEADY_FROM_S)
        .collect();
    for r in &steady {
        let tr = clock.t_replay(r);
        let Some(dm) = nearest(clock, daemon_ok, r) else {
            unmatched += 1;
            continue;
        };
        let td = clock.t_daemon(dm);
        compared += 1;
        d_heat = d_heat.max((f(dm, &["heating_setpoint_c"]) - f(r, &["heating_setpoint_c"])).abs());
        d_cool = d_cool.max((f(dm, &["cooling_setpoint_c"]) - f(r, &["cooling_setpoint_c"])).abs());
        d_open = d_open.max((open_s(dm, td, t_dc1) - open_s(r, tr, t_dc1)).abs());
        d_t = d_t.max((td - tr).abs());
        assert_eq!(dm["mode"], r["mode"], "mode at log {tr:.2} s");
        last_pair = Some((*r, dm));
    }
    // For information: the same over the whole timeline (doors opening
    // and closing: the door fraction moves fast there).
    let (mut all_n, mut all_heat, mut all_cool) = (0, 0.0f64, 0.0f64);
    for r in replay.iter().filter(|v| v["status"] == "ok") {
        if let Some(dm) = nearest(clock, daemon_ok, r) {
            all_n += 1;
            all_heat = all_heat.max((f(dm, &["heating_setpoint_c"]) - f(r, &["heating_setpoint_c"])).abs());
            all_cool = all_cool.max((f(dm, &["cooling_setpoint_c"]) - f(r, &["cooling_setpoint_c"])).abs());
        }
    }
    Compared {
        t_dc1,
        steady,
        compared,
        unmatched,
        d_heat,
        d_cool,
        d_open,
        d_t,
        last_pair,
        all_n,
        all_heat,
        all_cool,
    }
}

/// Everything the reports quote.
struct Summary<'a> {
    n: usize,
    python: &'a Path,
    python_from: &'a str,
    py_ready_s: f64,
    played: &'a Played,
    st: &'a Value,
    agree: &'a Agreement,
    clock: &'a LogClock,
    daemon_ok: usize,
    replay: usize,
    cmp: &'a Compared<'a>,
}

/// The three report lines: canplayer and the daemon's counters, the
/// subscribers, daemon vs replay.
fn report_all(s: &Summary) {
    let Summary {
        n,
        python,
        python_from,
        py_ready_s,
        played,
        st,
        agree,
        clock,
        ..
    } = *s;
    let Played {
        play_s,
        jitter_p99,
        jitter_max,
        ..
    } = *played;
    let Agreement {
        ref rust_by_seq,
        ref py_by_seq,
        py_first,
        ref overlap,
    } = *agree;
    let Compared {
        t_dc1,
        ref steady,
        compared,
        unmatched,
        d_heat,
        d_cool,
        d_open,
        d_t,
        last_pair,
        all_n,
        all_heat,
        all_cool,
    } = *s.cmp;
    report(&format!(
        "canplayer: {n} frames, {WINDOW_S} s of log, played in {play_s:.1} s; arrival jitter p99 {:.1} ms, max {:.1} ms; \
         daemon counted {} frames, {} decoded; Python subscriber ({}, from {python_from}) ready after {py_ready_s:.1} s",
        jitter_p99 * 1e3,
        jitter_max * 1e3,
        counter(st, "frames"),
        counter(st, "frames_decoded"),
        python.display(),
    ));
    report(&format!(
        "canplayer: subscribers: Rust {} messages (seq {}..{}), Python {} (seq {py_first}..), {} in both, payloads identical",
        rust_by_seq.len(),
        rust_by_seq.keys().next().unwrap(),
        rust_by_seq.keys().next_back().unwrap(),
        py_by_seq.len(),
        overlap.len(),
    ));
    let (r_last, d_last) = last_pair.expect("a matched setpoint at the steady end");
    report(&format!(
        "canplayer: daemon vs replay ({} daemon ok setpoints, {} replay setpoints): steady end (log ≥ {STEADY_FROM_S} s) \
         {compared} of {} replay setpoints matched ({unmatched} without a daemon setpoint from the same inputs within 1.5 s): \
         max |Δheat| {d_heat:.2e} K, |Δcool| {d_cool:.2e} K, |Δ door-open time| {:.1} ms (of {:.3} s), |Δt| {d_t:.2} s; \
         last: replay (log {:.2} s) heat < {:.6} cool > {:.6}, daemon (log {:.2} s) heat < {:.6} cool > {:.6}; \
         whole timeline {all_n} matched: max |Δheat| {all_heat:.2e} K, |Δcool| {all_cool:.2e} K",
        s.daemon_ok,
        s.replay,
        steady.len(),
        d_open * 1e3,
        open_s(r_last, clock.t_replay(r_last), t_dc1),
        clock.t_replay(r_last),
        f(r_last, &["heating_setpoint_c"]),
        f(r_last, &["cooling_setpoint_c"]),
        clock.t_daemon(d_last),
        f(d_last, &["heating_setpoint_c"]),
        f(d_last, &["cooling_setpoint_c"]),
    ));
}

/// Enough of the steady end matched, and daemon and replay agree there on
/// the door-open time and both setpoints.
fn assert_steady_end(cmp: &Compared) {
    let Compared {
        compared,
        d_open,
        d_heat,
        d_cool,
        ..
    } = *cmp;
    assert!(
        compared >= 2 && compared * 2 >= cmp.steady.len(),
        "too few replay setpoints of the steady end matched: {compared} of {}",
        cmp.steady.len()
    );
    assert!(d_open <= 0.25, "door-open time daemon vs replay: {d_open} s");
    assert!(d_heat <= 1e-3, "heating setpoint daemon vs replay: {d_heat} K");
    assert!(d_cool <= 1e-3, "cooling setpoint daemon vs replay: {d_cool} K");
}

#[test]
fn canplayer_replay_matches_offline_replay() {
    let _serial = serial();
    let (python, python_from) = python();
    let dbc = Dbc::load();
    let mut d = start("canplayer");
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    wait_can_open(&mut d, &s);
    let dir = TempDir::new("canplayer");
    let (window, times, frames) = write_window(&dir.0);
    let n = frames.len();

    let (py, py_ready_s) = start_python_subscriber(&python, d.port);
    let played = play_window(&window, &times, &frames);
    let st = wait_frames_counted(&mut d, &s, n);
    let rust = collect_rust_to_stopped(&mut d, &rx);
    let py_lines = collect_python_to_stopped(&py);
    drop(py);

    // 1. Python and Rust: the same messages, byte for byte, in order.
    let agree = subscribers_agree(&rust, &py_lines, played.offset + times[0]);

    // 2. The daemon against `hvac-setpoint replay` of the same file.
    let replay = run_offline_replay(&window, &d.config);
    let clock = LogClock {
        log0: times[0],
        offset: played.offset,
    };
    let daemon_ok: Vec<&Value> = rust.iter().map(|m| &m.v).filter(|v| v["status"] == "ok").collect();
    check_last_inputs(&dbc, &frames, &daemon_ok);
    let cmp = compare_steady_end(&dbc, &times, &frames, &clock, &replay, &daemon_ok);
    report_all(&Summary {
        n,
        python: &python,
        python_from,
        py_ready_s,
        played: &played,
        st: &st,
        agree: &agree,
        clock: &clock,
        daemon_ok: daemon_ok.len(),
        replay: replay.len(),
        cmp: &cmp,
    });
    assert_steady_end(&cmp);
}
