//! Two daemons configured with one vehicle id publish on one key: their
//! messages interleave (two sequences, two clocks) and the fleet would
//! show and store them as one bus. Each daemon's advanced publisher is a
//! source of its own (its session and entity id), so a vehicle is
//! published twice when a second source is heard after the first source
//! was, while the first goes on. A restarted daemon is a new source too,
//! but the old one is never heard again after the new one's first
//! message: that counts once.

use std::collections::HashMap;
use std::hash::Hash;

/// A source not heard for this long (s) no longer counts.
pub const FORGET_AFTER_S: f64 = 10.0;

/// When a source was first and last heard (Unix s, at arrival).
#[derive(Debug, Clone, Copy)]
struct Heard {
    first_unix_s: f64,
    last_unix_s: f64,
}

/// The sources heard per vehicle.
#[derive(Debug)]
pub struct Publishers<S> {
    vehicles: HashMap<String, HashMap<S, Heard>>,
}

impl<S> Default for Publishers<S> {
    fn default() -> Self {
        Publishers {
            vehicles: HashMap::new(),
        }
    }
}

impl<S: Hash + Eq + Clone> Publishers<S> {
    /// A message of `vehicle` from `source` arrived at `now_unix_s`: how
    /// many sources publish as that vehicle at once (1 when it is one
    /// daemon, restarted or not).
    pub fn heard(&mut self, vehicle: &str, source: S, now_unix_s: f64) -> usize {
        let sources = self.vehicles.entry(vehicle.to_owned()).or_default();
        sources.retain(|_, h| now_unix_s - h.last_unix_s <= FORGET_AFTER_S);
        let h = sources.entry(source.clone()).or_insert(Heard {
            first_unix_s: now_unix_s,
            last_unix_s: now_unix_s,
        });
        h.last_unix_s = now_unix_s;
        let first = h.first_unix_s;
        1 + sources
            .iter()
            .filter(|(s, h)| **s != source && h.last_unix_s >= first)
            .count()
    }
}
