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
//! binary. It is bounded like the daemon's own listeners: a request head
//! of at most 8 KiB within 5 s, at most 32 connections, anything else
//! answered with an error status and closed.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Semaphore, broadcast};
use tracing::{info, warn};

use super::FleetError;
use super::row::{Change, json_line};
use super::series::Series;
use super::watch::{View, listen, open, unix_now_s};

/// The page.
const PAGE: &str = include_str!("page.html");
/// The default address: loopback only.
pub const DEFAULT_HTTP: &str = "127.0.0.1:8470";
const HEAD_MAX_BYTES: usize = 8192;
const HEAD_TIMEOUT: Duration = Duration::from_secs(5);
const MAX_CONNECTIONS: usize = 32;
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

/// Serve until `shutdown` resolves.
pub async fn run(opts: ServeOptions, shutdown: impl Future<Output = ()>) -> Result<(), FleetError> {
    let listener = TcpListener::bind(opts.http).await.map_err(|e| FleetError::Http {
        addr: opts.http.to_string(),
        message: e.to_string(),
    })?;
    let s = open(&opts.connect, opts.config_file.as_deref()).await?;
    let (listening, mut rx) = listen(&s).await?;
    let state = Arc::new(Mutex::new(State::default()));
    let (events, _) = broadcast::channel::<String>(1024);
    let slots = Arc::new(Semaphore::new(MAX_CONNECTIONS));
    info!(http = %opts.http, "serving the fleet page");
    tokio::pin!(shutdown);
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
                let Ok((stream, _)) = conn else { continue };
                let Ok(slot) = slots.clone().try_acquire_owned() else {
                    tokio::spawn(refuse(stream));
                    continue;
                };
                let (state, events) = (state.clone(), events.subscribe());
                tokio::spawn(async move {
                    if let Err(e) = handle(stream, state, events).await {
                        warn!(error = %e, "http connection");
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

async fn refuse(mut stream: TcpStream) {
    let _ = stream
        .write_all(b"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\nConnection: close\r\n\r\n")
        .await;
}

async fn respond(stream: &mut TcpStream, status: &str, kind: &str, body: &[u8]) -> std::io::Result<()> {
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).await?;
    stream.write_all(body).await?;
    stream.shutdown().await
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
    state: Arc<Mutex<State>>,
    mut events: broadcast::Receiver<String>,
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
            let rows: Vec<String> = {
                let st = state.lock().unwrap_or_else(|p| p.into_inner());
                let now = unix_now_s();
                st.view
                    .fleet
                    .rows()
                    .map(|r| json_line(if r.gone { Change::Gone } else { Change::Setpoint }, r, now))
                    .collect()
            };
            stream
                .write_all(b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n")
                .await?;
            for r in rows {
                stream.write_all(format!("data: {r}\n\n").as_bytes()).await?;
            }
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
                stream.write_all(line.as_bytes()).await?;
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
