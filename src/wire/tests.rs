//! The contract held together: a full message as the daemon writes it,
//! read back through every view of the fleet. A field renamed, retyped or
//! dropped on either side fails here.

use serde::Serialize;
use serde_json::Value;

use super::precondition::*;
use super::setpoint::*;
use super::views::{PreconditionView, RowView, StoredView, View};
use super::{SCHEMA, Template};
use crate::solver::Mode;

fn used(value: f64) -> InputUsed {
    InputUsed {
        value: Some(value),
        age_s: Some(0.5),
        stale: false,
        clamped: true,
        defaulted: false,
        outside_grid: true,
        rejected_recently: false,
    }
}

/// Every field set, every number distinct, so that a field read from the
/// wrong place shows.
fn full_message() -> SetpointMessage {
    SetpointMessage {
        schema: SCHEMA,
        vehicle: "bus-4201".into(),
        seq: 4711,
        time_unix_s: 1_766_000_000.25,
        status: Status::Degraded,
        reasons: vec!["ambient stale".into()],
        heating_setpoint_c: 20.5,
        cooling_setpoint_c: 25.75,
        t_cab_c: Some(21.125),
        mode: Some(Mode::Heating),
        rh_on: Some(true),
        q_hvac_w: Some(4100.0),
        p_hvac_w: Some(1500.0),
        p_rh_w: Some(800.0),
        p_tot_w: Some(2300.0),
        pmv: Some(-0.42),
        ppd: Some(8.7),
        p_baseline_w: Some(3100.0),
        baseline: Some("fixed 22 °C".into()),
        t_cab_target_c: 21.0,
        t_cab_measured_c: Some(19.875),
        rh_measured_pct: Some(35.5),
        co2_measured_ppm: Some(1612.0),
        rh_amb_measured_pct: Some(71.5),
        rh_table_pct: Some(40.0),
        humidity_shift: None,
        t_cab_error_k: Some(-1.125),
        t_cab_off_target_s: Some(62.0),
        passenger_count: PassengerCountUsed {
            basis: Some(CountBasis::Integrated),
            boarded_since_absolute: 12.0,
            exited_since_absolute: 3.0,
            clamped_since_absolute: 0.0,
            drift_bound: 1.5,
            last_drift: Some(-2.0),
        },
        inputs: InputsUsed::from_list([used(-5.0), used(120.0), used(33.0), used(0.12)]),
        table: TableId {
            identity: "sha256:abc".into(),
            window: "B".into(),
            pmv_min: -0.5,
            pmv_max: 0.5,
        },
        precondition: Some(PreconditionUsed {
            state: PreconditionState::Preconditioning,
            setpoint_c: 23.5,
            heating: true,
            departure_unix_s: 1_766_003_000.0,
        }),
        cabin_air: Some(crate::table::air::AirSetpoint {
            v_fresh_m3_h: 412.5,
            fresh_air_m3_h: 437.5,
            door_air_m3_h: 905.0,
            rh_cab_pct: 31.5,
            co2_ppm: Some(1487.0),
            co2_limit_ppm: 1500.0,
            rh_amb_pct: 72.5,
            v_fresh_co2_m3_h: Some(37.5),
        }),
    }
}

/// A full plan message, every field set and distinct.
fn full_plan() -> PreconditionMessage {
    PreconditionMessage {
        schema: super::schema::PRECONDITION_SCHEMA.into(),
        vehicle: "bus-4201".into(),
        seq: 17,
        time_unix_s: 1_766_000_000.5,
        state: PreconditionState::Preconditioning,
        plugged_in: true,
        departure_unix_s: Some(1_766_003_000.0),
        departure: Some("2025-12-17T20:36:40Z".into()),
        departure_source: Some(DepartureSource::Received),
        start_unix_s: Some(1_766_001_200.0),
        start: Some("2025-12-17T20:06:40Z".into()),
        start_before_departure_min: Some(30.0),
        setpoint_c: Some(23.25),
        heating: Some(true),
        grid_kwh: Some(4.75),
        battery_kwh_saved: Some(2.125),
        pmv_at_departure: Some(-0.375),
        in_window: Some(true),
        t_amb_c: Some(-4.0),
        ghi_w_m2: Some(12.0),
        service_heat_c: Some(20.5),
        service_cool_c: Some(27.0),
        planned_unix_s: Some(1_765_999_990.0),
        error: Some("none really".into()),
    }
}

/// Every field of the view is a field of the written message, with the
/// same value.
fn agrees<V: View + Serialize>(written: &Value, payload: &[u8]) -> usize {
    let view = V::parse(payload).unwrap_or_else(|e| panic!("{}: {e}", std::any::type_name::<V>()));
    let Value::Object(read) = serde_json::to_value(&view).unwrap() else {
        panic!("a view is an object")
    };
    let written = written.as_object().unwrap();
    for (k, v) in &read {
        let w = written.get(k).unwrap_or_else(|| {
            panic!(
                "{} reads `{k}`, which the message does not have",
                std::any::type_name::<V>()
            )
        });
        assert_eq!(w, v, "{}: `{k}`", std::any::type_name::<V>());
        assert!(!v.is_null(), "`{k}` is set in the full message and must read back");
    }
    read.len()
}

#[test]
fn every_reader_reads_what_the_writer_writes() {
    let m = full_message();
    let payload = serde_json::to_vec(&m).unwrap();
    let written: Value = serde_json::from_slice(&payload).unwrap();
    assert_eq!(agrees::<RowView>(&written, &payload), 10);
    assert_eq!(agrees::<StoredView>(&written, &payload), 15);
    assert_eq!(written["precondition"]["state"], "preconditioning");
    assert_eq!(written["precondition"]["setpoint_c"], 23.5);
    // And the fleet's own parsers of a key and its payload.
    let key = Template::SETPOINT.key(&m.vehicle);
    let mut fleet = crate::fleet::row::Fleet::default();
    let row = fleet.on_setpoint(&key, &payload, None).unwrap();
    assert_eq!(
        (row.seq, row.p_tot_w, row.mode.as_deref()),
        (Some(4711), Some(2300.0), Some("heating"))
    );
    let (vehicle, seq, line) = crate::fleet::record::to_point(&key, &payload, None).unwrap();
    assert_eq!((vehicle.as_str(), seq), ("bus-4201", 4711));
    assert!(
        line.contains("p_tot_w=2300.0") && line.contains("t_cab_measured_c=19.875"),
        "{line}"
    );
}

#[test]
fn another_major_version_is_refused_by_every_reader() {
    let m = full_message();
    let v2 = serde_json::to_string(&m)
        .unwrap()
        .replace(SCHEMA, "hvac-setpoint/setpoint/2");
    assert!(RowView::parse(v2.as_bytes()).is_err());
    assert!(StoredView::parse(v2.as_bytes()).is_err());
    // A minor addition reads.
    let more = serde_json::to_string(&m)
        .unwrap()
        .replacen('{', r#"{"added_later":[1,2],"#, 1);
    assert!(RowView::parse(more.as_bytes()).is_ok());
    assert!(StoredView::parse(more.as_bytes()).is_ok());
}

#[test]
fn the_plan_reads_back_and_other_schemas_are_refused() {
    let m = full_plan();
    let payload = serde_json::to_vec(&m).unwrap();
    let written: Value = serde_json::from_slice(&payload).unwrap();
    assert_eq!(agrees::<PreconditionView>(&written, &payload), 11);
    // The writer's own type reads it back whole.
    let back: PreconditionMessage = serde_json::from_slice(&payload).unwrap();
    assert_eq!(back, m);
    for (state, name) in [
        (PreconditionState::Waiting, "waiting"),
        (PreconditionState::Preconditioning, "preconditioning"),
        (PreconditionState::Departed, "departed"),
        (PreconditionState::Unplugged, "unplugged"),
        (PreconditionState::Infeasible, "infeasible"),
    ] {
        assert_eq!(serde_json::to_value(state).unwrap(), name);
        assert_eq!(state.to_string(), name);
    }
    let key = Template::PRECONDITION.key(&m.vehicle);
    assert_eq!(Template::PRECONDITION.vehicle_of(&key), Ok("bus-4201"));
    // A setpoint message is no plan, and a plan no setpoint message.
    let sp = serde_json::to_vec(&full_message()).unwrap();
    assert!(PreconditionView::parse(&sp).is_err());
    assert!(RowView::parse(&payload).is_err());
    let v2 = String::from_utf8(payload.clone())
        .unwrap()
        .replace("hvac-setpoint/precondition/1", "hvac-setpoint/precondition/2");
    assert!(PreconditionView::parse(v2.as_bytes()).is_err());
}
