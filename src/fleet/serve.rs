//! `hvac-setpoint fleet serve --http ADDR`: the fleet view as one web page
//! for a depot's screen. The same subscriptions and rows as `fleet watch`;
//! `GET /` is the page (`page.html`), `GET /events` the rows as
//! server-sent events (every row at connect, then one event per update),
//! `GET /history.json` the last hour per bus ([`super::series`]) that the
//! page plots as small inline SVGs. Loopback by default.
//!
//! The HTTP side is hand-written on tokio: three GET routes without
//! bodies and one long-lived stream, where a server framework (hyper,
//! axum) would add some twenty crates and minutes of build to the daemon's
//! binary. It is bounded so that no client can lock the others out: a
//! request head of at most 8 KiB within 5 s; at most 256 connections in
//! all and 16 per client address, of which at most 128 (6 per address, a
//! browser's own limit per host) may be event streams, so that the page
//! and its history are served while the streams are full; every response
//! and every event must be taken by the client within 10 s, or the
//! connection is dropped (a tab that stopped reading frees its slot; the
//! kernel queues at most some 128 KiB per connection, so that a stall
//! shows).
//! A connection over a limit is answered `503 Service Unavailable` and
//! closed after its request is read (not reset), as far as 64 such
//! answers at once allow. The page has no authentication: a bind other
//! than loopback is warned about at start.

use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpSocket, TcpStream};
use tokio::sync::{Semaphore, broadcast};
use tracing::{info, warn};

use super::FleetError;
use super::row::{Change, json_line};
use super::series::Series;
use super::watch::{View, listen, open_retrying, unix_now_s};

/// The page.
const PAGE: &str = include_str!("page.html");
/// The default address: loopback only.
pub const DEFAULT_HTTP: &str = "127.0.0.1:8470";
const HEAD_MAX_BYTES: usize = 8192;
const HEAD_TIMEOUT: Duration = Duration::from_secs(5);
/// Connections at once, in all and per client address.
const MAX_CONNECTIONS: usize = 256;
const MAX_CONNECTIONS_PER_CLIENT: usize = 16;
/// Event streams at once, in all and per client address (a browser opens
/// at most 6 connections per host): fewer than the connections, so that
/// the page and its history are always served.
const MAX_STREAMS: usize = 128;
const MAX_STREAMS_PER_CLIENT: usize = 6;
/// A response, or one event, not taken by the client within this long:
/// the connection is dropped.
const WRITE_TIMEOUT: Duration = Duration::from_secs(10);
/// Bytes the kernel queues for a connection at most (Linux doubles it, and
/// the fixed size ends its autotuning to megabytes): a stream its client
/// stopped reading stalls after this much, and [`WRITE_TIMEOUT`] later it
/// is dropped.
const SEND_BUFFER_BYTES: u32 = 64 * 1024;
/// Responses are written in pieces of this size, each within
/// [`WRITE_TIMEOUT`] (a long history to a slow client is no stall).
const WRITE_CHUNK_BYTES: usize = 64 * 1024;
/// Refused connections answered (503) at once; past that they are closed
/// outright.
const MAX_REFUSALS: usize = 64;
/// How long a refused connection's request is read (so that closing it
/// is no reset).
const REFUSAL_DRAIN: Duration = Duration::from_secs(1);
/// A comment line this often keeps idle event streams open through
/// proxies and shows a dead client.
const KEEPALIVE: Duration = Duration::from_secs(15);

/// What `fleet serve` was asked for.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    pub http: SocketAddr,
    pub connect: Vec<String>,
    pub config_file: Option<PathBuf>,
}

#[derive(Default)]
struct State {
    view: View,
    series: Series,
}

/// What one client address holds.
#[derive(Debug, Default, Clone, Copy)]
struct Held {
    connections: usize,
    streams: usize,
}

/// The connections and streams per client address.
#[derive(Debug, Default)]
struct Clients(Mutex<HashMap<IpAddr, Held>>);

/// Which count a [`Slot`] holds.
#[derive(Debug, Clone, Copy)]
enum Kind {
    Connection,
    Stream,
}

/// One connection or stream of a client, counted while this lives.
struct Slot {
    clients: Arc<Clients>,
    ip: IpAddr,
    kind: Kind,
    _global: tokio::sync::OwnedSemaphorePermit,
}

impl Clients {
    /// A slot of `kind` for `ip` when both the global `pool` and the
    /// client's own limit have one.
    fn take(self: &Arc<Self>, ip: IpAddr, kind: Kind, pool: &Arc<Semaphore>) -> Option<Slot> {
        let mut m = self.0.lock().unwrap_or_else(|p| p.into_inner());
        let held = m.get(&ip).copied().unwrap_or_default();
        let (n, max) = match kind {
            Kind::Connection => (held.connections, MAX_CONNECTIONS_PER_CLIENT),
            Kind::Stream => (held.streams, MAX_STREAMS_PER_CLIENT),
        };
        if n >= max {
            return None;
        }
        // Only an address that holds something has an entry.
        let global = pool.clone().try_acquire_owned().ok()?;
        let held = m.entry(ip).or_default();
        match kind {
            Kind::Connection => held.connections += 1,
            Kind::Stream => held.streams += 1,
        }
        Some(Slot {
            clients: self.clone(),
            ip,
            kind,
            _global: global,
        })
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        let mut m = self.clients.0.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(held) = m.get_mut(&self.ip) {
            match self.kind {
                Kind::Connection => held.connections = held.connections.saturating_sub(1),
                Kind::Stream => held.streams = held.streams.saturating_sub(1),
            }
            if held.connections == 0 && held.streams == 0 {
                m.remove(&self.ip);
            }
        }
    }
}

/// The limits shared by the connections.
struct Limits {
    clients: Arc<Clients>,
    connections: Arc<Semaphore>,
    streams: Arc<Semaphore>,
    refusals: Arc<Semaphore>,
}

/// Serve until `shutdown` resolves.
pub async fn run(opts: ServeOptions, shutdown: impl Future<Output = ()>) -> Result<(), FleetError> {
    let listener = bind(opts.http).map_err(|e| FleetError::Http {
        addr: opts.http.to_string(),
        message: e.to_string(),
    })?;
    if !opts.http.ip().is_loopback() {
        warn!(
            http = %opts.http,
            "the fleet page has no authentication: anyone who can reach this address sees every bus; \
             keep it on loopback or a trusted depot network, or put an authenticating proxy in front"
        );
    }
    tokio::pin!(shutdown);
    let Some(s) = open_retrying(&opts.connect, opts.config_file.as_deref(), &mut shutdown).await? else {
        return Ok(());
    };
    let (listening, mut rx) = listen(&s).await?;
    let state = Arc::new(Mutex::new(State::default()));
    let (events, _) = broadcast::channel::<String>(1024);
    let limits = Arc::new(Limits {
        clients: Arc::default(),
        connections: Arc::new(Semaphore::new(MAX_CONNECTIONS)),
        streams: Arc::new(Semaphore::new(MAX_STREAMS)),
        refusals: Arc::new(Semaphore::new(MAX_REFUSALS)),
    });
    info!(http = %opts.http, "serving the fleet page");
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            heard = rx.recv() => {
                let Some(heard) = heard else { break };
                let mut st = state.lock().unwrap_or_else(|p| p.into_inner());
                let State { view, series } = &mut *st;
                if let Some((change, row)) = view.apply(heard) {
                    if change == Change::Setpoint {
                        series.push(row);
                    }
                    let _ = events.send(json_line(change, row, unix_now_s()));
                }
            }
            conn = listener.accept() => {
                let Ok((stream, peer)) = conn else { continue };
                let Some(slot) = limits.clients.take(peer.ip(), Kind::Connection, &limits.connections) else {
                    if let Ok(permit) = limits.refusals.clone().try_acquire_owned() {
                        tokio::spawn(async move {
                            refuse(stream).await;
                            drop(permit);
                        });
                    }
                    continue;
                };
                let (state, events, limits) = (state.clone(), events.subscribe(), limits.clone());
                tokio::spawn(async move {
                    if let Err(e) = handle(stream, peer.ip(), state, events, &limits).await {
                        warn!(error = %e, client = %peer, "http connection");
                    }
                    drop(slot);
                });
            }
        }
    }
    drop(listening);
    s.close().await.map_err(FleetError::zenoh("closing the session"))?;
    Ok(())
}

/// The page's listener on `addr`: its connections inherit its send buffer
/// of [`SEND_BUFFER_BYTES`].
fn bind(addr: SocketAddr) -> std::io::Result<TcpListener> {
    let s = if addr.is_ipv4() {
        TcpSocket::new_v4()?
    } else {
        TcpSocket::new_v6()?
    };
    s.set_reuseaddr(true)?;
    s.set_send_buffer_size(SEND_BUFFER_BYTES)?;
    s.bind(addr)?;
    s.listen(1024)
}

const BUSY: &[u8] =
    b"HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain\r\nContent-Length: 34\r\nRetry-After: 5\r\nConnection: close\r\n\r\ntoo many connections; retry later\n";

/// Answer 503 and close, having read what the client sent (closing with
/// unread bytes would be a reset, and the client would never see the
/// status).
async fn refuse(mut stream: TcpStream) {
    let _ = tokio::time::timeout(REFUSAL_DRAIN, async {
        stream.write_all(BUSY).await?;
        stream.shutdown().await?;
        let mut buf = [0u8; 1024];
        while stream.read(&mut buf).await? > 0 {}
        Ok::<(), std::io::Error>(())
    })
    .await;
}

/// `bytes` to the client, every [`WRITE_CHUNK_BYTES`] of them within
/// [`WRITE_TIMEOUT`], or an error.
async fn write_within(stream: &mut TcpStream, bytes: &[u8]) -> std::io::Result<()> {
    for chunk in bytes.chunks(WRITE_CHUNK_BYTES) {
        tokio::time::timeout(WRITE_TIMEOUT, stream.write_all(chunk))
            .await
            .map_err(|_| {
                std::io::Error::new(
                    std::io::ErrorKind::TimedOut,
                    "the client took nothing for 10 s: dropped",
                )
            })??;
    }
    Ok(())
}

async fn respond(stream: &mut TcpStream, status: &str, kind: &str, body: &[u8]) -> std::io::Result<()> {
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let mut all = head.into_bytes();
    all.extend_from_slice(body);
    write_within(stream, &all).await?;
    let _ = tokio::time::timeout(WRITE_TIMEOUT, stream.shutdown()).await;
    Ok(())
}

/// The request line's method and path, once the head is complete.
fn request_line(head: &[u8]) -> Option<(&str, &str)> {
    let text = std::str::from_utf8(head).ok()?;
    let mut parts = text.lines().next()?.split(' ');
    let (method, path, version) = (parts.next()?, parts.next()?, parts.next()?);
    version.starts_with("HTTP/1.").then_some((method, path))
}

async fn handle(
    mut stream: TcpStream,
    ip: IpAddr,
    state: Arc<Mutex<State>>,
    mut events: broadcast::Receiver<String>,
    limits: &Limits,
) -> std::io::Result<()> {
    let mut head = Vec::with_capacity(1024);
    let complete = tokio::time::timeout(HEAD_TIMEOUT, async {
        let mut buf = [0u8; 1024];
        while !head.windows(4).any(|w| w == b"\r\n\r\n") {
            let n = stream.read(&mut buf).await?;
            if n == 0 || head.len() + n > HEAD_MAX_BYTES {
                return Ok::<bool, std::io::Error>(false);
            }
            head.extend_from_slice(&buf[..n]);
        }
        Ok(true)
    })
    .await;
    if !matches!(complete, Ok(Ok(true))) {
        return respond(&mut stream, "400 Bad Request", "text/plain", b"bad or slow request\n").await;
    }
    let Some((method, path)) = request_line(&head) else {
        return respond(&mut stream, "400 Bad Request", "text/plain", b"bad request line\n").await;
    };
    if method != "GET" {
        return respond(&mut stream, "405 Method Not Allowed", "text/plain", b"GET only\n").await;
    }
    match path.split('?').next().unwrap_or_default() {
        "/" => respond(&mut stream, "200 OK", "text/html; charset=utf-8", PAGE.as_bytes()).await,
        "/history.json" => {
            let body = {
                let st = state.lock().unwrap_or_else(|p| p.into_inner());
                serde_json::to_vec(&st.series).unwrap_or_default()
            };
            respond(&mut stream, "200 OK", "application/json", &body).await
        }
        "/events" => {
            let Some(_stream_slot) = limits.clients.take(ip, Kind::Stream, &limits.streams) else {
                return respond(
                    &mut stream,
                    "503 Service Unavailable",
                    "text/plain",
                    b"too many event streams; close other tabs or retry later\n",
                )
                .await;
            };
            let rows: Vec<String> = {
                let st = state.lock().unwrap_or_else(|p| p.into_inner());
                let now = unix_now_s();
                st.view
                    .fleet
                    .rows()
                    .map(|r| json_line(if r.gone { Change::Gone } else { Change::Setpoint }, r, now))
                    .collect()
            };
            let mut first = String::from(
                "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
            );
            for r in rows {
                first.push_str("data: ");
                first.push_str(&r);
                first.push_str("\n\n");
            }
            write_within(&mut stream, first.as_bytes()).await?;
            loop {
                let line = tokio::select! {
                    ev = events.recv() => match ev {
                        Ok(line) => format!("data: {line}\n\n"),
                        // Fell behind: the next events still come.
                        Err(broadcast::error::RecvError::Lagged(n)) => format!(": {n} updates skipped\n\n"),
                        Err(broadcast::error::RecvError::Closed) => return Ok(()),
                    },
                    _ = tokio::time::sleep(KEEPALIVE) => ": keep-alive\n\n".to_owned(),
                };
                write_within(&mut stream, line.as_bytes()).await?;
            }
        }
        _ => respond(&mut stream, "404 Not Found", "text/plain", b"not found\n").await,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_lines_are_read_strictly() {
        assert_eq!(
            request_line(b"GET /events HTTP/1.1\r\nHost: x\r\n\r\n"),
            Some(("GET", "/events"))
        );
        assert_eq!(request_line(b"GET /\r\n\r\n"), None);
        assert_eq!(request_line(b"GET / SPDY/3\r\n\r\n"), None);
        assert_eq!(request_line(b"\xff\xfe / HTTP/1.1\r\n\r\n"), None);
    }
}
