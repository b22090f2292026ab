//! `hvac-setpoint curve` output read back with the daemon's own
//! `[fallback]` type.

use super::*;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FallbackOnly {
    fallback: FallbackConfig,
}

#[test]
fn curve_output_round_trips_as_the_daemons_fallback() {
    let dir = scratch("curve");
    let csv = dir.join("curve.csv");
    let out = bin()
        .args(["curve", "--window", "B", "--out"])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t_amb_c,heating_setpoint_c,cooling_setpoint_c"));
    let rows: Vec<[f64; 3]> = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    assert!(rows.len() >= 10, "{text}");
    let snippet = std::fs::read_to_string(dir.join("curve.toml")).unwrap();
    let parsed: FallbackOnly = toml::from_str(&snippet).unwrap();
    assert_eq!(parsed.fallback.curve, rows);
    // Spliced into the shipped daemon config in place of its [fallback],
    // it passes the daemon's own validation.
    let daemon = std::fs::read_to_string(root().join("config/daemon.toml")).unwrap();
    let shipped = DaemonConfig::from_toml_str(&daemon, Path::new("config/daemon.toml")).unwrap();
    assert_eq!(parsed.fallback.grace_s, shipped.fallback.grace_s);
    assert_eq!(parsed.fallback.unknown_ambient, shipped.fallback.unknown_ambient);
    let start = daemon.find("[fallback]").unwrap();
    let end = start + daemon[start..].find("\n[inputs").unwrap();
    let spliced = format!("{}{}\n{}", &daemon[..start], snippet, &daemon[end..]);
    let cfg = DaemonConfig::from_toml_str(&spliced, Path::new("spliced/daemon.toml")).unwrap();
    assert_eq!(cfg.fallback.curve, rows);
    // The daemon's interpolation and the study's curve agree everywhere.
    let ours = SetpointCurve { rows: rows.clone() };
    for i in 0..=400 {
        let t = -30.0 + 0.17 * i as f64;
        let (h, c) = ours.setpoints_c(t);
        let (dh, dc) = cfg.fallback.setpoints(Some(t));
        assert!((h - dh).abs() < 1e-12 && (c - dc).abs() < 1e-12, "{t}");
    }
    // The CLI's curve is the study's (same year, window, breakpoints).
    assert_eq!(ours, savings(full()).curve.curve());
    // A window the table does not have is an error naming the choices.
    let out = bin()
        .args(["curve", "--window", "Z", "--out"])
        .arg(dir.join("z.csv"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("operator"), "{err}");
}

#[test]
fn the_daemon_fallback_baseline_is_the_daemons_curve() {
    let daemon = DaemonConfig::from_toml_str(
        &std::fs::read_to_string(root().join("config/daemon.toml")).unwrap(),
        Path::new("config/daemon.toml"),
    )
    .unwrap();
    let cfg = BaselinesConfig::load(root().join("config/baselines.toml")).unwrap();
    let b = cfg.baselines.iter().find(|b| b.name == "daemon fallback").unwrap();
    assert_eq!(b.curve.rows, daemon.fallback.curve);
    for t in [-40.0, -20.0, -3.3, 0.0, 7.5, 22.0, 35.0, 50.0] {
        assert_eq!(b.curve.setpoints_c(t), daemon.fallback.setpoints(Some(t)));
    }
}
