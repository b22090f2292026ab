//! The shipped fleet configuration, loaded from the repository as it is:
//! `fleet router --config config/fleet/router.json5` (user/password from
//! `config/fleet/users.txt`, access control by user name) with a bus
//! client on `config/fleet/bus-client.json5` (bus-4201's credentials) and
//! the back end on `config/fleet/backend-client.json5`. A client without
//! credentials or with a wrong password is refused; bus-4201 publishes on
//! bus/bus-4201/** and its puts on bus/bus-4202/** never reach a
//! subscriber; the back end hears everything and publishes nothing; a real
//! daemon on the shipped bus config works through it all (setpoints, its
//! token, the status queryable, the history of its advanced publisher),
//! and its cellular egress carries 2 setpoints a second.

mod common;

use hvac_setpoint::wire::Template;
use std::time::{Duration, Instant};

use common::fleet::{Router, Watch, bus_daemon, client};
use common::{ROOT, SLOW, edit};
use hvac_setpoint::testing::Edit;
use zenoh::Wait;

const ROUTER: &str = "config/fleet/router.json5";
const BUS: &str = "config/fleet/bus-client.json5";
const BACKEND: &str = "config/fleet/backend-client.json5";

/// Every sample `sub` holds within `for_`, as `key=payload`.
fn drain(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    for_: Duration,
) -> Vec<String> {
    let t0 = Instant::now();
    let mut got = Vec::new();
    while t0.elapsed() < for_ {
        if let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(50)) {
            got.push(format!(
                "{}={}",
                s.key_expr(),
                String::from_utf8_lossy(&s.payload().to_bytes())
            ));
        }
    }
    got
}

#[test]
fn a_bus_publishes_its_own_keys_only() {
    let router = Router::start(&["--config", ROUTER]);
    let ep = router.endpoint.clone();

    // No credentials, or a wrong password: no session.
    assert!(
        client(&ep, None).is_err(),
        "a client without credentials got in\n{}",
        router.log()
    );
    let mut wrong = zenoh::Config::from_file(format!("{ROOT}/{BUS}")).unwrap();
    wrong
        .insert_json5("transport/auth/usrpwd/password", "\"not-the-password\"")
        .unwrap();
    wrong.insert_json5("connect/endpoints", &format!("[\"{ep}\"]")).unwrap();
    assert!(zenoh::open(wrong).wait().is_err(), "a wrong password got in");

    let backend = client(&ep, Some(BACKEND)).expect("the back end's credentials");
    let bus = client(&ep, Some(BUS)).expect("bus-4201's credentials");
    let heard = backend.declare_subscriber("bus/**").wait().unwrap();
    let bus_heard = bus.declare_subscriber("bus/bus-4201/in/**").wait().unwrap();
    // The subscription reaches the router: bus-4201's own key comes through.
    let t0 = Instant::now();
    loop {
        bus.put("bus/bus-4201/acl/probe", "warm-up").wait().unwrap();
        if heard.recv_timeout(Duration::from_millis(100)).ok().flatten().is_some() {
            break;
        }
        assert!(
            t0.elapsed() < SLOW,
            "bus-4201's own put never reached the back end\n{}",
            router.log()
        );
    }
    drain(&heard, Duration::from_millis(300));

    for i in 0..20 {
        bus.put("bus/bus-4201/acl/probe", format!("own-{i}")).wait().unwrap();
        // Not refused by the bus's session: the router drops them.
        bus.put("bus/bus-4202/acl/probe", format!("other-{i}")).wait().unwrap();
        bus.put(Template::SETPOINT.key("bus-4202"), format!("forged-{i}"))
            .wait()
            .unwrap();
        // The back end publishes nothing, not even a bus's input.
        backend.put("bus/bus-4201/in/ambient", "99").wait().unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let got = drain(&heard, Duration::from_secs(1));
    let own = got
        .iter()
        .filter(|g| g.starts_with("bus/bus-4201/acl/probe=own-"))
        .count();
    let foreign: Vec<&String> = got.iter().filter(|g| g.starts_with("bus/bus-4202")).collect();
    println!(
        "back end heard {own} of 20 own puts, {} of 40 on bus-4202's keys",
        foreign.len()
    );
    assert_eq!(own, 20, "{got:?}");
    assert!(
        foreign.is_empty(),
        "puts on another bus's keys got through: {foreign:?}"
    );
    let inputs = drain(&bus_heard, Duration::from_millis(200));
    assert!(inputs.is_empty(), "the back end published a bus input: {inputs:?}");
    drop((heard, bus_heard));
    bus.close().wait().unwrap();

    // A real daemon on the shipped bus config, through the access control.
    let mut d = bus_daemon("bus-4201", &ep, &[edit("+zenoh.config_file", format!("{ROOT}/{BUS}"))]);
    let mut w = Watch::start(&["--connect", &ep, "--config", BACKEND]);
    let row = w.wait_for("bus-4201's setpoint at the back end", SLOW, |x| {
        x["event"] == "setpoint" && x["vehicle"] == "bus-4201"
    });
    println!("through the access control: {row}");
    w.wait_for("bus-4201's token", SLOW, |x| {
        x["vehicle"] == "bus-4201" && x["alive"] == true
    });
    let st = d.status(&backend);
    assert_eq!(st["schema"], "hvac-setpoint/setpoint/1", "{st}");
    assert!(st["latest"]["seq"].is_number(), "{st}");
    // A late watcher gets the publisher's history through the router too.
    std::thread::sleep(Duration::from_secs(2));
    let mut late = Watch::start(&["--connect", &ep, "--config", BACKEND]);
    late.wait_for("a first line", SLOW, |_| true);
    std::thread::sleep(Duration::from_millis(500));
    while let Ok(v) = late.lines.try_recv() {
        late.seen.push(v);
    }
    let history = late.seen.iter().filter(|x| x["event"] == "setpoint").count();
    println!("late back end watcher: {history} messages at once");
    assert!(history >= 2, "no history through the access control: {:?}", late.seen);
    // Without credentials `fleet watch` is refused, exit status 2.
    let out = std::process::Command::new(common::bin())
        .args(["fleet", "watch", "--json", "--connect", &ep])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains(&ep),
        "the error names the endpoint"
    );
    d.terminate();
}

/// Setpoints at the back end over `for_`: a plain subscriber's count and
/// the distinct sequence numbers `fleet watch` (an advanced subscriber,
/// with recovery) heard, with its `missed`.
fn heard_at_back_end(ep: &str, vehicle: &str, for_: Duration) -> (usize, usize, u64) {
    let backend = client(ep, Some(BACKEND)).expect("the back end's credentials");
    let plain = backend
        .declare_subscriber(Template::SETPOINT.key(vehicle))
        .wait()
        .unwrap();
    let mut w = Watch::start(&["--connect", ep, "--config", BACKEND]);
    w.wait_for("a first setpoint", SLOW, |x| x["event"] == "setpoint");
    drain(&plain, Duration::from_secs(1));
    let from = w.seen.len();
    let plain_n = drain(&plain, for_).len();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(2) {
        if let Ok(v) = w.lines.recv_timeout(Duration::from_millis(100)) {
            w.seen.push(v);
        }
    }
    let seqs: std::collections::BTreeSet<u64> = w.seen[from..]
        .iter()
        .filter(|x| x["event"] == "setpoint")
        .filter_map(|x| x["seq"].as_u64())
        .collect();
    let missed = w.seen.iter().filter_map(|x| x["missed"].as_u64()).max().unwrap_or(0);
    (plain_n, seqs.len(), missed)
}

/// The shipped bus config thins the setpoints on the cellular link to 2
/// a second: a daemon publishing 10 a second reaches a plain subscriber
/// behind the router about twice a second; the same daemon on that file
/// with the rule at 1,000 a second reaches it 10 times a second.
#[test]
fn the_cellular_egress_carries_two_setpoints_a_second() {
    let router = Router::start(&["--config", ROUTER]);
    let ep = router.endpoint.clone();
    let dir = common::TempDir::new("downsampling");
    let shipped = std::fs::read_to_string(format!("{ROOT}/{BUS}")).unwrap();
    let unthinned = dir.0.join("bus-client-1000-per-s.json5");
    std::fs::write(&unthinned, shipped.edit("freq: 2.0", "freq: 1000.0")).unwrap();
    let for_ = Duration::from_secs(5);
    let mut got = Vec::new();
    for (what, file) in [
        ("shipped", format!("{ROOT}/{BUS}")),
        ("rule at 1000/s", unthinned.display().to_string()),
    ] {
        let mut d = bus_daemon(
            "bus-4201",
            &ep,
            &[edit("+zenoh.config_file", file), edit("output.period_ms", 100)],
        );
        let (plain, advanced, missed) = heard_at_back_end(&ep, "bus-4201", for_);
        println!(
            "{what}: 10 messages/s published; in {for_:?} a plain subscriber heard {plain}, fleet watch \
             {advanced} distinct seqs (missed {missed})"
        );
        got.push((plain, advanced));
        d.terminate();
    }
    let secs = for_.as_secs_f64();
    let (thinned, recovered) = got[0];
    assert!(
        (thinned as f64) <= 2.0 * secs + 2.0 && thinned >= 2,
        "shipped config: {thinned} messages in {secs} s at the back end, the link carries 2 a second"
    );
    assert!(
        (got[1].0 as f64) >= 8.0 * secs,
        "rule at 1000/s: {} messages in {secs} s, 10 a second published",
        got[1].0
    );
    // What the rule thins out, an advanced subscriber asks for and gets
    // (recovery replies are not puts): `fleet watch` hears every message.
    assert!(
        (recovered as f64) >= 8.0 * secs,
        "fleet watch behind the thinned link: {recovered} distinct messages"
    );
}
