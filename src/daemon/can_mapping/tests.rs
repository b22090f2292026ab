//! Tests of the CAN mapping (`mod.rs`): the output frames
//! (HVAC_SETPOINT, CM1) and the inputs read from frames.

use super::*;
use crate::daemon::pipeline::Pipeline;
use crate::table::Table;
use std::path::Path;
use std::sync::{Arc, RwLock};

#[test]
fn setpoint_frame_round_trips_through_the_dbc() {
    let text = crate::daemon::config::edit_bundled(&[
        (
            "dbc = \"bus.dbc\"",
            concat!("dbc = \"", env!("CARGO_MANIFEST_DIR"), "/config/bus.dbc\""),
        ),
        ("can_message = \"\"", "can_message = \"HVAC_SETPOINT\""),
    ]);
    let cfg = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml")).unwrap();
    let mapping = CanMapping::new(&cfg).unwrap();
    let table = Table::load(concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table")).unwrap();
    let counters = Arc::new(Counters::default());
    let mut p = Pipeline::new(Arc::new(cfg), Arc::new(table), counters, 0.0).unwrap();
    p.on_reading(0.0, InputId::Ambient, Reading::Value(-3.0));
    let m = p.poll(0.0, 0.0).unwrap();
    let frame = mapping.setpoint_frame(&m).unwrap();
    let decoder = mapping.decoder.as_ref().unwrap();
    let mut got = Vec::new();
    decoder.decode(&frame, |id, r| got.push((decoder.qualified_name(id), r)));
    let value = |name: &str| got.iter().find(|(n, _)| n.ends_with(name)).unwrap().1;
    let heat = value("HeatingSetpoint").value().unwrap();
    assert!(
        (heat - m.heating_setpoint_c).abs() <= 0.03125 / 2.0 + 1e-9,
        "{heat} vs {}",
        m.heating_setpoint_c
    );
    assert_eq!(value("Mode"), SignalReading::Value(1.0)); // heating
    assert_eq!(value("Status"), SignalReading::Value(1.0)); // degraded: optional inputs missing
    assert!(matches!(value("ExpectedPower"), SignalReading::Value(_)));
}

fn shipped_mapping(edits: &[(&str, &str)]) -> (DaemonConfig, CanMapping) {
    let mut all = vec![(
        "dbc = \"bus.dbc\"",
        concat!("dbc = \"", env!("CARGO_MANIFEST_DIR"), "/config/bus.dbc\""),
    )];
    all.extend_from_slice(edits);
    let text = crate::daemon::config::edit_bundled(&all);
    let cfg = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml")).unwrap();
    let mapping = CanMapping::new(&cfg).unwrap();
    (cfg, mapping)
}

#[test]
fn cm1_carries_the_target_or_not_available_from_the_configured_addresses() {
    let (cfg, m) = shipped_mapping(&[
        (
            "enabled = false\nmessage = \"CM1\"",
            "enabled = true\nmessage = \"CM1\"",
        ),
        ("address = 0x27", "address = 0x30"),
    ]);
    let c = &cfg.output.cm1;
    let sa = cfg.j1939_address();
    let fr = m.cm1_frame(Some(21.5), c, sa).unwrap();
    // PGN 57344 (PF 0xE0), priority 6, DA 0x19, SA 0x30.
    assert_eq!((fr.id, fr.extended, fr.len), (0x18E0_1930, true, 8));
    // Byte 1 fan "not requested"; bytes 2-3 (21.5 + 273) / 0.03125 = 9424; bytes 4-8 ones.
    assert_eq!(fr.data, [0xFF, 0xD0, 0x24, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]);
    let na = m.cm1_frame(None, c, sa).unwrap();
    assert_eq!(na.data, [0xFF; 8]);
    assert_eq!(m.cm1_frame(Some(f64::NAN), c, sa).unwrap().data, [0xFF; 8]);
    // Off: no frame; a DBC without the message: an error naming it.
    let (cfg, off) = shipped_mapping(&[]);
    assert!(off.cm1_frame(Some(21.5), &cfg.output.cm1, 0x27).is_none());
    let text = crate::daemon::config::edit_bundled(&[
        (
            "dbc = \"bus.dbc\"",
            concat!("dbc = \"", env!("CARGO_MANIFEST_DIR"), "/config/bus.dbc\""),
        ),
        (
            "enabled = false\nmessage = \"CM1\"",
            "enabled = true\nmessage = \"CM9\"",
        ),
    ]);
    let cfg = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml")).unwrap();
    let e = CanMapping::new(&cfg).err().unwrap().to_string();
    assert!(e.contains("output.cm1.message") && e.contains("CM9"), "{e}");
}

#[test]
fn a_passenger_count_is_read_by_its_type() {
    let (_, m) = shipped_mapping(&[]);
    let counters = Counters::default();
    let read = |data: [u8; 8]| {
        let fr = RawFrame::new_extended(0x18FD_C021, &data).unwrap();
        let mut got = Vec::new();
        m.on_frame(&fr, &counters, |i, r| got.push((i, r)));
        got
    };
    let ff = 0xFF;
    assert_eq!(
        read([0, 40, ff, ff, ff, ff, ff, ff]),
        [(InputId::Passengers(PassengerCount::OnBoard), Reading::Value(40.0))]
    );
    assert_eq!(
        read([1, 3, ff, ff, ff, ff, ff, ff]),
        [(InputId::Passengers(PassengerCount::Boarded), Reading::Value(3.0))]
    );
    assert_eq!(
        read([2, 5, ff, ff, ff, ff, ff, ff]),
        [(InputId::Passengers(PassengerCount::Exited), Reading::Value(5.0))]
    );
    assert_eq!(
        read([1, ff, ff, ff, ff, ff, ff, ff]),
        [(InputId::Passengers(PassengerCount::Boarded), Reading::Missing)]
    );
    for kind in [3, 7, 250, 0xFE, 0xFF] {
        assert!(read([kind, 9, ff, ff, ff, ff, ff, ff]).is_empty(), "type {kind}");
    }
    let c = counters.snapshot();
    assert_eq!((c.passenger_counts_unknown_type, c.frames, c.frames_decoded), (5, 9, 9));
    // AMB: the ambient and the cabin temperature; PGN 65164: humidity.
    let amb = RawFrame::new_extended(0x18FE_F517, &[ff, 0x40, 0x25, 0xC0, 0x22, ff, ff, ff]).unwrap();
    let mut got = Vec::new();
    m.on_frame(&amb, &counters, |i, r| got.push((i, r)));
    assert_eq!(
        got,
        [
            (InputId::CabTemperature, Reading::Value(0x2540 as f64 * 0.03125 - 273.0)),
            (InputId::Ambient, Reading::Value(5.0)),
        ]
    );
    let aai = RawFrame::new_extended(0x18FE_8C19, &[ff, ff, ff, ff, ff, ff, 113, ff]).unwrap();
    let mut got = Vec::new();
    m.on_frame(&aai, &counters, |i, r| got.push((i, r)));
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].0, InputId::CabHumidity);
    assert!((got[0].1 == Reading::Value(113.0 * 0.4)), "{got:?}");
    // A counter that sends the count on board only: every count is one.
    let (_, old) = shipped_mapping(&[("type_signal = \"PassengerCountType\"", "type_signal = \"\"")]);
    let fr = RawFrame::new_extended(0x18FD_C021, &[1, 3, ff, ff, ff, ff, ff, ff]).unwrap();
    let mut got = Vec::new();
    old.on_frame(&fr, &counters, |i, r| got.push((i, r)));
    assert_eq!(
        got,
        [(InputId::Passengers(PassengerCount::OnBoard), Reading::Value(3.0))]
    );
}

/// One frame is one arrival on the pipeline's queue: the main loop applies
/// all of an AMB frame's readings (the cabin temperature first, then the
/// ambient) before it judges a message due. Two events per frame let it
/// publish between them, the ambient not yet seen: a fallback message
/// with a measured cabin (seen in CI, `tests/fleet_watch.rs`).
#[tokio::test]
async fn one_frame_is_one_arrival_on_the_queue() {
    let (_, m) = shipped_mapping(&[]);
    let shared: SharedMapping = Arc::new(RwLock::new(Arc::new(m)));
    let counters = Counters::default();
    let (tx, mut rx) = mpsc::channel(8);
    let ff = 0xFF;
    let amb = RawFrame::new_extended(0x18FE_F517, &[ff, 0x40, 0x25, 0xC0, 0x22, ff, ff, ff]).unwrap();
    assert!(forward(&amb, 1.5, &shared, &tx, &counters).await);
    let mut queued = Vec::new();
    while let Ok(ev) = rx.try_recv() {
        queued.push(ev);
    }
    assert_eq!(queued.len(), 1, "the AMB frame as one arrival: {queued:?}");
    assert_eq!(queued[0].t_s, 1.5);
    assert_eq!(
        queued[0].readings(),
        [
            (InputId::CabTemperature, Reading::Value(0x2540 as f64 * 0.03125 - 273.0)),
            (InputId::Ambient, Reading::Value(5.0)),
        ]
    );
}

#[test]
fn an_arrival_holds_at_most_its_capacity() {
    let mut ev = Event::at(0.0);
    for i in 0..MAX_READINGS_PER_FRAME {
        assert!(ev.push(InputId::Ambient, Reading::Value(i as f64)));
    }
    assert!(!ev.push(InputId::Doors, Reading::Value(1.0)), "full");
    assert_eq!(ev.readings().len(), MAX_READINGS_PER_FRAME);
    assert!(ev.readings().iter().all(|(i, _)| *i == InputId::Ambient));
}

#[test]
fn the_air_sensors_are_read_where_enabled_and_a_missing_signal_is_named() {
    let ff = 0xFF;
    let counters = Counters::default();
    // 1,234 ppm, 62.4 % (156 × 0.4).
    let frame = RawFrame::new_extended(0x18FF_5219, &[0xD2, 0x04, 156, ff, ff, ff, ff, ff]).unwrap();
    // Off as shipped: the frame feeds nothing.
    let (_, off) = shipped_mapping(&[]);
    let mut got = Vec::new();
    off.on_frame(&frame, &counters, |i, r| got.push((i, r)));
    assert!(got.is_empty(), "{got:?}");
    // Enabled: both read.
    let text = crate::daemon::config::edit_bundled(&[(
        "dbc = \"bus.dbc\"",
        concat!("dbc = \"", env!("CARGO_MANIFEST_DIR"), "/config/bus.dbc\""),
    )]);
    let mut cfg = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml")).unwrap();
    cfg.feedback.cabin_co2.enabled = true;
    cfg.feedback.ambient_humidity.enabled = true;
    let on = CanMapping::new(&cfg).unwrap();
    let mut got = Vec::new();
    on.on_frame(&frame, &counters, |i, r| got.push((i, r)));
    got.sort_by_key(|(i, _)| format!("{i:?}"));
    assert_eq!(got.len(), 2, "{got:?}");
    assert_eq!(got[0], (InputId::AmbHumidity, Reading::Value(156.0 * 0.4)));
    assert_eq!(got[1], (InputId::CabCo2, Reading::Value(1234.0)));
    // A signal the DBC lacks is an error naming the key and the signal.
    cfg.feedback.cabin_co2.signal = Some("CO2".into());
    let e = CanMapping::new(&cfg).err().expect("an unknown signal").to_string();
    assert!(e.contains("feedback.cabin_co2") && e.contains("\"CO2\""), "{e}");
}
