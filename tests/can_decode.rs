//! The CAN decoding path without a socket: hand-computed frames for every
//! signal of the default DBC (`config/bus.dbc`), Intel and Motorola
//! signals at odd start bits from a small test DBC, J1939 PGN matching,
//! every outcome bucket, the candump parser and writer, the encoder, and
//! the committed synthetic service-day log (regenerated and compared byte
//! for byte; `UPDATE_SERVICE_DAY=1` rewrites it).
//!
//! Hand computations are in the comments next to each frame: byte n is
//! `data[n - 1]`, DBC bit b is bit b % 8 of byte b / 8 (0-based).

use std::path::PathBuf;

use hvac_setpoint::can::candump::{self, parse_line};
use hvac_setpoint::can::{
    CandumpReader, DEFAULT_DBC, DEFAULT_DBC_PATH, DecodeOutcome, Decoder, LogFrame, RawFrame, SignalId, SignalReading,
    Timestamp,
};
use hvac_setpoint::sim::service_day::{self, Expected, ServiceDayConfig};
use proptest::prelude::*;

fn default_decoder() -> Decoder {
    Decoder::from_dbc_str(DEFAULT_DBC, DEFAULT_DBC_PATH).expect("the default DBC compiles")
}

fn ext(id: u32, data: &[u8]) -> RawFrame {
    RawFrame::new_extended(id, data).expect("valid frame")
}

/// Decode a frame into (qualified signal name, reading) pairs.
fn decode_all(dec: &Decoder, frame: &RawFrame) -> (DecodeOutcome, Vec<(String, SignalReading)>) {
    let mut got = Vec::new();
    let outcome = dec.decode(frame, |id, r| got.push((dec.qualified_name(id), r)));
    (outcome, got)
}

fn reading(dec: &Decoder, frame: &RawFrame, name: &str) -> SignalReading {
    let (outcome, got) = decode_all(dec, frame);
    assert!(
        matches!(outcome, DecodeOutcome::Decoded { .. }),
        "{frame:?}: {outcome:?}"
    );
    got.into_iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("{name} not decoded from {frame:?}"))
        .1
}

fn assert_value(r: SignalReading, want: f64, what: &str) {
    match r {
        SignalReading::Value(v) => assert!((v - want).abs() < 1e-9, "{what}: decoded {v}, expected {want}"),
        other => panic!("{what}: decoded {other:?}, expected {want}"),
    }
}

#[test]
fn default_dbc_compiles_cleanly() {
    let dec = default_decoder();
    assert!(dec.warnings().is_empty(), "{:?}", dec.warnings());
    let summary: Vec<(String, u32, Option<u32>, bool, usize)> = dec
        .messages()
        .iter()
        .map(|m| (m.name.clone(), m.id, m.pgn, m.j1939, m.signals.len()))
        .collect();
    assert_eq!(
        summary,
        vec![
            ("AMB".into(), 0x18FE_F517, Some(65269), true, 5),
            ("AMB2".into(), 0x18FD_E019, Some(64992), true, 2),
            ("DC1".into(), 0x18FE_4E21, Some(65102), true, 3),
            ("DC2".into(), 0x18FD_A521, Some(64933), true, 30),
            ("PC".into(), 0x18FD_C021, Some(64960), true, 2),
            ("AAI".into(), 0x18FE_8C19, Some(65164), true, 1),
            // PDU1: the PGN has PS = 0 (the destination address).
            ("CM1".into(), 0x18E0_1927, Some(57344), true, 2),
            ("HVAC_SETPOINT".into(), 0x18FF_5027, Some(65360), true, 6),
        ]
    );
    // Issue 12's SPNs where the issue puts them.
    for (spn, message, signal, start_byte) in [
        (3043, "PC", "PassengerCountType", 0),
        (3047, "PC", "PatronCount", 1),
        (354, "AAI", "RelativeHumidity", 6),
        (986, "CM1", "RequestedPercentFanSpeed", 0),
        (1691, "CM1", "CabInteriorTempCommand", 1),
        (170, "AMB", "CabInteriorTemp", 1),
    ] {
        let id = dec.signal_by_spn(spn).unwrap_or_else(|| panic!("SPN {spn}"));
        assert_eq!(Some(id), dec.signal(message, signal), "SPN {spn}");
        let layout = dec.signal_info(id).layout;
        assert!(layout.little_endian, "SPN {spn}: Intel byte order");
        assert_eq!(
            layout.shift / 8,
            start_byte,
            "SPN {spn} in data byte {}",
            start_byte + 1
        );
    }
    // SPN attributes, units and lookups by PGN and SPN.
    let ambient = dec.signal("AMB", "AmbientAirTemp").unwrap();
    assert_eq!(dec.signal_info(ambient).spn, Some(171));
    assert_eq!(dec.signal_info(ambient).unit, "degC");
    assert_eq!(dec.signal_by_pgn(65269, "AmbientAirTemp"), Some(ambient));
    assert_eq!(dec.signal_by_spn(171), Some(ambient));
    assert_eq!(dec.signal_by_spn(3413), dec.signal("DC2", "OpenStatusDoor1"));
    assert_eq!(dec.signal_by_spn(3441), dec.signal("DC2", "EnableStatusDoor10"));
    assert_eq!(dec.signal("AMB", "NoSuchSignal"), None);
    assert_eq!(dec.signal("NoSuchMessage", "AmbientAirTemp"), None);
    // The file on disk is the built-in text.
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/bus.dbc");
    let from_file = Decoder::from_dbc_file(&path).unwrap();
    assert_eq!(from_file.signals(), dec.signals());
}

#[test]
fn amb_hand_computed() {
    let dec = default_decoder();
    // byte 1 0xC1 = 193 × 0.5 = 96.5 kPa; bytes 2–3 0x2320 = 8992 × 0.03125
    // − 273 = 8 °C; bytes 4–5 0x22C0 = 8896 → 5 °C; byte 6 0x28 = 40 − 40 =
    // 0 °C; bytes 7–8 0x2400 = 9216 → 15 °C.
    let f = ext(0x18FE_F517, &[0xC1, 0x20, 0x23, 0xC0, 0x22, 0x28, 0x00, 0x24]);
    let (outcome, got) = decode_all(&dec, &f);
    assert_eq!(
        outcome,
        DecodeOutcome::Decoded {
            message: dec.message("AMB").unwrap(),
            signals: 5
        }
    );
    let want = [
        ("AMB.BarometricPressure", 96.5),
        ("AMB.CabInteriorTemp", 8.0),
        ("AMB.AmbientAirTemp", 5.0),
        ("AMB.AirInletTemp", 0.0),
        ("AMB.RoadSurfaceTemp", 15.0),
    ];
    for ((name, r), (want_name, want)) in got.iter().zip(want) {
        assert_eq!(name, want_name);
        assert_value(*r, want, name);
    }
    // The −273 offset: raw 0 is −273 °C exactly; −7.5 °C is raw 8496 = 0x2130.
    let f = ext(0x18FE_F517, &[0xFF, 0xFF, 0xFF, 0x00, 0x00, 0xFF, 0xFF, 0xFF]);
    assert_value(reading(&dec, &f, "AMB.AmbientAirTemp"), -273.0, "raw 0");
    let f = ext(0x18FE_F517, &[0xFF, 0xFF, 0xFF, 0x30, 0x21, 0xFF, 0xFF, 0xFF]);
    assert_value(reading(&dec, &f, "AMB.AmbientAirTemp"), -7.5, "raw 0x2130");
    // 0xFAFF is the largest valid 2-byte value: 64255 × 0.03125 − 273.
    let f = ext(0x18FE_F517, &[0xFF, 0xFF, 0xFF, 0xFF, 0xFA, 0xFF, 0xFF, 0xFF]);
    assert_value(reading(&dec, &f, "AMB.AmbientAirTemp"), 1734.96875, "0xFAFF");
    // J1939 n/a and error codes are not numbers.
    for (lo, hi, want) in [
        (0xFF, 0xFF, SignalReading::NotAvailable),
        (0x00, 0xFF, SignalReading::NotAvailable),
        (0x00, 0xFE, SignalReading::Error),
        (0xFF, 0xFE, SignalReading::Error),
        (0x00, 0xFB, SignalReading::Error), // parameter-specific indicator
        (0x00, 0xFC, SignalReading::Error), // reserved
    ] {
        let f = ext(0x18FE_F517, &[0x00, lo, hi, lo, hi, 0xFF, lo, hi]);
        for name in ["AMB.CabInteriorTemp", "AMB.AmbientAirTemp", "AMB.RoadSurfaceTemp"] {
            assert_eq!(reading(&dec, &f, name), want, "{name} {hi:02X}{lo:02X}");
        }
        assert_eq!(reading(&dec, &f, "AMB.AirInletTemp"), SignalReading::NotAvailable);
        assert_value(reading(&dec, &f, "AMB.BarometricPressure"), 0.0, "0x00");
    }
    let f = ext(0x18FE_F517, &[0xFE, 0, 0, 0, 0, 0xFA, 0, 0]);
    assert_eq!(reading(&dec, &f, "AMB.BarometricPressure"), SignalReading::Error);
    assert_value(reading(&dec, &f, "AMB.AirInletTemp"), 210.0, "0xFA");
}

#[test]
fn amb2_hand_computed() {
    let dec = default_decoder();
    // byte 1 0xFA = 250 × 0.4 = 100 %; byte 2 0xAF = 175 × 0.4 = 70 mW/cm².
    let f = ext(0x18FD_E019, &[0xFA, 0xAF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert_value(reading(&dec, &f, "AMB2.SolarIntensity"), 100.0, "0xFA");
    assert_value(reading(&dec, &f, "AMB2.SolarSensorMax"), 70.0, "0xAF");
    let f = ext(0x18FD_E019, &[0x2D, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert_value(reading(&dec, &f, "AMB2.SolarIntensity"), 18.0, "0x2D");
    assert_eq!(reading(&dec, &f, "AMB2.SolarSensorMax"), SignalReading::NotAvailable);
    let f = ext(0x18FD_E019, &[0xFE, 0x00, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert_eq!(reading(&dec, &f, "AMB2.SolarIntensity"), SignalReading::Error);
    assert_value(reading(&dec, &f, "AMB2.SolarSensorMax"), 0.0, "0x00");
}

#[test]
fn dc1_hand_computed_with_value_table() {
    let dec = default_decoder();
    let position = dec.signal("DC1", "PositionOfDoors").unwrap();
    // byte 1 = 0xF2: bits 1–4 = 2 (all closed), bits 5–6 = 11 (n/a), bits
    // 7–8 = 11 (n/a): the frame of the rig's canplayer test.
    let f = ext(0x18FE_4E00, &[0xF2, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    let r = reading(&dec, &f, "DC1.PositionOfDoors");
    assert_value(r, 2.0, "0xF2");
    assert_eq!(dec.label(position, 2.0), Some("All doors closed"));
    assert_eq!(
        reading(&dec, &f, "DC1.RampWheelchairLiftPosition"),
        SignalReading::NotAvailable
    );
    assert_eq!(reading(&dec, &f, "DC1.Status2OfDoors"), SignalReading::NotAvailable);
    // 0x40 = 01 00 0000: position 0 (a door open), ramp 0 (inside), doors
    // enabled 1.
    let f = ext(0x18FE_4E21, &[0x40, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert_value(reading(&dec, &f, "DC1.PositionOfDoors"), 0.0, "0x40");
    assert_eq!(dec.label(position, 0.0), Some("At least one door open"));
    assert_value(reading(&dec, &f, "DC1.RampWheelchairLiftPosition"), 0.0, "0x40");
    assert_value(reading(&dec, &f, "DC1.Status2OfDoors"), 1.0, "0x40");
    // 0x11: position 1 (closing last door), ramp 1 (out).
    let f = ext(0x18FE_4E21, &[0x11, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert_value(reading(&dec, &f, "DC1.PositionOfDoors"), 1.0, "0x11");
    assert_eq!(dec.label(position, 1.0), Some("Closing last door"));
    assert_value(reading(&dec, &f, "DC1.RampWheelchairLiftPosition"), 1.0, "0x11");
    // 4-bit field: 14 error, 15 n/a; 2-bit fields: 10 error.
    let f = ext(0x18FE_4E21, &[0xAE, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert_eq!(reading(&dec, &f, "DC1.PositionOfDoors"), SignalReading::Error);
    assert_eq!(
        reading(&dec, &f, "DC1.RampWheelchairLiftPosition"),
        SignalReading::Error
    );
    assert_eq!(reading(&dec, &f, "DC1.Status2OfDoors"), SignalReading::Error);
    let f = ext(0x18FE_4E21, &[0x0F, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert_eq!(reading(&dec, &f, "DC1.PositionOfDoors"), SignalReading::NotAvailable);
    assert_eq!(dec.label(position, 5.0), None);
}

#[test]
fn dc2_hand_computed() {
    let dec = default_decoder();
    // byte 1 = 0x54 = 01 01 01 00: door 1 lock 00, open 01, enable 01; door
    // 2 lock 01. byte 2 = 0xE4 = 11 10 01 00: door 2 open 00, enable 01;
    // door 3 lock 10 (error), open 11 (n/a). byte 8 = 0xF1: door 10 open
    // (bits 56–57) 01, enable (58–59) 00.
    let f = ext(0x18FD_A521, &[0x54, 0xE4, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xF1]);
    let v = |name: &str| reading(&dec, &f, &format!("DC2.{name}"));
    assert_value(v("LockStatusDoor1"), 0.0, "lock 1");
    assert_value(v("OpenStatusDoor1"), 1.0, "open 1");
    assert_value(v("EnableStatusDoor1"), 1.0, "enable 1");
    assert_value(v("LockStatusDoor2"), 1.0, "lock 2");
    assert_value(v("OpenStatusDoor2"), 0.0, "open 2");
    assert_value(v("EnableStatusDoor2"), 1.0, "enable 2");
    assert_eq!(v("LockStatusDoor3"), SignalReading::Error);
    assert_eq!(v("OpenStatusDoor3"), SignalReading::NotAvailable);
    assert_eq!(v("EnableStatusDoor9"), SignalReading::NotAvailable);
    assert_eq!(v("LockStatusDoor10"), SignalReading::NotAvailable);
    assert_value(v("OpenStatusDoor10"), 1.0, "open 10");
    assert_value(v("EnableStatusDoor10"), 0.0, "enable 10");
    let open1 = dec.signal("DC2", "OpenStatusDoor1").unwrap();
    assert_eq!(dec.label(open1, 1.0), Some("Open"));
    // DC2 needs all 8 bytes (door 10 sits in byte 8).
    let short = ext(0x18FD_A521, &[0x54, 0xE4, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert!(matches!(
        dec.decode(&short, |_, _| panic!("nothing decoded")),
        DecodeOutcome::WrongDlc {
            needed_len: 8,
            got_len: 7,
            ..
        }
    ));
}

#[test]
fn passenger_counter_hand_computed() {
    let dec = default_decoder();
    // byte 2 = 0x13 = 19 passengers (the rig's canplayer frame sends 0x11).
    for (byte, want) in [(0x13u8, Some(19.0)), (0x00, Some(0.0)), (0xFA, Some(250.0))] {
        let f = ext(0x18FD_C021, &[0xFF, byte, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
        assert_value(reading(&dec, &f, "PC.PatronCount"), want.unwrap(), "count");
    }
    let f = ext(0x18FD_C000, &[0xFF, 0xFB, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert_eq!(reading(&dec, &f, "PC.PatronCount"), SignalReading::Error);
    let f = ext(0x18FD_C000, &[0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert_eq!(reading(&dec, &f, "PC.PatronCount"), SignalReading::NotAvailable);
}

#[test]
fn hvac_setpoint_encodes_to_the_hand_computed_frame() {
    let dec = default_decoder();
    let m = dec.message("HVAC_SETPOINT").unwrap();
    let s = |name: &str| dec.signal("HVAC_SETPOINT", name).unwrap();
    let mut enc = dec.encoder(m);
    // 20 °C → (20 + 273) / 0.03125 = 9376 = 0x24A0 → A0 24.
    // 24.5 °C → 9520 = 0x2530 → 30 25. Mode 1, panels 01, bits 38–39 unused
    // (11): byte 5 = 11 01 0001 = 0xD1. Status 0 with bits 44–47 unused:
    // 0xF0. 3456 W = 0x0D80 → 80 0D.
    let h = enc.set(s("HeatingSetpoint"), 20.0).unwrap();
    assert_eq!((h.raw, h.clamped), (0x24A0, false));
    enc.set(s("CoolingSetpoint"), 24.5).unwrap();
    enc.set(s("Mode"), 1.0).unwrap();
    enc.set(s("RadiantPanels"), 1.0).unwrap();
    enc.set(s("Status"), 0.0).unwrap();
    enc.set(s("ExpectedPower"), 3456.0).unwrap();
    let frame = enc.frame();
    assert_eq!(frame.id, 0x18FF_5027);
    assert!(frame.extended);
    assert_eq!(frame.payload(), &[0xA0, 0x24, 0x30, 0x25, 0xD1, 0xF0, 0x80, 0x0D]);
    assert_value(reading(&dec, &frame, "HVAC_SETPOINT.CoolingSetpoint"), 24.5, "cool");
    assert_value(reading(&dec, &frame, "HVAC_SETPOINT.ExpectedPower"), 3456.0, "W");
    // Another source address and priority; still the same PGN.
    enc.source_address(0x42).unwrap().priority(3).unwrap();
    assert_eq!(enc.frame().id, 0x0CFF_5042);
    assert_eq!(dec.match_frame(&enc.frame()), Some(m));
    // Clamping: never an n/a or error code by accident, never NaN.
    let p = enc.set(s("ExpectedPower"), 1e9).unwrap();
    assert_eq!((p.raw, p.clamped), (0xFAFF, true));
    let p = enc.set(s("ExpectedPower"), -5.0).unwrap();
    assert_eq!((p.raw, p.clamped, p.physical), (0, true, 0.0));
    let mode = enc.set(s("Mode"), 15.0).unwrap();
    assert_eq!((mode.raw, mode.clamped), (13, true));
    assert!(enc.set(s("Mode"), f64::NAN).is_err());
    enc.set_not_available(s("Mode")).unwrap();
    assert_eq!(
        reading(&dec, &enc.frame(), "HVAC_SETPOINT.Mode"),
        SignalReading::NotAvailable
    );
    enc.set_error(s("HeatingSetpoint")).unwrap();
    assert_eq!(
        reading(&dec, &enc.frame(), "HVAC_SETPOINT.HeatingSetpoint"),
        SignalReading::Error
    );
    // A signal of another message is refused.
    assert!(enc.set(dec.signal("AMB", "AmbientAirTemp").unwrap(), 1.0).is_err());
}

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

fn test_decoder() -> Decoder {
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

#[test]
fn candump_errors_carry_line_numbers() {
    let log = "(1700000000.000000) vcan0 18FEF517#FFFFFFC022FFFFFF\n\
               (1700000000.100000) vcan0 18FEF517#FFFFFFC022FFFFFF\n\
               \n\
               (1700000000.200000) vcan0 18FEF517FFFFFFC022FFFFFF\n\
               (1700000000.300000) vcan0 123##01122\n";
    let results: Vec<_> = CandumpReader::new(log.as_bytes()).collect();
    assert_eq!(results.len(), 4);
    assert!(results[0].is_ok() && results[1].is_ok());
    let err = results[2].as_ref().unwrap_err();
    assert_eq!(err.line(), 4);
    assert!(err.to_string().starts_with("line 4: expected `ID#DATA`"), "{err}");
    // An FD frame is a record, reported as such.
    let fd = results[3].as_ref().unwrap();
    assert!(matches!(fd.frame, LogFrame::Fd(_)));
    assert_eq!(fd.line, 5);
    // Invalid UTF-8 and an overlong line are errors of their line only:
    // the lines after them are read.
    let mut bytes = b"(1.000000) vcan0 123#00\n(2.000000) vcan0 123#\xFF\n".to_vec();
    bytes.extend(std::iter::repeat_n(b'0', 100_000));
    bytes.extend_from_slice(b"\n(3.000000) vcan0 123#03\n");
    let results: Vec<_> = CandumpReader::new(&bytes[..]).collect();
    assert_eq!(results.len(), 4);
    let utf8 = results[1].as_ref().unwrap_err();
    assert_eq!(utf8.line(), 2);
    assert!(utf8.to_string().contains("not UTF-8"), "{utf8}");
    let long = results[2].as_ref().unwrap_err();
    assert_eq!(long.line(), 3);
    assert!(long.to_string().contains("100000 bytes"), "{long}");
    assert_eq!(results[3].as_ref().unwrap().line, 4);
}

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
