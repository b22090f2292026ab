//! `hvac-setpoint replay`: the daemon's pipeline over a CAN log.

use std::cell::RefCell;
use std::io::{BufReader, Write};
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use super::Incomplete;
use crate::can::LogFormat;
use crate::daemon::replay::day_plot::day_svg;
use crate::daemon::replay::digest::Digest;
use crate::daemon::replay::{LogProblem, ReplayOptions, Speed, replay, timeline_line};

/// Problems of the log printed one by one; the rest are counted.
const SHOWN_PROBLEMS: u64 = 20;

#[derive(Debug, Args)]
#[command(after_long_help = "\
The log's format is detected from its content: `candump -L`
(`(sec.usec) iface ID#DATA`), candump's screen format (with -ta, -tA, -tz
or -td timestamps), Vector ASC, PCAN TRC (1.0 to 2.1) and CSV (python-can,
SavvyCAN); --format forces one. BLF and MF4 files: convert them first
(docs/daemon.md, \"Log formats\"). Frames go through the DBC and the
pipeline of the daemon config, and the daemon's publish deadline runs on
the log's own clock.

Output: a summary of the day (hours by mode and status, the setpoint
range, the energy the optimal setpoints drew against the configured
baseline, inputs that were stale or defaulted); with --timeline one line
per published setpoint before it, with --json one JSON object per setpoint
instead (the summary then goes to stderr); --plot FILE.svg draws the day.

Problems of the log are reported with their line numbers (the first 20,
then counted): a malformed line (too long, not UTF-8, not a frame) is
skipped; a timestamp that goes back is taken at the previous time; a gap
longer than --max-gap-s is bridged without period ticks and is not
service time (the summary gives its length apart). Frames from the
daemon's own source address (j1939.address) are reported as
an address conflict.

Exit status: 0; 1 if lines were skipped, timestamps went back, frames
came from the daemon's own address or the log has no timestamps (the
timeline is complete for the rest); 2 if the config or the log cannot be
used.

Examples:
  hvac-setpoint replay data/service-day.log
  hvac-setpoint replay data/service-day.log --timeline --plot day.svg")]
pub struct ReplayArgs {
    /// The CAN log (candump, ASC, TRC or CSV).
    pub log: PathBuf,
    /// The log's format, instead of detecting it: candump-l, candump
    /// (screen format), candump-delta (screen format with -td), asc, trc,
    /// csv.
    #[arg(long, value_name = "NAME")]
    pub format: Option<LogFormat>,
    /// Daemon config: DBC, inputs, conditioning, table, outputs (default:
    /// the first of config/daemon.toml, /etc/hvac-setpoint/daemon.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Pace: a factor of log speed (1 = real time) or `max`.
    #[arg(long, default_value = "max")]
    pub speed: Speed,
    /// A step between frames longer than this (s) is a gap in the log:
    /// reported, not filled with period ticks, not counted as service time.
    #[arg(long, default_value_t = crate::daemon::replay::DEFAULT_MAX_GAP_S)]
    pub max_gap_s: f64,
    /// Also print the timeline: one line per published setpoint.
    #[arg(long, conflicts_with = "json")]
    pub timeline: bool,
    /// One JSON object per published setpoint (the Zenoh payload schema)
    /// on stdout; the summary goes to stderr.
    #[arg(long)]
    pub json: bool,
    /// Draw the day (inputs, setpoints, power against the baseline) as SVG.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
}

pub fn run(a: ReplayArgs) -> anyhow::Result<()> {
    if !(a.max_gap_s.is_finite() && a.max_gap_s > 0.0) {
        anyhow::bail!("--max-gap-s {} must be a positive number of seconds", a.max_gap_s);
    }
    let config = super::defaults::daemon_config(a.config.as_deref())?;
    super::defaults::using("daemon config", &config);
    let file = std::fs::File::open(&a.log).with_context(|| format!("cannot open {}", a.log.display()))?;
    let name = a.log.display().to_string();
    let mut out = super::stdout();
    let mut t0 = None;
    let mut io_err = None;
    let mut problems = 0u64;
    // Both callbacks feed the summary: setpoints, and the gaps between them.
    let digest = RefCell::new(Digest::default());
    let opts = ReplayOptions {
        speed: a.speed,
        max_gap_s: a.max_gap_s,
        format: a.format,
    };
    let summary = replay(
        BufReader::new(file),
        &config.path,
        opts,
        |m| {
            digest.borrow_mut().add(m);
            if io_err.is_some() {
                return;
            }
            let r = if a.json {
                serde_json::to_writer(&mut out, m)
                    .map_err(std::io::Error::other)
                    .and_then(|_| writeln!(out))
            } else if a.timeline {
                let t = *t0.get_or_insert(m.time_unix_s);
                timeline_line(m, t, &mut out)
            } else {
                Ok(())
            };
            if let Err(e) = r {
                io_err = Some(e);
            }
        },
        |p: &LogProblem| {
            if let LogProblem::Gap { gap_s, .. } = p {
                digest.borrow_mut().gap(*gap_s);
            }
            problems += 1;
            if problems <= SHOWN_PROBLEMS {
                eprintln!("hvac-setpoint: warning: {name}: {p}");
            }
        },
    )?;
    if let Some(e) = io_err {
        return Err(e).context("cannot write the timeline");
    }
    let digest = digest.into_inner();
    if a.json {
        digest.write_text(&mut std::io::stderr())?;
    } else {
        digest.write_text(&mut out)?;
    }
    out.flush().context("cannot write the timeline")?;
    if let Some(path) = &a.plot {
        let svg = day_svg(&digest).map_err(|e| anyhow::anyhow!("--plot {}: {e}", path.display()))?;
        std::fs::write(path, svg).with_context(|| format!("--plot {}: cannot write", path.display()))?;
        eprintln!("drew {}", path.display());
    }
    if problems > SHOWN_PROBLEMS {
        eprintln!(
            "hvac-setpoint: warning: {name}: {} more problems not shown",
            problems - SHOWN_PROBLEMS
        );
    }
    let c = &summary.counters;
    if let Some(f) = summary.format {
        eprintln!("hvac-setpoint: {name}: read as {} ({})", f.title(), f.name());
    }
    eprintln!(
        "replayed {:.0} s of log: {} frames ({} decoded, {} unknown id, {} bad DLC, {} error, {} remote, {} unsupported), {} setpoints",
        summary.log_span_s,
        c.frames,
        c.frames_decoded,
        c.frames_unknown_id,
        c.frames_bad_dlc,
        c.frames_error,
        c.frames_remote,
        c.frames_unsupported,
        summary.messages
    );
    let counts = c.passenger_counts_on_board
        + c.passenger_counts_boarding
        + c.passenger_counts_exiting
        + c.passenger_counts_unknown_type;
    if counts > 0 {
        eprintln!(
            "passenger counts: {} on board, {} boarding, {} exiting, {} of unknown type (not used)",
            c.passenger_counts_on_board,
            c.passenger_counts_boarding,
            c.passenger_counts_exiting,
            c.passenger_counts_unknown_type
        );
    }
    if summary.gaps > 0 {
        eprintln!(
            "hvac-setpoint: note: {name}: {} gap(s) longer than {} s, {:.0} s in all, not counted as service time",
            summary.gaps, a.max_gap_s, summary.gap_s
        );
    }
    if summary.own_address_frames > 0 {
        eprintln!(
            "hvac-setpoint: warning: {name}: address conflict: {} frame(s) from the daemon's own source address \
             (j1939.address); give the daemon a free address, or check that the log was not recorded \
             with this daemon on the bus",
            summary.own_address_frames
        );
    }
    if summary.untimed {
        return Err(Incomplete(format!(
            "{name}: no timestamps in the log (candump without -t): record with `candump -L` or `candump -ta`"
        ))
        .into());
    }
    if summary.malformed_lines > 0 || summary.backwards > 0 || summary.own_address_frames > 0 {
        return Err(Incomplete(format!(
            "{name}: {} malformed line(s) skipped, {} timestamp(s) going back, {} frame(s) from the daemon's own address",
            summary.malformed_lines, summary.backwards, summary.own_address_frames
        ))
        .into());
    }
    Ok(())
}
