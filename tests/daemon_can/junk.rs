//! Junk on the bus: counted, survived.

use super::*;

/// Every kind of frame the daemon may see on a bus it does not own, in
/// random order. Error frames too: on a real bus a controller's driver
/// makes them (bus-off, error-passive, bus errors); vcan has no controller,
/// but the kernel passes a frame written with CAN_ERR_FLAG on to the sockets
/// that asked for error frames (CAN_RAW_ERR_FILTER), as a driver's would
/// be. CAN FD frames (`frames_unsupported`) cannot reach the daemon's
/// classic CAN socket; that bucket is the decoder's unit tests' (and the
/// candump paths').
fn junk(dbc: &Dbc, rng: &mut ChaCha8Rng) -> Vec<RawFrame> {
    fn bytes(rng: &mut ChaCha8Rng, n: usize) -> Vec<u8> {
        (0..n).map(|_| rng.r#gen()).collect()
    }
    let mut out = Vec::new();
    // Random bytes, random length, on random standard and extended ids.
    for _ in 0..200 {
        let n = rng.gen_range(0..=8);
        let data = bytes(rng, n);
        out.push(if rng.gen_bool(0.5) {
            RawFrame::new_standard(rng.gen_range(0..=0x7FF), &data).unwrap()
        } else {
            RawFrame::new_extended(rng.gen_range(0..=0x1FFF_FFFF), &data).unwrap()
        });
    }
    // Random bytes and lengths on the known messages, from random J1939
    // priorities and source addresses (matched by PGN): decoded, or a bad
    // DLC when too short; whatever values come out.
    for _ in 0..100 {
        let msg = ["AMB", "AMB2", "DC1", "DC2", "PC"][rng.gen_range(0..5)];
        let id = dbc.0.message_info(dbc.0.message(msg).unwrap()).id;
        let id = (id & !0x1C00_00FF) | (rng.gen_range(0..8u32) << 26) | rng.gen_range(0..=0xFFu32);
        let n = rng.gen_range(0..=8);
        out.push(RawFrame::new_extended(id, &bytes(rng, n)).unwrap());
    }
    // Wrong DLC: known messages with fewer bytes than their signals need.
    for (msg, n) in [("AMB", 4), ("AMB", 7), ("AMB2", 1), ("DC1", 0), ("DC2", 3), ("PC", 1)] {
        let id = dbc.0.message_info(dbc.0.message(msg).unwrap()).id;
        out.push(RawFrame::new_extended(id, &bytes(rng, n)).unwrap());
    }
    // Unknown ids: standard (the DBC's messages are all extended), and
    // extended ids whose PGN is in no message.
    for id in [0x000, 0x123, 0x7FF] {
        out.push(RawFrame::new_standard(id, &[0xFF; 8]).unwrap());
    }
    for id in [0x0000_0000, 0x18FF_0017, 0x18EA_00FF, 0x1FFF_FFFF] {
        out.push(RawFrame::new_extended(id, &[0xFF; 8]).unwrap());
    }
    // Remote frames, also on the known messages' ids.
    out.push(RawFrame::new_remote(0x123, false, 0).unwrap());
    out.push(RawFrame::new_remote(0x7FF, false, 8).unwrap());
    for msg in ["AMB", "PC"] {
        let id = dbc.0.message_info(dbc.0.message(msg).unwrap()).id;
        out.push(RawFrame::new_remote(id, true, 8).unwrap());
    }
    // Error frames: controller problem (RX warning), bus-off, a bus error
    // (protocol violation: bit stuffing), restarted.
    for (class, data) in [
        (0x004, [0, 0x04, 0, 0, 0, 0, 0, 0]),
        (0x040, [0; 8]),
        (0x008, [0, 0, 0x04, 0, 0, 0, 0, 0]),
        (0x100, [0; 8]),
    ] {
        out.push(RawFrame::new_error(class, data).unwrap());
    }
    // Shuffle (Fisher–Yates).
    for i in (1..out.len()).rev() {
        out.swap(i, rng.gen_range(0..=i));
    }
    out
}

#[test]
fn junk_frames_are_counted_and_survived() {
    let _serial = serial();
    let dbc = Dbc::load();
    let mut d = start("junk");
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    wait_can_open(&mut d, &s);
    let mut bus = Bus::open();
    let mut expected: BTreeMap<&str, u64> = BUCKETS.iter().map(|b| (*b, 0)).collect();

    // Good inputs first: a setpoint to keep.
    let before = drive(&mut d, &mut bus, &rx, &dbc, &WINTER);
    *expected.get_mut("frames_decoded").unwrap() = bus.written;

    let seed = 20240116;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let frames = junk(&dbc, &mut rng);
    for fr in &frames {
        *expected.get_mut(dbc.bucket(fr)).unwrap() += 1;
    }
    // Paced a little so that a daemon on an emulated CPU never finds its
    // socket's receive buffer full (that loss would be the kernel's,
    // invisible to the daemon's counters).
    let t0 = Instant::now();
    for (i, fr) in frames.iter().enumerate() {
        bus.send(fr);
        if i % 25 == 24 {
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let junk_s = t0.elapsed().as_secs_f64();

    // It keeps publishing …
    let seq0 = before["seq"].as_u64().unwrap();
    next_where(&rx, Duration::from_secs(10), |v| v["seq"].as_u64() > Some(seq0))
        .unwrap_or_else(|| panic!("no setpoint after the junk frames\n{}", d.log()));
    // … and, with good frames again, returns to the same setpoint (once
    // the random values on the known ids have aged out of the
    // plausibility check).
    let after = drive(&mut d, &mut bus, &rx, &dbc, &WINTER);
    for k in ["heating_setpoint_c", "cooling_setpoint_c"] {
        assert_eq!(after[k], before[k], "{k} after the junk");
    }
    *expected.get_mut("frames_decoded").unwrap() += bus.written - expected.values().sum::<u64>();

    // Every frame written is counted, each in its bucket.
    let written = bus.written;
    // `frames` counts a frame on arrival, its bucket after the decode: wait
    // for the buckets too, or a status reply between the two sees one short.
    let st = d.wait_status(&s, &format!("frames = {written}"), Duration::from_secs(20), |st| {
        counter(st, "frames") >= written && BUCKETS.iter().map(|b| counter(st, b)).sum::<u64>() >= written
    });
    let c = &st["counters"];
    let got: BTreeMap<&str, u64> = BUCKETS.iter().map(|b| (*b, counter(&st, b))).collect();
    report(&format!(
        "junk: {} junk frames (seed {seed}) among {written} written in all ({junk_s:.2} s for the junk); \
         the daemon counted frames = {}, buckets {:?} (sum {}); samples rejected {}, clamped {}; publishes {}",
        frames.len(),
        counter(&st, "frames"),
        got,
        got.values().sum::<u64>(),
        c["samples_rejected"],
        c["samples_clamped"],
        c["publishes"],
    ));
    assert_eq!(counter(&st, "frames"), written, "frames counted vs written: {c}");
    assert_eq!(
        got.values().sum::<u64>(),
        written,
        "the buckets must sum to frames: {c}"
    );
    assert_eq!(
        got, expected,
        "bucket by bucket, daemon vs the decoder on the frames written"
    );
    assert!(
        expected["frames_bad_dlc"] >= 6
            && expected["frames_remote"] >= 4
            && expected["frames_error"] == 4
            && expected["frames_unknown_id"] >= 200
    );
    d.assert_running();
}
