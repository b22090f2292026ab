//! `hvac-setpoint replay`: the daemon's whole pipeline over a CAN log
//! (any format [`crate::can::logformat`] reads, detected from the content
//! or forced), without a bus, on the log's own clock: the frames go through the same
//! DBC mapping and pipeline as in `serve`, and the publish deadline runs
//! in log time, so the timeline is what the daemon would have published.
//! `--speed` paces it (1 = log speed, 10 = ten times faster, max = as fast
//! as possible).
//!
//! A log's clock can be broken: a timestamp that goes back (logs joined,
//! a clock set back) is reported with its line and held at the previous
//! time; a gap longer than `max_gap_s` (a parked bus, or one absurd
//! timestamp) is reported with its line and not filled with period ticks,
//! so the output stays bounded by the log, never by its timestamps. A
//! gap is not service time: its length is reported ([`ReplaySummary::gap_s`])
//! and the summary ([`digest::Digest::gap`]) leaves it out of the hours
//! and the energy; `--speed` does not wait it out either. A log without
//! timestamps (candump's screen format recorded without `-t`) has no
//! clock: it is reported, and its frames are not replayed.
//!
//! Frames from the daemon's own source address (`j1939.address`,
//! 0x27 as shipped: CM1 and HVAC_SETPOINT from it) are another node on
//! the daemon's address, an address conflict (unless the log was recorded
//! with this daemon on the bus): they are counted
//! ([`ReplaySummary::own_address_frames`]) and the first of each PGN is
//! reported with its line.
//!
//! Its summary is [`digest`], its figure [`day_plot`].

pub mod day_plot;
pub mod digest;

use std::io::{BufRead, Write};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::can::j1939::pgn_of;
use crate::can::{LogFormat, LogFrame, LogReader};
use crate::daemon::can_mapping::{CanMapping, arrival};
use crate::daemon::counters::{CounterSnapshot, Counters};
use crate::daemon::error::DaemonError;
use crate::daemon::load::load_all;
use crate::daemon::pipeline::Pipeline;
use crate::wire::setpoint::SetpointMessage;

/// How fast to replay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// Log time divided by this factor.
    Factor(f64),
    Max,
}

/// A `--speed` that is neither a positive factor nor `max`.
#[derive(Debug, thiserror::Error)]
#[error("{0:?}: give a positive factor (1 = log speed) or `max`")]
pub struct SpeedError(String);

impl std::str::FromStr for Speed {
    type Err = SpeedError;
    fn from_str(s: &str) -> Result<Self, SpeedError> {
        if s == "max" {
            return Ok(Speed::Max);
        }
        match s.parse::<f64>() {
            Ok(f) if f.is_finite() && f > 0.0 => Ok(Speed::Factor(f)),
            _ => Err(SpeedError(s.to_string())),
        }
    }
}

/// A step between two frames longer than this (s) is a gap in the log
/// (a parked bus, a logger restarted, a broken timestamp): the daemon's
/// shortest staleness limit as shipped is 30 s and its longest 900 s, so 10
/// minutes without a single frame is no service time on a live bus.
pub const DEFAULT_MAX_GAP_S: f64 = 600.0;

/// The replay's options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayOptions {
    pub speed: Speed,
    /// A longer step between two frames is a gap: reported, and bridged
    /// without period ticks, and not counted as service time.
    pub max_gap_s: f64,
    /// The log's format; `None` detects it from the content.
    pub format: Option<LogFormat>,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            speed: Speed::Max,
            max_gap_s: DEFAULT_MAX_GAP_S,
            format: None,
        }
    }
}

/// Something wrong with the log, reported with its line.
#[derive(Debug, Clone, PartialEq)]
pub enum LogProblem {
    /// A line that is not a candump frame (skipped).
    Malformed { line: usize, reason: String },
    /// A timestamp earlier than the one before (held at that time).
    Backwards { line: usize, back_s: f64 },
    /// A step forward longer than `max_gap_s` (no ticks across it, not
    /// service time).
    Gap { line: usize, gap_s: f64 },
    /// The first frame of a PGN from the daemon's own source address.
    OwnAddress { line: usize, id: u32, source_address: u8 },
    /// The log's lines carry no timestamps: nothing to replay on.
    Untimed { line: usize },
}

impl std::fmt::Display for LogProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LogProblem::Malformed { line, reason } => write!(f, "line {line}: {reason}; line skipped"),
            LogProblem::Backwards { line, back_s } => write!(
                f,
                "line {line}: the timestamp goes back {back_s:.6} s; the frame is taken at the previous time"
            ),
            LogProblem::Gap { line, gap_s } => write!(
                f,
                "line {line}: a gap of {gap_s:.0} s in the log; no period ticks are simulated across it, and it is not counted as service time"
            ),
            LogProblem::OwnAddress {
                line,
                id,
                source_address,
            } => write!(
                f,
                "line {line}: frame {id:08X} (PGN {pgn:#06X}) comes from source address {source_address:#04X}, the daemon's own \
                 (j1939.address): another node uses that address (an address conflict), unless the log was \
                 recorded with this daemon on the bus; further frames of this PGN are counted, not shown",
                pgn = pgn_of(*id)
            ),
            LogProblem::Untimed { line } => write!(
                f,
                "line {line}: the log has no timestamps (candump without -t): replay needs the log's clock; \
                 record with `candump -L` or `candump -ta`; no frame replayed"
            ),
        }
    }
}

/// What a replay did.
#[derive(Debug, Clone)]
pub struct ReplaySummary {
    pub messages: u64,
    pub malformed_lines: u64,
    pub backwards: u64,
    pub gaps: u64,
    /// Log time in the gaps (s): in `log_span_s`, not service time.
    pub gap_s: f64,
    pub counters: CounterSnapshot,
    /// Log time covered (s), gaps included, reversals not.
    pub log_span_s: f64,
    /// The format read (detected or forced; None for an empty log).
    pub format: Option<LogFormat>,
    /// Frames from the daemon's own source address (an address conflict),
    /// also in `counters.frames`.
    pub own_address_frames: u64,
    /// Whether the log had no timestamps (nothing was replayed).
    pub untimed: bool,
}

/// Replay `input` with the daemon config `config`, calling `emit` for
/// each published setpoint and `problem` for each problem of the log.
pub fn replay<R: BufRead>(
    input: R,
    config: &Path,
    opts: ReplayOptions,
    mut emit: impl FnMut(&SetpointMessage),
    mut problem: impl FnMut(&LogProblem),
) -> Result<ReplaySummary, DaemonError> {
    let loaded = load_all(config)?;
    let counters = Arc::new(Counters::default());
    let mut pipeline: Option<Pipeline> = None;
    let mut t_first: Option<f64> = None;
    let mut last_t = 0.0;
    let (mut messages, mut malformed, mut backwards, mut gaps) = (0u64, 0u64, 0u64, 0u64);
    let mut gap_s = 0.0;
    let own_sa = loaded.cfg.j1939_address();
    let (mut own_frames, mut own_pgns) = (0u64, Vec::<u32>::new());
    let mut untimed = false;
    let wall = Instant::now();
    let mut out = |m: Option<SetpointMessage>| {
        if let Some(m) = m {
            messages += 1;
            emit(&m);
        }
    };
    let mut reader = LogReader::new(input, opts.format);
    while let Some(rec) = reader.next() {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                malformed += 1;
                let reason = e.to_string();
                let reason = reason.split_once(": ").map_or(reason.as_str(), |(_, r)| r).to_string();
                problem(&LogProblem::Malformed { line: e.line(), reason });
                continue;
            }
        };
        if !reader.timed() {
            untimed = true;
            problem(&LogProblem::Untimed { line: rec.line });
            break;
        }
        if let LogFrame::Can(f) = &rec.frame
            && f.extended
            && !f.error
            && (f.id & 0xFF) as u8 == own_sa
        {
            own_frames += 1;
            let pgn = pgn_of(f.id);
            if !own_pgns.contains(&pgn) && own_pgns.len() < 64 {
                own_pgns.push(pgn);
                problem(&LogProblem::OwnAddress {
                    line: rec.line,
                    id: f.id,
                    source_address: own_sa,
                });
            }
        }
        let unix = rec.timestamp.as_secs_f64();
        let t0 = *t_first.get_or_insert(unix);
        let raw_t = unix - t0;
        let mut gap = false;
        let t = if raw_t < last_t {
            backwards += 1;
            problem(&LogProblem::Backwards {
                line: rec.line,
                back_s: last_t - raw_t,
            });
            last_t
        } else {
            if raw_t - last_t > opts.max_gap_s {
                gaps += 1;
                gap = true;
                gap_s += raw_t - last_t;
                problem(&LogProblem::Gap {
                    line: rec.line,
                    gap_s: raw_t - last_t,
                });
            }
            raw_t
        };
        last_t = t;
        if let Speed::Factor(f) = opts.speed
            && !gap
        {
            // Log time less the gaps: a gap is not waited out.
            let due = Duration::from_secs_f64(((t - gap_s) / f).clamp(0.0, 1e9));
            if let Some(wait) = due.checked_sub(wall.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        let p = match &mut pipeline {
            Some(p) => p,
            None => {
                let mut p = Pipeline::new(loaded.cfg.clone(), loaded.table.clone(), counters.clone(), 0.0).map_err(
                    |source| DaemonError::Window {
                        config: config.to_owned(),
                        source,
                    },
                )?;
                p.set_baseline(loaded.baseline.clone());
                pipeline.insert(p)
            }
        };
        // The period deadlines up to this frame (none across a gap: the
        // next poll, at the frame's time, is due anyway).
        if !gap {
            loop {
                let due = p.next_due_s();
                if !(due.is_finite() && due <= t) {
                    break;
                }
                out(p.poll(due, t0 + due));
            }
        }
        match rec.frame {
            LogFrame::Can(frame) => {
                p.on_arrival(&arrival(&frame, t, &loaded.mapping, &counters));
            }
            LogFrame::Fd(_) => CanMapping::on_unsupported_frame(&counters),
        }
        out(p.poll(t, t0 + t));
    }
    Ok(ReplaySummary {
        messages,
        malformed_lines: malformed,
        backwards,
        gaps,
        gap_s,
        counters: counters.snapshot(),
        log_span_s: last_t,
        format: reader.format(),
        own_address_frames: own_frames,
        untimed,
    })
}

/// One line of the human-readable timeline.
pub fn timeline_line(m: &SetpointMessage, t0_unix: f64, w: &mut impl Write) -> std::io::Result<()> {
    let f = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |v| format!("{v:.p$}"));
    writeln!(
        w,
        "{:>9.1} s  {:<8} heat<{:>6.2} cool>{:>6.2}  {:<8} cab {:>6} °C  P {:>7} W  | T∞ {:>6} GHI {:>6} pax {:>5} door {:>5}",
        m.time_unix_s - t0_unix,
        m.status.to_string(),
        m.heating_setpoint_c,
        m.cooling_setpoint_c,
        m.mode.map_or("-".into(), |x| x.to_string()),
        f(m.t_cab_c, 2),
        f(m.p_tot_w, 0),
        f(m.inputs.t_amb_c.value, 2),
        f(m.inputs.ghi_w_m2.value, 0),
        f(m.inputs.passengers.value, 0),
        f(m.inputs.door_open_frac.value, 3),
    )
}
