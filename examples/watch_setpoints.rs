//! Subscribe to the setpoints a bus daemon (`hvac-setpoint serve`)
//! publishes over Zenoh and print one line per message: the vehicle, the
//! sequence number, the status, the mode, the heating and cooling
//! setpoints and the expected power and PMV.
//!
//! Each daemon publishes on `bus/{vehicle}/hvac/setpoint` one JSON object
//! of schema `hvac-setpoint/setpoint/1` (fields named as in `hvac-setpoint
//! solve --json`). This reader keeps only the fields it prints and ignores
//! the rest, so that a field added to the schema does not break it; it
//! skips messages of another schema family or major version, as
//! `hvac-setpoint fleet watch` does.
//!
//! The session is a Zenoh client that connects to the one endpoint given
//! (default `tcp/127.0.0.1:7447`: a daemon or a `hvac-setpoint fleet
//! router` on this machine), listens on nothing and does no multicast
//! scouting, so it talks to no other host than the one named.
//!
//! ```text
//! cargo run --release --example watch_setpoints
//! cargo run --release --example watch_setpoints -- --connect tcp/192.0.2.10:7447 --vehicle bus-4201
//! ```
//!
//! Options: `--connect ENDPOINT`, `--vehicle ID` (default: every bus),
//! `--count N` (stop after N messages; default: run until interrupted).

use serde::Deserialize;
use zenoh::Wait;

/// The schema family, and the major version of it this reader understands.
const SCHEMA_FAMILY: &str = "hvac-setpoint/setpoint/";
const SCHEMA_MAJOR: u32 = 1;

/// Every message names its schema.
#[derive(Debug, Deserialize)]
struct Schema {
    schema: String,
}

/// The part of a setpoint message printed here.
#[derive(Debug, Deserialize)]
struct Setpoint {
    vehicle: String,
    seq: u64,
    status: String,
    heating_setpoint_c: f64,
    cooling_setpoint_c: f64,
    /// `null` while the daemon runs its fallback curve.
    mode: Option<String>,
    p_tot_w: Option<f64>,
    pmv: Option<f64>,
}

fn main() -> zenoh::Result<()> {
    let (mut connect, mut vehicle, mut count) = ("tcp/127.0.0.1:7447".to_owned(), "*".to_owned(), None);
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().ok_or_else(|| format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--connect" => connect = value,
            "--vehicle" => vehicle = value,
            "--count" => count = Some(value.parse::<u64>()?),
            _ => return Err(format!("unknown option {flag}").into()),
        }
    }

    let mut config = zenoh::Config::default();
    config.insert_json5("mode", r#""client""#)?;
    config.insert_json5("connect/endpoints", &serde_json::to_string(&[&connect])?)?;
    config.insert_json5("listen/endpoints", "[]")?;
    config.insert_json5("scouting/multicast/enabled", "false")?;
    let session = zenoh::open(config).wait()?;

    let key = format!("bus/{vehicle}/hvac/setpoint");
    let subscriber = session.declare_subscriber(&key).wait()?;
    eprintln!("listening on {key} via {connect}");
    let mut printed = 0;
    while count.is_none_or(|n| printed < n) {
        let sample = subscriber.recv()?;
        let payload = sample.payload().to_bytes();
        // The schema first: another major version may not have these fields.
        let schema = serde_json::from_slice::<Schema>(&payload).map_or_else(|_| "none".to_owned(), |h| h.schema);
        let major = schema.strip_prefix(SCHEMA_FAMILY).and_then(|v| v.parse::<u32>().ok());
        if major != Some(SCHEMA_MAJOR) {
            eprintln!(
                "{}: skipped, schema {schema} is not {SCHEMA_FAMILY}{SCHEMA_MAJOR}",
                sample.key_expr()
            );
            continue;
        }
        let m: Setpoint = match serde_json::from_slice(&payload) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("{}: skipped, not a setpoint message ({e})", sample.key_expr());
                continue;
            }
        };
        println!(
            "{} seq {} {}: {}, heat below {:.2} °C, cool above {:.2} °C, P_tot {} W, PMV {}",
            m.vehicle,
            m.seq,
            m.status,
            m.mode.as_deref().unwrap_or("fallback curve"),
            m.heating_setpoint_c,
            m.cooling_setpoint_c,
            m.p_tot_w.map_or("-".to_owned(), |v| format!("{v:.0}")),
            m.pmv.map_or("-".to_owned(), |v| format!("{v:+.2}")),
        );
        printed += 1;
    }
    session.close().wait()?;
    Ok(())
}
