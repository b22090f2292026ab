//! `serve` started in-process, as a library user (or a test) would: the
//! daemon runs on the test's own tokio runtime and stops when the shutdown
//! future it was given resolves, after its final "stopped" message.

mod common;

use hvac_setpoint::wire::Template;
use std::time::Duration;

use common::{TempDir, edit, free_port, shipped_config, zenoh_inputs};
use hvac_setpoint::daemon::server;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn serve_runs_in_process_and_stops_on_its_shutdown_future() {
    let dir = TempDir::new("inprocess");
    let port = free_port();
    let mut edits = zenoh_inputs();
    edits.push(edit("output.period_ms", 200));
    let config = dir.0.join("daemon.toml");
    std::fs::write(&config, shipped_config("inproc-bus", port, &edits)).unwrap();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let daemon = tokio::spawn(server::run(config, async {
        let _ = stop_rx.await;
    }));

    let session = loop {
        match zenoh::open(common::client_config(port)).await {
            Ok(s) => break s,
            Err(_) => tokio::time::sleep(Duration::from_millis(100)).await,
        }
    };
    let sub = session
        .declare_subscriber(Template::SETPOINT.key("inproc-bus"))
        .await
        .unwrap();
    // Inputs until a setpoint from them arrives.
    let ok = tokio::time::timeout(common::SLOW, async {
        loop {
            for (k, v) in [("ambient", "-2"), ("ghi", "0"), ("passengers", "20"), ("doors", "1")] {
                session.put(format!("bus/inproc-bus/in/{k}"), v).await.unwrap();
            }
            if let Ok(Ok(sample)) = tokio::time::timeout(Duration::from_millis(300), sub.recv_async()).await {
                let v: serde_json::Value = serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
                if v["status"] == "ok" {
                    break v;
                }
            }
        }
    })
    .await
    .expect("an ok setpoint from the in-process daemon");
    assert_eq!(ok["inputs"]["t_amb_c"]["value"], -2.0);
    // The baseline of daemon.toml, priced in the same conditions.
    assert_eq!(ok["baseline"], "fixed 22 °C");
    assert!(
        ok["p_baseline_w"].as_f64().unwrap() > ok["p_tot_w"].as_f64().unwrap(),
        "{ok}"
    );
    // And the energy since start on the status queryable, once a few
    // messages went out.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let replies = session.get(Template::STATUS.key("inproc-bus")).await.unwrap();
    let reply = replies.recv_async().await.unwrap();
    let st: serde_json::Value = serde_json::from_slice(&reply.result().unwrap().payload().to_bytes()).unwrap();
    let e = &st["energy"];
    assert!(e["covered_s"].as_f64().unwrap() > 0.5, "{e}");
    assert!(
        e["e_baseline_wh"].as_f64().unwrap() > e["e_optimal_wh"].as_f64().unwrap(),
        "{e}"
    );
    assert!(e["e_optimal_wh"].as_f64().unwrap() > 0.0, "{e}");

    // Shutdown: the future resolves, the daemon says "stopped" and returns.
    stop_tx.send(()).unwrap();
    let stopped = tokio::time::timeout(Duration::from_secs(5), async {
        loop {
            let sample = sub.recv_async().await.unwrap();
            let v: serde_json::Value = serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
            if v["status"] == "stopped" {
                break v;
            }
        }
    })
    .await
    .expect("a stopped message");
    assert!(stopped["reasons"].to_string().contains("daemon stopping"));
    let result = tokio::time::timeout(Duration::from_secs(5), daemon)
        .await
        .expect("serve returns within 5 s of its shutdown future")
        .unwrap();
    assert!(result.is_ok(), "{result:?}");
    session.close().await.unwrap();
}
