//! The J1939 CM1 command: heard on the bus, decoded by an independent
//! decoder, equal to the published targets.

use super::*;

/// The CM1 frames heard, decoded by python cantools: (arrival, decoded).
fn cantools_decode(frames: &[(f64, RawFrame)]) -> (String, Vec<(f64, Value)>) {
    let (py, _) = python();
    let mut child = Command::new(&py)
        .arg(format!("{ROOT}/tests/python/decode_frames.py"))
        .arg(format!("{ROOT}/config/bus.dbc"))
        .arg("CM1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", py.display()));
    let mut input = String::new();
    for (t, fr) in frames {
        let data: String = fr.data[..usize::from(fr.len)]
            .iter()
            .map(|b| format!("{b:02X}"))
            .collect();
        input.push_str(&format!("{t:.6} {:08X} {data}\n", fr.id));
    }
    child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "decode_frames.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut lines = std::str::from_utf8(&out.stdout).unwrap().lines();
    let head: Value = serde_json::from_str(lines.next().expect("a header line")).unwrap();
    let decoded: Vec<(f64, Value)> = lines
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .map(|v| (f(&v, &["t"]), v))
        .collect();
    assert_eq!(decoded.len(), frames.len(), "one decoded line per frame");
    (head["cantools"].as_str().unwrap_or("?").to_owned(), decoded)
}

/// The target rule (issue 12), applied to a published message.
fn rule_target(v: &Value) -> f64 {
    let (heat, cool) = (f(v, &["heating_setpoint_c"]), f(v, &["cooling_setpoint_c"]));
    match v["mode"].as_str() {
        Some("heating") => heat,
        Some("cooling") => cool,
        Some("passive") => f(v, &["t_cab_c"]).clamp(heat, cool),
        _ => (heat + cool) / 2.0,
    }
}

#[test]
fn cm1_commands_carry_the_published_targets() {
    let _serial = serial();
    let dbc = Dbc::load();
    let cm1 = dbc.0.message("CM1").expect("CM1 in the DBC");
    let sp = dbc.0.message("HVAC_SETPOINT").unwrap();
    let listener = Listener::start();
    let mut d = start_with(
        "cm1",
        &[
            edit("output.cm1.enabled", true),
            edit("output.cm1.period_ms", 250),
            edit("j1939.address", 0x28),
            edit("output.cm1.destination_address", 0x1A),
            edit("output.can_message", "HVAC_SETPOINT"),
        ],
    );
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    d.wait_status(&s, "the CAN socket open", SLOW, |st| counter(st, "can_reconnects") >= 1);
    let mut bus = Bus::open();
    let mut published: Vec<(f64, Value)> = Vec::new();
    // Before any input: the fallback (no mode), for 1.5 s.
    let t_start = Instant::now();
    while t_start.elapsed() < Duration::from_millis(1500) {
        if let Ok(m) = rx.recv_timeout(Duration::from_millis(100)) {
            published.push(m);
        }
    }
    assert!(
        published
            .iter()
            .all(|(_, v)| v["status"] == "fallback" && v["mode"].is_null())
    );
    // Winter (heating), then, after the inputs went stale, summer (cooling):
    // 3 s of steady inputs each.
    let mut phases = Vec::new();
    for (name, ambient, sun, mode) in [
        ("winter", -8.46875, 12.4, "heating"),
        ("summer", 31.59375, 71.6, "cooling"),
    ] {
        if name == "summer" {
            std::thread::sleep(Duration::from_secs_f64(STALE_S + 0.5));
            published.extend(rx.try_iter());
        }
        let frames = case_frames(&dbc, ambient, sun, None, Some(12));
        drive(
            &mut d,
            &mut bus,
            &rx,
            &mut published,
            &frames,
            &format!("{name} ok"),
            |v| v["status"] == "ok" && v["mode"] == mode,
        );
        let steady_from = unix_now();
        while unix_now() - steady_from < 3.0 {
            for fr in &frames {
                bus.send(fr);
            }
            std::thread::sleep(Duration::from_millis(200));
            published.extend(rx.try_iter());
        }
        phases.push((name, mode, steady_from, unix_now()));
    }
    let st = d.status(&s);
    let heard_at_status = listener
        .frames()
        .iter()
        .filter(|(_, fr)| dbc.0.match_frame(fr) == Some(cm1))
        .count();
    d.terminate();
    std::thread::sleep(Duration::from_millis(300));
    published.extend(rx.try_iter());
    let stopped_at = published
        .iter()
        .find(|(_, v)| v["status"] == "stopped")
        .map(|(t, _)| *t)
        .expect("a stopped setpoint");
    let heard = listener.frames();
    drop(listener);
    let ours: Vec<(f64, RawFrame)> = heard
        .iter()
        .filter(|(_, fr)| dbc.0.match_frame(fr) == Some(cm1))
        .copied()
        .collect();
    let setpoint_frames = heard.iter().filter(|(_, fr)| dbc.0.match_frame(fr) == Some(sp)).count();
    let (version, decoded) = cantools_decode(&ours);

    // Every frame: the identifier and the fixed bytes, by cantools and by hand.
    for ((_, fr), (_, v)) in ours.iter().zip(&decoded) {
        assert_eq!(
            (v["priority"].as_u64(), v["pgn"].as_u64()),
            (Some(6), Some(57344)),
            "{v}"
        );
        assert_eq!((v["da"].as_u64(), v["sa"].as_u64()), (Some(0x1A), Some(0x28)), "{v}");
        assert_eq!(fr.id, 0x18E0_1A28, "by hand: priority 6, PF 0xE0, DA 0x1A, SA 0x28");
        assert!(fr.extended && fr.len == 8 && fr.data[3..] == [0xFF; 5], "{fr:?}");
        assert_eq!(v["raw"]["RequestedPercentFanSpeed"], 255, "fan speed not requested");
        assert_eq!(fr.data[0], 0xFF);
        let by_hand = f64::from(u16::from_le_bytes([fr.data[1], fr.data[2]])) * 0.03125 - 273.0;
        let raw = v["raw"]["CabInteriorTempCommand"].as_u64().unwrap();
        if raw != 0xFFFF {
            assert_eq!(f(v, &["phys", "CabInteriorTempCommand"]), by_hand);
        }
    }
    // The last frame came after the stopped setpoint's HVAC_SETPOINT frame
    // (Status 3, byte 6 bits 1-4): "not available".
    let (t_last, last) = decoded.last().expect("CM1 frames on the bus");
    assert_eq!(
        last["raw"]["CabInteriorTempCommand"], 0xFFFF,
        "the last CM1: not available"
    );
    let stopped_frame = heard
        .iter()
        .position(|(_, fr)| dbc.0.match_frame(fr) == Some(sp) && fr.data[5] & 0x0F == 3)
        .expect("the stopped HVAC_SETPOINT frame");
    let last_cm1 = heard
        .iter()
        .rposition(|(_, fr)| dbc.0.match_frame(fr) == Some(cm1))
        .unwrap();
    assert!(last_cm1 > stopped_frame, "the n/a CM1 after the stopped setpoint frame");
    let commands = &decoded[..decoded.len() - 1];
    assert!(
        commands
            .iter()
            .all(|(_, v)| v["raw"]["CabInteriorTempCommand"] != 0xFFFF)
    );

    // Each command is the target of a setpoint published within the
    // 1.5 s before it (the CM1 period repeats the latest), and the target
    // follows the rule.
    for (_, v) in &published {
        let want = rule_target(v);
        assert!(
            (f(v, &["t_cab_target_c"]) - want).abs() < 1e-9,
            "target {} vs rule {want}: {v}",
            v["t_cab_target_c"]
        );
    }
    let half_lsb = 0.03125 / 2.0 + 1e-9;
    // (From the first setpoint this subscriber got: the daemon published
    // before it subscribed.)
    let first_seen = published[0].0;
    for (t, v) in commands.iter().filter(|(t, _)| *t >= first_seen) {
        let cmd = f(v, &["phys", "CabInteriorTempCommand"]);
        let matched = published
            .iter()
            .filter(|(tp, _)| *tp <= t + 0.3 && *tp >= t - 1.5)
            .any(|(_, m)| (f(m, &["t_cab_target_c"]) - cmd).abs() <= half_lsb);
        let near: Vec<String> = published
            .iter()
            .filter(|(tp, _)| (tp - t).abs() <= 3.0)
            .map(|(tp, m)| format!("{:+.3} s {} {}", tp - t, m["status"], m["t_cab_target_c"]))
            .collect();
        assert!(
            matched,
            "the CM1 command {cmd} °C at {t} matches no setpoint published just before: {near:?}"
        );
    }
    // The steady phases: every command is the phase's heating/cooling setpoint.
    let mut lines = Vec::new();
    for (name, mode, from, to) in &phases {
        let ok: Vec<&Value> = published
            .iter()
            .filter(|(t, v)| t >= from && t <= to && v["status"] == "ok")
            .map(|(_, v)| v)
            .collect();
        let key = if *mode == "heating" {
            "heating_setpoint_c"
        } else {
            "cooling_setpoint_c"
        };
        let want = f(ok.first().expect("ok setpoints in the phase"), &[key]);
        let in_phase: Vec<f64> = commands
            .iter()
            .filter(|(t, _)| t >= &(from + 0.3) && t <= to)
            .map(|(_, v)| f(v, &["phys", "CabInteriorTempCommand"]))
            .collect();
        assert!(
            in_phase.len() >= 9,
            "{name}: {} CM1 frames in 3 s at 250 ms",
            in_phase.len()
        );
        assert!(
            in_phase.iter().all(|c| (c - want).abs() <= half_lsb),
            "{name}: {in_phase:?} vs {key} {want}"
        );
        lines.push(format!("{name} {} frames = {key} {want:.4} °C", in_phase.len()));
    }
    let fallback_cmd = f(&commands[0].1, &["phys", "CabInteriorTempCommand"]);
    assert!(
        (fallback_cmd - 22.5).abs() <= half_lsb,
        "before any input: the middle of 19–26 °C, got {fallback_cmd}"
    );
    // One frame per period.
    let mut gaps: Vec<f64> = commands.windows(2).map(|w| w[1].0 - w[0].0).collect();
    gaps.sort_by(f64::total_cmp);
    let (p50, max) = (gaps[gaps.len() / 2], gaps[gaps.len() - 1]);
    assert!(
        (0.2..=0.3).contains(&p50),
        "median CM1 interval {p50} s (period 0.25 s)"
    );
    assert!(max < 1.0, "longest CM1 interval {max} s");
    let counted = counter(&st, "can_out_cm1_frames") as i64;
    assert!(
        (counted - heard_at_status as i64).abs() <= 1,
        "can_out_cm1_frames {counted} vs {heard_at_status} heard"
    );
    assert!(
        setpoint_frames >= published.len() - 1,
        "HVAC_SETPOINT frames {setpoint_frames} for {} setpoints",
        published.len()
    );
    report(&format!(
        "cm1: {} CM1 frames decoded by cantools {version} (and by hand): 0x18E01A28, fan 0xFF, first {fallback_cmd} °C \
         (fallback), {}; interval p50 {:.0} ms, max {:.0} ms; last frame not available, {:.0} ms after the stopped \
         setpoint; {setpoint_frames} HVAC_SETPOINT frames beside them",
        ours.len(),
        lines.join(", "),
        p50 * 1e3,
        max * 1e3,
        (t_last - stopped_at) * 1e3,
    ));
}
