//! The interface goes down and comes back (or goes away and comes back).

use super::*;

fn ip(args: &[&str]) {
    let out = Command::new("ip").args(args).output().expect("run ip (iproute2)");
    assert!(
        out.status.success(),
        "ip {} failed (this test needs root, as in the test VM): {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Creates the interface again as the rig does (txqueuelen 1000) and
/// brings it up, also when a test fails half-way.
fn restore_iface() {
    let iface = iface();
    if !Path::new(&format!("/sys/class/net/{iface}")).exists() {
        let _ = Command::new("ip")
            .args(["link", "add", "dev", &iface, "type", "vcan"])
            .status();
        let _ = Command::new("ip")
            .args(["link", "set", "dev", &iface, "txqueuelen", "1000"])
            .status();
    }
    let _ = Command::new("ip").args(["link", "set", "dev", &iface, "up"]).status();
}

struct RestoreOnDrop;

impl Drop for RestoreOnDrop {
    fn drop(&mut self) {
        restore_iface();
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Outage {
    /// `ip link set dev vcan0 down` … `up`.
    Down,
    /// `ip link del dev vcan0` … `add` + `up` (an adapter unplugged and
    /// plugged in again: a new interface under the same name).
    Deleted,
}

fn outage_and_recovery(kind: Outage) {
    let _serial = serial();
    let iface = iface();
    let dbc = Dbc::load();
    let mut d = start("link");
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    wait_can_open(&mut d, &s);
    let mut bus = Bus::open();
    let before = drive(&mut d, &mut bus, &rx, &dbc, &WINTER);
    let st0 = d.status(&s);

    let _guard = RestoreOnDrop;
    match kind {
        Outage::Down => ip(&["link", "set", "dev", &iface, "down"]),
        Outage::Deleted => ip(&["link", "del", "dev", &iface]),
    }
    drop(bus);
    // Gone for a while: the daemon lives on and keeps publishing.
    let seq0 = before["seq"].as_u64().unwrap();
    let gone = Instant::now();
    next_where(&rx, Duration::from_secs(10), |v| v["seq"].as_u64() > Some(seq0))
        .unwrap_or_else(|| panic!("no setpoint while {iface} was {kind:?}\n{}", d.log()));
    if let Some(left) = Duration::from_millis(1500).checked_sub(gone.elapsed()) {
        std::thread::sleep(left);
    }
    d.assert_running();
    let st_gone = d.status(&s);

    if kind == Outage::Deleted {
        ip(&["link", "add", "dev", &iface, "type", "vcan"]);
        ip(&["link", "set", "dev", &iface, "txqueuelen", "1000"]);
    }
    ip(&["link", "set", "dev", &iface, "up"]);
    let up = Instant::now();
    let decoded0 = counter(&st_gone, "frames_decoded");
    let mut bus = Bus::open();
    let frames = dbc.frames(&WINTER);
    let mut first_sent = None;
    let recovered = loop {
        for fr in &frames {
            bus.send(fr);
        }
        first_sent.get_or_insert_with(|| up.elapsed().as_secs_f64());
        let st = d.status(&s);
        if counter(&st, "frames_decoded") > decoded0 {
            break up.elapsed().as_secs_f64();
        }
        d.assert_running();
        assert!(
            up.elapsed() < Duration::from_secs(10),
            "{kind:?}: no frame decoded within 10 s after {iface} came back up: {}\n{}",
            st["counters"],
            d.log()
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    // The setpoints flow again, from the same inputs.
    let again = drive(&mut d, &mut bus, &rx, &dbc, &WINTER);
    assert_eq!(again["heating_setpoint_c"], before["heating_setpoint_c"]);
    assert!(again["seq"].as_u64() > before["seq"].as_u64());
    let written = bus.written;
    let st = match kind {
        // The daemon's socket stays bound to a downed interface: every
        // frame sent after `up` reaches it.
        Outage::Down => d.wait_status(&s, "every frame after `up` counted", Duration::from_secs(5), |st| {
            counter(st, "frames") - counter(&st_gone, "frames") >= written
        }),
        // A new interface: what was sent before the daemon reopened is
        // nobody's (no socket was bound to it yet).
        Outage::Deleted => d.status(&s),
    };
    let counted = counter(&st, "frames") - counter(&st_gone, "frames");
    report(&format!(
        "link: {kind:?}: {iface} gone {:.1} s; after `up` the first frames went out at +{:.3} s and were decoded by \
         +{recovered:.3} s (upper bound: status polled every ~50 ms); can_reconnects {} → {} (while gone) → {}; \
         frames written after up {written}, counted {counted}",
        up.duration_since(gone).as_secs_f64(),
        first_sent.unwrap_or(f64::NAN),
        counter(&st0, "can_reconnects"),
        counter(&st_gone, "can_reconnects"),
        counter(&st, "can_reconnects"),
    ));
    assert!(
        recovered <= 2.0,
        "{kind:?}: frames decoded again only {recovered:.3} s after the link came up (limit 2 s)"
    );
    assert!(
        counter(&st, "can_reconnects") > counter(&st0, "can_reconnects"),
        "{kind:?}: can_reconnects did not count the recovery: {}",
        st["counters"]
    );
    if kind == Outage::Down {
        // The daemon's socket stays bound to a downed interface: nothing
        // sent after `up` may be lost.
        assert_eq!(
            counted, written,
            "frames written after `up` vs counted: {}",
            st["counters"]
        );
    }
    d.assert_running();
}

#[test]
fn interface_down_and_up_recovers() {
    outage_and_recovery(Outage::Down);
}

#[test]
fn interface_deleted_and_created_again_recovers() {
    outage_and_recovery(Outage::Deleted);
}
