//! The command-line front, run as a user would: the real binary, its JSON
//! and its error messages.

use std::io::Write;
use std::process::{Command, Stdio};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn run_with_stdin(args: &[&str], stdin: &str) -> (bool, String, String) {
    let mut child = bin()
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(stdin.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.success(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn solve_json(args: &[&str]) -> serde_json::Value {
    let out = bin().arg("solve").args(args).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn solve_json_has_the_documented_fields() {
    let v = solve_json(&["--ambient", "-10", "--passengers", "40", "--door", "0.15"]);
    for key in [
        "t_cab_c",
        "t_rh_c",
        "t_si_c",
        "t_so_c",
        "t_mr_c",
        "q_hvac_w",
        "p_hvac_w",
        "p_rh_w",
        "p_tot_w",
        "pmv",
        "ppd",
        "mode",
        "rh_on",
        "sun_altitude_deg",
        "residuals_w",
        "flows",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert_eq!(v["mode"], "heating");
    assert_eq!(v["residuals_w"].as_array().unwrap().len(), 4);
    assert!((v["pmv"].as_f64().unwrap() + 0.5).abs() < 1e-6);
}

#[test]
fn both_methods_agree_through_the_cli() {
    let args = [
        "--ambient",
        "31",
        "--dni",
        "650",
        "--dhi",
        "120",
        "--sun-altitude",
        "50",
        "--pmv-max",
        "0.8",
    ];
    let r = solve_json(&args);
    let mut o_args = args.to_vec();
    o_args.extend(["--method", "optimize"]);
    let o = solve_json(&o_args);
    assert_eq!(r["mode"], "cooling");
    let (pr, po) = (r["p_tot_w"].as_f64().unwrap(), o["p_tot_w"].as_f64().unwrap());
    assert!((pr - po).abs() <= (1e-3 * pr).max(1.0), "{pr} vs {po}");
}

#[test]
fn time_and_place_give_the_sun_altitude() {
    // Summer noon in Zürich: the sun stands about 66° high.
    let v = solve_json(&[
        "--ambient",
        "25",
        "--time",
        "2024-06-21T11:30:00Z",
        "--lat",
        "47.37",
        "--lon",
        "8.54",
        "--dni",
        "800",
        "--dhi",
        "100",
    ]);
    let alt = v["sun_altitude_deg"].as_f64().unwrap();
    assert!((alt - 66.0).abs() < 1.0, "{alt}");
}

#[test]
fn bad_inputs_name_what_is_wrong() {
    let out = bin().args(["solve", "--door", "1.7"]).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("door_open_frac"), "{err}");
    let out = bin()
        .args(["solve", "--bus", "/nonexistent/bus.toml"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("/nonexistent/bus.toml"), "{err}");
    let out = bin().args(["solve", "--dni", "500"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("--sun-altitude"), "{err}");
}

/// `curve` and `study` share their place flags and refuse the same
/// impossible places, naming the flag, before reading a file. `curve`
/// used to refuse --lat 200 only at the first weather row ("weather row
/// …: latitude 200° is outside −90…90°"), and took --utc-offset 15
/// without a word: it wrote a curve for it and exited 0.
#[test]
fn an_impossible_place_is_refused_by_curve_and_study() {
    let dir = std::env::temp_dir().join(format!("hvac-cli-place-{}", std::process::id()));
    for (flag, value) in [("--lat", "200"), ("--lon", "-181"), ("--utc-offset", "15")] {
        for cmd in [
            &["curve", "--window", "B", "--out"][..],
            &["study", "--no-progress", "--out"][..],
        ] {
            let out = bin().args(cmd).arg(&dir).args([flag, value]).output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(
                out.status.code() == Some(2) && err.contains(&format!("{flag} {value}")),
                "{} {flag} {value}: {err}",
                cmd[0]
            );
        }
    }
    assert!(!dir.exists(), "nothing written");
}

#[test]
fn pmv_batch_round_trip_and_line_numbers() {
    let (ok, out, _) = run_with_stdin(
        &["pmv"],
        "ta,tr,vel,rh,met,clo\n22,22,0.1,60,1.2,0.5\n27,27,0.1,60,1.2,0.5\n",
    );
    assert!(ok);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "pmv,ppd");
    let pmv: f64 = lines[1].split(',').next().unwrap().parse().unwrap();
    assert!((pmv + 0.75).abs() < 0.01, "{pmv}");
    assert_eq!(lines.len(), 3);

    let (ok, out, err) = run_with_stdin(&["pmv"], "22,22,0.1,60,1.2,0.5\n22,22,zero,60,1.2,0.5\n");
    assert!(!ok);
    assert!(err.contains("line 2"), "{err}");
    // The good row before the bad one was written.
    assert_eq!(out.lines().count(), 2, "{out}");
}

#[test]
fn replay_of_the_service_day_ends_with_a_summary_and_draws_the_day() {
    let dir = std::env::temp_dir().join(format!("hvac-cli-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("day.svg");
    let out = bin()
        .args(["replay", "data/service-day.log", "--plot"])
        .arg(&svg)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    // A person reads it in ten seconds: a handful of lines, not the timeline.
    assert!(text.lines().count() <= 10, "{text}");
    assert!(text.starts_with("summary: 0.70 h of setpoints"), "{text}");
    let energy = text.lines().find(|l| l.contains("energy")).unwrap();
    assert!(
        energy.contains("kWh with these setpoints") && energy.contains("with the baseline \"fixed 22 °C\""),
        "{energy}"
    );
    let pct: f64 = energy
        .split(": ")
        .last()
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(pct > 0.0 && pct < 100.0, "{energy}");
    for word in ["heating", "cooling", "heat below", "cool above", "inputs"] {
        assert!(text.contains(word), "{word}: {text}");
    }
    let picture = std::fs::read_to_string(&svg).unwrap();
    for label in [
        "ambient (°C)",
        "irradiance",
        "passengers",
        "door-open fraction",
        "setpoints (°C)",
        "electric power (W)",
        "baseline",
    ] {
        assert!(picture.contains(label), "the figure lacks {label}");
    }
    // The timeline is still there on request.
    let out = bin()
        .args(["replay", "data/service-day.log", "--timeline"])
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.lines().count() > 2000 && text.contains("summary:"),
        "{} lines",
        text.lines().count()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn man_pages_and_completions_come_from_the_clap_definitions() {
    let dir = std::env::temp_dir().join(format!("hvac-cli-man-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = bin().args(["generate", "man"]).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let serve = std::fs::read_to_string(dir.join("hvac-setpoint-serve.1")).unwrap();
    assert!(
        serve.contains(".TH") && serve.contains("SIGHUP"),
        "the serve page carries its long help"
    );
    let top = std::fs::read_to_string(dir.join("hvac-setpoint.1")).unwrap();
    for sub in ["solve", "serve", "replay", "table", "study", "curve"] {
        assert!(top.contains(sub), "the main page lists {sub}");
        assert!(dir.join(format!("hvac-setpoint-{sub}.1")).exists(), "page of {sub}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
    let out = bin().args(["generate", "completions", "bash"]).output().unwrap();
    let bash = String::from_utf8(out.stdout).unwrap();
    assert!(
        bash.contains("complete") && bash.contains("--ambient") && bash.contains("replay"),
        "{}",
        &bash[..200.min(bash.len())]
    );
    let out = bin().args(["generate", "man", "/no/such/dir"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no such folder"));
}
