//! The daemon as a J1939 node on SocketCAN: the CAN writer, which sends
//! the output frames (the optional setpoint message and CM1) only from a
//! source address it has claimed (SAE J1939-81), answers requests for its
//! claim, gives the address up to a node with a lower NAME, and watches
//! the other commanders (CM1 and HVAC_SETPOINT from other nodes) for
//! `j1939.cm1_policy`. The claim is the pure [`AddressClaimer`], the
//! commanders the pure [`Commanders`]; this is the socket around them.
//!
//! Why a raw CAN socket and not the kernel's J1939 stack (`CAN_J1939`
//! sockets, module can-j1939): the kernel does not claim addresses
//! itself. With NAME-bound sockets it keeps a table of the claims it has
//! seen and sends from the address a NAME holds, but the procedure
//! (sending PGN 60928, the 250 ms wait, answering requests, moving to
//! another address or sending Cannot Claim) is left to user space, e.g.
//! can-utils' j1939acd. The daemon would still need the whole procedure,
//! plus a second kind of socket (not wrapped by the socketcan crate), and
//! its reader on the raw socket — the decoding path measured at 0 lost of
//! 8,000 frames/s — stays as it is either way. So the procedure is done
//! here, on one raw socket that both writes and reads: the kernel does not
//! hand a raw socket the frames it sent itself (CAN_RAW_RECV_OWN_MSGS is
//! off), so whatever this socket receives came from another node, and its
//! filters let through only Address Claimed, Request, CM1, HVAC_SETPOINT
//! and frames from the daemon's own address (a conflict).
//!
//! Requests (PGN 59904, J1939-21): for Address Claimed, answered with the
//! claim (a Cannot Claim after its pseudo-random delay, J1939-81); for a
//! PGN the daemon has sent (CM1, its setpoint frame), with its latest
//! frame of it (a CM1 only where the policy lets it out); for any other
//! PGN, addressed to the daemon's claimed address, with a NACK (PGN
//! 59392); global requests for other PGNs are not answered.
//!
//! A daemon with nothing to send claims nothing: the claim starts with the
//! first output frame, which is held (with the latest of each kind) until
//! the claim stands 250 ms later. Without an address every output frame is
//! dropped and counted (`can_out_not_claimed`); reading CAN and publishing
//! on Zenoh go on. The writer ends when its queue's senders are gone, after
//! it has sent what is queued (the final "stopped" frame and CM1 among it).

use std::sync::Arc;
use std::time::Duration;

use socketcan::tokio::CanSocket;
use socketcan::{CanFilter, SocketOptions};
use tokio::sync::mpsc;
use tracing::{info, warn};

use crate::can::RawFrame;
use crate::can::address_claim::{AddressClaimer, Event, PGN_ADDRESS_CLAIMED, State, Step};
use crate::can::j1939::J1939Id;
use crate::daemon::clock::Clock;
use crate::daemon::commanders::Commanders;
use crate::daemon::config::{CanConfig, Cm1Policy, DaemonConfig};
use crate::daemon::counters::Counters;
use crate::daemon::io::can_socket::OutFrame;
use crate::daemon::status::{J1939Status, SharedNode};

/// The node's settings, from `[j1939]` (restart-only).
#[derive(Debug, Clone)]
pub struct NodeConfig {
    pub can: CanConfig,
    pub claimer: AddressClaimer,
    pub policy: Cm1Policy,
    pub yield_ms: u64,
}

impl NodeConfig {
    pub fn from_config(cfg: &DaemonConfig) -> NodeConfig {
        let j = &cfg.j1939;
        NodeConfig {
            can: cfg.can.clone(),
            claimer: AddressClaimer::new(
                j.name.name(),
                cfg.j1939_address(),
                (j.address_range[0], j.address_range[1]),
            ),
            policy: j.cm1_policy,
            yield_ms: (j.cm1_yield_s * 1000.0).round() as u64,
        }
    }
}

/// The status before the node sent anything.
pub fn initial_status(cfg: &DaemonConfig) -> J1939Status {
    let n = NodeConfig::from_config(cfg);
    let mut s = J1939Status::default();
    describe(&mut s, &n, None);
    s
}

const EFF: u32 = libc::CAN_EFF_FLAG;

/// What the node's socket lets through (extended frames only): Address
/// Claimed (PF 0xEE), Request (PF 0xEA), CM1 (PF 0xE0), HVAC_SETPOINT
/// (PGN 0xFF50), and anything from `own` (a conflict).
fn filters(own: Option<u8>) -> Vec<CanFilter> {
    let pf = 0x03FF_0000 | EFF;
    let mut f = vec![
        CanFilter::new(0x00EE_0000 | EFF, pf),
        CanFilter::new(0x00EA_0000 | EFF, pf),
        CanFilter::new(0x00E0_0000 | EFF, pf),
        CanFilter::new(0x00FF_5000 | EFF, 0x03FF_FF00 | EFF),
    ];
    if let Some(a) = own {
        f.push(CanFilter::new(u32::from(a) | EFF, 0xFF | EFF));
    }
    f
}

fn open(interface: &str, own: Option<u8>) -> std::io::Result<CanSocket> {
    let s = CanSocket::open(interface)?;
    s.set_filters(&filters(own))?;
    Ok(s)
}

/// The status fields that follow from the claim.
fn describe(s: &mut J1939Status, n: &NodeConfig, lost: Option<&str>) {
    let c = &n.claimer;
    s.name = c.name().to_string();
    s.preferred_address = c.preferred();
    s.address = c.address();
    s.claim = match c.state() {
        State::Idle => "unclaimed",
        State::Claiming { lost: true, .. } => "lost",
        State::Claiming { .. } => "claiming",
        State::Claimed { .. } => "claimed",
        State::CannotClaim => "cannot_claim",
    };
    if let Some(l) = lost {
        s.reason = Some(l.to_string());
    }
    s.cm1_policy = match n.policy {
        Cm1Policy::Yield => "yield",
        Cm1Policy::Warn => "warn",
    };
}

/// The node's task state.
struct Node {
    n: NodeConfig,
    commanders: Commanders,
    counters: Arc<Counters>,
    shared: SharedNode,
    clock: Clock,
    sock: Option<CanSocket>,
    /// The address the socket's filters were set for.
    filtered_for: Option<u8>,
    /// The latest setpoint frame and CM1 while the claim is pending.
    held: [Option<OutFrame>; 2],
    /// The latest setpoint frame and CM1 sent (answers to requests).
    last_sent: [Option<OutFrame>; 2],
    lost_reason: Option<String>,
}

impl Node {
    fn now_ms(&self) -> u64 {
        (self.clock.now_s() * 1000.0).round().max(0.0) as u64
    }

    fn try_open(&mut self) {
        if self.sock.is_some() {
            return;
        }
        let own = self.n.claimer.own_address();
        match open(&self.n.can.interface, own) {
            Ok(s) => {
                self.sock = Some(s);
                self.filtered_for = own;
            }
            Err(e) => {
                Counters::inc(&self.counters.can_out_open_errors);
                warn!(interface = %self.n.can.interface, error = %e, "cannot open the CAN interface to send on it");
            }
        }
    }

    /// Write one frame; a failure drops the socket (reopened later).
    async fn write(&mut self, raw: RawFrame) -> bool {
        self.try_open();
        let (Some(s), Ok(frame)) = (&self.sock, socketcan::CanFrame::try_from(raw)) else {
            return false;
        };
        match s.write_frame(frame).await {
            Ok(()) => true,
            Err(e) => {
                warn!(interface = %self.n.can.interface, error = %e, "cannot send on CAN, reopening");
                self.sock = None;
                false
            }
        }
    }

    /// Send what a step of the claim asks for, log and count its events.
    async fn apply(&mut self, step: Step) {
        for raw in step.send {
            let claim = J1939Id::from_can_id(raw.id).pgn == PGN_ADDRESS_CLAIMED;
            if self.write(raw).await {
                Counters::inc(if claim {
                    &self.counters.j1939_claims_sent
                } else {
                    &self.counters.j1939_nacks_sent
                });
            }
        }
        if step.events.iter().any(|e| matches!(e, Event::Claiming { .. })) {
            // The 250 ms count from the frame on the bus, not from before
            // the write.
            self.n.claimer.claim_sent(self.now_ms());
        }
        let mut flush = false;
        for ev in step.events {
            match ev {
                Event::Claiming { address } => {
                    info!(address = %hex(address), name = %self.n.claimer.name(), "J1939: claiming the source address")
                }
                Event::Claimed { address } => {
                    info!(address = %hex(address), "J1939: source address claimed");
                    flush = true;
                }
                Event::Lost { address, to } => {
                    Counters::inc(&self.counters.j1939_addresses_lost);
                    let r = format!("address {} lost to the node with the lower NAME {to}", hex(address));
                    warn!("J1939: {r}; nothing is sent from it any more");
                    self.lost_reason = Some(r);
                }
                Event::Defended { address, against } => {
                    info!(address = %hex(address), against = %against, "J1939: another node claimed the daemon's address with a higher NAME; claimed again")
                }
                Event::CannotClaim => {
                    warn!(
                        "J1939: cannot claim a source address (j1939.address and j1939.address_range taken, or the NAME is \
                         not arbitrary-address capable): Cannot Claim sent; nothing more is sent on CAN, reading and \
                         publishing go on"
                    );
                    for h in self.held.iter_mut() {
                        if h.take().is_some() {
                            Counters::inc(&self.counters.can_out_not_claimed);
                        }
                    }
                }
                Event::RequestAnswered => Counters::inc(&self.counters.j1939_requests_answered),
                Event::Nacked { .. } => {} // counted as sent above
                Event::Requested { pgn, .. } => {
                    // Answered with the latest frame of that PGN sent.
                    let f = self
                        .last_sent
                        .iter()
                        .flatten()
                        .find(|f| J1939Id::from_can_id(f.raw.id).pgn == pgn)
                        .copied();
                    if let Some(f) = f
                        && self.send_out(f).await
                    {
                        Counters::inc(&self.counters.j1939_requests_answered);
                    }
                }
                Event::Conflict { pgn } => {
                    Counters::inc(&self.counters.j1939_address_conflicts);
                    let own = self.n.claimer.own_address().unwrap_or_default();
                    let text = format!(
                        "another node sends PGN {pgn} from the daemon's address {} (an address conflict)",
                        hex(own)
                    );
                    let mut g = self.shared.lock().unwrap_or_else(|p| p.into_inner());
                    if g.j1939.address_conflicts == 0 {
                        warn!("J1939: {text} (j1939_address_conflicts)");
                    }
                    g.j1939.address_conflicts += 1;
                    g.j1939.last_conflict = Some(text);
                }
                Event::Malformed { pgn, len } => {
                    Counters::inc(&self.counters.j1939_malformed);
                    warn!(pgn, len, "J1939: a frame of wrong length ignored (j1939_malformed)");
                }
            }
        }
        if flush {
            for h in [self.held[0].take(), self.held[1].take()].into_iter().flatten() {
                self.send_out(h).await;
            }
        }
        self.refresh_filters();
        self.publish_status();
    }

    /// Filters follow the address held (frames from it by others).
    fn refresh_filters(&mut self) {
        let own = self.n.claimer.own_address();
        if own != self.filtered_for
            && let Some(s) = &self.sock
        {
            if let Err(e) = s.set_filters(&filters(own)) {
                warn!(error = %e, "cannot set the CAN filters of the J1939 node");
            }
            self.filtered_for = own;
        }
    }

    fn publish_status(&self) {
        let now = self.now_ms();
        let mut g = self.shared.lock().unwrap_or_else(|p| p.into_inner());
        describe(&mut g.j1939, &self.n, self.lost_reason.as_deref());
        g.j1939.cm1_yielding_to = match self.n.policy {
            Cm1Policy::Yield => self.commanders.spoke_within(now, self.n.yield_ms),
            Cm1Policy::Warn => None,
        };
        g.commanders_seen = self.commanders.snapshot(now);
    }

    /// An output frame from the daemon.
    async fn on_out(&mut self, f: OutFrame) {
        match self.n.claimer.state() {
            State::Idle => {
                self.held[usize::from(f.cm1)] = Some(f);
                let step = self.n.claimer.start(self.now_ms());
                self.apply(step).await;
            }
            State::Claiming { .. } => {
                if self.held[usize::from(f.cm1)].replace(f).is_some() {
                    Counters::inc(&self.counters.can_out_dropped);
                }
            }
            State::Claimed { .. } => {
                self.send_out(f).await;
            }
            State::CannotClaim => Counters::inc(&self.counters.can_out_not_claimed),
        }
    }

    /// Send an output frame from the claimed address (CM1 held back while
    /// another commander speaks, under "yield"); whether it went out.
    async fn send_out(&mut self, OutFrame { mut raw, cm1 }: OutFrame) -> bool {
        let Some(address) = self.n.claimer.address() else {
            Counters::inc(&self.counters.can_out_not_claimed);
            return false;
        };
        if cm1
            && self.n.policy == Cm1Policy::Yield
            && self.commanders.spoke_within(self.now_ms(), self.n.yield_ms).is_some()
        {
            Counters::inc(&self.counters.can_out_cm1_yielded);
            return false;
        }
        if raw.extended {
            raw.id = (raw.id & !0xFF) | u32::from(address);
        }
        let sent = self.write(raw).await;
        if sent && raw.extended {
            self.n.claimer.provide(J1939Id::from_can_id(raw.id).pgn);
            self.last_sent[usize::from(cm1)] = Some(OutFrame { raw, cm1 });
        }
        Counters::inc(if sent {
            &self.counters.can_out_frames
        } else {
            &self.counters.can_out_dropped
        });
        if sent && cm1 {
            Counters::inc(&self.counters.can_out_cm1_frames);
        }
        sent
    }

    /// A frame from another node.
    async fn on_in(&mut self, raw: RawFrame) {
        let now = self.now_ms();
        if raw.extended
            && !raw.remote
            && !raw.error
            && let Some(new) = self.commanders.on_frame(raw.id, now)
        {
            Counters::inc(&self.counters.commander_frames);
            if new {
                let id = J1939Id::from_can_id(raw.id);
                warn!(
                    source = %hex(id.source_address),
                    pgn = id.pgn,
                    policy = ?self.n.policy,
                    "J1939: another commander on the bus (commanders_seen)"
                );
            }
        }
        let step = self.n.claimer.on_frame(&raw, now);
        self.apply(step).await;
    }
}

fn hex(a: u8) -> String {
    format!("{a:#04X}")
}

/// What woke the node.
enum Wake {
    Out(Option<OutFrame>),
    In(std::io::Result<socketcan::CanFrame>),
    Deadline,
    Retry,
}

/// Run the node until the queue's senders are gone.
pub async fn run(
    n: NodeConfig,
    mut rx: mpsc::Receiver<OutFrame>,
    counters: Arc<Counters>,
    shared: SharedNode,
    clock: Clock,
) {
    let retry = Duration::from_millis(n.can.reconnect_interval_ms.max(10));
    let mut node = Node {
        n,
        commanders: Commanders::default(),
        counters,
        shared,
        clock,
        sock: None,
        filtered_for: None,
        held: [None, None],
        last_sent: [None, None],
        lost_reason: None,
    };
    node.try_open();
    node.publish_status();
    loop {
        let deadline = node
            .n
            .claimer
            .deadline_ms()
            .map(|ms| tokio::time::Instant::from_std(node.clock.instant_at(ms as f64 / 1000.0)));
        let wake = tokio::select! {
            biased;
            _ = async { tokio::time::sleep_until(deadline.expect("guarded")).await }, if deadline.is_some() => Wake::Deadline,
            r = async { node.sock.as_ref().expect("guarded").read_frame().await }, if node.sock.is_some() => Wake::In(r),
            m = rx.recv() => Wake::Out(m),
            _ = tokio::time::sleep(retry), if node.sock.is_none() => Wake::Retry,
        };
        match wake {
            Wake::Out(None) => {
                // Stopping while the claim is pending: what is held cannot go.
                for h in node.held.iter_mut() {
                    if h.take().is_some() {
                        Counters::inc(&node.counters.can_out_not_claimed);
                    }
                }
                break;
            }
            Wake::Out(Some(f)) => node.on_out(f).await,
            Wake::In(Ok(frame)) => node.on_in(RawFrame::from(frame)).await,
            Wake::In(Err(e)) => {
                warn!(interface = %node.n.can.interface, error = %e, "J1939 node: CAN read failed, reopening");
                node.sock = None;
            }
            Wake::Deadline => {
                let step = node.n.claimer.poll(node.now_ms());
                node.apply(step).await;
            }
            Wake::Retry => node.try_open(),
        }
    }
}
