//! The committed synthetic service-day log: regenerated and compared byte
//! for byte (`UPDATE_SERVICE_DAY=1` rewrites it), and plausible.

use super::*;

fn service_day_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/service-day.log")
}

#[test]
fn service_day_log_is_fresh_and_round_trips() {
    let dec = default_decoder();
    let config = ServiceDayConfig::default();
    let frames = service_day::generate(&dec, &config).unwrap();
    let mut text = Vec::new();
    service_day::write_log(&mut text, &config.interface, &frames).unwrap();
    let path = service_day_path();
    if std::env::var_os("UPDATE_SERVICE_DAY").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    let committed = std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; write it with UPDATE_SERVICE_DAY=1 cargo test --release --test can_decode",
            path.display()
        )
    });
    assert!(
        committed == text,
        "{} is stale: regenerate it with `UPDATE_SERVICE_DAY=1 cargo test --release --test \
         can_decode service_day` and commit it",
        path.display()
    );
    assert_eq!(text, service_day::default_log(&dec).unwrap().into_bytes());

    // Read it back through the parser; every frame decodes, every value
    // within one LSB (half of one, by rounding) of what was meant.
    let file = std::io::BufReader::new(std::fs::File::open(&path).unwrap());
    let mut n = 0;
    let mut last = Timestamp::default();
    for (record, generated) in CandumpReader::new(file).zip(&frames) {
        let record = record.unwrap();
        assert_eq!(record.interface, "vcan0");
        assert!(record.timestamp >= last, "line {}: time goes back", record.line);
        last = record.timestamp;
        assert_eq!(record.timestamp, generated.timestamp);
        let LogFrame::Can(frame) = record.frame else {
            panic!("line {}: not a classic frame", record.line)
        };
        let mut decoded = Vec::new();
        let outcome = dec.decode(&frame, |id, r| decoded.push((id, r)));
        assert!(
            matches!(outcome, DecodeOutcome::Decoded { .. }),
            "line {}: {outcome:?}",
            record.line
        );
        for &(id, want) in &generated.values {
            let got = decoded.iter().find(|(d, _)| *d == id).map(|(_, r)| *r);
            let info = dec.signal_info(id);
            match (want, got) {
                (Expected::Value(w), Some(SignalReading::Value(g))) => assert!(
                    (g - w).abs() <= info.resolution() / 2.0 + 1e-9,
                    "line {}: {} = {g}, meant {w}",
                    record.line,
                    dec.qualified_name(id)
                ),
                (Expected::NotAvailable, Some(SignalReading::NotAvailable)) => {}
                (w, g) => panic!("line {}: {} = {g:?}, meant {w:?}", record.line, dec.qualified_name(id)),
            }
        }
        n += 1;
    }
    assert_eq!(n, frames.len());
    assert!(text.len() < 4_000_000, "the log is {} bytes", text.len());
}

/// The passenger counts of the service day: (time, on board) of type 0,
/// and (time, type, count) of types 1 and 2, in time order, read from the
/// frames' raw bytes (byte 1 the type, byte 2 the count: PGN 64960).
#[allow(clippy::type_complexity)]
fn passenger_counts(
    dec: &Decoder,
    frames: &[service_day::GeneratedFrame],
) -> (Vec<(Timestamp, f64)>, Vec<(Timestamp, f64, f64)>) {
    let pc = dec.message("PC").unwrap();
    let (mut on_board, mut moves) = (Vec::new(), Vec::new());
    for f in frames.iter().filter(|f| dec.match_frame(&f.frame) == Some(pc)) {
        let (kind, n) = (f.frame.data[0], f64::from(f.frame.data[1]));
        match kind {
            0 => on_board.push((f.timestamp, n)),
            1 | 2 => moves.push((f.timestamp, f64::from(kind), n)),
            other => panic!("passenger count type {other} in the service day"),
        }
    }
    (on_board, moves)
}

/// Stops with counts: pairs of an exiting and a boarding report.
fn stops_of(moves: &[(Timestamp, f64, f64)]) -> usize {
    moves.iter().filter(|m| m.1 == 2.0).count()
}

#[test]
fn service_day_is_plausible() {
    let dec = default_decoder();
    let config = ServiceDayConfig::default();
    let frames = service_day::generate(&dec, &config).unwrap();
    let pick = |m: &str, s: &str| {
        let id = dec.signal(m, s).unwrap();
        frames
            .iter()
            .flat_map(move |f| {
                f.values
                    .iter()
                    .filter(move |(i, _)| *i == id)
                    .map(move |(_, v)| (f.timestamp, *v))
            })
            .filter_map(|(t, v)| match v {
                Expected::Value(v) => Some((t, v)),
                Expected::NotAvailable => None,
            })
            .collect::<Vec<_>>()
    };
    let split = config.start.as_micros() + 1200 * 1_000_000 + 60 * 1_000_000;
    let (winter, summer): (Vec<_>, Vec<_>) = pick("AMB", "AmbientAirTemp")
        .into_iter()
        .partition(|(t, _)| t.as_micros() < split);
    assert_eq!((winter.len(), summer.len()), (1200, 1200));
    assert!(winter.iter().all(|(_, v)| (-9.0..=0.0).contains(v)), "winter ambient");
    assert!(summer.iter().all(|(_, v)| (27.0..=35.0).contains(v)), "summer ambient");
    for w in pick("AMB", "AmbientAirTemp").windows(2) {
        if w[1].0.as_micros() - w[0].0.as_micros() < 2_000_000 {
            assert!((w[1].1 - w[0].1).abs() < 0.5, "ambient jumps at {:?}", w[1].0);
        }
    }
    // The counts on board (type 0), at the block starts and every 5th stop;
    // the boardings and exitings (types 1 and 2) at every stop, and what
    // they integrate to between two counts on board: the count on board
    // but for the counter's misses (one boarding at every 7th stop).
    let (on_board, moves) = passenger_counts(&dec, &frames);
    let passengers: Vec<(Timestamp, f64)> = on_board.clone();
    assert!(
        moves.len() >= 2 * stops_of(&moves) && moves.iter().any(|m| m.1 == 2.0),
        "boardings and exitings at each stop"
    );
    let mut integrated: Option<f64> = None;
    let mut drifts = Vec::new();
    let (mut i, mut j) = (0, 0);
    let mut last_t = 0u64;
    while i < on_board.len() || j < moves.len() {
        if j == moves.len() || (i < on_board.len() && on_board[i].0 <= moves[j].0) {
            // (Not across the depot gap between the blocks: a new block.)
            let t = on_board[i].0.as_micros();
            if let Some(x) = integrated.filter(|_| t - last_t < 100_000_000) {
                drifts.push(x - on_board[i].1);
            }
            integrated = Some(on_board[i].1);
            last_t = t;
            i += 1;
        } else {
            let (t, kind, n) = moves[j];
            let x = integrated.expect("a count on board before the first stop");
            integrated = Some(if kind == 1.0 { x + n } else { (x - n).max(0.0) });
            last_t = t.as_micros();
            j += 1;
        }
    }
    assert!(drifts.len() >= 4, "{} re-anchors", drifts.len());
    assert!(drifts.iter().all(|d| (-2.0..=0.0).contains(d)), "drifts {drifts:?}");
    assert!(
        drifts.iter().any(|d| *d < 0.0),
        "the counter's misses show as drift: {drifts:?}"
    );
    let max = passengers.iter().map(|p| p.1).fold(0.0, f64::max);
    assert!(passengers.len() >= 6, "{} counts on board", passengers.len());
    assert!((40.0..=160.0).contains(&max), "peak load {max}");
    let mut sorted: Vec<f64> = passengers.iter().map(|p| p.1).collect();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    assert!((8.0..=40.0).contains(&median), "median load {median}");
    // Doors: open 15–40 s per stop, stops ~1–2 min apart.
    let position = pick("DC1", "PositionOfDoors");
    let mut opened = None;
    let mut stops = Vec::new();
    for &(t, v) in &position {
        match (opened, v == 0.0) {
            (None, true) => opened = Some(t),
            (Some(o), false) => {
                stops.push((o, t));
                opened = None;
            }
            _ => {}
        }
    }
    assert!(stops.len() >= 20, "{} stops", stops.len());
    for (o, c) in &stops {
        let open_s = (c.as_micros() - o.as_micros()) as f64 / 1e6;
        assert!((10.0..=40.5).contains(&open_s), "doors open {open_s} s");
    }
    for w in stops.windows(2) {
        let gap = (w[1].0.as_micros() - w[0].0.as_micros()) as f64 / 1e6;
        assert!(gap >= 55.0, "stops {gap} s apart");
        assert!(gap <= 150.0 || gap > 200.0, "stops {gap} s apart");
    }
    let solar = pick("AMB2", "SolarIntensity");
    let winter_max = solar
        .iter()
        .filter(|(t, _)| t.as_micros() < split)
        .map(|s| s.1)
        .fold(0.0, f64::max);
    let summer_max = solar
        .iter()
        .filter(|(t, _)| t.as_micros() >= split)
        .map(|s| s.1)
        .fold(0.0, f64::max);
    assert!(winter_max < 25.0 && summer_max > 60.0, "{winter_max} {summer_max}");
}
