//! `hvac-setpoint bench`: the library's hot kernels run N times on fixed
//! inputs and timed by the wall clock: one scenario solved by the root
//! method with the radiant heaters off and on, one setpoint-table query
//! with all fields, one PMV. On the bus's own edge computer it tells what
//! that hardware does; `cargo bench` (criterion) is the statistics on a
//! development machine.
//!
//! Run under `valgrind --tool=callgrind --toggle-collect='*run_kernel*'`
//! it gives the instructions per iteration, a figure that does not depend
//! on what else the machine runs: `tests/instructions.rs` holds it against
//! the reference counts in `benches/instructions.toml`.

use std::hint::black_box;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, ValueEnum};

use crate::comfort::pmv::{PmvInputs, pmv_ppd};
use crate::physics::model::{BusModel, Scenario};
use crate::solver::{Method, PmvWindow, RadiantChoice, SolveOptions, solve};
use crate::table::{Table, TableInputs};

#[derive(Debug, Args)]
#[command(after_long_help = "\
Examples:
  hvac-setpoint bench solve-rh-off
  hvac-setpoint bench table-query --iterations 1000000
  valgrind --tool=callgrind --callgrind-out-file=/dev/null \\
      --toggle-collect='*run_kernel*' hvac-setpoint bench pmv --iterations 1000

The scenario is the solve benchmark's winter hour (T∞ −5 °C, DNI 200 and
DHI 80 W/m², sun 15° high, 30 passengers, doors open 10 % of the time,
PMV window ±0.5) on the bundled bus; the queries walk through 97 points
across the default table; the PMV is a passenger at 21 °C air with the
mean radiant temperature varying over 97 values.")]
pub struct BenchArgs {
    /// The kernel to run.
    #[arg(value_enum)]
    pub kernel: Kernel,
    /// How many times (default: about half a second's worth on a 2020s
    /// desktop core).
    #[arg(long)]
    pub iterations: Option<u64>,
    /// Table for `table-query` and `humidity-shift`.
    #[arg(long, default_value = "lookup/default.table")]
    pub table: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Kernel {
    /// One scenario, root method, radiant heaters off.
    SolveRhOff,
    /// One scenario, root method, radiant heaters on (30 passengers).
    SolveRhOn,
    /// solve-rh-off with the cabin's water balance and 15 m³/h of fresh
    /// air per passenger (the bus file's [cabin_air], 60 % outside).
    SolveHumid,
    /// One query of the setpoint table, all fields.
    TableQuery,
    /// One PMV and PPD (EN ISO 7730), clothing temperature iteration included.
    Pmv,
    /// The daemon's humidity correction: the table's model solved at
    /// each of the window's two PMV limits, at the table's cabin humidity
    /// and at a measured one (four root searches), at the winter hour's
    /// inputs.
    HumidityShift,
}

/// The inputs a kernel works on, made before the clock starts.
enum Work {
    Solve(Box<BusModel>, SolveOptions),
    Query(Box<Table>),
    Pmv,
    Humidity(Box<crate::table::humidity::HumidityModel>),
}

/// The winter hour of the solve kernels, here and in `benches/solve.rs`.
pub fn winter() -> Scenario {
    Scenario {
        t_amb_c: -5.0,
        dni_w_m2: 200.0,
        dhi_w_m2: 80.0,
        sun_altitude_deg: 15.0,
        passengers: 30.0,
        door_open_frac: 0.1,
        zeta_sh: 0.5,
    }
}

/// The `i`-th query of the table kernels, here and in `benches/table.rs`:
/// a walk through 97 points across the default table's axes, so that the
/// cell search is real.
pub fn query_inputs(i: u64) -> TableInputs {
    let f = (i % 97) as f64 / 97.0;
    TableInputs::new(-20.0 + 55.0 * f, 900.0 * (1.0 - f), 150.0 * f, 0.5 * f)
}

/// Run the kernel `n` times; the sum of one output of each is returned so
/// that nothing is optimised away. Not inlined: callgrind counts inside it.
#[inline(never)]
fn run_kernel(work: &Work, n: u64) -> f64 {
    let mut sum = 0.0;
    match work {
        Work::Solve(model, opts) => {
            let (sc, window) = (winter(), PmvWindow::new(-0.5, 0.5).expect("a valid window"));
            for _ in 0..n {
                if let Ok(s) = solve(model, black_box(&sc), window, *opts) {
                    sum += s.best.p_tot_w;
                }
            }
        }
        Work::Query(table) => {
            for i in 0..n {
                let q = query_inputs(i);
                sum += table.query(black_box(&q), 1).heating_setpoint_c;
            }
        }
        Work::Humidity(model) => {
            let q = TableInputs::new(-5.0, 280.0, 30.0, 0.1);
            for i in 0..n {
                let rh_measured_pct = 50.0 + (i % 11) as f64;
                if let Ok([heat_k, _]) = model.shifts_k(black_box(&q), 1, false, 40.0, rh_measured_pct) {
                    sum += heat_k;
                }
            }
        }
        Work::Pmv => {
            for i in 0..n {
                let inp = PmvInputs::without_work(21.0, 15.0 + (i % 97) as f64 / 8.0, 0.1, 40.0, 1.2, 1.2);
                if let Ok(r) = pmv_ppd(black_box(&inp)) {
                    sum += r.pmv;
                }
            }
        }
    }
    black_box(sum)
}

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    let (work, default_n) = match args.kernel {
        Kernel::SolveHumid => {
            let mut cfg = crate::physics::config::BusConfig::bundled();
            let Some(air) = cfg.cabin_air.as_mut() else {
                anyhow::bail!("the built-in bus file has no [cabin_air] section");
            };
            air.humidity = crate::physics::cabin_air_config::Humidity::Balance;
            air.fresh_air = crate::physics::cabin_air_config::FreshAir::Fixed;
            let opts = SolveOptions {
                method: Method::Root,
                radiant: RadiantChoice::Off,
            };
            (Work::Solve(Box::new(BusModel::new(cfg)?), opts), 20_000)
        }
        Kernel::SolveRhOff | Kernel::SolveRhOn => {
            let radiant = if args.kernel == Kernel::SolveRhOn {
                RadiantChoice::On
            } else {
                RadiantChoice::Off
            };
            let opts = SolveOptions {
                method: Method::Root,
                radiant,
            };
            let n = if radiant == RadiantChoice::On { 10_000 } else { 100_000 };
            (Work::Solve(Box::new(BusModel::bundled()), opts), n)
        }
        Kernel::TableQuery => {
            let table = Table::load(&args.table)
                .with_context(|| format!("cannot load the table {} (pass one with --table)", args.table.display()))?;
            (Work::Query(Box::new(table)), 5_000_000)
        }
        Kernel::Pmv => (Work::Pmv, 2_000_000),
        Kernel::HumidityShift => {
            let table = Table::load(&args.table)
                .with_context(|| format!("cannot load the table {} (pass one with --table)", args.table.display()))?;
            let model = crate::table::humidity::HumidityModel::of_table(&table)
                .map_err(|e| anyhow::anyhow!("the table {}: {e}", args.table.display()))?;
            (Work::Humidity(Box::new(model)), 50_000)
        }
    };
    let n = args.iterations.unwrap_or(default_n);
    let t0 = Instant::now();
    let checksum = run_kernel(&work, n);
    let elapsed_s = t0.elapsed().as_secs_f64();
    let name = args
        .kernel
        .to_possible_value()
        .map(|v| v.get_name().to_owned())
        .unwrap_or_default();
    let each_ns = if n > 0 { elapsed_s * 1e9 / n as f64 } else { 0.0 };
    let mut out = super::stdout();
    writeln!(
        out,
        "{name}: {n} iterations in {:.3} ms, {} each (checksum {checksum:.6e})",
        elapsed_s * 1e3,
        if each_ns >= 1e3 {
            format!("{:.2} µs", each_ns / 1e3)
        } else {
            format!("{each_ns:.1} ns")
        }
    )?;
    out.flush()?;
    Ok(())
}
