//! The savings against today's setpoint curves (issue 11): the baseline
//! controller against direct solves at the same cabin temperature, the
//! savings at equal PPD and with no hour worse over every shipped baseline
//! and concept on the bundled year, the derived curve between the table and
//! the worst baseline, the curve's averaged comfort, and `curve` output
//! read back with the daemon's own `[fallback]` type.

#[path = "../common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use hvac_setpoint::baseline::{BaselinesConfig, SetpointCurve};
use hvac_setpoint::daemon::config::{DaemonConfig, FallbackConfig};
use hvac_setpoint::solver::{self, Method, Mode, PmvWindow, RadiantChoice, ScenarioSolver, SolveOptions};
use hvac_setpoint::study::concepts::Family;
use hvac_setpoint::study::savings::BaselineStudy;
use hvac_setpoint::study::savings::curve;
use hvac_setpoint::study::savings::policies::Hour;
use hvac_setpoint::study::{self, StudyOptions, StudyResults};
use hvac_setpoint::testing::Edit;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> Command {
    common::bin_at_root()
}

fn scratch(name: &str) -> PathBuf {
    let d = common::scratch("savings", name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn options(quick: bool) -> StudyOptions {
    StudyOptions {
        quick,
        study_file: root().join("config/study.toml"),
        bus_file: root().join("config/bus.toml"),
        baselines_file: Some(root().join("config/baselines.toml")),
        ..StudyOptions::default()
    }
}

/// The study on the bundled year (full, as the README reports it), once.
fn full() -> &'static StudyResults {
    static RUN: OnceLock<StudyResults> = OnceLock::new();
    RUN.get_or_init(|| {
        // The comparison table path in config/baselines.toml is relative to
        // the working directory.
        std::env::set_current_dir(root()).unwrap();
        study::run(&options(false)).unwrap()
    })
}

fn quick() -> &'static StudyResults {
    static RUN: OnceLock<StudyResults> = OnceLock::new();
    RUN.get_or_init(|| {
        std::env::set_current_dir(root()).unwrap();
        study::run(&options(true)).unwrap()
    })
}

fn savings(r: &StudyResults) -> &BaselineStudy {
    r.baselines.as_ref().expect("baselines evaluated")
}

fn family_index(b: &BaselineStudy, f: Family) -> usize {
    b.families.iter().position(|x| x.family == f).unwrap()
}

mod baseline_controller;
mod curve_output;
mod derived_curve;
mod equal_ppd;
mod outputs;
