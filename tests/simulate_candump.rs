//! `simulate --candump` and `--plot` from the outside: the log a run
//! writes replays through the daemon's pipeline with the run's own cabin
//! temperature and setpoints, its HVAC_POWER frames carry the run's power,
//! the figure is well-formed SVG, and unwritable paths are refused naming
//! the path.

use std::path::Path;
use std::process::{Command, Output};

use hvac_setpoint::can::{
    CandumpReader, DEFAULT_DBC, DEFAULT_DBC_PATH, DecodeOutcome, Decoder, LogFrame, SignalReading,
};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
/// The log time of a constant-conditions run's t = 0 (2024-01-01 UTC).
const LOG_START_S: f64 = 1_704_067_200.0;

fn bin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"))
        .current_dir(ROOT)
        .args(args)
        .output()
        .unwrap()
}

/// The CSV's rows as (t_s, column values by name).
fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(str::to_owned).collect();
    r.records()
        .map(|rec| {
            head.iter()
                .cloned()
                .zip(rec.unwrap().iter().map(str::to_owned))
                .collect()
        })
        .collect()
}

fn num(row: &std::collections::HashMap<String, String>, k: &str) -> f64 {
    row[k].parse().unwrap_or_else(|e| panic!("{k} = {:?}: {e}", row[k]))
}

#[test]
fn the_candump_log_replays_with_the_runs_cabin_setpoints_and_power() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, log) = (dir.path().join("run.csv"), dir.path().join("run.log"));
    let o = bin(&[
        "simulate",
        "--ambient",
        "-5",
        "--ghi",
        "150",
        "--passengers",
        "40",
        "--door",
        "0.1",
        "--hours",
        "1",
        "--policy",
        "daemon",
        "--start-cabin-c",
        "20",
        "--out",
        csv.to_str().unwrap(),
        "--candump",
        log.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = csv_rows(&csv);
    assert_eq!(rows.len(), 3600);
    let at = |t_s: f64| &rows[(t_s.round() as usize).clamp(1, rows.len()) - 1];

    // The log decodes frame by frame through the bundled DBC; HVAC_POWER
    // at n + 250 ms carries the step [n, n + 1 s), the CSV's row n + 1.
    let dec = Decoder::from_dbc_str(DEFAULT_DBC, DEFAULT_DBC_PATH).unwrap();
    let power = dec.message("HVAC_POWER").expect("HVAC_POWER in config/bus.dbc");
    let p_hvac = dec.signal("HVAC_POWER", "HvacElectricPower").unwrap();
    let mode = dec.signal("HVAC_POWER", "UnitMode").unwrap();
    let (mut lines, mut power_frames, mut last_t) = (0, 0, 0.0);
    for rec in CandumpReader::new(std::io::BufReader::new(std::fs::File::open(&log).unwrap())) {
        let rec = rec.unwrap();
        lines += 1;
        let t = rec.timestamp.as_secs_f64() - LOG_START_S;
        assert!(t >= last_t, "line {}: time goes back", rec.line);
        last_t = t;
        let LogFrame::Can(frame) = rec.frame else {
            panic!("line {}: not a classic frame", rec.line)
        };
        let mut got = Vec::new();
        let outcome = dec.decode(&frame, |id, r| got.push((id, r)));
        assert!(
            matches!(outcome, DecodeOutcome::Decoded { .. }),
            "line {}: {outcome:?}",
            rec.line
        );
        if dec.match_frame(&frame) == Some(power) {
            power_frames += 1;
            let row = at(t.floor() + 1.0);
            let value = |id| match got.iter().find(|(i, _)| *i == id) {
                Some((_, SignalReading::Value(v))) => *v,
                other => panic!("line {}: {other:?}", rec.line),
            };
            let want_w = num(row, "p_hvac_w");
            assert!(
                (value(p_hvac) - want_w).abs() <= 0.5 + 1e-9,
                "line {}: HvacElectricPower {} W, the run drew {want_w} W",
                rec.line,
                value(p_hvac)
            );
            let want_mode = if num(row, "q_hvac_w") == 0.0 {
                0.0
            } else if row["mode"] == "heating" {
                1.0
            } else {
                2.0
            };
            assert_eq!(value(mode), want_mode, "line {}: {row:?}", rec.line);
        }
    }
    assert_eq!(power_frames, 3599, "one HVAC_POWER frame a second");
    assert!(lines > 20 * 3599, "{lines} lines");

    // The replay decodes the cabin temperature the run produced (through
    // the daemon's 30 s filter: compared where the run's cabin is steady)
    // and, fed the same signals, gives the run's setpoints.
    let o = bin(&["replay", log.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("0 unknown id"), "{err}");
    let (mut compared, mut worst_k, mut worst_sp_k) = (0, 0.0f64, 0.0f64);
    for line in String::from_utf8(o.stdout).unwrap().lines() {
        let m: serde_json::Value = serde_json::from_str(line).unwrap();
        let t = m["time_unix_s"].as_f64().unwrap() - LOG_START_S;
        let Some(measured_c) = m["t_cab_measured_c"].as_f64() else {
            continue;
        };
        if !(900.0..=3590.0).contains(&t) {
            continue;
        }
        let window: Vec<f64> = (0..150).map(|k| num(at(t - k as f64), "t_cab_c")).collect();
        let (lo, hi) = window
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        if hi - lo > 0.02 {
            continue;
        }
        let run_c = num(at(t), "t_cab_c");
        worst_k = worst_k.max((measured_c - run_c).abs());
        let sp = m["heating_setpoint_c"].as_f64().unwrap();
        worst_sp_k = worst_sp_k.max((sp - num(at(t), "heat_sp_c")).abs());
        compared += 1;
    }
    eprintln!(
        "{compared} steady messages compared: cabin within {worst_k:.4} K, heating setpoint within {worst_sp_k:.4} K"
    );
    assert!(compared > 200, "{compared} steady messages compared");
    // Half a 0.03125 K step of SPN 170 and the filter's residue.
    assert!(
        worst_k < 0.03,
        "the replay's cabin differs from the run's by {worst_k} K"
    );
    assert!(
        worst_sp_k < 0.05,
        "the replay's heating setpoint differs by {worst_sp_k} K"
    );
}

#[test]
fn the_plot_is_well_formed_svg_with_every_panel() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("run.svg");
    let o = bin(&[
        "simulate",
        "--ambient",
        "-10",
        "--hours",
        "0.5",
        "--policy",
        "fixed:20",
        "--radiant",
        "on",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&svg).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("not well-formed SVG: {e}"));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    for label in [
        "temperature (°C)",
        "cabin air",
        "interior mass",
        "inner shell",
        "outer shell",
        "panels",
        "heating setpoint",
        "cooling setpoint",
        "PMV",
        "comfort window",
        "electric power (W)",
        "HVAC unit",
        "ambient (°C)",
        "door-open fraction",
        "time from the start (min)",
    ] {
        assert!(text.contains(label), "the figure lacks {label}");
    }
    assert!(text.len() < 1_000_000, "{} bytes", text.len());
}

#[test]
fn unwritable_candump_and_plot_paths_are_refused_naming_them() {
    for flag in ["--candump", "--plot"] {
        let path = "/no/such/folder/run.out";
        let o = bin(&["simulate", "--hours", "0.05", "--policy", "fixed:20", flag, path]);
        assert_eq!(o.status.code(), Some(2), "{flag}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(path) && err.contains(flag), "{flag}: {err}");
    }
}
