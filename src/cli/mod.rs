//! Command-line interface: the argument definitions (clap) and the dispatch
//! to one module per subcommand. The `--help` texts are the user manual.

mod curve;
mod pmv;
mod replay;
mod serve;
mod solve;
mod study;
mod table;

use clap::{Parser, Subcommand};

/// Minimum-power HVAC setpoints for electric city buses.
///
/// A steady-state model of the bus (four thermal reservoirs: radiant
/// panels, cabin air, inner and outer shell), thermal comfort after
/// EN ISO 7730, and the minimum electric power that keeps the passengers'
/// mean PMV inside a window (Widmer et al., ETH Zürich).
#[derive(Debug, Parser)]
#[command(name = "hvac-setpoint", version, about, long_about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Solve one steady state: the minimum power that keeps the mean PMV in
    /// the window, with the whole heat-flow picture.
    Solve(solve::SolveArgs),
    /// PMV and PPD (EN ISO 7730) for CSV rows `ta,tr,vel,rh,met,clo` on
    /// stdin; writes `pmv,ppd` rows, unrounded, to stdout.
    ///
    /// Units: air and mean radiant temperature °C, air velocity m/s,
    /// relative humidity %, metabolic rate met, clothing clo. One header
    /// line is allowed. A malformed line stops the run with its line number;
    /// the rows before it are already written.
    Pmv,
    /// Run the online daemon: vehicle signals in over SocketCAN or Zenoh,
    /// setpoints out on Zenoh.
    Serve(serve::ServeArgs),
    /// Run the daemon's pipeline over a candump log (`candump -L` format)
    /// on the log's own clock, printing the setpoint timeline.
    Replay(replay::ReplayArgs),
    /// The precomputed setpoint table: build it from a grid config, query
    /// it, or inspect a table file.
    #[command(subcommand)]
    Table(table::TableCommand),
    /// The year-round study (paper Secs. 4–5): scenarios from a weather
    /// year, every HVAC concept and comfort window, monthly demand, Pareto
    /// fronts, sensitivity, the savings against today's setpoint curves,
    /// and a summary beside the paper's claims.
    Study(study::StudyArgs),
    /// A setpoint curve of the ambient temperature alone (heating and
    /// cooling setpoint per ambient breakpoint) for HVAC controllers that
    /// take only a curve, derived from the year's hourly optimal states;
    /// as CSV and as a [fallback] table for the daemon.
    Curve(curve::CurveArgs),
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Solve(args) => solve::run(args),
        Command::Pmv => pmv::run(),
        Command::Serve(args) => serve::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Table(cmd) => table::run(cmd),
        Command::Study(args) => study::run(args),
        Command::Curve(args) => curve::run(args),
    }
}
