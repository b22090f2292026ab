//! SAE J1939-81 address claiming, pure: the 64-bit NAME a node claims an
//! address with, and the claim procedure as a state machine (time and
//! received frames in, frames to send and the state out), so that it is
//! tested on a host without CAN and the socket around it stays thin
//! (`daemon::io::j1939_node`).
//!
//! The procedure (J1939-81, "address claim procedure"):
//! - before any other frame, a node sends Address Claimed (PGN 60928, to
//!   global, from the address it wants, its NAME as the data) and waits
//!   [`CLAIM_TIMEOUT_MS`] (250 ms) for contention before it uses the
//!   address; this state machine waits the 250 ms at any address (the
//!   standard lets nodes at 0–127 and 248–253 skip it: waiting costs a
//!   quarter of a second once and is never wrong);
//! - an Address Claimed from another node for the same address is
//!   contention, decided by the NAME: the lower NAME wins. The winner
//!   claims again (so that the loser hears it); the loser stops using the
//!   address at once and, if its NAME says it is arbitrary-address capable,
//!   claims a free address of its configured range, otherwise (or with the
//!   range full) it sends Cannot Claim (Address Claimed from the null
//!   address 254) and sends nothing else;
//! - a Request (PGN 59904) for PGN 60928, to global or to the node's
//!   address, is answered with the node's Address Claimed (or Cannot
//!   Claim). J1939-81, "Cannot Claim Address": a node without an address
//!   answers a Request for Address Claimed with Cannot Claim after a
//!   pseudo-random delay of 0–153 ms (0.6 ms × a number 0–255), so that
//!   several nodes without an address, all answering the same global
//!   request, do not collide; the number here comes from the NAME and the
//!   count of such answers ([`cannot_claim_delay_ms`]), so two nodes with
//!   different NAMEs wait differently and one node differently each time.
//!   Requests that come while an answer is pending get that one answer.
//!   The Address Claimed answer of a node that holds an address, and the
//!   Cannot Claim of a node that just lost contention, go at once (the
//!   standard asks no delay for them);
//! - a Request to the node's claimed address (destination-specific) for a
//!   PGN it does not provide is answered with a NACK (J1939-21,
//!   "Acknowledgement", PGN 59392, control byte 1, to global, with the
//!   requester's address and the PGN asked for); a global request for such
//!   a PGN is not answered (J1939-21: no NACK to a global request). The
//!   PGNs the node sends ([`AddressClaimer::provide`]) are reported as
//!   [`Event::Requested`] for the socket around it to answer with the
//!   frame. While the claim is pending (the 250 ms) nothing but the claim
//!   goes out, so no NACK either.
//!
//! Other timing of J1939-81 and what is done with it: the 250 ms wait
//! after an Address Claimed counts from the frame on the bus
//! ([`AddressClaimer::claim_sent`]); nodes at 0–127 and 248–253 may skip
//! it but this one never does (above); a node that has not tried to claim
//! sends nothing, not even an answer to a request.
//!
//! Frames from the node's own address that are not its own (the socket
//! this runs on does not receive what it sent) are another node on the
//! same address without a claim: reported as [`Event::Conflict`]. Bad
//! input (an Address Claimed shorter than 8 bytes, a Request shorter than
//! 3) is reported as [`Event::Malformed`] and changes nothing.

use std::collections::BTreeMap;

use crate::can::RawFrame;
use crate::can::j1939::{GLOBAL_ADDRESS, J1939Id};

/// PGN 60928, Address Claimed (and Cannot Claim from address 254).
pub const PGN_ADDRESS_CLAIMED: u32 = 0xEE00;
/// PGN 59904, Request.
pub const PGN_REQUEST: u32 = 0xEA00;
/// The null address: the source of Cannot Claim.
pub const NULL_ADDRESS: u8 = 254;
/// The highest address a node may claim.
pub const MAX_ADDRESS: u8 = 253;
/// J1939-81: a claim stands if no contending claim came within this.
pub const CLAIM_TIMEOUT_MS: u64 = 250;
/// J1939-81: Address Claimed and Request go at priority 6.
const PRIORITY: u8 = 6;
/// PGN 59392, Acknowledgement (J1939-21).
pub const PGN_ACKNOWLEDGEMENT: u32 = 0xE800;
/// J1939-21, Acknowledgement, byte 1: 1 = negative acknowledgement (NACK).
pub const ACK_CONTROL_NACK: u8 = 1;
/// J1939-81, "Cannot Claim Address": the longest pseudo-random delay
/// before Cannot Claim in answer to a Request for Address Claimed
/// (0.6 ms × 255).
pub const CANNOT_CLAIM_DELAY_MAX_MS: u64 = 153;

/// The pseudo-random delay (ms, 0–153) before the `answer`-th (from 0)
/// Cannot Claim sent in answer to a Request for Address Claimed
/// (J1939-81, "Cannot Claim Address": 0.6 ms × a pseudo-random number
/// 0–255). The number is the low byte of a SplitMix64 step of the NAME
/// and the answer's count: deterministic (tests can predict it), different
/// for different NAMEs and from one answer to the next.
pub fn cannot_claim_delay_ms(name: Name, answer: u64) -> u64 {
    let mut z = name.0 ^ answer.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    // 0.6 ms × (0..=255), to the nearest ms: 0..=153.
    ((z & 0xFF) * 6 + 5) / 10
}

/// A 64-bit J1939 NAME; the lower value has the higher priority.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Name(pub u64);

/// The fields of a NAME (J1939-81, "NAME"), by bit from the lowest:
/// identity number 0–20, manufacturer code 21–31, ECU instance 32–34,
/// function instance 35–39, function 40–47, a reserved bit 48, vehicle
/// system 49–55, vehicle system instance 56–59, industry group 60–62,
/// arbitrary address capable 63.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NameFields {
    pub arbitrary_address_capable: bool,
    /// 3 bits (0 global, 1 on-highway, 2 agricultural, …).
    pub industry_group: u8,
    /// 4 bits.
    pub vehicle_system_instance: u8,
    /// 7 bits.
    pub vehicle_system: u8,
    /// 8 bits.
    pub function: u8,
    /// 5 bits.
    pub function_instance: u8,
    /// 3 bits.
    pub ecu_instance: u8,
    /// 11 bits, assigned by SAE.
    pub manufacturer_code: u16,
    /// 21 bits, unique per unit of a manufacturer (a serial number).
    pub identity_number: u32,
}

impl NameFields {
    /// The NAME, or the first field too wide for its bits.
    pub fn name(&self) -> Result<Name, String> {
        let fields: [(&str, u64, u32); 8] = [
            ("industry_group", u64::from(self.industry_group), 3),
            ("vehicle_system_instance", u64::from(self.vehicle_system_instance), 4),
            ("vehicle_system", u64::from(self.vehicle_system), 7),
            ("function", u64::from(self.function), 8),
            ("function_instance", u64::from(self.function_instance), 5),
            ("ecu_instance", u64::from(self.ecu_instance), 3),
            ("manufacturer_code", u64::from(self.manufacturer_code), 11),
            ("identity_number", u64::from(self.identity_number), 21),
        ];
        for (field, v, bits) in fields {
            if v >> bits != 0 {
                return Err(format!(
                    "{field} = {v} does not fit its {bits} bits (at most {})",
                    (1u64 << bits) - 1
                ));
            }
        }
        Ok(Name(
            (u64::from(self.arbitrary_address_capable) << 63)
                | (u64::from(self.industry_group) << 60)
                | (u64::from(self.vehicle_system_instance) << 56)
                | (u64::from(self.vehicle_system) << 49)
                | (u64::from(self.function) << 40)
                | (u64::from(self.function_instance) << 35)
                | (u64::from(self.ecu_instance) << 32)
                | (u64::from(self.manufacturer_code) << 21)
                | u64::from(self.identity_number),
        ))
    }
}

impl Name {
    /// Bit 63.
    pub const fn arbitrary_address_capable(self) -> bool {
        self.0 >> 63 == 1
    }

    /// As sent: little-endian, identity number first.
    pub const fn to_bytes(self) -> [u8; 8] {
        self.0.to_le_bytes()
    }

    /// From the data of an Address Claimed (8 bytes, else None).
    pub fn from_data(data: &[u8]) -> Option<Name> {
        let b: [u8; 8] = data.try_into().ok()?;
        Some(Name(u64::from_le_bytes(b)))
    }
}

impl std::fmt::Display for Name {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:016X}", self.0)
    }
}

/// Where the claim is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    /// Nothing claimed yet (nothing to send so far).
    Idle,
    /// Address Claimed sent for `address`; it stands at `until_ms`.
    /// `lost`: an earlier address was lost to a lower NAME.
    Claiming { address: u8, until_ms: u64, lost: bool },
    /// The node holds `address`.
    Claimed { address: u8 },
    /// No address: Cannot Claim sent, nothing else goes out.
    CannotClaim,
}

/// What a frame or a deadline did (for logs and counters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// A claim started (or restarted) for `address`.
    Claiming { address: u8 },
    /// The claim for `address` stands.
    Claimed { address: u8 },
    /// `address` lost to a node with the lower NAME `to`.
    Lost { address: u8, to: Name },
    /// Another node claimed `address` with a higher NAME: claimed again.
    Defended { address: u8, against: Name },
    /// No address left: Cannot Claim sent.
    CannotClaim,
    /// A Request for Address Claimed, answered (a Cannot Claim answer:
    /// when it is sent, after its delay).
    RequestAnswered,
    /// A Request to the node's address for `pgn`, which it does not
    /// provide: NACK sent to global, naming `requester`.
    Nacked { pgn: u32, requester: u8 },
    /// A Request (to global or to the node) for `pgn`, which the node
    /// provides ([`AddressClaimer::provide`]): the socket answers it.
    Requested { pgn: u32, requester: u8 },
    /// A frame of `pgn` from the node's address by another node.
    Conflict { pgn: u32 },
    /// An Address Claimed or Request with a wrong length: ignored.
    Malformed { pgn: u32, len: u8 },
}

/// The claim procedure for one NAME.
#[derive(Clone, Debug)]
pub struct AddressClaimer {
    name: Name,
    preferred: u8,
    range: (u8, u8),
    state: State,
    /// The other nodes' claims heard: address → NAME.
    others: BTreeMap<u8, Name>,
    /// PGNs besides Address Claimed the node sends (requests for them are
    /// not NACKed).
    provided: Vec<u32>,
    /// A Cannot Claim answer waiting for its pseudo-random delay: when.
    cannot_claim_due_ms: Option<u64>,
    /// Cannot Claim answers scheduled so far (the delay's sequence).
    cannot_claim_answers: u64,
}

/// Frames to send and what happened, from one step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Step {
    pub send: Vec<RawFrame>,
    pub events: Vec<Event>,
}

impl AddressClaimer {
    /// A node of `name` that prefers `preferred` and, if its NAME is
    /// arbitrary-address capable, falls back to `range` (inclusive; both
    /// ≤ 253, checked by the config).
    pub fn new(name: Name, preferred: u8, range: (u8, u8)) -> AddressClaimer {
        AddressClaimer {
            name,
            preferred: preferred.min(MAX_ADDRESS),
            range: (range.0.min(MAX_ADDRESS), range.1.min(MAX_ADDRESS)),
            state: State::Idle,
            others: BTreeMap::new(),
            provided: Vec::new(),
            cannot_claim_due_ms: None,
            cannot_claim_answers: 0,
        }
    }

    /// The node sends `pgn` (e.g. CM1, its setpoint frame): a Request for
    /// it is [`Event::Requested`], not a NACK. Idempotent.
    pub fn provide(&mut self, pgn: u32) {
        if !self.provided.contains(&pgn) {
            self.provided.push(pgn);
        }
    }

    pub fn name(&self) -> Name {
        self.name
    }

    pub fn preferred(&self) -> u8 {
        self.preferred
    }

    pub fn state(&self) -> State {
        self.state
    }

    /// The address frames may be sent from now (only a claim that stands).
    pub fn address(&self) -> Option<u8> {
        match self.state {
            State::Claimed { address } => Some(address),
            _ => None,
        }
    }

    /// The address claimed or being claimed (frames from it by others are
    /// a conflict).
    pub fn own_address(&self) -> Option<u8> {
        match self.state {
            State::Claimed { address } | State::Claiming { address, .. } => Some(address),
            _ => None,
        }
    }

    /// When [`AddressClaimer::poll`] has something to do: the end of the
    /// 250 ms of a claim, or a delayed Cannot Claim answer.
    pub fn deadline_ms(&self) -> Option<u64> {
        match self.state {
            State::Claiming { until_ms, .. } => Some(until_ms),
            _ => self.cannot_claim_due_ms,
        }
    }

    /// Start claiming (once; later calls do nothing): Address Claimed for
    /// the preferred address.
    pub fn start(&mut self, now_ms: u64) -> Step {
        let mut step = Step::default();
        if self.state == State::Idle {
            self.claim(self.preferred, now_ms, false, &mut step);
        }
        step
    }

    /// The Address Claimed frame of a claim is on the bus at `now_ms` (the
    /// socket took it): the 250 ms run from then, never from before the
    /// write, which a loaded system may hold up for milliseconds.
    pub fn claim_sent(&mut self, now_ms: u64) {
        if let State::Claiming { until_ms, .. } = &mut self.state {
            *until_ms = (*until_ms).max(now_ms.saturating_add(CLAIM_TIMEOUT_MS));
        }
    }

    /// The 250 ms are over: the claim stands; or a Cannot Claim answer's
    /// delay is over: it goes out.
    pub fn poll(&mut self, now_ms: u64) -> Step {
        let mut step = Step::default();
        if let State::Claiming { address, until_ms, .. } = self.state
            && now_ms >= until_ms
        {
            self.state = State::Claimed { address };
            step.events.push(Event::Claimed { address });
        }
        if let Some(due) = self.cannot_claim_due_ms
            && now_ms >= due
        {
            self.cannot_claim_due_ms = None;
            if self.state == State::CannotClaim {
                step.send.push(self.claim_frame(NULL_ADDRESS));
                step.events.push(Event::RequestAnswered);
            }
        }
        step
    }

    /// A frame another node sent (extended data frames; others are
    /// ignored).
    pub fn on_frame(&mut self, frame: &RawFrame, now_ms: u64) -> Step {
        let mut step = Step::default();
        if !frame.extended || frame.remote || frame.error {
            return step;
        }
        let id = J1939Id::from_can_id(frame.id);
        match id.pgn {
            PGN_ADDRESS_CLAIMED => self.on_claim(id.source_address, frame, now_ms, &mut step),
            PGN_REQUEST => self.on_request(id, frame, now_ms, &mut step),
            pgn => {
                if Some(id.source_address) == self.own_address() {
                    step.events.push(Event::Conflict { pgn });
                }
            }
        }
        step
    }

    fn on_claim(&mut self, sa: u8, frame: &RawFrame, now_ms: u64, step: &mut Step) {
        let Some(theirs) = Name::from_data(frame.payload()) else {
            step.events.push(Event::Malformed {
                pgn: PGN_ADDRESS_CLAIMED,
                len: frame.len,
            });
            return;
        };
        if theirs == self.name {
            return; // our own NAME (a looped-back frame): nothing to decide
        }
        // A node that claims (or cannot claim) gives up its earlier address.
        self.others.retain(|_, n| *n != theirs);
        if sa > MAX_ADDRESS {
            return; // Cannot Claim from another node
        }
        self.others.insert(sa, theirs);
        let Some(ours) = self.own_address().filter(|&a| a == sa) else {
            return;
        };
        if theirs < self.name {
            step.events.push(Event::Lost {
                address: ours,
                to: theirs,
            });
            match self.free_address() {
                Some(next) if self.name.arbitrary_address_capable() => self.claim(next, now_ms, true, step),
                _ => self.cannot_claim(step),
            }
        } else {
            // We win: claim again, so that the other node hears it and
            // moves (J1939-81: the node with the higher-priority NAME
            // transmits its Address Claimed).
            step.send.push(self.claim_frame(ours));
            step.events.push(Event::Defended {
                address: ours,
                against: theirs,
            });
        }
    }

    fn on_request(&mut self, id: J1939Id, frame: &RawFrame, now_ms: u64, step: &mut Step) {
        let global = match id.destination_address {
            Some(GLOBAL_ADDRESS) => true,
            Some(da) if Some(da) == self.own_address() => false,
            _ => return,
        };
        let d = frame.payload();
        if d.len() < 3 {
            step.events.push(Event::Malformed {
                pgn: PGN_REQUEST,
                len: frame.len,
            });
            return;
        }
        let pgn = u32::from(d[0]) | (u32::from(d[1]) << 8) | (u32::from(d[2]) << 16);
        if pgn != PGN_ADDRESS_CLAIMED {
            self.on_other_request(pgn, id.source_address, global, step);
            return;
        }
        match self.state {
            State::Idle => return, // a node that sends nothing holds no address
            State::Claiming { address, .. } | State::Claimed { address } => step.send.push(self.claim_frame(address)),
            State::CannotClaim => {
                // J1939-81, "Cannot Claim Address": after a pseudo-random
                // delay of 0–153 ms; `poll` sends it and reports it.
                if self.cannot_claim_due_ms.is_none() {
                    let delay_ms = cannot_claim_delay_ms(self.name, self.cannot_claim_answers);
                    self.cannot_claim_answers += 1;
                    self.cannot_claim_due_ms = Some(now_ms.saturating_add(delay_ms));
                }
                return;
            }
        }
        step.events.push(Event::RequestAnswered);
    }

    /// A Request for a PGN other than Address Claimed (J1939-21,
    /// "Request" and "Acknowledgement"): provided → reported; else, if it
    /// was addressed to the node at its claimed address, NACK to global.
    fn on_other_request(&mut self, pgn: u32, requester: u8, global: bool, step: &mut Step) {
        let Some(address) = self.address() else {
            return; // no address held (or the 250 ms pending): nothing goes out
        };
        if self.provided.contains(&pgn) {
            step.events.push(Event::Requested { pgn, requester });
        } else if !global {
            step.send.push(nack_frame(address, requester, pgn));
            step.events.push(Event::Nacked { pgn, requester });
        }
    }

    /// The first address of the range no other node holds (and not the
    /// one just lost).
    fn free_address(&self) -> Option<u8> {
        let (lo, hi) = self.range;
        (lo..=hi).find(|a| !self.others.contains_key(a))
    }

    fn claim(&mut self, address: u8, now_ms: u64, lost: bool, step: &mut Step) {
        self.state = State::Claiming {
            address,
            until_ms: now_ms.saturating_add(CLAIM_TIMEOUT_MS),
            lost,
        };
        step.send.push(self.claim_frame(address));
        step.events.push(Event::Claiming { address });
    }

    fn cannot_claim(&mut self, step: &mut Step) {
        self.state = State::CannotClaim;
        step.send.push(self.claim_frame(NULL_ADDRESS));
        step.events.push(Event::CannotClaim);
    }

    /// Address Claimed from `sa` to global (Cannot Claim from 254).
    pub fn claim_frame(&self, sa: u8) -> RawFrame {
        let id = J1939Id {
            priority: PRIORITY,
            pgn: PGN_ADDRESS_CLAIMED,
            destination_address: Some(GLOBAL_ADDRESS),
            source_address: sa,
        };
        RawFrame::new_extended(id.to_can_id(), &self.name.to_bytes()).expect("8 bytes, a 29-bit id")
    }
}

/// A NACK (J1939-21, "Acknowledgement", PGN 59392) from `sa` for the
/// request of `pgn` by `requester`: to global (J1939-21 sends the
/// acknowledgement to global and names the requester in byte 5), bytes:
/// control 1 (NACK), group function 0xFF (not applicable), two reserved
/// 0xFF, the requester's address, the PGN asked for (3 bytes, LSB first).
pub fn nack_frame(sa: u8, requester: u8, pgn: u32) -> RawFrame {
    let id = J1939Id {
        priority: PRIORITY,
        pgn: PGN_ACKNOWLEDGEMENT,
        destination_address: Some(GLOBAL_ADDRESS),
        source_address: sa,
    };
    let p = pgn.to_le_bytes();
    let data = [ACK_CONTROL_NACK, 0xFF, 0xFF, 0xFF, requester, p[0], p[1], p[2]];
    RawFrame::new_extended(id.to_can_id(), &data).expect("8 bytes, a 29-bit id")
}

/// A Request for `pgn` from `sa` to `da` (tests and tools).
pub fn request_frame(pgn: u32, sa: u8, da: u8) -> RawFrame {
    let id = J1939Id {
        priority: PRIORITY,
        pgn: PGN_REQUEST,
        destination_address: Some(da),
        source_address: sa,
    };
    let b = pgn.to_le_bytes();
    RawFrame::new_extended(id.to_can_id(), &b[..3]).expect("3 bytes, a 29-bit id")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped NAME's shape: arbitrary-address capable, on-highway.
    fn ours() -> Name {
        NameFields {
            arbitrary_address_capable: true,
            industry_group: 1,
            vehicle_system_instance: 0,
            vehicle_system: 0,
            function: 21,
            function_instance: 1,
            ecu_instance: 0,
            manufacturer_code: 0,
            identity_number: 0x27,
        }
        .name()
        .unwrap()
    }

    fn claim_from(sa: u8, name: Name) -> RawFrame {
        AddressClaimer::new(name, sa, (sa, sa)).claim_frame(sa)
    }

    fn claimed(c: &mut AddressClaimer) {
        c.start(0);
        c.poll(CLAIM_TIMEOUT_MS);
    }

    #[test]
    fn name_fields_pack_as_j1939_81_lays_them_out() {
        let n = ours();
        assert_eq!(n.0, 0x9000_1508_0000_0027);
        assert!(n.arbitrary_address_capable());
        assert_eq!(n.to_bytes(), [0x27, 0, 0, 0, 0x08, 0x15, 0x00, 0x90]);
        assert_eq!(Name::from_data(&n.to_bytes()), Some(n));
        assert_eq!(Name::from_data(&[1, 2, 3]), None);
        let wide = NameFields {
            identity_number: 1 << 21,
            ..NameFields {
                arbitrary_address_capable: false,
                industry_group: 0,
                vehicle_system_instance: 0,
                vehicle_system: 0,
                function: 0,
                function_instance: 0,
                ecu_instance: 0,
                manufacturer_code: 0,
                identity_number: 0,
            }
        };
        assert!(wide.name().unwrap_err().contains("identity_number"));
    }

    #[test]
    fn claims_first_and_holds_the_address_after_250_ms() {
        let mut c = AddressClaimer::new(ours(), 0x27, (0x80, 0xF7));
        assert_eq!(c.address(), None, "nothing may go out before the claim");
        let s = c.start(1000);
        assert_eq!(s.send, vec![c.claim_frame(0x27)]);
        assert_eq!(s.send[0].id, 0x18EE_FF27);
        assert_eq!(c.address(), None);
        assert_eq!(c.deadline_ms(), Some(1250));
        // The frame went out 6 ms later: the wait counts from then.
        c.claim_sent(1006);
        c.claim_sent(1000);
        assert_eq!(c.deadline_ms(), Some(1256));
        assert!(c.poll(1255).events.is_empty());
        assert_eq!(c.address(), None);
        assert_eq!(c.poll(1256).events, vec![Event::Claimed { address: 0x27 }]);
        assert_eq!(c.address(), Some(0x27));
        assert!(c.start(2000).send.is_empty(), "start is once");
        c.claim_sent(3000);
        assert_eq!(c.deadline_ms(), None, "a claim that stands is not re-armed");
    }

    #[test]
    fn a_higher_name_on_our_address_is_answered_with_our_claim() {
        let mut c = AddressClaimer::new(ours(), 0x27, (0x80, 0xF7));
        claimed(&mut c);
        let s = c.on_frame(&claim_from(0x27, Name(u64::MAX)), 500);
        assert_eq!(s.send, vec![c.claim_frame(0x27)]);
        assert_eq!(
            s.events,
            vec![Event::Defended {
                address: 0x27,
                against: Name(u64::MAX)
            }]
        );
        assert_eq!(c.address(), Some(0x27));
    }

    #[test]
    fn a_lower_name_takes_the_address_and_the_next_free_one_is_claimed() {
        let mut c = AddressClaimer::new(ours(), 0x27, (0x80, 0x82));
        claimed(&mut c);
        // 0x80 is already held by someone else.
        assert!(c.on_frame(&claim_from(0x80, Name(5)), 300).send.is_empty());
        let s = c.on_frame(&claim_from(0x27, Name(1)), 400);
        assert_eq!(c.address(), None, "the address is given up at once");
        assert_eq!(s.send, vec![c.claim_frame(0x81)]);
        assert_eq!(
            s.events,
            vec![
                Event::Lost {
                    address: 0x27,
                    to: Name(1)
                },
                Event::Claiming { address: 0x81 }
            ]
        );
        assert!(matches!(
            c.state(),
            State::Claiming {
                address: 0x81,
                lost: true,
                ..
            }
        ));
        c.poll(650);
        assert_eq!(c.address(), Some(0x81));
    }

    #[test]
    fn losing_while_claiming_counts_too() {
        let mut c = AddressClaimer::new(ours(), 0x27, (0x80, 0x80));
        c.start(0);
        let s = c.on_frame(&claim_from(0x27, Name(1)), 100);
        assert_eq!(s.send, vec![c.claim_frame(0x80)]);
        assert_eq!(c.poll(250).events, vec![], "the new claim has its own 250 ms");
        c.poll(350);
        assert_eq!(c.address(), Some(0x80));
    }

    #[test]
    fn with_the_range_full_or_no_arbitrary_address_it_cannot_claim() {
        let mut c = AddressClaimer::new(ours(), 0x27, (0x80, 0x80));
        claimed(&mut c);
        c.on_frame(&claim_from(0x80, Name(7)), 300);
        let s = c.on_frame(&claim_from(0x27, Name(1)), 400);
        assert_eq!(s.send, vec![c.claim_frame(NULL_ADDRESS)]);
        assert_eq!(s.send[0].id, 0x18EE_FFFE);
        assert_eq!(s.events.last(), Some(&Event::CannotClaim));
        assert_eq!((c.state(), c.address()), (State::CannotClaim, None));
        assert_eq!(c.deadline_ms(), None);

        let fixed = Name(ours().0 & !(1 << 63));
        let mut c = AddressClaimer::new(fixed, 0x27, (0x80, 0xF7));
        claimed(&mut c);
        let s = c.on_frame(&claim_from(0x27, Name(1)), 400);
        assert_eq!(
            s.events,
            vec![
                Event::Lost {
                    address: 0x27,
                    to: Name(1)
                },
                Event::CannotClaim
            ]
        );
        assert_eq!(c.address(), None);
    }

    #[test]
    fn a_request_for_address_claimed_is_answered() {
        let mut c = AddressClaimer::new(ours(), 0x27, (0x80, 0xF7));
        let req = request_frame(PGN_ADDRESS_CLAIMED, 0x31, GLOBAL_ADDRESS);
        assert_eq!((req.id, req.payload()), (0x18EA_FF31, &[0x00, 0xEE, 0x00][..]));
        assert!(
            c.on_frame(&req, 0).send.is_empty(),
            "a node that sends nothing claims nothing"
        );
        claimed(&mut c);
        assert_eq!(c.on_frame(&req, 300).send, vec![c.claim_frame(0x27)]);
        // Directed to us, and to another node.
        assert_eq!(
            c.on_frame(&request_frame(PGN_ADDRESS_CLAIMED, 0x31, 0x27), 300)
                .send
                .len(),
            1
        );
        assert!(
            c.on_frame(&request_frame(PGN_ADDRESS_CLAIMED, 0x31, 0x28), 300)
                .send
                .is_empty()
        );
        // Another PGN: not answered here.
        assert!(
            c.on_frame(&request_frame(65269, 0x31, GLOBAL_ADDRESS), 300)
                .send
                .is_empty()
        );
        // After Cannot Claim: answered from 254, after its delay (below).
        let mut c = cannot_claim_node();
        assert!(c.on_frame(&req, 400).send.is_empty());
        let due = c.deadline_ms().expect("an answer pending");
        assert_eq!(c.poll(due).send, vec![c.claim_frame(NULL_ADDRESS)]);
    }

    /// A node that lost 0x27 with a NAME that is not arbitrary-address
    /// capable: Cannot Claim sent, no address.
    fn cannot_claim_node() -> AddressClaimer {
        let mut c = AddressClaimer::new(Name(ours().0 & !(1 << 63)), 0x27, (0x80, 0xF7));
        claimed(&mut c);
        let s = c.on_frame(&claim_from(0x27, Name(1)), 300);
        assert_eq!(s.send, vec![c.claim_frame(NULL_ADDRESS)], "at once on losing");
        assert_eq!(c.state(), State::CannotClaim);
        c
    }

    #[test]
    fn cannot_claim_answers_a_request_after_its_pseudo_random_delay() {
        let mut c = cannot_claim_node();
        let name = c.name();
        let d0 = cannot_claim_delay_ms(name, 0);
        let d1 = cannot_claim_delay_ms(name, 1);
        // This NAME's first two delays (so that the test shows a wait).
        assert_eq!((d0, d1), (D0_MS, D1_MS));
        assert_eq!(c.deadline_ms(), None);
        let req = request_frame(PGN_ADDRESS_CLAIMED, 0x31, GLOBAL_ADDRESS);
        let s = c.on_frame(&req, 1000);
        assert_eq!(s, Step::default(), "nothing at once: J1939-81 asks for the delay");
        assert_eq!(c.deadline_ms(), Some(1000 + d0));
        // A second request while the answer is pending: the same answer.
        assert_eq!(c.on_frame(&req, 1000 + d0 / 2), Step::default());
        assert_eq!(c.deadline_ms(), Some(1000 + d0));
        assert_eq!(c.poll(1000 + d0 - 1), Step::default());
        let s = c.poll(1000 + d0);
        assert_eq!(s.send, vec![c.claim_frame(NULL_ADDRESS)]);
        assert_eq!(s.events, vec![Event::RequestAnswered]);
        assert_eq!(c.deadline_ms(), None);
        assert_eq!(c.poll(5000), Step::default(), "sent once");
        // The next request waits the next delay of the sequence.
        c.on_frame(&req, 2000);
        assert_eq!(c.deadline_ms(), Some(2000 + d1));
        assert_eq!(c.poll(2000 + d1).send.len(), 1);
    }

    /// The delays of [`ours`] without arbitrary-address capability.
    const D0_MS: u64 = 121;
    const D1_MS: u64 = 34;

    #[test]
    fn cannot_claim_delays_spread_over_0_to_153_ms() {
        let mut seen = [0u32; (CANNOT_CLAIM_DELAY_MAX_MS + 1) as usize];
        let n = 20_000u64;
        let mut sum_ms = 0;
        for k in 0..n {
            let d = cannot_claim_delay_ms(Name(ours().0 + (k % 100)), k / 100);
            assert!(d <= CANNOT_CLAIM_DELAY_MAX_MS, "{d} ms");
            seen[d as usize] += 1;
            sum_ms += d;
        }
        // 0.6 ms steps of 0..=255, rounded to ms: both ends are reached,
        // and the mean is the middle (76.5 ms).
        assert!(seen[0] > 0 && seen[CANNOT_CLAIM_DELAY_MAX_MS as usize] > 0);
        let mean_ms = sum_ms as f64 / n as f64;
        assert!((mean_ms - 76.5).abs() < 1.5, "mean {mean_ms:.2} ms");
        // Two NAMEs one apart answer at different times.
        let a: Vec<u64> = (0..8).map(|i| cannot_claim_delay_ms(Name(1), i)).collect();
        let b: Vec<u64> = (0..8).map(|i| cannot_claim_delay_ms(Name(2), i)).collect();
        assert_ne!(a, b);
        assert!(a.windows(2).any(|w| w[0] != w[1]), "one NAME's delays vary: {a:?}");
    }

    #[test]
    fn a_request_to_our_address_for_a_pgn_we_do_not_send_is_nacked() {
        let mut c = AddressClaimer::new(ours(), 0x27, (0x80, 0xF7));
        let amb = 65269; // AMB, 0xFEF5: not the daemon's
        let to_us = request_frame(amb, 0x31, 0x27);
        c.start(0);
        assert_eq!(
            c.on_frame(&to_us, 100),
            Step::default(),
            "nothing but the claim in the 250 ms"
        );
        c.poll(CLAIM_TIMEOUT_MS);
        let s = c.on_frame(&to_us, 300);
        let nack = nack_frame(0x27, 0x31, amb);
        assert_eq!(s.send, vec![nack]);
        assert_eq!(
            s.events,
            vec![Event::Nacked {
                pgn: amb,
                requester: 0x31
            }]
        );
        // J1939-21: PGN 59392 to global from 0x27, priority 6; NACK, the
        // requester, the PGN LSB first.
        assert_eq!(nack.id, 0x18E8_FF27);
        assert_eq!(nack.payload(), &[1, 0xFF, 0xFF, 0xFF, 0x31, 0xF5, 0xFE, 0x00][..]);
        // Global, or to another node: no NACK.
        assert_eq!(
            c.on_frame(&request_frame(amb, 0x31, GLOBAL_ADDRESS), 300),
            Step::default()
        );
        assert_eq!(c.on_frame(&request_frame(amb, 0x31, 0x28), 300), Step::default());
        // A PGN the node sends: reported, to global and to the node.
        c.provide(0xE000);
        c.provide(0xE000);
        for da in [0x27, GLOBAL_ADDRESS] {
            let s = c.on_frame(&request_frame(0xE000, 0x00, da), 300);
            assert!(s.send.is_empty());
            assert_eq!(
                s.events,
                vec![Event::Requested {
                    pgn: 0xE000,
                    requester: 0x00
                }]
            );
        }
        // Without an address (Cannot Claim): nothing.
        let mut c = cannot_claim_node();
        assert_eq!(c.on_frame(&to_us, 400), Step::default());
        // After a move the new address is the one NACKed from.
        let mut c = AddressClaimer::new(ours(), 0x27, (0x80, 0xF7));
        claimed(&mut c);
        c.on_frame(&claim_from(0x27, Name(1)), 300);
        c.poll(300 + CLAIM_TIMEOUT_MS);
        assert_eq!(c.on_frame(&to_us, 600), Step::default(), "0x27 is not ours any more");
        let s = c.on_frame(&request_frame(amb, 0x31, 0x80), 600);
        assert_eq!(s.send, vec![nack_frame(0x80, 0x31, amb)]);
    }

    #[test]
    fn malformed_claims_and_requests_change_nothing() {
        let mut c = AddressClaimer::new(ours(), 0x27, (0x80, 0xF7));
        claimed(&mut c);
        for len in 0..8 {
            let short = RawFrame::new_extended(0x18EE_FF27, &[0u8; 8][..len]).unwrap();
            let s = c.on_frame(&short, 300);
            assert!(s.send.is_empty());
            assert_eq!(
                s.events,
                vec![Event::Malformed {
                    pgn: PGN_ADDRESS_CLAIMED,
                    len: len as u8
                }]
            );
            let req = RawFrame::new_extended(0x18EA_FF31, &[0u8; 8][..len.min(2)]).unwrap();
            assert!(c.on_frame(&req, 300).send.is_empty());
        }
        // Remote, standard and error frames are not looked at.
        let rtr = RawFrame::new_remote(0x18EE_FF27, true, 8).unwrap();
        assert_eq!(c.on_frame(&rtr, 300), Step::default());
        let std = RawFrame::new_standard(0x27, &[1]).unwrap();
        assert_eq!(c.on_frame(&std, 300), Step::default());
        assert_eq!(c.address(), Some(0x27));
    }

    #[test]
    fn other_frames_from_our_address_are_a_conflict() {
        let mut c = AddressClaimer::new(ours(), 0x27, (0x80, 0xF7));
        let cm1 = RawFrame::new_extended(0x18E0_1927, &[0xFF; 8]).unwrap();
        assert!(c.on_frame(&cm1, 0).events.is_empty(), "no address yet, no conflict");
        claimed(&mut c);
        assert_eq!(c.on_frame(&cm1, 300).events, vec![Event::Conflict { pgn: 0xE000 }]);
        let other = RawFrame::new_extended(0x18E0_1928, &[0xFF; 8]).unwrap();
        assert!(c.on_frame(&other, 300).events.is_empty());
    }

    #[test]
    fn a_node_that_moves_frees_its_old_address() {
        let mut c = AddressClaimer::new(ours(), 0x27, (0x80, 0x81));
        claimed(&mut c);
        c.on_frame(&claim_from(0x80, Name(9)), 300);
        // Node 9 moves to 0x90: 0x80 is free again.
        c.on_frame(&claim_from(0x90, Name(9)), 310);
        c.on_frame(&claim_from(0x27, Name(1)), 320);
        assert!(matches!(c.state(), State::Claiming { address: 0x80, .. }));
    }
}
