//! The setpoint as a CAN frame (output.can_message).

use super::*;

/// Whether a HVAC_SETPOINT frame carries a published setpoint, signal by
/// signal, to the signals' resolution (0.03125 K, 1 W); unknown values
/// must be "not available".
fn frame_carries(dbc: &Dbc, fr: &RawFrame, v: &Value) -> Result<(), String> {
    let get = |sig: &str| dbc.try_value(fr, "HVAC_SETPOINT", sig);
    let close = |sig: &str, want: Option<f64>, tol: f64| -> Result<(), String> {
        match (get(sig), want) {
            (Some(a), Some(b)) if (a - b).abs() <= tol + 1e-9 => Ok(()),
            (None, None) => Ok(()),
            (a, b) => Err(format!("{sig}: frame {a:?}, setpoint {b:?}")),
        }
    };
    close("HeatingSetpoint", v["heating_setpoint_c"].as_f64(), 0.03125 / 2.0)?;
    close("CoolingSetpoint", v["cooling_setpoint_c"].as_f64(), 0.03125 / 2.0)?;
    let mode = v["mode"].as_str().map(|m| match m {
        "passive" => 0.0,
        "heating" => 1.0,
        "cooling" => 2.0,
        other => panic!("mode {other:?}"),
    });
    close("Mode", mode, 0.0)?;
    close(
        "RadiantPanels",
        v["rh_on"].as_bool().map(|b| f64::from(u8::from(b))),
        0.0,
    )?;
    let status = match v["status"].as_str() {
        Some("ok") => 0.0,
        Some("degraded") => 1.0,
        Some("fallback") => 2.0,
        Some("stopped") => 15.0,
        other => panic!("status {other:?}"),
    };
    close("Status", Some(status), 0.0)?;
    close("ExpectedPower", v["p_tot_w"].as_f64(), 0.5)
}

#[test]
fn setpoint_frames_go_out_on_the_bus() {
    let _serial = serial();
    let dbc = Dbc::load();
    let out = dbc.0.message("HVAC_SETPOINT").expect("HVAC_SETPOINT in the DBC");
    // A listener on the bus, open before the daemon starts: it sees every
    // frame the daemon sends.
    let listener = open_can(&iface());
    listener.set_read_timeout(Duration::from_millis(100)).unwrap();
    let heard: Arc<Mutex<Vec<RawFrame>>> = Arc::default();
    let done = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (h2, d2) = (heard.clone(), done.clone());
    let listen = std::thread::spawn(move || {
        while !d2.load(std::sync::atomic::Ordering::Relaxed) {
            if let Ok(fr) = listener.read_frame() {
                h2.lock().unwrap().push(RawFrame::from(fr));
            }
        }
    });
    let mut d = start_with("can-out", &[edit("output.can_message", "HVAC_SETPOINT")]);
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    d.wait_status(&s, "the CAN socket open", SLOW, |st| counter(st, "can_reconnects") >= 1);
    let mut bus = Bus::open();
    let got = drive(&mut d, &mut bus, &rx, &dbc, &WINTER);
    // The next published setpoints (every period, 1 s), the inputs kept
    // fresh: all ok, each in a frame.
    let frames = dbc.frames(&WINTER);
    let mut published = vec![got];
    let t0 = Instant::now();
    while published.len() < 4 {
        for fr in &frames {
            bus.send(fr);
        }
        if let Some(v) = next_where(&rx, Duration::from_millis(200), |_| true) {
            assert_eq!(v["status"], "ok", "inputs kept fresh: {v}");
            published.push(v);
        }
        assert!(t0.elapsed() < SLOW, "no periodic setpoints\n{}", d.log());
    }
    std::thread::sleep(Duration::from_millis(500));
    let heard_so_far = heard.lock().unwrap().clone();
    let ours: Vec<&RawFrame> = heard_so_far
        .iter()
        .filter(|fr| dbc.0.match_frame(fr) == Some(out))
        .collect();
    let first = ours.first().expect("no HVAC_SETPOINT frame on the bus");
    // Before any input the daemon publishes its fallback.
    assert_eq!(
        dbc.try_value(first, "HVAC_SETPOINT", "Status"),
        Some(2.0),
        "the first frame, before any input, is a fallback"
    );
    for v in &published {
        let errs: Vec<String> = ours.iter().filter_map(|fr| frame_carries(&dbc, fr, v).err()).collect();
        assert!(
            errs.len() < ours.len(),
            "no frame on the bus carries the setpoint seq {} ({}): {:?}",
            v["seq"],
            v["heating_setpoint_c"],
            errs.last()
        );
    }
    // Every frame the daemon sent is one of its setpoints: ok ones carry
    // the winter case's (all equal, with steady inputs).
    let ok_frames = ours
        .iter()
        .filter(|fr| dbc.try_value(fr, "HVAC_SETPOINT", "Status") == Some(0.0))
        .count();
    let mismatched = ours
        .iter()
        .filter(|fr| dbc.try_value(fr, "HVAC_SETPOINT", "Status") == Some(0.0))
        .filter(|fr| frame_carries(&dbc, fr, &published[0]).is_err())
        .count();
    // The daemon reads its own frames back (local loopback) and counts them.
    let st = d.status(&s);
    report(&format!(
        "can output: {} HVAC_SETPOINT frames on {} ({ok_frames} ok, the first a fallback); the ok ones carry heat < {:.4} °C, \
         cool > {:.4} °C, P_tot {:.0} W as published on Zenoh ({mismatched} differ); the daemon counted {} frames decoded \
         ({} written by the test)",
        ours.len(),
        iface(),
        f(&published[0], &["heating_setpoint_c"]),
        f(&published[0], &["cooling_setpoint_c"]),
        f(&published[0], &["p_tot_w"]),
        counter(&st, "frames_decoded"),
        bus.written,
    ));
    assert!(
        ok_frames >= published.len(),
        "{ok_frames} ok frames for {} ok setpoints",
        published.len()
    );
    assert_eq!(mismatched, 0, "ok frames that differ from the published setpoint");
    assert!(
        counter(&st, "frames_decoded") > bus.written,
        "the daemon's own setpoint frames, looped back, are counted too"
    );
    d.assert_running();
    // At SIGTERM the writer sends what is queued before it stops: the last
    // frame on the bus says "stopped" (Status 3).
    drop(s);
    d.terminate();
    std::thread::sleep(Duration::from_millis(300));
    done.store(true, std::sync::atomic::Ordering::Relaxed);
    listen.join().unwrap();
    let heard = heard.lock().unwrap().clone();
    let last = heard
        .iter()
        .rfind(|fr| dbc.0.match_frame(fr) == Some(out))
        .expect("setpoint frames");
    assert_eq!(
        dbc.try_value(last, "HVAC_SETPOINT", "Status"),
        Some(3.0),
        "the last setpoint frame is the final \"stopped\" one"
    );
}
