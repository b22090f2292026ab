//! The depot state machine on injected unix times: when it plans, when the
//! plan's setpoint is held, and what leaves it undisturbed.

use super::*;

/// 2026-12-24 00:00:00 UTC.
const MIDNIGHT: f64 = 1_798_070_400.0;

fn cfg(timetable: &[&str]) -> DepotDaemonConfig {
    DepotDaemonConfig {
        enabled: true,
        timetable: timetable.iter().map(|t| (*t).to_owned()).collect(),
        ..DepotDaemonConfig::default()
    }
}

fn depot(timetable: &[&str]) -> Depot {
    Depot::new(&cfg(timetable), LocalClock::Fixed(FixedOffset::east_opt(3600).unwrap()))
}

fn at(unix_s: f64) -> Vec<u8> {
    format!("\"{}\"", rfc3339(unix_s).unwrap()).into_bytes()
}

/// A plan for `req` that starts `start_min` before departure.
fn plan_for(req: PlanRequest, now: f64, start_min: f64) -> DepotPlan {
    DepotPlan {
        departure_unix_s: req.departure_unix_s,
        planned_unix_s: now,
        start_before_departure_min: start_min,
        setpoint_c: 23.5,
        heating: true,
        grid_kwh: 3.0,
        battery_kwh_saved: 1.5,
        pmv_at_departure: -0.3,
        in_window: true,
        t_amb_c: -5.0,
        ghi_w_m2: 0.0,
        service_heat_c: 20.5,
        service_cool_c: 27.0,
    }
}

#[test]
fn payloads_parse_strictly() {
    assert_eq!(
        parse_departure(b"\"2026-12-24T05:10:00+01:00\""),
        Ok(MIDNIGHT + 4.0 * 3600.0 + 600.0)
    );
    assert_eq!(
        parse_departure(b" 2026-12-24T04:10:00Z\n"),
        Ok(MIDNIGHT + 4.0 * 3600.0 + 600.0)
    );
    for bad in [
        &b"05:10"[..],
        b"\"2026-12-24T05:10:00\"",
        b"1798070400",
        b"{\"departure\": 1}",
        b"\xff\xfe",
        b"",
        b"\"unterminated",
    ] {
        let e = parse_departure(bad).unwrap_err();
        assert!(e.to_string().contains("RFC 3339"), "{e}");
    }
    assert_eq!(parse_plugged_in(b"true"), Some(true));
    assert_eq!(parse_plugged_in(b" false "), Some(false));
    for bad in [&b"1"[..], b"\"true\"", b"yes", b"", b"null"] {
        assert_eq!(parse_plugged_in(bad), None);
    }
}

#[test]
fn timetable_gives_the_next_departure_on_the_local_clock() {
    let tz = LocalClock::Fixed(FixedOffset::east_opt(3600).unwrap());
    let times = cfg(&["05:10", "13:40"]).timetable_times();
    // 03:00 local → 05:10 local (04:10 UTC) today.
    let now = MIDNIGHT + 2.0 * 3600.0;
    assert_eq!(
        next_in_timetable(now, &times, tz),
        Some(MIDNIGHT + 4.0 * 3600.0 + 600.0)
    );
    // 20:00 local → tomorrow's 05:10.
    let now = MIDNIGHT + 19.0 * 3600.0;
    assert_eq!(
        next_in_timetable(now, &times, tz),
        Some(MIDNIGHT + 86_400.0 + 4.0 * 3600.0 + 600.0)
    );
    assert_eq!(next_in_timetable(now, &[], tz), None);
}

#[test]
fn plans_at_plug_in_and_on_a_new_departure_only() {
    let mut d = depot(&[]);
    let now = MIDNIGHT;
    d.on_departure_payload(now, &at(now + 7200.0)).unwrap();
    // Not plugged in: no plan, state unplugged, no override.
    assert_eq!(d.poll(now), None);
    assert_eq!(d.state(now), PreconditionState::Unplugged);
    d.on_plugged_in(true);
    let req = d.poll(now + 1.0).expect("a plan at plug-in");
    assert_eq!(req.departure_unix_s, now + 7200.0);
    assert!((req.departure_in_min - 7199.0 / 60.0).abs() < 1e-9);
    // One at a time.
    assert_eq!(d.poll(now + 2.0), None);
    d.on_plan(now + 2.0, req.departure_unix_s, Ok(plan_for(req, now, 30.0)));
    assert_eq!(d.state(now + 2.0), PreconditionState::Waiting);
    assert_eq!(d.poll(now + 3.0), None, "no new plan without a reason");
    // The same departure again: nothing; a new one: a plan at once.
    d.on_departure_payload(now + 4.0, &at(now + 7200.0)).unwrap();
    assert_eq!(d.poll(now + 5.0), None);
    d.on_departure_payload(now + 6.0, &at(now + 9000.0)).unwrap();
    let req2 = d.poll(now + 7.0).expect("a plan for the new departure");
    assert_eq!(req2.departure_unix_s, now + 9000.0);
    // A stale answer (for the old departure) is not taken.
    d.on_plan(now + 8.0, now + 7200.0, Ok(plan_for(req, now, 30.0)));
    assert!(d.plan().is_none());
    // Periodic replanning while waiting.
    let req3 = d.poll(now + 7.0 + 300.0).expect("replanned after replan_every_s");
    d.on_plan(
        now + 308.0,
        req3.departure_unix_s,
        Ok(plan_for(req3, now + 308.0, 30.0)),
    );
    assert!(d.poll(now + 400.0).is_none());
    assert!(d.poll(now + 608.0).is_some());
}

#[test]
fn setpoints_are_overridden_only_inside_the_window_and_resume_at_departure() {
    let mut d = depot(&[]);
    let now = MIDNIGHT;
    let dep = now + 3600.0;
    d.on_plugged_in(true);
    d.on_departure_payload(now, &at(dep)).unwrap();
    let req = d.poll(now).unwrap();
    d.on_plan(now, dep, Ok(plan_for(req, now, 30.0)));
    let start = dep - 1800.0;
    assert_eq!(d.override_at(start - 1.0), None);
    assert_eq!(d.state(start - 1.0), PreconditionState::Waiting);
    let o = d.override_at(start).expect("held from the start");
    assert_eq!((o.setpoint_c, o.heating, o.departure_unix_s), (23.5, true, dep));
    assert_eq!(d.state(dep - 1.0), PreconditionState::Preconditioning);
    // No periodic replanning inside the window.
    assert_eq!(d.poll(dep - 1.0), None);
    let m = d.message(dep - 1.0, "b", 1);
    assert_eq!(m.state, PreconditionState::Preconditioning);
    assert_eq!((m.start_unix_s, m.setpoint_c), (Some(start), Some(23.5)));
    assert_eq!(m.departure.as_deref(), rfc3339(dep).as_deref());
    // At departure: departed, normal setpoints.
    assert_eq!(d.poll(dep), None);
    assert_eq!(d.state(dep), PreconditionState::Departed);
    assert_eq!(d.override_at(dep), None);
    assert!(d.message_due(dep));
    let m = d.message(dep, "b", 2);
    assert_eq!((m.state, m.departure_unix_s), (PreconditionState::Departed, Some(dep)));
    assert_eq!(m.departure_source, None, "a passed departure is no longer the next");
    assert!(!d.message_due(dep + 1.0));
}

#[test]
fn unplugging_ends_the_preconditioning() {
    let mut d = depot(&[]);
    let now = MIDNIGHT;
    d.on_plugged_in(true);
    d.on_departure_payload(now, &at(now + 600.0)).unwrap();
    let req = d.poll(now).unwrap();
    // The plan starts at once (start_before ≥ the time to departure).
    d.on_plan(now, req.departure_unix_s, Ok(plan_for(req, now, 10.0)));
    assert!(d.override_at(now + 1.0).is_some());
    d.on_plugged_in(false);
    assert_eq!(d.override_at(now + 2.0), None);
    assert_eq!(d.state(now + 2.0), PreconditionState::Unplugged);
    assert_eq!(d.poll(now + 3.0), None);
    let m = d.message(now + 3.0, "b", 1);
    assert_eq!((m.plugged_in, m.setpoint_c), (false, None));
    // Plugged in again: planned again at once.
    d.on_plugged_in(true);
    assert!(d.poll(now + 4.0).is_some());
}

#[test]
fn a_past_departure_and_a_bad_message_change_nothing() {
    let mut d = depot(&[]);
    let now = MIDNIGHT;
    d.on_plugged_in(true);
    d.on_departure_payload(now, &at(now + 3600.0)).unwrap();
    let req = d.poll(now).unwrap();
    d.on_plan(now, req.departure_unix_s, Ok(plan_for(req, now, 30.0)));
    let before = (d.plan().copied(), d.next_departure(now + 1.0));
    let e = d.on_departure_payload(now + 1.0, &at(now - 60.0)).unwrap_err();
    assert!(matches!(e, DepartureError::Past { .. }), "{e}");
    assert!(e.to_string().contains("in the past"), "{e}");
    for bad in [&b"tomorrow"[..], b"\xff", b"{}", b"05:10"] {
        assert!(matches!(
            d.on_departure_payload(now + 2.0, bad),
            Err(DepartureError::Payload { .. })
        ));
    }
    assert_eq!((d.plan().copied(), d.next_departure(now + 1.0)), before);
    assert_eq!(d.poll(now + 3.0), None, "no replanning for them");
}

#[test]
fn the_timetable_is_used_when_no_departure_was_received() {
    let mut d = depot(&["05:10"]);
    // 04:00 local (03:00 UTC); the 05:10 departure is 04:10 UTC.
    let now = MIDNIGHT + 3.0 * 3600.0;
    let dep = MIDNIGHT + 4.0 * 3600.0 + 600.0;
    d.on_plugged_in(true);
    let req = d.poll(now).expect("a plan for the timetable's departure");
    assert_eq!(req.departure_unix_s, dep);
    d.on_plan(now, dep, Ok(plan_for(req, now, 30.0)));
    assert_eq!(
        d.message(now, "b", 1).departure_source,
        Some(DepartureSource::Timetable)
    );
    // A received departure takes over …
    d.on_departure_payload(now + 1.0, &at(now + 1800.0)).unwrap();
    let req = d.poll(now + 2.0).unwrap();
    assert_eq!(req.departure_unix_s, now + 1800.0);
    d.on_plan(now + 2.0, req.departure_unix_s, Ok(plan_for(req, now + 2.0, 10.0)));
    assert_eq!(
        d.message(now + 3.0, "b", 2).departure_source,
        Some(DepartureSource::Received)
    );
    // … and once it has passed, the timetable's next is planned at once.
    assert_eq!(
        d.poll(now + 1800.0),
        Some(PlanRequest {
            departure_unix_s: dep,
            departure_in_min: (dep - now - 1800.0) / 60.0,
        })
    );
}

#[test]
fn a_planner_error_is_infeasible_with_the_tables_setpoints() {
    let mut d = depot(&[]);
    let now = MIDNIGHT;
    d.on_plugged_in(true);
    d.on_departure_payload(now, &at(now + 600.0)).unwrap();
    let req = d.poll(now).unwrap();
    d.on_plan(
        now,
        req.departure_unix_s,
        Err("the bus file has no [dynamic] section".into()),
    );
    assert_eq!(d.state(now + 1.0), PreconditionState::Infeasible);
    assert_eq!(d.override_at(now + 1.0), None);
    let m = d.message(now + 1.0, "b", 1);
    assert!(m.error.as_deref().unwrap().contains("[dynamic]"));
    assert_eq!(m.departure_unix_s, Some(now + 600.0));
    // Not retried at once, but after replan_every_s.
    assert_eq!(d.poll(now + 2.0), None);
    // No ambient yet: asked again in RETRY_S.
    let req = d.poll(now + 300.0).unwrap();
    d.cannot_plan(now + 300.0, "no ambient temperature yet".into());
    assert_eq!(d.poll(now + 305.0), None);
    assert_eq!(
        d.poll(now + 300.0 + RETRY_S).map(|r| r.departure_unix_s),
        Some(req.departure_unix_s)
    );
}

#[test]
fn a_departure_more_than_a_day_ahead_waits() {
    let mut d = depot(&[]);
    d.on_plugged_in(true);
    d.on_departure_payload(MIDNIGHT, &at(MIDNIGHT + 25.0 * 3600.0)).unwrap();
    assert_eq!(d.poll(MIDNIGHT), None);
    assert_eq!(d.state(MIDNIGHT), PreconditionState::Waiting);
    assert!(d.poll(MIDNIGHT + 3600.0 + 1.0).is_some());
}
