//! Subscribe to the setpoints a bus daemon (`hvac-setpoint serve`)
//! publishes over Zenoh and print one line per message: the vehicle, the
//! sequence number, the status, the mode, the heating and cooling
//! setpoints and the expected power and PMV.
//!
//! Each daemon publishes on `bus/{vehicle}/hvac/setpoint` one JSON object
//! of schema `hvac-setpoint/setpoint/1` (fields named as in `hvac-setpoint
//! solve --json`). It reads them through the library's wire contract
//! (`hvac_setpoint::wire`), as `hvac-setpoint fleet record` does: the key
//! template, and a view that keeps the fields it needs and ignores the
//! rest, so that a field added to the schema does not break it, while a
//! message of another schema family or major version is skipped.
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

use hvac_setpoint::wire::Template;
use hvac_setpoint::wire::views::{StoredView, View};
use zenoh::Wait;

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

    let key = Template::SETPOINT.key(&vehicle);
    let subscriber = session.declare_subscriber(&key).wait()?;
    eprintln!("listening on {key} via {connect}");
    let mut printed = 0;
    while count.is_none_or(|n| printed < n) {
        let sample = subscriber.recv()?;
        let payload = sample.payload().to_bytes();
        // The wire contract's reader: the schema checked first, unknown
        // fields ignored.
        let m = match StoredView::parse(&payload) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("{}: skipped, {e}", sample.key_expr());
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
