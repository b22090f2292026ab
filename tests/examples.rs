//! The programs of `examples/`, run as a user runs them, held against the
//! command line's answer for the same inputs: `solve_scenario` against
//! `hvac-setpoint solve --json`, `query_table` against `hvac-setpoint
//! table query --json`, and `watch_setpoints` against a bus daemon behind
//! a `fleet router` on loopback.
//!
//! The example binaries are the ones cargo built next to this test
//! (`target/<profile>/examples/`): `cargo test` builds them; a run of this
//! test alone (`--test examples`) needs `cargo build --examples` with the
//! same profile first. A binary older than its source or the library's is
//! refused, not run.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, SystemTime};

use common::fleet::{Router, bus_daemon};
use common::{ROOT, SLOW};
use serde_json::Value;

const BUS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/bus.toml");
const TABLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table");

/// The newest modification time of the files under `dir` (recursively).
fn newest(dir: &Path) -> SystemTime {
    let mut t = SystemTime::UNIX_EPOCH;
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        let m = if p.is_dir() {
            newest(&p)
        } else {
            e.metadata().and_then(|m| m.modified()).unwrap_or(t)
        };
        t = t.max(m);
    }
    t
}

/// The built example `name`, checked to be newer than its source, the
/// library's sources and the manifest.
fn example(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    // target/<profile>/deps/examples-<hash> → target/<profile>/examples/<name>
    let profile_dir = exe.parent().and_then(Path::parent).unwrap();
    let path = profile_dir.join("examples").join(name);
    let profile = profile_dir.file_name().unwrap().to_string_lossy();
    let build = format!("cargo build --profile {profile} --examples (plain `cargo test` builds them)");
    let built = std::fs::metadata(&path)
        .and_then(|m| m.modified())
        .unwrap_or_else(|_| panic!("no example binary {}: build it with {build}", path.display()));
    let root = Path::new(ROOT);
    let sources = [
        newest(&root.join("src")),
        std::fs::metadata(root.join(format!("examples/{name}.rs")))
            .and_then(|m| m.modified())
            .unwrap(),
        std::fs::metadata(root.join("Cargo.toml"))
            .and_then(|m| m.modified())
            .unwrap(),
    ];
    assert!(
        sources.iter().all(|s| *s <= built),
        "{} is older than its sources: rebuild it with {build}",
        path.display()
    );
    path
}

/// Run `cmd` from a folder that is not the repository's (the examples
/// find their files from anywhere) and return its stdout.
fn stdout_of(cmd: &mut Command) -> String {
    let out = cmd.current_dir(std::env::temp_dir()).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        out.status.success(),
        "{cmd:?}: {}\n{text}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

/// The value after `label` on the line that starts (trimmed) with it.
fn field<'a>(text: &'a str, label: &str) -> &'a str {
    text.lines()
        .find_map(|l| l.trim_start().strip_prefix(label))
        .and_then(|rest| rest.split_whitespace().next())
        .unwrap_or_else(|| panic!("no line `{label} …` in:\n{text}"))
}

fn json_of(cmd: &mut Command) -> Value {
    let text = stdout_of(cmd);
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

#[test]
fn solve_scenario_prints_what_solve_json_computes() {
    let scenarios: [&[&str]; 3] = [
        &["--ambient", "-5", "--passengers", "40", "--door", "0.15"],
        &[
            "--ambient",
            "30",
            "--dni",
            "700",
            "--dhi",
            "120",
            "--sun-altitude",
            "55",
            "--passengers",
            "50",
            "--door",
            "0.1",
        ],
        &[
            "--ambient",
            "14",
            "--dhi",
            "60",
            "--sun-altitude",
            "15",
            "--passengers",
            "20",
        ],
    ];
    let mut modes = Vec::new();
    for args in scenarios {
        let text = stdout_of(Command::new(example("solve_scenario")).args(args));
        println!("solve_scenario {}:\n{text}", args.join(" "));
        let cli = json_of(
            Command::new(common::bin())
                .args(["solve", "--json", "--bus", BUS])
                .args(args),
        );
        let num = |k: &str| {
            cli[k]
                .as_f64()
                .unwrap_or_else(|| panic!("solve --json has no {k}: {cli}"))
        };

        // The same state, to the digits printed.
        assert_eq!(field(&text, "P_tot"), format!("{:.1}", num("p_tot_w")), "{args:?}");
        assert_eq!(field(&text, "P_hvac"), format!("{:.1}", num("p_hvac_w")), "{args:?}");
        assert_eq!(field(&text, "T_cab"), format!("{:.2}", num("t_cab_c")), "{args:?}");
        assert_eq!(
            field(&text, "comfort         PMV").trim_end_matches(','),
            format!("{:+.3}", num("pmv")),
            "{args:?}"
        );
        let mode = field(&text, "operating mode").trim_end_matches(',');
        assert_eq!(mode, cli["mode"].as_str().unwrap(), "{args:?}");
        modes.push(mode.to_owned());

        // The printed flows close the cabin air's balance, eq. (16), to
        // their rounding (0.05 W each).
        let q = |sym: &str| field(&text, sym).parse::<f64>().unwrap();
        let cabin = q("Q_pass ") + q("Q_h,rh ") - q("Q_h,si ") - q("Q_door ") + q("Q_sol,cab ") + q("Q_hvac ");
        assert!(cabin.abs() <= 0.3, "{args:?}: the cabin row sums to {cabin} W");
        let outer = q("Q_k ") - q("Q_h,so ") - q("Q_r,so ") + q("Q_sol,so ");
        assert!(outer.abs() <= 0.2, "{args:?}: the outer shell row sums to {outer} W");
    }
    assert_eq!(modes[..2], ["heating", "cooling"]);
}

/// One printed row of `query_table`: the four inputs, then the mode and
/// the values.
struct Row {
    inputs: [String; 4],
    mode: String,
    values: Vec<String>,
}

fn table_rows(text: &str) -> Vec<Row> {
    text.lines()
        .filter(|l| l.matches('|').count() == 2 && !l.contains("mode"))
        .map(|l| {
            let words: Vec<&str> = l.split_whitespace().filter(|w| *w != "|").collect();
            Row {
                inputs: [0, 1, 2, 3].map(|i| words[i].to_owned()),
                mode: words[4].to_owned(),
                values: words[5..].iter().map(|w| (*w).to_owned()).collect(),
            }
        })
        .collect()
}

#[test]
fn query_table_prints_what_table_query_json_answers() {
    let defaults = stdout_of(&mut Command::new(example("query_table")));
    let given = stdout_of(Command::new(example("query_table")).args([TABLE, "-3.5,150,55,0.25"]));
    println!("query_table:\n{defaults}\nquery_table {TABLE} -3.5,150,55,0.25:\n{given}");
    let (defaults, given) = (table_rows(&defaults), table_rows(&given));
    assert_eq!((defaults.len(), given.len()), (4, 1));
    assert_eq!(given[0].inputs, ["-3.5", "150", "55", "0.25"]);
    for row in defaults.iter().chain(&given) {
        let [ambient, ghi, passengers, door] = &row.inputs;
        let cli = json_of(Command::new(common::bin()).args([
            "table",
            "query",
            "--json",
            "--table",
            TABLE,
            "--ambient",
            ambient,
            "--ghi",
            ghi,
            "--passengers",
            passengers,
            "--door",
            door,
        ]));
        let num = |k: &str| {
            cli[k]
                .as_f64()
                .unwrap_or_else(|| panic!("table query --json has no {k}: {cli}"))
        };
        assert_eq!(row.mode, cli["mode"].as_str().unwrap(), "{:?}", row.inputs);
        let expect = [
            format!("{:.2}", num("t_cab_c")),
            format!("{:.2}", num("heating_setpoint_c")),
            format!("{:.2}", num("cooling_setpoint_c")),
            format!("{:.1}", num("p_tot_w")),
            format!("{:+.3}", num("pmv")),
            format!("{:.2}", num("ppd")),
        ];
        assert_eq!(row.values[..expect.len()], expect, "{:?}", row.inputs);
        assert!(num("heating_setpoint_c") <= num("cooling_setpoint_c"), "{cli}");
    }
    // The winter night heats, the crowded hot stop cools.
    assert_eq!(defaults[0].mode, "heating");
    assert_eq!(defaults[3].mode, "cooling");
}

#[test]
fn watch_setpoints_prints_a_bus_behind_a_loopback_router() {
    const BUS_ID: &str = "bus-7301";
    let router = Router::start(&[]);
    let _daemon = bus_daemon(BUS_ID, &router.endpoint, &[]);
    let mut child = Command::new(example("watch_setpoints"))
        .args(["--connect", &router.endpoint, "--vehicle", BUS_ID, "--count", "4"])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let out = BufReader::new(child.stdout.take().unwrap());
    let (tx, lines) = mpsc::channel();
    std::thread::spawn(move || {
        for line in out.lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut seen = Vec::new();
    let deadline = std::time::Instant::now() + SLOW;
    while seen.len() < 4 {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match lines.recv_timeout(left.max(Duration::from_millis(1))) {
            Ok(l) => seen.push(l),
            Err(_) => {
                let _ = child.kill();
                panic!("{} lines from watch_setpoints within {SLOW:?}: {seen:?}", seen.len());
            }
        }
    }
    let status = child.wait().unwrap();
    println!("watch_setpoints:\n{}", seen.join("\n"));
    assert!(status.success(), "watch_setpoints --count 4: {status}");
    let (mut seqs, mut from_table) = (Vec::new(), 0);
    for l in &seen {
        // "bus-7301 seq 2 degraded: heating, heat below 20.34 °C, cool above
        // 26.82 °C, P_tot 3290 W, PMV -0.50"; before the first input
        // "… fallback: fallback curve, …, P_tot - W, PMV -".
        let w: Vec<&str> = l.split_whitespace().collect();
        assert_eq!((w[0], w[1]), (BUS_ID, "seq"), "{l}");
        seqs.push(w[2].parse::<u64>().unwrap());
        let after = |label: &str| {
            l.split_once(label)
                .and_then(|(_, r)| r.split_whitespace().next())
                .and_then(|v| v.trim_end_matches(',').parse::<f64>().ok())
        };
        let (heat, cool) = (after("heat below ").unwrap(), after("cool above ").unwrap());
        assert!((5.0..=40.0).contains(&heat) && heat <= cool, "{l}");
        match w[3] {
            "fallback:" => assert_eq!(after("P_tot "), None, "{l}"),
            "ok:" | "degraded:" => {
                assert!(matches!(w[4], "heating," | "cooling," | "passive,"), "{l}");
                assert!(after("P_tot ").is_some_and(|p| p >= 0.0), "{l}");
                assert!(after("PMV ").is_some_and(|p| p.abs() < 3.0), "{l}");
                from_table += 1;
            }
            _ => panic!("status of {l}"),
        }
    }
    assert!(seqs.windows(2).all(|s| s[0] < s[1]), "sequence numbers {seqs:?}");
    assert!(from_table > 0, "no setpoint from the table: {seen:?}");
}
