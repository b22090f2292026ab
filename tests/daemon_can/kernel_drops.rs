//! Frames the kernel dropped for a daemon too slow: counted.

use super::*;

#[test]
fn frames_the_kernel_drops_are_counted() {
    let _serial = serial();
    let dbc = Dbc::load();
    let mut d = start("drops");
    let s = d.session();
    wait_can_open(&mut d, &s);
    let mut bus = Bus::open();
    // Freeze the daemon (SIGSTOP): its socket's receive queue fills up and
    // the kernel drops the rest of what is written meanwhile.
    let frames = dbc.frames(&WINTER);
    let backlog0 = backlog_drops();
    d.signal("STOP");
    for i in 0..8000 {
        bus.send(&frames[i % frames.len()]);
        if i % 100 == 99 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    d.signal("CONT");
    let backlog = backlog_drops() - backlog0;
    let written = bus.written;
    let st = d.wait_status(
        &s,
        &format!("frames + can_kernel_drops = {written} written − {backlog} backlog drops"),
        SLOW,
        |st| counter(st, "frames") + counter(st, "can_kernel_drops") + backlog >= written,
    );
    let (counted, dropped) = (counter(&st, "frames"), counter(&st, "can_kernel_drops"));
    report(&format!(
        "kernel drops: {written} frames written while the daemon was stopped: it counted {counted} (its socket's queue), \
         the kernel dropped {dropped} for it (SO_MEMINFO) and {backlog} in its input backlog"
    ));
    assert!(
        dropped > 0,
        "the stopped daemon's socket cannot have queued {written} frames"
    );
    assert_eq!(counted + dropped + backlog, written, "{}", st["counters"]);
    d.assert_running();
}
