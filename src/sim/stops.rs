//! The plan of a synthetic service-day block (`service_day.rs` turns it
//! into frames): the stops with their door cycles and passenger counts,
//! the door states at any instant, the block's target load, and the
//! seeded random draws they use (uniform, Irwin–Hall normal, binomial by
//! counting, so the log is bit-for-bit the same on every platform).

use rand::{Rng, RngCore};
use rand_chacha::ChaCha8Rng;

use super::block::BlockSpec;

/// A uniform number in [a, b).
pub(super) fn uniform(rng: &mut ChaCha8Rng, a: f64, b: f64) -> f64 {
    a + (b - a) * rng.r#gen::<f64>()
}

/// An approximately standard normal number (Irwin–Hall: 12 uniforms − 6).
pub(super) fn normal(rng: &mut ChaCha8Rng) -> f64 {
    (0..12).map(|_| rng.r#gen::<f64>()).sum::<f64>() - 6.0
}

/// Successes in `n` trials of probability `p`.
pub(super) fn binomial(rng: &mut ChaCha8Rng, n: u32, p: f64) -> u32 {
    (0..n).filter(|_| rng.r#gen::<f64>() < p).count() as u32
}

/// Microseconds from the block start.
pub(super) type Micros = u64;

pub(super) const S: Micros = 1_000_000;
pub(super) const MS: Micros = 1_000;

pub(super) fn micros(seconds: f64) -> Micros {
    // Whole milliseconds: door events on a millisecond grid.
    ((seconds * 1000.0).round().max(0.0) as Micros) * MS
}

/// One door's movement at a stop.
#[derive(Clone, Copy, Debug)]
pub(super) struct DoorCycle {
    pub(super) open_at: Micros,
    /// Starts closing (still open until `closed_at`).
    pub(super) closing_at: Micros,
    pub(super) closed_at: Micros,
}

/// One stop.
#[derive(Clone, Debug)]
pub(super) struct Stop {
    pub(super) enabled_from: Micros,
    pub(super) enabled_to: Micros,
    /// Per door; `None` if the door stays shut.
    pub(super) doors: Vec<Option<DoorCycle>>,
    /// Door closing last: the DC1 "closing last door" interval.
    pub(super) last_closing: (Micros, Micros),
    pub(super) first_open: Micros,
    pub(super) count_at: Micros,
    pub(super) alighted: u32,
    pub(super) boarded: u32,
    pub(super) load_after: u32,
}

/// The door states at a time.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct DoorState {
    pub(super) position: u8,
    pub(super) any_enabled: bool,
    pub(super) open: Vec<bool>,
    pub(super) enabled: bool,
}

pub(super) fn door_state(stops: &[Stop], doors: usize, t: Micros) -> DoorState {
    let mut state = DoorState {
        position: 2,
        any_enabled: false,
        open: vec![false; doors],
        enabled: false,
    };
    // Stops are in time order and never overlap.
    let i = stops.partition_point(|s| s.enabled_to <= t);
    if let Some(stop) = stops.get(i)
        && stop.enabled_from <= t
    {
        state.enabled = true;
        state.any_enabled = true;
        for (d, cycle) in stop.doors.iter().enumerate() {
            if let Some(c) = cycle {
                state.open[d] = c.open_at <= t && t < c.closed_at;
            }
        }
        if stop.first_open <= t && t < stop.last_closing.0 {
            state.position = 0;
        } else if stop.last_closing.0 <= t && t < stop.last_closing.1 {
            state.position = 1;
        }
    }
    state
}

pub(super) fn target_load(block: &BlockSpec, t_s: f64) -> f64 {
    if let Some((from, to, load)) = block.peak
        && t_s >= f64::from(from)
        && t_s < f64::from(to)
    {
        return load;
    }
    let f = t_s / f64::from(block.duration_s.max(1));
    block.passengers[0] + (block.passengers[1] - block.passengers[0]) * f
}

/// The stops of a block and the passenger load before the first one.
pub(super) fn plan_stops(block: &BlockSpec, capacity: u32, rng: &mut ChaCha8Rng) -> (u32, Vec<Stop>) {
    let doors = usize::from(block.doors);
    let mut load = target_load(block, 0.0).round().clamp(0.0, f64::from(capacity)) as u32;
    let initial = load;
    let mut stops = Vec::new();
    let duration = f64::from(block.duration_s);
    let mut arrival = uniform(rng, 30.0, 70.0);
    while arrival + 60.0 < duration {
        let target = target_load(block, arrival);
        let p_alight = uniform(rng, 0.15, 0.28);
        let alight = binomial(rng, load, p_alight);
        let lambda = (target * p_alight + (target - f64::from(load)) * 0.3).max(0.0);
        let trials = 60u32.max((lambda * 2.0).ceil() as u32);
        let room = capacity.saturating_sub(load - alight);
        let board = binomial(rng, trials, (lambda / f64::from(trials)).min(1.0)).min(room);
        load = load - alight + board;

        let enabled_from = arrival + 1.5;
        let first_open = arrival + uniform(rng, 2.0, 4.0);
        let dwell = (15.0 + 0.5 * f64::from(board + alight) + uniform(rng, 0.0, 6.0)).clamp(15.0, 40.0);
        let mut cycles: Vec<Option<(f64, f64)>> = Vec::with_capacity(doors);
        for d in 0..doors {
            // The front door opens at every stop, the others at most.
            let opens = d == 0 || rng.r#gen::<f64>() < 0.75;
            if opens {
                let open_at = first_open + if d == 0 { 0.0 } else { uniform(rng, 0.0, 1.5) };
                cycles.push(Some((open_at, 0.0)));
            } else {
                cycles.push(None);
            }
        }
        // The last door to close is a random open one; the others finish
        // closing before it starts.
        let open_doors: Vec<usize> = (0..doors).filter(|&d| cycles[d].is_some()).collect();
        let last = open_doors[(rng.next_u32() as usize) % open_doors.len()];
        let closing = 2.5;
        let last_closing_at = first_open + dwell - closing;
        let mut door_cycles = vec![None; doors];
        for &d in &open_doors {
            let (open_at, _) = cycles[d].unwrap_or_default();
            let closing_at = if d == last {
                last_closing_at
            } else {
                last_closing_at - closing - uniform(rng, 0.2, 3.0)
            };
            let closing_at = closing_at.max(open_at + 5.0);
            door_cycles[d] = Some(DoorCycle {
                open_at: micros(open_at),
                closing_at: micros(closing_at),
                closed_at: micros(closing_at + closing),
            });
        }
        let last_cycle = door_cycles[last].unwrap_or(DoorCycle {
            open_at: 0,
            closing_at: 0,
            closed_at: 0,
        });
        let all_closed = door_cycles
            .iter()
            .flatten()
            .map(|c| c.closed_at)
            .max()
            .unwrap_or(last_cycle.closed_at);
        let closed_s = all_closed as f64 / S as f64;
        stops.push(Stop {
            enabled_from: micros(enabled_from),
            enabled_to: all_closed + 500 * MS,
            doors: door_cycles,
            last_closing: (last_cycle.closing_at, last_cycle.closed_at.max(all_closed)),
            first_open: micros(first_open),
            count_at: micros(closed_s + uniform(rng, 0.5, 1.5)),
            alighted: alight,
            boarded: board,
            load_after: load,
        });
        let departure = closed_s + uniform(rng, 2.0, 5.0);
        arrival = departure + uniform(rng, 40.0, 80.0);
    }
    (initial, stops)
}
