//! Which messages were already stored, so that each is stored once: per
//! source (a daemon's publisher; a restarted daemon is a new source and
//! counts from 0 again) the sequence numbers seen, in a bounded window.

use std::collections::{BTreeSet, HashMap};
use std::hash::Hash;

/// Sequence numbers kept per source; everything below the window counts
/// as seen (far more than a publisher caches: `zenoh.cache_max_samples`).
pub const WINDOW: usize = 8192;

#[derive(Debug, Default)]
struct Window {
    /// Every number below this counts as seen.
    floor: u64,
    set: BTreeSet<u64>,
}

/// The messages seen, per source `S`.
#[derive(Debug)]
pub struct Seen<S> {
    sources: HashMap<S, Window>,
}

impl<S> Default for Seen<S> {
    fn default() -> Self {
        Seen {
            sources: HashMap::new(),
        }
    }
}

impl<S: Hash + Eq> Seen<S> {
    /// True the first time `seq` of `source` is offered.
    pub fn first_time(&mut self, source: S, seq: u64) -> bool {
        let w = self.sources.entry(source).or_default();
        if seq < w.floor || !w.set.insert(seq) {
            return false;
        }
        if w.set.len() > WINDOW
            && let Some(min) = w.set.pop_first()
        {
            w.floor = min + 1;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_number_once_per_source_in_any_order() {
        let mut s = Seen::default();
        assert!(s.first_time("a", 5));
        assert!(s.first_time("a", 3), "late (recovered) ones count");
        assert!(!s.first_time("a", 5));
        assert!(s.first_time("b", 5), "another source");
        for i in 10..10 + WINDOW as u64 {
            assert!(s.first_time("a", i));
        }
        assert!(!s.first_time("a", 4), "below the window: seen");
        assert!(!s.first_time("a", 20));
    }
}
