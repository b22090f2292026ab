//! Every signal of the default DBC (`config/bus.dbc`) from hand-computed
//! frames, and the setpoint output encoded to its hand-computed frame.

use super::*;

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
            // The project's own: the simulated bus's (and the service day's)
            // HVAC power, for the calibration.
            ("HVAC_POWER".into(), 0x18FF_5119, Some(65361), true, 3),
            // The project's own: the cabin's CO2 and the outdoor humidity.
            ("CABIN_AIR".into(), 0x18FF_5219, Some(65362), true, 2),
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

#[test]
fn hvac_power_hand_computed() {
    let dec = default_decoder();
    // 12,345 W = 0x3039 → 39 30; panels 1,500 W = 0x05DC → DC 05; mode 2
    // (cooling) with bits 36–39 unused (1111): byte 5 = 0xF2; bytes 6–8
    // unused.
    let f = ext(0x18FF_5119, &[0x39, 0x30, 0xDC, 0x05, 0xF2, 0xFF, 0xFF, 0xFF]);
    assert_value(reading(&dec, &f, "HVAC_POWER.HvacElectricPower"), 12_345.0, "W");
    assert_value(reading(&dec, &f, "HVAC_POWER.PanelElectricPower"), 1_500.0, "W");
    assert_value(reading(&dec, &f, "HVAC_POWER.UnitMode"), 2.0, "mode");
    let m = dec.message("HVAC_POWER").unwrap();
    let mut enc = dec.encoder(m);
    enc.set(dec.signal("HVAC_POWER", "HvacElectricPower").unwrap(), 12_345.0)
        .unwrap();
    enc.set(dec.signal("HVAC_POWER", "PanelElectricPower").unwrap(), 1_500.0)
        .unwrap();
    enc.set(dec.signal("HVAC_POWER", "UnitMode").unwrap(), 2.0).unwrap();
    assert_eq!(enc.frame(), f);
    // 40 kW, the unit's range, is well inside 1 W/bit's 0..64,255 W.
    let p = enc
        .set(dec.signal("HVAC_POWER", "HvacElectricPower").unwrap(), 40_000.0)
        .unwrap();
    assert_eq!((p.raw, p.clamped), (40_000, false));
    let f = ext(0x18FF_5119, &[0xFF, 0xFF, 0xDC, 0x05, 0xF2, 0xFF, 0xFF, 0xFF]);
    assert_eq!(
        reading(&dec, &f, "HVAC_POWER.HvacElectricPower"),
        SignalReading::NotAvailable
    );
}

#[test]
fn cabin_air_hand_computed() {
    let dec = default_decoder();
    // 1,234 ppm = 0x04D2 → D2 04; 62.4 % = 156 × 0.4 → 0x9C; bytes 4–8
    // unused.
    let f = ext(0x18FF_5219, &[0xD2, 0x04, 0x9C, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert_value(reading(&dec, &f, "CABIN_AIR.CabinCO2"), 1_234.0, "ppm");
    assert_value(reading(&dec, &f, "CABIN_AIR.AmbientRelativeHumidity"), 62.4, "%");
    let m = dec.message("CABIN_AIR").unwrap();
    let mut enc = dec.encoder(m);
    enc.set(dec.signal("CABIN_AIR", "CabinCO2").unwrap(), 1_234.0).unwrap();
    enc.set(dec.signal("CABIN_AIR", "AmbientRelativeHumidity").unwrap(), 62.4)
        .unwrap();
    assert_eq!(enc.frame(), f);
    // Not available (0xFFFF) and error (0xFExx) are no numbers.
    let f = ext(0x18FF_5219, &[0xFF, 0xFF, 0xFE, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    assert_eq!(reading(&dec, &f, "CABIN_AIR.CabinCO2"), SignalReading::NotAvailable);
    assert_eq!(
        reading(&dec, &f, "CABIN_AIR.AmbientRelativeHumidity"),
        SignalReading::Error
    );
}
