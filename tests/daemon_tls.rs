//! Issue 10, defect 1: a Zenoh TLS listener (mutual TLS, as on a fleet
//! network) under an attack of idle TCP connections, with a low
//! RLIMIT_NOFILE. 300 connections that never start a handshake must not
//! lock legitimate mTLS clients out: while the attack lasts the daemon
//! keeps publishing and a reload (SIGHUP) still opens its files; a
//! legitimate client connects within 2 s after the attacker stops.
//!
//! Certificates (a CA, the daemon's, a client's) are made by `rcgen` in
//! the test. Everything runs on loopback.

mod common;

use hvac_setpoint::wire::Template;
use std::net::TcpStream;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::time::{Duration, Instant};

use common::{Daemon, counter, edit, free_port, shipped_config};
use rcgen::{BasicConstraints, CertificateParams, DnType, IsCa, Issuer, KeyPair};
use zenoh::Wait;

/// The descriptor limit the daemon runs with (soft and hard).
const NOFILE: u64 = 256;
/// Idle connections of the attack.
const ATTACK: usize = 300;

struct Pki {
    ca: String,
    server_cert: String,
    server_key: String,
    client_cert: String,
    client_key: String,
}

fn pki(dir: &Path) -> Pki {
    let mut ca_params = CertificateParams::new(Vec::<String>::new()).unwrap();
    ca_params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca_params.distinguished_name.push(DnType::CommonName, "test fleet CA");
    let ca_key = KeyPair::generate().unwrap();
    let ca_cert = ca_params.self_signed(&ca_key).unwrap();
    let issuer = Issuer::new(ca_params, ca_key);
    let leaf = |name: &str, file: &str| {
        let mut p = CertificateParams::new(vec!["localhost".to_string(), "127.0.0.1".to_string()]).unwrap();
        p.distinguished_name.push(DnType::CommonName, name);
        let key = KeyPair::generate().unwrap();
        let cert = p.signed_by(&key, &issuer).unwrap();
        let (c, k) = (dir.join(format!("{file}.pem")), dir.join(format!("{file}.key")));
        std::fs::write(&c, cert.pem()).unwrap();
        std::fs::write(&k, key.serialize_pem()).unwrap();
        (c.display().to_string(), k.display().to_string())
    };
    let (server_cert, server_key) = leaf("bus-daemon", "server");
    let (client_cert, client_key) = leaf("fleet-client", "client");
    let ca = dir.join("ca.pem");
    std::fs::write(&ca, ca_cert.pem()).unwrap();
    Pki {
        ca: ca.display().to_string(),
        server_cert,
        server_key,
        client_cert,
        client_key,
    }
}

/// A legitimate mTLS client in client mode: `zenoh::open` returns once it
/// is connected (or fails).
fn mtls_client(pki: &Pki, port: u16) -> zenoh::Config {
    let mut c = zenoh::Config::default();
    for (k, v) in [
        ("mode", "\"client\"".to_string()),
        ("connect/endpoints", format!("[\"tls/localhost:{port}\"]")),
        ("listen/endpoints", "[]".into()),
        ("scouting/multicast/enabled", "false".into()),
        ("connect/timeout_ms", "1500".into()),
        ("transport/link/tls/root_ca_certificate", format!("{:?}", pki.ca)),
        ("transport/link/tls/enable_mtls", "true".into()),
        (
            "transport/link/tls/connect_certificate",
            format!("{:?}", pki.client_cert),
        ),
        (
            "transport/link/tls/connect_private_key",
            format!("{:?}", pki.client_key),
        ),
    ] {
        c.insert_json5(k, &v).unwrap();
    }
    c
}

#[test]
fn idle_tcp_connections_do_not_lock_out_mtls_clients() {
    let tls_port = free_port();
    let mut pki_out = None;
    let mut d = Daemon::spawn(
        "tls",
        "tls-bus",
        |dir, port| {
            let pki = pki(dir);
            let zenoh_file = dir.join("zenoh.json5");
            std::fs::write(
                &zenoh_file,
                format!(
                    "{{ transport: {{ link: {{ tls: {{ listen_private_key: {:?}, listen_certificate: {:?}, \
                     root_ca_certificate: {:?}, enable_mtls: true }} }} }} }}",
                    pki.server_key, pki.server_cert, pki.ca
                ),
            )
            .unwrap();
            pki_out = Some(pki);
            shipped_config(
                "tls-bus",
                port,
                &[
                    edit("can.enabled", false),
                    edit("output.period_ms", 200),
                    edit(
                        "zenoh.listen",
                        vec![format!("tcp/127.0.0.1:{port}"), format!("tls/127.0.0.1:{tls_port}")],
                    ),
                    edit("+zenoh.config_file", zenoh_file.display().to_string()),
                ],
            )
        },
        |_, cmd| {
            // SAFETY: setrlimit is async-signal-safe; nothing else runs
            // between fork and exec.
            unsafe {
                cmd.pre_exec(|| {
                    let lim = libc::rlimit {
                        rlim_cur: NOFILE,
                        rlim_max: NOFILE,
                    };
                    if libc::setrlimit(libc::RLIMIT_NOFILE, &lim) == 0 {
                        Ok(())
                    } else {
                        Err(std::io::Error::last_os_error())
                    }
                });
            }
        },
    );
    let pki = pki_out.unwrap();
    // The way in works before the attack (and proves the certificates).
    let s = d.session();
    let before = zenoh::open(mtls_client(&pki, tls_port))
        .wait()
        .unwrap_or_else(|e| panic!("no mTLS session before the attack: {e}\n{}", d.log()));
    before.close().wait().unwrap();
    let sub = s.declare_subscriber(Template::SETPOINT.key("tls-bus")).wait().unwrap();

    // The attack: 300 TCP connections that never say a word, held 6 s.
    let mut idle = Vec::new();
    for _ in 0..ATTACK {
        match TcpStream::connect(("127.0.0.1", tls_port)) {
            Ok(c) => idle.push(c),
            Err(e) => panic!("the attacker could not connect: {e}"),
        }
    }
    let attack = Instant::now();
    let mut stamps = Vec::new();
    let mut reloaded = false;
    while attack.elapsed() < Duration::from_secs(6) {
        if let Ok(Some(_)) = sub.recv_timeout(Duration::from_millis(50)) {
            stamps.push(attack.elapsed().as_secs_f64());
        }
        if !reloaded && attack.elapsed() > Duration::from_secs(3) {
            d.signal("HUP");
            reloaded = true;
        }
    }
    d.assert_running();
    // The largest gap between messages, counting from the attack's start.
    let gap = std::iter::once(0.0)
        .chain(stamps.iter().copied())
        .collect::<Vec<_>>()
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(0.0, f64::max);
    // (0.20 s measured on a quiet machine; the bound leaves room for a
    // loaded CI host, and still fails at once on a daemon that stops
    // publishing, as the one before the guard did: no message at all.)
    assert!(
        stamps.len() >= 20 && gap < 1.0,
        "publishing during the attack: {} messages, largest gap {gap:.2} s (period 0.2 s)\n{}",
        stamps.len(),
        d.log()
    );
    let st = d.wait_status(&s, "the reload during the attack", common::SLOW, |v| {
        counter(v, "reloads_ok") + counter(v, "reloads_failed") >= 1
    });
    assert_eq!(
        counter(&st, "reloads_ok"),
        1,
        "SIGHUP under attack: {}\n{}",
        st["counters"],
        d.log()
    );

    // The attacker stops; a legitimate client gets in within 2 s.
    drop(idle);
    let stop = Instant::now();
    let client = loop {
        match zenoh::open(mtls_client(&pki, tls_port)).wait() {
            Ok(c) => break c,
            Err(e) => assert!(
                stop.elapsed() < Duration::from_secs(10),
                "no mTLS session 10 s after the attack: {e}\n{}",
                d.log()
            ),
        }
    };
    let took = stop.elapsed();
    let csub = client
        .declare_subscriber(Template::SETPOINT.key("tls-bus"))
        .wait()
        .unwrap();
    assert!(
        csub.recv_timeout(Duration::from_secs(5)).ok().flatten().is_some(),
        "no setpoint over the mTLS session"
    );
    assert!(
        took < Duration::from_secs(2),
        "the mTLS client got in {took:?} after the attack"
    );
    let st = d.status(&s);
    let log = std::fs::read_to_string(&d.log).unwrap();
    let warnings = log.lines().filter(|l| l.contains("WARN")).count();
    eprintln!(
        "tls attack: {} messages during it, largest gap {gap:.3} s; mTLS client in after {took:?}; guard {}; {warnings} warning lines",
        stamps.len(),
        serde_json::json!({
            "accepted": st["counters"]["guard_accepted"],
            "evicted": st["counters"]["guard_evicted"],
            "hello_timeouts": st["counters"]["guard_hello_timeouts"],
            "passed": st["counters"]["guard_passed"],
        })
    );
    assert!(warnings < 60, "{warnings} warning lines\n{}", d.log());
    client.close().wait().unwrap();
    drop(s);
    d.terminate();
}
