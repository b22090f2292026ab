//! The daemon as a J1939 node (SAE J1939-81 address claim, other
//! commanders), against third-party tools on vcan0: can-utils' `cansend`
//! and `j1939acd` (the kernel J1939 stack's address-claim daemon) play
//! the other nodes, `candump -L` records the bus, and the checks read the
//! recording, not the daemon's own account: the claim, the yield to a
//! lower NAME, Cannot Claim and its pseudo-random delay before answering a
//! request (J1939-81), the NACK to a request for a PGN the daemon does not
//! send (J1939-21), other commanders.

use super::*;

use std::process::{Child, Stdio};

use hvac_setpoint::can::address_claim::{CANNOT_CLAIM_DELAY_MAX_MS, Name, cannot_claim_delay_ms};

/// A frame as candump recorded it: kernel time (s), id, data.
#[derive(Debug, Clone)]
struct Heard {
    t: f64,
    id: u32,
    data: Vec<u8>,
}

impl Heard {
    fn pf(&self) -> u8 {
        ((self.id >> 16) & 0xFF) as u8
    }
    fn sa(&self) -> u8 {
        (self.id & 0xFF) as u8
    }
    fn is_claim(&self) -> bool {
        self.pf() == 0xEE
    }
    fn is_cm1(&self) -> bool {
        self.pf() == 0xE0
    }
}

/// `candump -L` on the test interface into a file, until dropped.
struct Candump {
    child: Child,
    path: PathBuf,
    _dir: TempDir,
}

impl Candump {
    fn start() -> Candump {
        let dir = TempDir::new("j1939-candump");
        let path = dir.0.join("bus.log");
        let out = std::fs::File::create(&path).unwrap();
        let child = Command::new("candump")
            .args(["-L", &iface()])
            .stdout(out)
            .stderr(Stdio::null())
            .spawn()
            .expect("candump (can-utils) on PATH");
        // candump needs a moment to bind before it hears anything.
        std::thread::sleep(Duration::from_millis(300));
        Candump { child, path, _dir: dir }
    }

    /// Every frame so far.
    fn frames(&self) -> Vec<Heard> {
        let text = std::fs::read_to_string(&self.path).unwrap_or_default();
        text.lines()
            .filter_map(|l| {
                let mut it = l.split_whitespace();
                let t = it.next()?.trim_matches(|c| c == '(' || c == ')').parse().ok()?;
                let (id, data) = it.nth(1)?.split_once('#')?;
                let id = u32::from_str_radix(id, 16).ok()?;
                let data = (0..data.len() / 2)
                    .map(|i| u8::from_str_radix(&data[2 * i..2 * i + 2], 16).unwrap())
                    .collect();
                Some(Heard { t, id, data })
            })
            .collect()
    }
}

impl Drop for Candump {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `cansend IFACE FRAME` (can-utils' syntax, e.g. `18EEFF27#0100000000000000`).
fn cansend(frame: &str) {
    let st = Command::new("cansend")
        .args([&iface(), frame])
        .status()
        .expect("cansend (can-utils) on PATH");
    assert!(st.success(), "cansend {frame}: {st}");
}

/// The daemon's NAME as the status gives it, as sent (little-endian).
fn name_bytes(st: &Value) -> Vec<u8> {
    let hex = st["j1939"]["name"].as_str().expect("j1939.name in the status");
    u64::from_str_radix(hex, 16).unwrap().to_le_bytes().to_vec()
}

fn claim_is(st: &Value, claim: &str, address: Option<u64>) -> bool {
    st["j1939"]["claim"] == claim && st["j1939"]["address"].as_u64() == address
}

/// The daemon with CM1 every 200 ms and these `[j1939]` edits.
fn start_node(tag: &str, more: &[Edit]) -> Daemon {
    let mut edits = vec![edit("output.cm1.enabled", true), edit("output.cm1.period_ms", 200)];
    edits.extend(more.iter().cloned());
    start_with(tag, &edits)
}

#[test]
fn claims_before_its_first_frame_and_yields_to_a_lower_name() {
    let _serial = serial();
    let dump = Candump::start();
    let mut d = start_node("j1939-claim", &[edit("j1939.cm1_policy", "warn")]);
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    let st = d.wait_status(&s, "0x27 claimed and CM1 sent", SLOW, |st| {
        claim_is(st, "claimed", Some(0x27)) && counter(st, "can_out_cm1_frames") >= 3
    });
    let ours = name_bytes(&st);
    // Another node claims 0x27 with NAME 1 (lower: it wins).
    let t_contest = unix_now();
    cansend("18EEFF27#0100000000000000");
    d.wait_status(&s, "moved to 0x80 and CM1 again", SLOW, |st| {
        claim_is(st, "claimed", Some(0x80)) && counter(st, "can_out_cm1_frames") >= 6
    });
    // A request for Address Claimed, then bad input: a short request, a
    // short Address Claimed, one on the daemon's new address.
    let t_request = unix_now();
    cansend("18EAFF31#00EE00");
    cansend("18EAFF31#00");
    cansend("18EEFF80#0102");
    std::thread::sleep(Duration::from_millis(500));
    let st = d.status(&s);
    assert!(counter(&st, "j1939_requests_answered") >= 1, "{}", st["counters"]);
    assert_eq!(counter(&st, "j1939_malformed"), 2, "{}", st["counters"]);
    assert!(claim_is(&st, "claimed", Some(0x80)), "{}", st["j1939"]);
    d.assert_running();
    let before = rx.try_iter().count();
    assert!(
        next_where(&rx, Duration::from_secs(3), |_| true).is_some(),
        "still publishing on Zenoh ({before} messages before)"
    );
    let heard = dump.frames();
    drop(dump);
    let is_ours = |h: &&Heard| (h.is_claim() && h.data == ours) || h.is_cm1();
    let daemon: Vec<&Heard> = heard.iter().filter(is_ours).collect();
    let first = daemon.first().expect("the daemon sent nothing");
    assert!(
        first.is_claim() && first.sa() == 0x27,
        "the first frame is Address Claimed from 0x27: {first:?}"
    );
    // The 250 ms of J1939-81 between a claim and the first frame from its
    // address, on candump's kernel timestamps (5 ms allowed for them
    // against the daemon's monotonic clock).
    let first_cm1 = daemon.iter().find(|h| h.is_cm1()).expect("a CM1");
    let wait_ms = (first_cm1.t - first.t) * 1000.0;
    assert!(
        first_cm1.sa() == 0x27 && wait_ms >= 245.0,
        "{first_cm1:?} {wait_ms:.1} ms after the claim"
    );
    let contest = heard
        .iter()
        .find(|h| h.is_claim() && h.sa() == 0x27 && h.data == [1, 0, 0, 0, 0, 0, 0, 0])
        .expect("the contending claim in the recording");
    assert!(contest.t >= t_contest - 1.0);
    let moved = daemon
        .iter()
        .find(|h| h.is_claim() && h.sa() == 0x80 && h.t >= contest.t)
        .expect("the daemon's claim of 0x80");
    let yield_ms = (moved.t - contest.t) * 1000.0;
    let late_cm1: Vec<&&Heard> = daemon
        .iter()
        .filter(|h| h.is_cm1() && h.sa() == 0x27 && h.t > contest.t)
        .collect();
    let first_cm1_80 = daemon
        .iter()
        .find(|h| h.is_cm1() && h.sa() == 0x80)
        .expect("CM1 from 0x80");
    let wait_80_ms = (first_cm1_80.t - moved.t) * 1000.0;
    let answered = daemon
        .iter()
        .filter(|h| h.is_claim() && h.sa() == 0x80 && h.t >= t_request - 1.0 && h.t > moved.t)
        .count();
    let foreign_sa = daemon
        .iter()
        .filter(|h| h.is_cm1() && ![0x27, 0x80].contains(&h.sa()))
        .count();
    report(&format!(
        "j1939: Address Claimed from 0x27 first, CM1 from it {wait_ms:.1} ms later; a lower NAME's claim of 0x27 \
         yielded in {yield_ms:.2} ms (claim of 0x80), CM1 from 0x80 {wait_80_ms:.1} ms after that; {} CM1 from 0x27 \
         after the contest; request answered ({answered} claim(s) of 0x80 after it); {} frames in the recording",
        late_cm1.len(),
        heard.len()
    ));
    assert!(yield_ms < 250.0, "yielded after {yield_ms:.1} ms");
    assert!(late_cm1.is_empty(), "CM1 from 0x27 after it was lost: {late_cm1:?}");
    assert!(wait_80_ms >= 245.0, "CM1 from 0x80 {wait_80_ms:.1} ms after its claim");
    assert!(answered >= 1, "the request was not answered");
    assert_eq!(foreign_sa, 0);
    d.assert_running();
}

#[test]
fn without_an_address_left_it_sends_cannot_claim_and_goes_quiet() {
    let _serial = serial();
    let dump = Candump::start();
    let mut d = start_node(
        "j1939-cannot",
        &[
            edit("j1939.cm1_policy", "warn"),
            edit("j1939.name.arbitrary_address_capable", false),
        ],
    );
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    let st = d.wait_status(&s, "0x27 claimed", SLOW, |st| {
        claim_is(st, "claimed", Some(0x27)) && counter(st, "can_out_cm1_frames") >= 2
    });
    let ours = name_bytes(&st);
    // j1939acd (kernel J1939 sockets) claims 0x27 with a lower NAME.
    let t_acd = unix_now();
    let mut acd = Command::new("j1939acd")
        .args(["-r", "39", "0000000000000001", &iface()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("j1939acd (can-utils) on PATH");
    let st = d.wait_status(&s, "cannot_claim", SLOW, |st| claim_is(st, "cannot_claim", None));
    let cm1_then = counter(&st, "can_out_cm1_frames");
    // Quiet on CAN, still publishing on Zenoh, degraded with the reason.
    let msg = next_where(&rx, SLOW, |v| {
        v["reasons"]
            .as_array()
            .is_some_and(|r| r.iter().any(|x| x.as_str().unwrap_or("").contains("J1939")))
    })
    .expect("a setpoint naming the J1939 reason");
    assert_ne!(msg["status"], "ok", "{msg}");
    std::thread::sleep(Duration::from_secs(1));
    let st = d.status(&s);
    assert_eq!(
        counter(&st, "can_out_cm1_frames"),
        cm1_then,
        "CM1 sent without an address"
    );
    assert!(counter(&st, "can_out_not_claimed") >= 3, "{}", st["counters"]);
    d.assert_running();
    let _ = acd.kill();
    let _ = acd.wait();
    let heard = dump.frames();
    drop(dump);
    let acd_claim = heard
        .iter()
        .find(|h| h.is_claim() && h.sa() == 0x27 && h.data == [1, 0, 0, 0, 0, 0, 0, 0] && h.t >= t_acd - 1.0)
        .expect("j1939acd's claim of 0x27 in the recording");
    let cannot = heard
        .iter()
        .find(|h| h.is_claim() && h.sa() == 0xFE && h.data == ours)
        .expect("the daemon's Cannot Claim (source 254)");
    let yield_ms = (cannot.t - acd_claim.t) * 1000.0;
    let after: Vec<&Heard> = heard.iter().filter(|h| h.is_cm1() && h.t > acd_claim.t).collect();
    report(&format!(
        "j1939: j1939acd claimed 0x27 with a lower NAME; Cannot Claim {yield_ms:.2} ms later, then {} CM1 (status \
         {}, reasons {})",
        after.len(),
        msg["status"],
        msg["reasons"]
    ));
    assert!((0.0..250.0).contains(&yield_ms), "{yield_ms:.1} ms");
    assert!(after.is_empty(), "CM1 after losing the address: {after:?}");
}

#[test]
fn other_commanders_are_counted_by_source_and_yielded_to() {
    let _serial = serial();
    for policy in ["yield", "warn"] {
        let dump = Candump::start();
        let mut d = start_node(
            &format!("j1939-{policy}"),
            &[edit("j1939.cm1_policy", policy), edit("j1939.cm1_yield_s", 2.0)],
        );
        let s = d.session();
        d.wait_status(&s, "claimed, CM1 sent", SLOW, |st| {
            claim_is(st, "claimed", Some(0x27)) && counter(st, "can_out_cm1_frames") >= 2
        });
        // The cab controller (0x31) and the engine ECU (0x00) send CM1 to
        // global, and another setpoint daemon (0x40) its HVAC_SETPOINT.
        cansend("18E0FF31#FFD024FFFFFFFFFF");
        cansend("18E0FF00#FFD024FFFFFFFFFF");
        cansend("18E0FF00#FFD024FFFFFFFFFF");
        cansend("18FF5040#0000000000000000");
        let t_last = unix_now();
        std::thread::sleep(Duration::from_secs(4));
        let st = d.status(&s);
        d.assert_running();
        let heard = dump.frames();
        drop(dump);
        let last_other = heard
            .iter()
            .filter(|h| h.sa() == 0x40 && h.pf() == 0xFF)
            .map(|h| h.t)
            .next_back()
            .unwrap_or(t_last);
        let ours: Vec<f64> = heard
            .iter()
            .filter(|h| h.is_cm1() && h.sa() == 0x27)
            .map(|h| h.t)
            .collect();
        let during = ours.iter().filter(|&&t| t > last_other && t < last_other + 2.0).count();
        let resumed = ours.iter().find(|&&t| t >= last_other + 2.0).map(|t| t - last_other);
        let seen: BTreeMap<u64, (u64, u64)> = st["commanders_seen"]
            .as_array()
            .expect("commanders_seen in the status")
            .iter()
            .map(|c| {
                (
                    c["source_address"].as_u64().unwrap(),
                    (
                        c["cm1_frames"].as_u64().unwrap(),
                        c["hvac_setpoint_frames"].as_u64().unwrap(),
                    ),
                )
            })
            .collect();
        report(&format!(
            "j1939 cm1_policy = {policy}: {during} CM1 from the daemon in the 2 s after the last other commander, \
             resumed {resumed:?} s after it; commanders_seen {seen:?}, can_out_cm1_yielded {}",
            counter(&st, "can_out_cm1_yielded")
        ));
        assert_eq!(seen, BTreeMap::from([(0x00, (2, 0)), (0x31, (1, 0)), (0x40, (0, 1))]));
        assert_eq!(counter(&st, "commander_frames"), 4);
        if policy == "yield" {
            assert_eq!(during, 0, "CM1 while another commander spoke within 2 s");
            assert!(counter(&st, "can_out_cm1_yielded") >= 5);
            let r = resumed.expect("CM1 again after 2 s");
            assert!(r < 2.5, "resumed {r:.2} s after");
        } else {
            assert!(during >= 8, "warn keeps sending: {during} CM1 in 2 s at 200 ms");
            assert_eq!(counter(&st, "can_out_cm1_yielded"), 0);
        }
        drop(s);
        d.terminate();
    }
}

#[test]
fn cannot_claim_answers_requests_after_the_pseudo_random_delay() {
    let _serial = serial();
    let dump = Candump::start();
    let mut d = start_node(
        "j1939-delay",
        &[
            edit("j1939.cm1_policy", "warn"),
            edit("j1939.name.arbitrary_address_capable", false),
        ],
    );
    let s = d.session();
    let st = d.wait_status(&s, "0x27 claimed", SLOW, |st| claim_is(st, "claimed", Some(0x27)));
    let ours = name_bytes(&st);
    let name = Name(u64::from_le_bytes(ours.clone().try_into().unwrap()));
    // Lose 0x27 to NAME 1: Cannot Claim at once (no delay on losing).
    cansend("18EEFF27#0100000000000000");
    d.wait_status(&s, "cannot_claim", SLOW, |st| claim_is(st, "cannot_claim", None));
    // Two global requests for Address Claimed, 400 ms apart (more than
    // the longest delay, 153 ms: each gets an answer of its own).
    for _ in 0..2 {
        std::thread::sleep(Duration::from_millis(400));
        cansend("18EAFF31#00EE00");
    }
    std::thread::sleep(Duration::from_millis(600));
    let st = d.status(&s);
    d.assert_running();
    let heard = dump.frames();
    drop(dump);
    let requests: Vec<&Heard> = heard.iter().filter(|h| h.id == 0x18EA_FF31).collect();
    assert_eq!(requests.len(), 2, "{requests:?}");
    let mut measured_ms = Vec::new();
    for (i, r) in requests.iter().enumerate() {
        let answer = heard
            .iter()
            .find(|h| h.id == 0x18EE_FFFE && h.data == ours && h.t > r.t)
            .unwrap_or_else(|| panic!("no Cannot Claim after request {i}"));
        measured_ms.push(((answer.t - r.t) * 1000.0, cannot_claim_delay_ms(name, i as u64)));
    }
    let cannots = heard.iter().filter(|h| h.id == 0x18EE_FFFE && h.data == ours).count();
    report(&format!(
        "j1939: Cannot Claim answered two global requests (measured ms, J1939-81 pseudo-random delay ms): \
         {measured_ms:?}; {cannots} Cannot Claim frames in all (1 on losing + 2 answers)"
    ));
    assert_eq!(cannots, 3, "one Cannot Claim on losing, one per request");
    assert_eq!(counter(&st, "j1939_requests_answered"), 2, "{}", st["counters"]);
    for (got_ms, want_ms) in measured_ms {
        assert!(want_ms <= CANNOT_CLAIM_DELAY_MAX_MS);
        // Never before the delay (1 ms: the daemon's clock in whole ms);
        // after it, within 60 ms: the emulated VM's scheduling, measured
        // up to 9 ms for the yield (docs/daemon.md), with room for load.
        assert!(
            got_ms >= want_ms as f64 - 1.0 && got_ms <= want_ms as f64 + 60.0,
            "answered {got_ms:.1} ms after the request; the delay is {want_ms} ms"
        );
    }
}

#[test]
fn requests_to_its_address_for_other_pgns_are_nacked_not_global_ones() {
    let _serial = serial();
    let dump = Candump::start();
    let mut d = start_node(
        "j1939-nack",
        &[edit("j1939.cm1_policy", "warn"), edit("output.cm1.period_ms", 3000)],
    );
    let s = d.session();
    d.wait_status(&s, "0x27 claimed, a CM1 sent", SLOW, |st| {
        claim_is(st, "claimed", Some(0x27)) && counter(st, "can_out_cm1_frames") >= 1
    });
    let answered0 = counter(&d.status(&s), "j1939_requests_answered");
    // AMB (65269 = 0xFEF5), which the daemon does not send: to 0x27 from
    // 0x31, to global, to another node (0x28); then CM1 (0xE000) to 0x27.
    cansend("18EA2731#F5FE00");
    cansend("18EAFF31#F5FE00");
    cansend("18EA2831#F5FE00");
    std::thread::sleep(Duration::from_millis(200));
    cansend("18EA2700#00E000");
    std::thread::sleep(Duration::from_millis(500));
    let st = d.status(&s);
    d.assert_running();
    let heard = dump.frames();
    drop(dump);
    let nacks: Vec<&Heard> = heard.iter().filter(|h| h.pf() == 0xE8).collect();
    let cm1_request = heard
        .iter()
        .find(|h| h.id == 0x18EA_2700)
        .expect("the CM1 request in the recording");
    let cm1_answer = heard
        .iter()
        .find(|h| h.is_cm1() && h.sa() == 0x27 && h.t > cm1_request.t)
        .map(|h| (h.t - cm1_request.t) * 1000.0);
    report(&format!(
        "j1939: NACKs on the bus {nacks:?}; a request for CM1 answered {cm1_answer:?} ms later (period 3 s); \
         j1939_nacks_sent {}",
        counter(&st, "j1939_nacks_sent")
    ));
    // J1939-21: one NACK, to global from 0x27: control 1, group function
    // n/a, reserved, the requester 0x31, PGN 0x00FEF5 LSB first.
    assert_eq!(nacks.len(), 1, "only the request to 0x27 is NACKed: {nacks:?}");
    assert_eq!(nacks[0].id, 0x18E8_FF27);
    assert_eq!(nacks[0].data, [1, 0xFF, 0xFF, 0xFF, 0x31, 0xF5, 0xFE, 0x00]);
    assert_eq!(counter(&st, "j1939_nacks_sent"), 1, "{}", st["counters"]);
    // CM1, which it sends, is answered with its latest CM1, not NACKed.
    let ms = cm1_answer.expect("a CM1 after the request for it");
    assert!(ms < 100.0, "the CM1 answer came {ms:.1} ms after the request");
    assert_eq!(
        counter(&st, "j1939_requests_answered"),
        answered0 + 1,
        "{}",
        st["counters"]
    );
}
