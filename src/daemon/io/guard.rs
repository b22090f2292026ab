//! The guard in front of Zenoh's TLS listeners.
//!
//! Zenoh's TLS listener (zenoh-link-tls 1.x over tls-listener 0.11) keeps
//! every accepted TCP connection in its handshake set for the whole TLS
//! handshake timeout (10 s), without a bound on that set, and after every
//! failed or timed-out handshake its accept loop sleeps 100 ms. A few
//! hundred idle TCP connections therefore take the process's descriptors
//! while they last and lock legitimate clients out for tens of seconds to
//! minutes after they are gone. Zenoh offers no setting against it, so
//! the daemon listens on each configured `tls/…` endpoint itself and
//! passes on only what looks like a TLS client:
//!
//! 1. every TCP connection must send its first bytes (a TLS ClientHello:
//!    a handshake record, `0x16 0x03 …`) within `hello_timeout_ms`, or it
//!    is closed (`guard_hello_timeouts`; other bytes: `guard_not_tls`);
//! 2. at most `max_pending` connections wait for their first bytes; a new
//!    one closes the oldest waiting one (`guard_evicted`), so a flood can
//!    delay a client by at most the time it takes the flood to push it out;
//! 3. at most `max_connections` pass to Zenoh's listener, which listens on
//!    a loopback port instead (`guard_passed`, `guard_refused`); each is
//!    relayed byte for byte, so TLS (and mTLS) stays end to end between
//!    the client and Zenoh;
//! 4. a failed accept (out of descriptors) closes the oldest waiting
//!    connection to free one (`guard_accept_errors`) and is retried after
//!    10 ms, never leaving the kernel's backlog to rot.
//!
//! The relay costs one loopback hop (tens of µs) per message of a TLS
//! client; plain `tcp/` endpoints are not guarded (Zenoh's own
//! `accept_pending`/`accept_timeout` bound them).

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio_util::sync::CancellationToken;
use tracing::{info, warn};

use crate::daemon::config::GuardConfig;
use crate::daemon::counters::Counters;
use crate::daemon::error::DaemonError;

/// One guarded endpoint: where the daemon listens, and the endpoint Zenoh
/// listens on instead.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GuardedEndpoint {
    /// As configured, e.g. `tls/0.0.0.0:7447#tls_handshake_timeout_ms=2000`.
    pub configured: String,
    /// The address part (`0.0.0.0:7447`).
    pub public: String,
    /// What Zenoh listens on: the same endpoint on `127.0.0.1:PORT`.
    pub upstream: String,
    pub upstream_addr: SocketAddr,
}

/// Split a Zenoh endpoint `proto/address[?metadata][#config]` into its
/// protocol, address and the rest (`?…` / `#…`, kept as written).
fn split_endpoint(endpoint: &str) -> Option<(&str, &str, &str)> {
    let (proto, rest) = endpoint.split_once('/')?;
    let cut = rest.find(['?', '#']).unwrap_or(rest.len());
    Some((proto, &rest[..cut], &rest[cut..]))
}

/// The listen endpoints to give Zenoh, and the guarded ones: with the
/// guard enabled every `tls/` endpoint is moved to a free loopback port
/// (`free_port` picks it).
pub fn plan(
    listen: &[String],
    guard: &GuardConfig,
    mut free_port: impl FnMut() -> std::io::Result<u16>,
) -> Result<(Vec<String>, Vec<GuardedEndpoint>), DaemonError> {
    let mut zenoh = Vec::new();
    let mut guarded = Vec::new();
    for e in listen {
        match split_endpoint(e) {
            Some(("tls", public, rest)) if guard.enabled => {
                let port = free_port().map_err(|err| DaemonError::Guard {
                    endpoint: e.clone(),
                    message: format!("no free loopback port for the guard: {err}"),
                })?;
                let upstream_addr = SocketAddr::from(([127, 0, 0, 1], port));
                let upstream = format!("tls/{upstream_addr}{rest}");
                zenoh.push(upstream.clone());
                guarded.push(GuardedEndpoint {
                    configured: e.clone(),
                    public: public.to_string(),
                    upstream,
                    upstream_addr,
                });
            }
            _ => zenoh.push(e.clone()),
        }
    }
    Ok((zenoh, guarded))
}

/// A free TCP port on 127.0.0.1 (bound, then released for Zenoh).
pub fn free_loopback_port() -> std::io::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}

/// Bind the public address of a guarded endpoint.
pub async fn bind(ep: &GuardedEndpoint) -> std::io::Result<TcpListener> {
    TcpListener::bind(ep.public.as_str()).await
}

/// Connections waiting for their first bytes, oldest first, and the
/// number passed on.
#[derive(Default)]
struct State {
    next_id: u64,
    pending: VecDeque<(u64, CancellationToken)>,
    passed: u64,
}

impl State {
    /// Close the oldest waiting connection; false if none waits.
    fn evict_oldest(&mut self) -> bool {
        match self.pending.pop_front() {
            Some((_, token)) => {
                token.cancel();
                true
            }
            None => false,
        }
    }

    fn forget(&mut self, id: u64) {
        self.pending.retain(|(i, _)| *i != id);
    }
}

fn lock(s: &Mutex<State>) -> std::sync::MutexGuard<'_, State> {
    s.lock().unwrap_or_else(|p| p.into_inner())
}

/// Serve one guarded endpoint until `cancel` fires.
pub async fn run(
    listener: TcpListener,
    ep: GuardedEndpoint,
    cfg: GuardConfig,
    counters: Arc<Counters>,
    cancel: CancellationToken,
) {
    info!(endpoint = %ep.configured, upstream = %ep.upstream, "TLS guard listening");
    let state = Arc::new(Mutex::new(State::default()));
    loop {
        let accepted = tokio::select! {
            _ = cancel.cancelled() => break,
            a = listener.accept() => a,
        };
        let stream = match accepted {
            Ok((stream, _peer)) => stream,
            Err(e) => {
                Counters::inc(&counters.guard_accept_errors);
                if lock(&state).evict_oldest() {
                    Counters::inc(&counters.guard_evicted);
                }
                warn!(endpoint = %ep.configured, error = %e, "TLS guard: accept failed (guard_accept_errors)");
                tokio::time::sleep(Duration::from_millis(10)).await;
                continue;
            }
        };
        Counters::inc(&counters.guard_accepted);
        let token = cancel.child_token();
        let id = {
            let mut s = lock(&state);
            if s.passed >= cfg.max_connections {
                Counters::inc(&counters.guard_refused);
                continue; // dropped: closed
            }
            while s.pending.len() as u64 >= cfg.max_pending && s.evict_oldest() {
                Counters::inc(&counters.guard_evicted);
            }
            s.next_id += 1;
            let id = s.next_id;
            s.pending.push_back((id, token.clone()));
            id
        };
        let (state, counters, upstream) = (state.clone(), counters.clone(), ep.upstream_addr);
        let hello = Duration::from_millis(cfg.hello_timeout_ms);
        let max_connections = cfg.max_connections;
        tokio::spawn(async move {
            let first = tokio::select! {
                _ = token.cancelled() => return, // evicted or stopping
                r = first_bytes(stream, hello) => r,
            };
            lock(&state).forget(id);
            let (stream, bytes, n) = match first {
                First::Hello(stream, bytes, n) => (stream, bytes, n),
                First::Timeout => return Counters::inc(&counters.guard_hello_timeouts),
                First::NotTls | First::Closed => return Counters::inc(&counters.guard_not_tls),
            };
            {
                let mut s = lock(&state);
                if s.passed >= max_connections {
                    Counters::inc(&counters.guard_refused);
                    return;
                }
                s.passed += 1;
            }
            Counters::inc(&counters.guard_passed);
            tokio::select! {
                _ = token.cancelled() => {}
                _ = relay(stream, upstream, &bytes[..n]) => {}
            }
            lock(&state).passed -= 1;
        });
    }
}

enum First {
    Hello(TcpStream, Box<[u8; 1024]>, usize),
    Timeout,
    NotTls,
    Closed,
}

/// Wait for the first bytes of a connection: a TLS handshake record?
async fn first_bytes(mut stream: TcpStream, limit: Duration) -> First {
    let mut buf = Box::new([0u8; 1024]);
    match tokio::time::timeout(limit, stream.read(&mut buf[..])).await {
        Err(_) => First::Timeout,
        Ok(Err(_)) | Ok(Ok(0)) => First::Closed,
        // TLS record: content type 22 (handshake), version major 3.
        Ok(Ok(n)) if buf[0] == 0x16 && (n < 2 || buf[1] == 0x03) => First::Hello(stream, buf, n),
        Ok(Ok(_)) => First::NotTls,
    }
}

/// Relay a client to Zenoh's listener: its first bytes, then both ways.
async fn relay(mut client: TcpStream, upstream: SocketAddr, first: &[u8]) {
    let Ok(mut zenoh) = TcpStream::connect(upstream).await else {
        return;
    };
    let _ = client.set_nodelay(true);
    let _ = zenoh.set_nodelay(true);
    if zenoh.write_all(first).await.is_ok() {
        let _ = tokio::io::copy_bidirectional(&mut client, &mut zenoh).await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tls_endpoints_move_behind_the_guard() {
        let listen = vec![
            "tcp/127.0.0.1:7447".to_string(),
            "tls/0.0.0.0:7448#tls_handshake_timeout_ms=2000".to_string(),
        ];
        let mut ports = [40001u16].into_iter();
        let (zenoh, guarded) = plan(&listen, &GuardConfig::default(), || Ok(ports.next().unwrap())).unwrap();
        assert_eq!(
            zenoh,
            [
                "tcp/127.0.0.1:7447",
                "tls/127.0.0.1:40001#tls_handshake_timeout_ms=2000"
            ]
        );
        assert_eq!(guarded.len(), 1);
        assert_eq!(guarded[0].public, "0.0.0.0:7448");
        let off = GuardConfig {
            enabled: false,
            ..GuardConfig::default()
        };
        let (zenoh, guarded) = plan(&listen, &off, || unreachable!()).unwrap();
        assert_eq!(zenoh, listen);
        assert!(guarded.is_empty());
    }

    #[tokio::test]
    async fn idle_and_junk_connections_never_reach_zenoh_and_a_client_passes() {
        // An upstream that counts what reaches it.
        let upstream = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let upstream_addr = upstream.local_addr().unwrap();
        let reached = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let r = reached.clone();
        tokio::spawn(async move {
            while let Ok((mut s, _)) = upstream.accept().await {
                r.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let mut b = [0u8; 16];
                let n = s.read(&mut b).await.unwrap_or(0);
                let _ = s.write_all(&b[..n]).await; // echo
            }
        });
        let public = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let public_addr = public.local_addr().unwrap();
        let ep = GuardedEndpoint {
            configured: "tls/test".into(),
            public: public_addr.to_string(),
            upstream: format!("tls/{upstream_addr}"),
            upstream_addr,
        };
        let cfg = GuardConfig {
            enabled: true,
            hello_timeout_ms: 200,
            max_pending: 4,
            max_connections: 8,
        };
        let counters = Arc::new(Counters::default());
        let cancel = CancellationToken::new();
        tokio::spawn(run(public, ep, cfg, counters.clone(), cancel.clone()));
        // Ten idle connections: at most four wait, six are evicted.
        let mut idle = Vec::new();
        for _ in 0..10 {
            idle.push(TcpStream::connect(public_addr).await.unwrap());
        }
        // Junk: not a TLS record.
        let mut junk = TcpStream::connect(public_addr).await.unwrap();
        junk.write_all(b"GET / HTTP/1.1\r\n\r\n").await.unwrap();
        // A TLS-looking client gets through and is relayed.
        let mut client = TcpStream::connect(public_addr).await.unwrap();
        client.write_all(&[0x16, 0x03, 0x01, 0x00]).await.unwrap();
        let mut echo = [0u8; 4];
        client.read_exact(&mut echo).await.unwrap();
        assert_eq!(echo, [0x16, 0x03, 0x01, 0x00]);
        tokio::time::sleep(Duration::from_millis(400)).await;
        let c = counters.snapshot();
        assert_eq!(reached.load(std::sync::atomic::Ordering::SeqCst), 1, "{c:?}");
        assert_eq!(c.guard_accepted, 12);
        assert_eq!(c.guard_passed, 1);
        assert_eq!(c.guard_not_tls, 1);
        assert!(c.guard_evicted >= 6, "{c:?}");
        assert_eq!(c.guard_evicted + c.guard_hello_timeouts, 10, "{c:?}");
        cancel.cancel();
    }
}
