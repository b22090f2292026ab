//! Property tests: random frames and lines never panic; encode/decode and
//! candump write/parse round-trip.

use super::*;
use crate::test_dbc::test_decoder;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Any frame, valid or not, decodes without panicking, and a decoded
    /// frame reports as many signals as the callback saw.
    #[test]
    fn random_frames_never_panic(
        id in any::<u32>(),
        extended in any::<bool>(),
        remote in any::<bool>(),
        error in any::<bool>(),
        len in 0u8..=12,
        data in any::<[u8; 8]>(),
        j1939_id in any::<bool>(),
    ) {
        let dec = default_decoder();
        let id = if j1939_id { 0x18FE_0000 | (id & 0xFFFF) } else { id };
        let frame = RawFrame { id, extended, remote, error, len, data };
        let mut seen = 0u16;
        let outcome = dec.decode(&frame, |_, r| {
            seen += 1;
            if let SignalReading::Value(v) = r {
                assert!(v.is_finite());
            }
        });
        match outcome {
            DecodeOutcome::Decoded { signals, .. } => prop_assert_eq!(signals, seen),
            _ => prop_assert_eq!(seen, 0),
        }
        let test = test_decoder();
        test.decode(&frame, |_, _| {});
    }

    /// Encoding any in-range physical value and decoding it gives it back
    /// within half an LSB, for every signal of the default DBC.
    #[test]
    fn encode_decode_round_trip(fractions in proptest::collection::vec(0.0f64..=1.0, 47)) {
        let dec = default_decoder();
        for (i, info) in dec.signals().iter().enumerate() {
            let id = dec.signals().iter().position(|s| s == info).map(|_| i).unwrap();
            let sid = dec.signal_in(info.message, &info.name).unwrap();
            prop_assert_eq!(sid.index(), id);
            let lo = info.min.unwrap_or(info.offset);
            let valid_max = info.missing.valid_max().unwrap_or(info.layout.mask()) as f64;
            let hi = info.max.unwrap_or(f64::MAX).min(valid_max * info.factor + info.offset);
            let want = lo + (hi - lo) * fractions[i % fractions.len()];
            let mut enc = dec.encoder(info.message);
            let e = enc.set(sid, want).unwrap();
            prop_assert!(!e.clamped, "{} {want}", info.name);
            let mut got = None;
            dec.decode(&enc.frame(), |s, r| if s == sid { got = Some(r) });
            match got {
                Some(SignalReading::Value(v)) => {
                    prop_assert!((v - want).abs() <= info.resolution() / 2.0 + 1e-9, "{} {want} -> {v}", info.name);
                    prop_assert_eq!(v, e.physical);
                }
                other => prop_assert!(false, "{}: {other:?}", info.name),
            }
        }
    }

    /// Arbitrary text never panics the candump parser.
    #[test]
    fn random_lines_never_panic(line in "\\PC{0,80}") {
        let _ = parse_line(&line, 1);
    }

    /// Near-candump text never panics either (more of the grammar reached).
    #[test]
    fn near_candump_lines_never_panic(
        line in "\\(1[0-9]{0,10}\\.[0-9]{0,7}\\) [a-z0-9]{1,6} [0-9A-Fa-f]{0,9}#{0,3}[0-9A-FRr_.]{0,20}( [RTX])?"
    ) {
        let _ = parse_line(&line, 1);
    }

    /// Whatever candump writes, the parser reads back exactly.
    #[test]
    fn candump_write_parse_round_trip(
        secs in 0u64..10_000_000_000,
        micros in 0u32..1_000_000,
        iface in "[a-z][a-z0-9]{0,14}",
        kind in 0u8..4,
        id in any::<u32>(),
        len in 0u8..=8,
        data in any::<[u8; 8]>(),
    ) {
        let frame = match kind {
            0 => RawFrame::new_standard(id & 0x7FF, &data[..usize::from(len)]),
            1 => RawFrame::new_extended(id & 0x1FFF_FFFF, &data[..usize::from(len)]),
            2 => RawFrame::new_remote(id & 0x1FFF_FFFF, id & 1 == 0, len).map(|mut f| {
                if !f.extended { f.id &= 0x7FF; }
                f
            }),
            _ => RawFrame::new_error(id & 0x1FFF_FFFF, data),
        };
        let frame = frame.or_else(|| RawFrame::new_remote(id & 0x7FF, false, len)).unwrap();
        let mut out = Vec::new();
        let ts = Timestamp::new(secs, micros);
        candump::write_record(&mut out, ts, &iface, &LogFrame::Can(frame)).unwrap();
        let text = String::from_utf8(out).unwrap();
        let record = parse_line(&text, 1).unwrap().unwrap();
        prop_assert_eq!(record.timestamp, ts);
        prop_assert_eq!(&record.interface, &iface);
        prop_assert_eq!(record.frame, LogFrame::Can(frame));
    }
}
