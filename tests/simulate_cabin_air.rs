//! `hvac-setpoint simulate` with the cabin air's water balance and fresh
//! air: service days of the bundled weather year with a fixed rate per
//! passenger against demand control, the summary's and the time series'
//! cabin-air fields.

use std::path::PathBuf;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The bundled bus file with the water balance and `fresh_air`.
fn bus_file(fresh_air: &str) -> PathBuf {
    let text = std::fs::read_to_string(format!("{ROOT}/config/bus.toml")).unwrap();
    let text = text
        .replace("humidity = \"fixed\"", "humidity = \"balance\"")
        .replace("fresh_air = \"none\"", &format!("fresh_air = \"{fresh_air}\""));
    let dir = std::env::temp_dir().join(format!("hvac-simulate-cabin-air-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("bus-{fresh_air}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

fn day(fresh_air: &str, date: &str, out: Option<&std::path::Path>) -> serde_json::Value {
    let bus = bus_file(fresh_air);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"));
    cmd.current_dir(ROOT).args(["simulate", "--bus"]).arg(&bus).args([
        "--date",
        date,
        "--policy",
        "baseline:UIC 553 sliding",
        "--json",
    ]);
    if let Some(out) = out {
        cmd.arg("--out").arg(out);
    }
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn f(v: &serde_json::Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("{k}: {v}"))
}

#[test]
fn demand_control_holds_the_co2_and_saves_energy_in_winter() {
    let limit = 1500.0;
    for date in ["2023-01-16", "2023-07-20"] {
        let fixed = day("fixed", date, None);
        let demand = day("demand", date, None);
        eprintln!(
            "{date}: fixed {:.2} kWh, CO2 ≤ {:.0} ppm, RH {:.0} … {:.0} %, {:.0} m³; demand {:.2} kWh, CO2 ≤ {:.0} ppm, RH {:.0} … {:.0} %, {:.0} m³",
            f(&fixed, "energy_kwh"),
            f(&fixed, "co2_max_ppm"),
            f(&fixed, "rh_cab_min_pct"),
            f(&fixed, "rh_cab_max_pct"),
            f(&fixed, "fresh_air_m3"),
            f(&demand, "energy_kwh"),
            f(&demand, "co2_max_ppm"),
            f(&demand, "rh_cab_min_pct"),
            f(&demand, "rh_cab_max_pct"),
            f(&demand, "fresh_air_m3"),
        );
        // The damper's setpoint is 200 ppm below the limit; a boarding's
        // overshoot stays within 50 ppm of the limit.
        assert!(f(&demand, "co2_max_ppm") <= limit + 50.0, "{date}: {demand}");
        assert!(f(&demand, "fresh_air_m3") < f(&fixed, "fresh_air_m3"), "{date}");
        if date.contains("-01-") {
            assert!(
                f(&fixed, "energy_kwh") > 1.05 * f(&demand, "energy_kwh"),
                "{date}: fixed {} vs demand {} kWh",
                f(&fixed, "energy_kwh"),
                f(&demand, "energy_kwh")
            );
        }
        for v in [&fixed, &demand] {
            let (lo, hi) = (f(v, "rh_cab_min_pct"), f(v, "rh_cab_max_pct"));
            assert!(0.0 < lo && lo <= hi && hi <= 100.0, "{lo} … {hi}");
            assert!(f(v, "latent_kwh") >= 0.0);
        }
    }
}

#[test]
fn the_time_series_carries_the_cabin_air() {
    let dir = std::env::temp_dir().join(format!("hvac-simulate-cabin-air-ts-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("run.csv");
    let v = day("demand", "2023-01-16", Some(&out));
    let text = std::fs::read_to_string(&out).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for col in ["rh_cab_pct", "co2_ppm", "fresh_air_m3_h", "q_latent_w"] {
        assert!(header.contains(&col), "{col} missing from {header:?}");
    }
    let last = &v["final"];
    for k in ["rh_cab_pct", "co2_ppm", "fresh_air_m3_h", "q_latent_w"] {
        assert!(last[k].is_number(), "{k}: {last}");
    }
}
