//! `hvac-setpoint replay`: the daemon's whole pipeline over a candump log,
//! without a bus, on the log's own clock: the frames go through the same
//! DBC mapping and pipeline as in `serve`, and the publish deadline runs
//! in log time, so the timeline is what the daemon would have published.
//! `--speed` paces it (1 = log speed, 10 = ten times faster, max = as fast
//! as possible).
//!
//! A log's clock can be broken: a timestamp that goes back (logs joined,
//! a clock set back) is reported with its line and held at the previous
//! time; a gap longer than `max_gap_s` (a parked bus, or one absurd
//! timestamp) is reported with its line and not filled with period ticks,
//! so the output stays bounded by the log, never by its timestamps.
//!
//! Its summary is [`digest`], its figure [`day_plot`].

pub mod day_plot;
pub mod digest;

use std::io::{BufRead, Write};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::can::{CandumpReader, LogFrame};
use crate::daemon::can_mapping::{CanMapping, arrival};
use crate::daemon::counters::{CounterSnapshot, Counters};
use crate::daemon::error::DaemonError;
use crate::daemon::load::load_all;
use crate::daemon::pipeline::Pipeline;
use crate::daemon::status::EnergyTally;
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

/// The replay's options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayOptions {
    pub speed: Speed,
    /// A longer step between two frames is a gap: reported, and bridged
    /// without period ticks.
    pub max_gap_s: f64,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            speed: Speed::Max,
            max_gap_s: 600.0,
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
    /// A step forward longer than `max_gap_s` (no ticks across it).
    Gap { line: usize, gap_s: f64 },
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
                "line {line}: a gap of {gap_s:.0} s in the log; no period ticks are simulated across it"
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
    pub counters: CounterSnapshot,
    /// Log time covered (s), gaps included, reversals not.
    pub log_span_s: f64,
    /// The pipeline's energy tally (as the daemon's status queryable).
    pub energy: EnergyTally,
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
    let wall = Instant::now();
    let mut out = |m: Option<SetpointMessage>| {
        if let Some(m) = m {
            messages += 1;
            emit(&m);
        }
    };
    for rec in CandumpReader::new(input) {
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
            let due = Duration::from_secs_f64((t / f).min(1e9));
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
        counters: counters.snapshot(),
        log_span_s: last_t,
        energy: pipeline.as_ref().map(Pipeline::energy).unwrap_or_default(),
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
