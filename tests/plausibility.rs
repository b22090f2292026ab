//! Implausible, stuck and disagreeing sensors, black-box: `hvac-setpoint
//! replay --json` over candump logs as real buses record them (a chassis
//! controller's AMB with the cab-interior field unfilled, raw 0x0000 =
//! −273 °C, every second; one ambient from three nodes, one of them "not
//! available"; an ambient that never moves), and the status queryable of
//! a daemon started in-process listing each signal's health.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use common::{Edit, ROOT, TempDir, bin, edit, free_port, shipped_config, zenoh_inputs};
use hvac_setpoint::wire::Template;

const T0: u64 = 1_700_000_000;

/// SPN 170/171 raw (0.03125 °C/bit, offset −273 °C), little-endian hex.
fn temp_hex(t_c: Option<f64>) -> String {
    let raw = t_c.map_or(0xFFFF, |t| ((t + 273.0) / 0.03125).round() as u16);
    format!("{:02X}{:02X}", raw & 0xFF, raw >> 8)
}

/// An AMB frame (PGN 65269) from `sa` at `t_s`: the cab-interior field as
/// raw hex (`"0000"`: unfilled), the ambient (None: not available).
fn amb(t_s: f64, sa: u8, cab_hex: &str, ambient_c: Option<f64>) -> String {
    format!(
        "({t_s:.6}) vcan0 18FEF5{sa:02X}#FF{cab_hex}{}FFFFFF\n",
        temp_hex(ambient_c)
    )
}

/// A config for the test: the shipped one with `edits`, in `dir`.
fn config(dir: &TempDir, edits: &[Edit]) -> PathBuf {
    let path = dir.0.join("daemon.toml");
    std::fs::write(&path, shipped_config("plaus-bus", free_port(), edits)).unwrap();
    path
}

/// The published messages of a replay (JSON, one per setpoint).
fn replay(log: &str, config: &Path) -> Vec<serde_json::Value> {
    let dir = config.parent().unwrap();
    let path = dir.join("bus.log");
    std::fs::write(&path, log).unwrap();
    let out = Command::new(bin())
        .current_dir(ROOT)
        .arg("replay")
        .arg(&path)
        .arg("--config")
        .arg(config)
        .arg("--json")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let msgs: Vec<serde_json::Value> = stdout.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert!(msgs.len() > 5, "{stdout}");
    msgs
}

fn reasons(m: &serde_json::Value) -> String {
    m["reasons"].to_string()
}

#[test]
fn an_unfilled_cab_interior_field_is_rejected_and_reported_not_used() {
    let dir = TempDir::new("plaus-cab");
    let cfg = config(&dir, &[]);
    let log: String = (0..30).map(|i| amb((T0 + i) as f64, 0x17, "0000", Some(5.0))).collect();
    let msgs = replay(&log, &cfg);
    // (The last message is the final one, at the end of the log.)
    for m in &msgs[..msgs.len() - 1] {
        assert!(m["t_cab_measured_c"].is_null(), "−273 °C used: {m}");
        assert!(
            reasons(m).contains("feedback.cabin_temperature: implausible sample -273 outside the plausible band"),
            "{m}"
        );
        assert_ne!(m["status"], "ok", "{m}");
        assert_eq!(
            m["inputs"]["t_amb_c"]["value"], 5.0,
            "the ambient of the same frame is used"
        );
    }
    // The same frames with the field filled (21 °C): measured, no reason.
    let log: String = (0..30)
        .map(|i| amb((T0 + i) as f64, 0x17, &temp_hex(Some(21.0)), Some(5.0)))
        .collect();
    let msgs = replay(&log, &cfg);
    let m = &msgs[msgs.len() / 2];
    assert_eq!(m["t_cab_measured_c"], 21.0, "{m}");
    assert!(!reasons(m).contains("implausible"), "{m}");
}

#[test]
fn one_ambient_from_three_nodes_takes_the_first_valid_or_the_preferred() {
    // Every second: 0x21 says "not available", 0x31 sends 20 °C, 0x17 5 °C.
    let mut log = String::new();
    for i in 0..40 {
        let t = (T0 + i) as f64;
        log += &amb(t, 0x21, "FFFF", None);
        log += &amb(t, 0x31, "FFFF", Some(20.0));
        log += &amb(t, 0x17, "FFFF", Some(5.0));
    }
    let dir = TempDir::new("plaus-src");
    let msgs = replay(&log, &config(&dir, &[]));
    // (The first message goes out on the first frame, 0x21's, before any
    // ambient arrived.)
    assert!(msgs[0]["inputs"]["t_amb_c"]["value"].is_null());
    for m in &msgs[1..] {
        // 0x31's, untouched by 0x17's: no step between two sensors.
        assert_eq!(m["inputs"]["t_amb_c"]["value"], 20.0, "{m}");
        assert!(!reasons(m).contains("implausible"), "{m}");
    }
    let dir = TempDir::new("plaus-pref");
    let msgs = replay(
        &log,
        &config(&dir, &[edit("+inputs.ambient.preferred_source_address", 0x17)]),
    );
    for m in &msgs[1..] {
        assert_eq!(m["inputs"]["t_amb_c"]["value"], 5.0, "{m}");
    }
    // Preferring the node that sends "not available": no ambient at all.
    let dir = TempDir::new("plaus-na");
    let msgs = replay(
        &log,
        &config(&dir, &[edit("+inputs.ambient.preferred_source_address", 0x21)]),
    );
    assert!(msgs.iter().all(|m| m["inputs"]["t_amb_c"]["value"].is_null()));
}

#[test]
fn an_ambient_unchanged_for_longer_than_stuck_after_s_is_flagged_but_used() {
    let log: String = (0..180)
        .map(|i| amb((T0 + i) as f64, 0x17, "FFFF", Some(5.0)))
        .collect();
    let dir = TempDir::new("plaus-stuck");
    let msgs = replay(&log, &config(&dir, &[edit("inputs.ambient.stuck_after_s", 60.0)]));
    let flagged = |m: &serde_json::Value| reasons(m).contains("inputs.ambient: the value 5 unchanged for");
    let t = |m: &serde_json::Value| m["time_unix_s"].as_f64().unwrap() - T0 as f64;
    assert!(msgs.iter().filter(|m| t(m) < 60.0).all(|m| !flagged(m)));
    let late: Vec<_> = msgs.iter().filter(|m| t(m) > 62.0 && t(m) < 179.0).collect();
    assert!(!late.is_empty() && late.iter().all(|m| flagged(m)), "{late:?}");
    assert!(late.iter().all(|m| m["inputs"]["t_amb_c"]["value"] == 5.0));
    // Shipped (2 h): three minutes of a steady ambient are normal.
    let dir = TempDir::new("plaus-steady");
    let msgs = replay(&log, &config(&dir, &[]));
    assert!(msgs.iter().all(|m| !flagged(m)));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_status_lists_each_signals_health() {
    let dir = TempDir::new("plaus-status");
    let port = free_port();
    let mut edits = zenoh_inputs();
    edits.extend([
        edit("output.period_ms", 200),
        edit("feedback.cabin_temperature.source", "zenoh"),
        edit("+feedback.cabin_temperature.key", "bus/{vehicle}/in/cab"),
        edit("-feedback.cabin_temperature.message", ""),
        edit("-feedback.cabin_temperature.signal", ""),
    ]);
    let config = dir.0.join("daemon.toml");
    std::fs::write(&config, shipped_config("plaus-st", port, &edits)).unwrap();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let daemon = tokio::spawn(hvac_setpoint::daemon::server::run(config, async {
        let _ = stop_rx.await;
    }));
    let session = loop {
        match zenoh::open(common::client_config(port)).await {
            Ok(s) => break s,
            Err(_) => tokio::time::sleep(Duration::from_millis(100)).await,
        }
    };
    let status = tokio::time::timeout(common::SLOW, async {
        loop {
            for (k, v) in [
                ("ambient", "-2"),
                ("ghi", "0"),
                ("passengers", "20"),
                ("doors", "1"),
                ("cab", "-273"),
            ] {
                session.put(format!("bus/plaus-st/in/{k}"), v).await.unwrap();
            }
            tokio::time::sleep(Duration::from_millis(300)).await;
            let replies = session.get(Template::STATUS.key("plaus-st")).await.unwrap();
            if let Ok(reply) = replies.recv_async().await
                && let Ok(sample) = reply.result()
            {
                let st: serde_json::Value = serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
                let cab = st["signals"]
                    .as_array()
                    .and_then(|a| a.iter().find(|s| s["signal"] == "feedback.cabin_temperature"))
                    .cloned();
                if cab
                    .as_ref()
                    .is_some_and(|c| c["rejected_implausible"].as_u64() >= Some(2))
                {
                    break st;
                }
            }
        }
    })
    .await
    .expect("the status reports the cabin's rejected samples");
    let signals = status["signals"].as_array().unwrap();
    let names: Vec<_> = signals.iter().map(|s| s["signal"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "inputs.ambient",
            "inputs.irradiance",
            "inputs.passengers",
            "inputs.doors",
            "feedback.cabin_temperature",
            "feedback.cabin_humidity",
            "feedback.cabin_co2",
            "feedback.ambient_humidity"
        ]
    );
    let cab = &signals[4];
    assert_eq!(cab["last_implausible"], -273.0, "{cab}");
    assert_eq!(cab["plausible"], serde_json::json!([-40.0, 70.0]));
    assert!(
        status["counters"]["samples_implausible"].as_u64().unwrap() >= 2,
        "{status}"
    );
    assert!(
        reasons(&status["latest"]).contains("feedback.cabin_temperature: implausible"),
        "{status}"
    );
    // Zenoh inputs have no source address.
    assert_eq!(signals[0]["sources_seen"], serde_json::json!([]));
    assert_eq!(signals[0]["stuck_after_s"], 7200.0);
    stop_tx.send(()).unwrap();
    let result = tokio::time::timeout(Duration::from_secs(5), daemon)
        .await
        .expect("serve returns");
    assert!(result.unwrap().is_ok());
    session.close().await.unwrap();
}
