//! A small test database: Intel and Motorola signals at odd start bits,
//! floats, multiplexing, J1939 PGN matching, every outcome bucket, and the
//! DBC loader's errors.

use super::*;

/// Intel and Motorola at odd start bits, signed, float and multiplexed
/// signals, an 11-bit message and J1939 PDU1, in a small test database.
const TEST_DBC: &str = r#"VERSION ""

NS_ :
	CM_
	SIG_VALTYPE_

BS_:

BU_: A B

BO_ 291 ODD: 8 A
 SG_ IntelOdd : 3|12@1+ (1,0) [0|4095] "" B
 SG_ MotoOdd : 21|10@0+ (1,0) [0|1023] "" B
 SG_ MotoSigned : 35|12@0- (0.5,-10) [0|0] "V" B
 SG_ IntelSigned : 49|7@1- (1,0) [-64|63] "" B

BO_ 292 FLOATS: 8 A
 SG_ IntelFloat : 0|32@1- (1,0) [0|0] "" B
 SG_ MotoFloat : 39|32@0- (2,1) [0|0] "" B

BO_ 293 MUX: 4 A
 SG_ Selector M : 0|8@1+ (1,0) [0|255] "" B
 SG_ WideValue m0 : 8|16@1+ (0.1,0) [0|6553.5] "" B
 SG_ NarrowValue m1 : 8|8@1- (1,0) [-128|127] "" B
 SG_ Always : 24|8@1+ (1,0) [0|255] "" B

BO_ 256 SHORT: 4 A
 SG_ Word : 16|16@1+ (1,0) [0|65535] "" B

BO_ 2565808407 PROP_A: 8 A
 SG_ Payload : 0|8@1+ (1,0) [0|255] "" B

BO_ 2566845719 AMB_IC: 8 A
 SG_ Ambient : 24|16@1+ (0.03125,-273) [-273|1734.96875] "degC" B

BO_ 2566845729 AMB_BCM: 8 A
 SG_ Ambient : 24|16@1+ (0.03125,-273) [-273|1734.96875] "degC" B

SIG_VALTYPE_ 292 IntelFloat : 1;
SIG_VALTYPE_ 292 MotoFloat : 1;
"#;

pub(crate) fn test_decoder() -> Decoder {
    Decoder::from_dbc_str(TEST_DBC, "test.dbc").expect("the test DBC compiles")
}

#[test]
fn intel_and_motorola_at_odd_start_bits() {
    let dec = test_decoder();
    // IntelOdd 3|12@1+ = 0xABC: bits 3..=14, 0xABC << 3 = 0x55E0 → byte 1
    //   0xE0, byte 2 0x55.
    // MotoOdd 21|10@0+ = 0x2D9 = 10 1101 1001: MSB at byte 3 bit 5: byte 3
    //   bits 5..0 = 101101 (0x2D), byte 4 bits 7..4 = 1001 (0x90).
    // MotoSigned 35|12@0- raw −100 = 0xF9C: byte 5 bits 3..0 = 0xF, byte 6
    //   = 0x9C; × 0.5 − 10 = −60 V.
    // IntelSigned 49|7@1- raw −5 = 111 1011: bits 49..=55 → byte 7 = 0xF6.
    let f = RawFrame::new_standard(291, &[0xE0, 0x55, 0x2D, 0x90, 0x0F, 0x9C, 0xF6, 0x00]).unwrap();
    assert_value(reading(&dec, &f, "ODD.IntelOdd"), f64::from(0xABC), "IntelOdd");
    assert_value(reading(&dec, &f, "ODD.MotoOdd"), f64::from(0x2D9), "MotoOdd");
    assert_value(reading(&dec, &f, "ODD.MotoSigned"), -60.0, "MotoSigned");
    assert_value(reading(&dec, &f, "ODD.IntelSigned"), -5.0, "IntelSigned");
    // No J1939 semantics on an 11-bit message: all ones is a number.
    let ones = RawFrame::new_standard(291, &[0xFF; 8]).unwrap();
    assert_value(reading(&dec, &ones, "ODD.IntelOdd"), 4095.0, "ones");
    assert_value(reading(&dec, &ones, "ODD.MotoSigned"), -10.5, "ones");
    // The encoder writes the same bytes.
    let m = dec.message("ODD").unwrap();
    let mut enc = dec.encoder(m);
    for (name, v) in [
        ("IntelOdd", f64::from(0xABC)),
        ("MotoOdd", f64::from(0x2D9)),
        ("MotoSigned", -60.0),
        ("IntelSigned", -5.0),
    ] {
        enc.set(dec.signal("ODD", name).unwrap(), v).unwrap();
    }
    assert_eq!(enc.frame(), f);
    // The signals' needs: MotoOdd ends in byte 4, IntelSigned in byte 7.
    assert_eq!(dec.message_info(m).needed_len, 7);
    let seven = RawFrame::new_standard(291, &f.data[..7]).unwrap();
    assert!(matches!(
        dec.decode(&seven, |_, _| {}),
        DecodeOutcome::Decoded { signals: 4, .. }
    ));
}

#[test]
fn ieee_float_signals_both_byte_orders() {
    let dec = test_decoder();
    // IntelFloat: 1.5f32 = 0x3FC00000 little-endian in bytes 1–4.
    // MotoFloat 39|32@0-: MSB at byte 5 bit 7, bytes 5–8 big-endian;
    //   −2.25f32 = 0xC0100000; × 2 + 1 = −3.5.
    let f = RawFrame::new_standard(292, &[0x00, 0x00, 0xC0, 0x3F, 0xC0, 0x10, 0x00, 0x00]).unwrap();
    assert_value(reading(&dec, &f, "FLOATS.IntelFloat"), 1.5, "IntelFloat");
    assert_value(reading(&dec, &f, "FLOATS.MotoFloat"), -3.5, "MotoFloat");
    // NaN is never a value.
    let nan = RawFrame::new_standard(292, &[0x00, 0x00, 0xC0, 0x7F, 0x7F, 0x80, 0x00, 0x00]).unwrap();
    assert_eq!(reading(&dec, &nan, "FLOATS.IntelFloat"), SignalReading::Error);
    assert_eq!(reading(&dec, &nan, "FLOATS.MotoFloat"), SignalReading::Error);
}

#[test]
fn multiplexed_signals_follow_the_selector() {
    let dec = test_decoder();
    let f = RawFrame::new_standard(293, &[0, 0x10, 0x27, 7]).unwrap();
    let (outcome, got) = decode_all(&dec, &f);
    assert!(matches!(outcome, DecodeOutcome::Decoded { signals: 3, .. }));
    let names: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["MUX.Selector", "MUX.WideValue", "MUX.Always"]);
    assert_value(got[1].1, 1000.0, "0x2710 × 0.1");
    let f = RawFrame::new_standard(293, &[1, 0xF0, 0x27, 7]).unwrap();
    let (_, got) = decode_all(&dec, &f);
    let names: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["MUX.Selector", "MUX.NarrowValue", "MUX.Always"]);
    assert_value(got[1].1, -16.0, "0xF0 signed");
    let f = RawFrame::new_standard(293, &[9, 0, 0, 7]).unwrap();
    assert!(matches!(
        dec.decode(&f, |_, _| {}),
        DecodeOutcome::Decoded { signals: 2, .. }
    ));
}

#[test]
fn j1939_messages_match_by_pgn() {
    let dec = default_decoder();
    let amb = dec.message("AMB").unwrap();
    // AMB from any priority and source address.
    for id in [0x18FE_F517, 0x18FE_F500, 0x0CFE_F521, 0x1CFE_F5FE, 0x00FE_F500] {
        let f = ext(id, &[0xFF, 0xFF, 0xFF, 0xC0, 0x22, 0xFF, 0xFF, 0xFF]);
        assert_eq!(dec.match_frame(&f), Some(amb), "{id:08X}");
        assert_value(reading(&dec, &f, "AMB.AmbientAirTemp"), 5.0, "AMB");
    }
    // A neighbouring PGN (CCVS 65265) and data page 1 are other PGs.
    for id in [0x18FE_F100, 0x19FE_F517] {
        assert_eq!(dec.match_frame(&ext(id, &[0; 8])), None, "{id:08X}");
    }
    // The same number as an 11-bit id is not J1939.
    assert_eq!(dec.match_frame(&RawFrame::new_standard(0x517, &[0; 8]).unwrap()), None);

    let dec = test_decoder();
    // PDU1 (PF 0xEF < 240): the destination byte is not part of the PGN.
    let prop = dec.message("PROP_A").unwrap();
    assert_eq!(dec.message_info(prop).pgn, Some(0xEF00));
    for id in [0x18EF_2117, 0x18EF_0017, 0x1CEF_FF42, 0x00EF_2100] {
        assert_eq!(dec.match_frame(&ext(id, &[1; 8])), Some(prop), "{id:08X}");
    }
    assert_eq!(dec.match_frame(&ext(0x18EE_2117, &[1; 8])), None);
    // Two senders of one PGN: the exact id picks its message; a third
    // sender gets the first in file order.
    let ic = dec.message("AMB_IC").unwrap();
    let bcm = dec.message("AMB_BCM").unwrap();
    assert_eq!(dec.match_frame(&ext(0x18FE_F517, &[0; 8])), Some(ic));
    assert_eq!(dec.match_frame(&ext(0x18FE_F521, &[0; 8])), Some(bcm));
    assert_eq!(dec.match_frame(&ext(0x0CFE_F521, &[0; 8])), Some(ic));
    assert_eq!(dec.match_frame(&ext(0x18FE_F533, &[0; 8])), Some(ic));
}

#[test]
fn every_frame_lands_in_one_bucket() {
    let dec = test_decoder();
    let none = |_: SignalId, _: SignalReading| panic!("no signal expected");
    // Wrong DLC: SHORT needs 4 bytes.
    let f = RawFrame::new_standard(256, &[1, 2, 3]).unwrap();
    let short = dec.message("SHORT").unwrap();
    assert_eq!(
        dec.decode(&f, none),
        DecodeOutcome::WrongDlc {
            message: short,
            needed_len: 4,
            got_len: 3
        }
    );
    let f = RawFrame::new_standard(256, &[]).unwrap();
    assert!(matches!(
        dec.decode(&f, none),
        DecodeOutcome::WrongDlc { got_len: 0, .. }
    ));
    // Longer than the DBC length is fine.
    let f = RawFrame::new_standard(256, &[1, 2, 0x34, 0x12, 5, 6, 7, 8]).unwrap();
    assert_value(reading(&dec, &f, "SHORT.Word"), 4660.0, "0x1234");
    // Unknown ids.
    assert_eq!(
        dec.decode(&RawFrame::new_standard(0x7FF, &[0; 8]).unwrap(), none),
        DecodeOutcome::UnknownId
    );
    assert_eq!(dec.decode(&ext(0x1234_5678, &[0; 8]), none), DecodeOutcome::UnknownId);
    // 256 as a 29-bit id is not SHORT.
    assert_eq!(dec.decode(&ext(256, &[0; 8]), none), DecodeOutcome::UnknownId);
    // Error and remote frames, even with a known id.
    let err = RawFrame::new_error(0x004, [0, 0x0C, 0, 0, 0, 0, 0, 0]).unwrap();
    assert_eq!(dec.decode(&err, none), DecodeOutcome::ErrorFrame);
    let err_known = RawFrame::new_error(256, [0; 8]).unwrap();
    assert_eq!(dec.decode(&err_known, none), DecodeOutcome::ErrorFrame);
    let rtr = RawFrame::new_remote(256, false, 4).unwrap();
    assert_eq!(dec.decode(&rtr, none), DecodeOutcome::RemoteFrame);
    // Not classic CAN.
    let mut bad = RawFrame::new_standard(256, &[1, 2, 3, 4]).unwrap();
    bad.len = 9;
    assert_eq!(dec.decode(&bad, none), DecodeOutcome::Invalid);
    bad.len = 4;
    bad.id = 0x800;
    assert_eq!(dec.decode(&bad, none), DecodeOutcome::Invalid);
}

#[test]
fn dbc_errors_name_the_file_and_line() {
    let err = Decoder::from_dbc_str(
        "VERSION \"\"\n\nBO_ 1 X: 8 A\n SG_ S : 0|8@1+ (1,0) [0|1 \"\" B\n",
        "bad.dbc",
    )
    .unwrap_err();
    assert_eq!((err.path.as_str(), err.line), ("bad.dbc", Some(4)), "{err}");
    assert!(err.to_string().starts_with("bad.dbc:4: DBC syntax error"), "{err}");

    let cases = [
        (
            "BO_ 1 X: 2 A\n SG_ S : 8|16@1+ (1,0) [0|0] \"\" B\n",
            2,
            "needs 3 bytes but message X is 2 bytes long",
        ),
        ("BO_ 1 X: 8 A\n SG_ S : 60|8@1+ (1,0) [0|0] \"\" B\n", 2, "past the end"),
        ("BO_ 1 X: 8 A\n SG_ S : 0|8@1+ (0,0) [0|0] \"\" B\n", 2, "factor 0"),
        (
            "BO_ 1 X: 8 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\n\nBO_ 1 Y: 8 A\n SG_ T : 0|8@1+ (1,0) [0|0] \"\" B\n",
            4,
            "already used by message X",
        ),
        (
            "BO_ 1 X: 8 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\n SG_ S : 8|8@1+ (1,0) [0|0] \"\" B\n",
            2,
            "defined twice",
        ),
        (
            "BO_ 419360000 X: 8 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\n",
            1,
            "no extended flag",
        ),
        (
            "BO_ 1 X: 8 A\n SG_ S m1 : 0|8@1+ (1,0) [0|0] \"\" B\n",
            2,
            "no multiplexor",
        ),
    ];
    for (text, line, needle) in cases {
        let err = Decoder::from_dbc_str(text, "case.dbc").unwrap_err();
        assert_eq!(err.line, Some(line), "{err}");
        assert!(err.to_string().contains(needle), "`{err}` lacks `{needle}`");
        assert!(err.to_string().starts_with(&format!("case.dbc:{line}: ")), "{err}");
    }
    let err = Decoder::from_dbc_file("/nonexistent/bus.dbc").unwrap_err();
    assert!(
        err.to_string().starts_with("/nonexistent/bus.dbc: cannot read"),
        "{err}"
    );

    // CAN FD messages are skipped with a warning, not refused.
    let dec = Decoder::from_dbc_str(
        "BO_ 1 FD: 64 A\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\n\nBO_ 2 OK: 8 A\n SG_ T : 0|8@1+ (1,0) [0|0] \"\" B\n",
        "fd.dbc",
    )
    .unwrap();
    assert_eq!(dec.messages().len(), 1);
    assert!(
        dec.warnings()[0].contains("FD (64 bytes) skipped"),
        "{:?}",
        dec.warnings()
    );
}

#[test]
fn j1939_detection_follows_the_dbc_attributes() {
    let body = "BO_ 2566845719 AMB: 8 A\n SG_ T : 24|16@1+ (0.03125,-273) [0|0] \"\" B\n\n\
                BO_ 2566845720 OTHER: 8 A\n SG_ T : 24|16@1+ (0.03125,-273) [0|0] \"\" B\n\n";
    let attrs = "BA_DEF_  \"ProtocolType\" STRING ;\n\
                 BA_DEF_ BO_  \"VFrameFormat\" ENUM  \"StandardCAN\",\"ExtendedCAN\",\"reserved\",\"J1939PG\";\n";
    // No attributes: every 29-bit message is J1939.
    let plain = Decoder::from_dbc_str(body, "plain.dbc").unwrap();
    assert!(plain.messages().iter().all(|m| m.j1939));
    // ProtocolType other than J1939: exact ids, no n/a ranges ...
    let text = format!("{body}{attrs}BA_ \"ProtocolType\" \"\";\n");
    let canopen = Decoder::from_dbc_str(&text, "p.dbc").unwrap();
    assert!(canopen.messages().iter().all(|m| !m.j1939));
    let f = ext(0x18FE_F517, &[0xFF; 8]);
    assert_value(reading(&canopen, &f, "AMB.T"), 65535.0 * 0.03125 - 273.0, "no J1939");
    assert_eq!(canopen.match_frame(&ext(0x18FE_F500, &[0xFF; 8])), None);
    // ... unless the message says J1939PG (enum index 3).
    let text = format!("{text}BA_ \"VFrameFormat\" BO_ 2566845719 3;\n");
    let mixed = Decoder::from_dbc_str(&text, "m.dbc").unwrap();
    let flags: Vec<bool> = mixed.messages().iter().map(|m| m.j1939).collect();
    assert_eq!(flags, [true, false]);
    assert_eq!(reading(&mixed, &f, "AMB.T"), SignalReading::NotAvailable);
    // ProtocolType J1939, one message marked ExtendedCAN.
    let text = format!("{body}{attrs}BA_ \"ProtocolType\" \"J1939\";\nBA_ \"VFrameFormat\" BO_ 2566845720 1;\n");
    let dec = Decoder::from_dbc_str(&text, "j.dbc").unwrap();
    let flags: Vec<bool> = dec.messages().iter().map(|m| m.j1939).collect();
    assert_eq!(flags, [true, false]);
}
