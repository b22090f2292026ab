//! Other commanders on the bus, pure: who else sends the J1939 CM1 cab
//! temperature command (PGN 57344) or this project's own setpoint frame
//! (HVAC_SETPOINT, PGN 65360), counted by source address, and whether the
//! daemon's CM1 must be held back under `j1939.cm1_policy = "yield"` (a
//! commander spoke in the last `cm1_yield_s`). On real vehicles the cab
//! controller and the engine ECU may both send CM1 to global; two
//! commanders make the HVAC controller follow whichever spoke last.

use serde::Serialize;

use crate::can::j1939::J1939Id;

/// PGN 57344, CM1 Cab Message 1.
pub const PGN_CM1: u32 = 0xE000;
/// PGN 65360, HVAC_SETPOINT of `config/bus.dbc` (this project's own).
pub const PGN_HVAC_SETPOINT: u32 = 0xFF50;

/// One other commander, as the status lists it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CommanderSeen {
    pub source_address: u8,
    pub cm1_frames: u64,
    pub hvac_setpoint_frames: u64,
    /// Since its last frame (s), at the time of the snapshot.
    pub last_seen_s_ago: f64,
}

/// The commanders heard (a bus has a handful: a short list).
#[derive(Debug, Clone, Default)]
pub struct Commanders {
    seen: Vec<(u8, u64, u64, u64)>,
    /// The last CM1 or HVAC_SETPOINT from another node (ms, source).
    last: Option<(u64, u8)>,
}

impl Commanders {
    /// A frame from another node; true when it was a commander's (the
    /// first from this source is reported by the caller's log).
    pub fn on_frame(&mut self, id: u32, now_ms: u64) -> Option<bool> {
        let id = J1939Id::from_can_id(id);
        let cm1 = match id.pgn {
            PGN_CM1 => true,
            PGN_HVAC_SETPOINT => false,
            _ => return None,
        };
        let sa = id.source_address;
        let new = !self.seen.iter().any(|s| s.0 == sa);
        if new {
            self.seen.push((sa, 0, 0, now_ms));
            self.seen.sort_by_key(|s| s.0);
        }
        if let Some(s) = self.seen.iter_mut().find(|s| s.0 == sa) {
            if cm1 {
                s.1 += 1;
            } else {
                s.2 += 1;
            }
            s.3 = now_ms;
        }
        self.last = Some((now_ms, sa));
        Some(new)
    }

    /// The commander that spoke within `window_ms` before `now_ms`.
    pub fn spoke_within(&self, now_ms: u64, window_ms: u64) -> Option<u8> {
        self.last
            .filter(|&(t, _)| now_ms.saturating_sub(t) < window_ms)
            .map(|(_, sa)| sa)
    }

    pub fn snapshot(&self, now_ms: u64) -> Vec<CommanderSeen> {
        self.seen
            .iter()
            .map(|&(source_address, cm1_frames, hvac_setpoint_frames, t)| CommanderSeen {
                source_address,
                cm1_frames,
                hvac_setpoint_frames,
                last_seen_s_ago: now_ms.saturating_sub(t) as f64 / 1000.0,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commanders_are_counted_by_source_and_the_window_is_the_last_one() {
        let mut c = Commanders::default();
        assert_eq!(c.on_frame(0x18E0_FF31, 1000), Some(true));
        assert_eq!(c.on_frame(0x18E0_FF31, 1100), Some(false));
        assert_eq!(c.on_frame(0x18E0_FF00, 1200), Some(true));
        assert_eq!(c.on_frame(0x18FF_5040, 1300), Some(true));
        assert_eq!(c.on_frame(0x18FE_F500, 1400), None, "AMB is no command");
        let s = c.snapshot(2300);
        assert_eq!(
            s.iter()
                .map(|x| (x.source_address, x.cm1_frames, x.hvac_setpoint_frames))
                .collect::<Vec<_>>(),
            vec![(0x00, 1, 0), (0x31, 2, 0), (0x40, 0, 1)]
        );
        assert_eq!(s[1].last_seen_s_ago, 1.2);
        assert_eq!(c.spoke_within(2299, 1000), Some(0x40));
        assert_eq!(c.spoke_within(2300, 1000), None);
        assert_eq!(Commanders::default().spoke_within(0, 1000), None);
    }
}
