//! The setpoint table: the shipped file is what the current code builds,
//! bad files and bad grid configs are refused with clear errors, and the
//! GHI decomposition's altitudes are what the weather year says.

use std::path::Path;

use chrono::{NaiveDateTime, TimeZone, Utc};
use hvac_setpoint::table::file::{self, FORMAT_VERSION};
use hvac_setpoint::table::grid::GridConfig;
use hvac_setpoint::table::{Table, build};
use hvac_setpoint::testing::Edit;

const GRID: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/config/grid.toml");
const DEFAULT_TABLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table");

fn default_bytes() -> Vec<u8> {
    std::fs::read(DEFAULT_TABLE).expect("lookup/default.table is committed; build it with `hvac-setpoint table build`")
}

#[test]
fn default_table_is_what_the_current_code_builds() {
    let loaded = GridConfig::load(GRID).unwrap();
    let built = file::encode(&build::build(&loaded, false).unwrap());
    let shipped = default_bytes();
    assert!(
        built == shipped,
        "lookup/default.table is stale: rebuild it with `cargo run --release -- table build --grid config/grid.toml --out lookup/default.table`"
    );
    let t = Table::from_bytes(&shipped).unwrap();
    t.check_matches(&loaded, "lookup/default.table").unwrap();
    assert!(shipped.len() <= 20_000_000, "{} bytes", shipped.len());
}

#[test]
fn damaged_files_are_refused() {
    let good = default_bytes();
    assert!(Table::from_bytes(&good).is_ok());

    let truncated = &good[..good.len() - 1000];
    let e = Table::from_bytes(truncated).unwrap_err().to_string();
    assert!(e.contains("truncated"), "{e}");

    let mut flipped = good.clone();
    let i = flipped.len() / 2;
    flipped[i] ^= 0x10;
    let e = Table::from_bytes(&flipped).unwrap_err().to_string();
    assert!(e.contains("checksum"), "{e}");

    let mut version = good.clone();
    version[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    let e = Table::from_bytes(&version).unwrap_err().to_string();
    assert!(e.contains("version") && e.contains("rebuild"), "{e}");

    let e = Table::from_bytes(b"PK\x03\x04 not a table at all")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a setpoint table"), "{e}");
    assert!(Table::from_bytes(&[]).is_err());

    // A body that decodes but whose shape is wrong: re-encode with data cut.
    let (mut body, _) = file::decode(&good).unwrap();
    body.data.truncate(body.data.len() - 18);
    let e = Table::from_bytes(&file::encode(&body)).unwrap_err().to_string();
    assert!(e.contains("inconsistent"), "{e}");

    let e = Table::load("/nonexistent/x.table").unwrap_err().to_string();
    assert!(e.contains("/nonexistent/x.table"), "{e}");
}

#[test]
fn a_table_that_does_not_match_the_grid_config_is_refused() {
    let t = Table::from_bytes(&default_bytes()).unwrap();
    let dir = tempdir();
    let text = std::fs::read_to_string(GRID)
        .unwrap()
        .edit("-22.5, -20.0", "-22.0, -20.0");
    let path = dir.join("grid.toml");
    std::fs::write(&path, text).unwrap();
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/config/bus.toml"),
        dir.join("bus.toml"),
    )
    .unwrap();
    let other = GridConfig::load(&path).unwrap();
    let e = t.check_matches(&other, "default.table").unwrap_err().to_string();
    assert!(e.contains("t_amb_c") && e.contains("breakpoints"), "{e}");
}

fn tempdir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!(
        "hvac-table-test-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn grid_error(edit: impl Fn(String) -> String) -> String {
    let text = edit(std::fs::read_to_string(GRID).unwrap());
    GridConfig::from_toml_str(&text, Path::new("test/grid.toml"))
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_grid_configs_are_refused_with_the_key_named() {
    let e = grid_error(|t| t.edit("[0.0, 5.0, 10.0, 20.0", "[0.0, 10.0, 5.0, 20.0"));
    assert!(
        e.contains("passengers") && e.contains("strictly increasing") && e.contains("test/grid.toml"),
        "{e}"
    );
    let e = grid_error(|t| t.edit("[0.0, 0.03, 0.07, 0.12, 0.2, 0.3, 0.45, 0.65, 1.0]", "[]"));
    assert!(e.contains("door_open_frac") && e.contains("empty"), "{e}");
    let e = grid_error(|t| t.edit("heating = \"hp\"", "heating = \"hp\"\nresolution = 3"));
    assert!(e.contains("resolution"), "{e}");
    let e = grid_error(|t| t.edit("name = \"passengers\"", "name = \"passenger_count\""));
    assert!(e.contains("passenger_count"), "{e}");
    let e = grid_error(|t| t.edit("name = \"passengers\"", "name = \"t_amb_c\""));
    assert!(e.contains("twice"), "{e}");
    let e = grid_error(|t| t.edit("pmv_min = -0.2", "pmv_min = 0.9"));
    assert!(e.contains("\"A\""), "{e}");
    let e = grid_error(|t| t.edit("zeta_sh = 0.425", ""));
    assert!(e.contains("zeta_sh"), "{e}");
}

/// The `[ghi] sun_altitude_by_ghi` table of config/grid.toml is the median
/// sun altitude (NREL SPA, mid-hour) of the weather year's daylight hours
/// in GHI bins around each entry, within 3°.
#[test]
fn ghi_altitudes_are_the_weather_years_medians() {
    let loaded = GridConfig::load(GRID).unwrap();
    let table = &loaded.grid.ghi.sun_altitude_by_ghi;
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/weather/pvgis_tmy_45.000N_8.000E_2005_2016.csv"
    ))
    .unwrap();
    let mut hours: Vec<(f64, f64)> = Vec::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 6 || f[0].len() != 13 || f[0].as_bytes()[8] != b':' {
            continue;
        }
        let Ok(t) = NaiveDateTime::parse_from_str(f[0], "%Y%m%d:%H%M") else {
            continue;
        };
        let ghi: f64 = f[3].parse().unwrap();
        if ghi <= 0.0 {
            continue;
        }
        let mid = Utc.from_utc_datetime(&t) + chrono::Duration::minutes(30);
        let alt = hvac_setpoint::physics::solar::sun_position(&mid, 45.0, 8.0)
            .unwrap()
            .altitude_deg;
        hours.push((ghi, alt));
    }
    assert!(hours.len() > 4000, "{}", hours.len());
    // Bin edges half-way between the table's GHI values.
    for (i, p) in table.iter().enumerate().skip(1) {
        let lo = (table[i - 1][0] + p[0]) / 2.0;
        let hi = table.get(i + 1).map_or(f64::INFINITY, |n| (p[0] + n[0]) / 2.0);
        let mut alts: Vec<f64> = hours.iter().filter(|h| h.0 > lo && h.0 <= hi).map(|h| h.1).collect();
        alts.sort_by(f64::total_cmp);
        let median = alts[alts.len() / 2];
        eprintln!(
            "GHI {:6.0} W/m²: table {:5.1}°, weather median {median:5.1}° ({} h)",
            p[0],
            p[1],
            alts.len()
        );
        assert!(
            (median - p[1]).abs() <= 3.0,
            "GHI {}: table {} vs median {median}",
            p[0],
            p[1]
        );
    }
}

/// One default comfort window (issue 15): without a window, `solve` and
/// `table query` answer for EN ISO 7730 category B (PMV ±0.5), the
/// window the shipped daemon config serves, and `table query` finds it by
/// its limits, not as the table's first window (A, ±0.2, in the bundled
/// grid: the two used to differ by about 2 K of setpoint without a word).
#[test]
fn solve_table_query_and_the_daemon_default_to_the_same_window() {
    let bin = env!("CARGO_BIN_EXE_hvac-setpoint");
    let json = |args: &[&str]| -> serde_json::Value {
        let o = std::process::Command::new(bin).args(args).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let t = Table::from_bytes(&default_bytes()).unwrap();
    let i = t.default_window_index().unwrap();
    let w = &t.header.windows[i];
    assert_eq!((w.name.as_str(), w.pmv_min, w.pmv_max), ("B", -0.5, 0.5));
    assert_ne!(i, 0, "the bundled grid lists window A first, so this tests the choice");

    let query = [
        "table",
        "query",
        "--table",
        DEFAULT_TABLE,
        "--ambient",
        "0",
        "--ghi",
        "0",
        "--json",
    ];
    let q = json(&query);
    assert_eq!(q["window"], "B", "{q}");
    let qb = json(&[&query[..], &["--window", "B"]].concat());
    assert_eq!(q, qb);

    let s = json(&["solve", "--ambient", "0", "--ghi", "0", "--json"]);
    assert_eq!(
        (s["window"]["min"].as_f64(), s["window"]["max"].as_f64()),
        (Some(-0.5), Some(0.5)),
        "{s}"
    );

    let daemon =
        hvac_setpoint::daemon::config::DaemonConfig::load(concat!(env!("CARGO_MANIFEST_DIR"), "/config/daemon.toml"))
            .unwrap();
    assert_eq!(daemon.window, w.name);

    // A table without such a window says so and lists what it has.
    let mut other = t.clone();
    other.header.windows[i].pmv_min = -0.4;
    let e = other.default_window_index().unwrap_err().to_string();
    assert!(e.contains("--window NAME") && e.contains("A, B"), "{e}");
}
