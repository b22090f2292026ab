//! A setpoint table with the cabin air (`config/grid-cabin-air.toml`: the
//! bus's water and CO2 balances, demand-controlled fresh air, the ambient
//! humidity as an axis): at its grid points the query's fresh-air flow,
//! cabin RH and CO2 are the direct solve's; between them they follow it
//! (the errors printed with `--nocapture`); a table of the paper's dry bus
//! is what it always was; the grid's mistakes are refused by name.
//!
//! The tables here span a part of the shipped grid's ranges (same
//! breakpoints, fewer of them) so that they build in seconds.

use std::path::{Path, PathBuf};
use std::process::Command;

use hvac_setpoint::physics::cabin_air_config::AirOverride;
use hvac_setpoint::physics::model::BusModel;
use hvac_setpoint::solver::{Mode, PmvWindow, RadiantChoice, SolveOptions, cabin_air_with, solve_with_air};
use hvac_setpoint::table::file::{self, DRY_FORMAT_VERSION, FORMAT_VERSION};
use hvac_setpoint::table::grid::{AxisName, GridConfig, LoadedGrid};
use hvac_setpoint::table::{Table, TableInputs, build};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The shipped cabin-air grid with some axes' breakpoints replaced.
fn grid_text(axes: &[(&str, &str)], extra: impl Fn(String) -> String) -> String {
    let text = std::fs::read_to_string(Path::new(ROOT).join("config/grid-cabin-air.toml")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for (name, bp) in axes {
        let i = lines
            .iter()
            .position(|l| l.trim() == format!("name = \"{name}\""))
            .unwrap_or_else(|| panic!("axis {name} in config/grid-cabin-air.toml"));
        assert!(lines[i + 1].starts_with("breakpoints = "), "{}", lines[i + 1]);
        lines[i + 1] = format!("breakpoints = {bp}");
    }
    extra(lines.join("\n") + "\n")
}

fn load(text: String) -> Result<LoadedGrid, String> {
    GridConfig::load_text(text, &Path::new(ROOT).join("config/grid-test.toml")).map_err(|e| e.to_string())
}

/// A small part of the shipped grid, its breakpoints (a winter and a
/// summer range: between −5 and 25 °C the random points do not go).
fn small_axes() -> Vec<(&'static str, &'static str)> {
    vec![
        ("t_amb_c", "[-10.0, -5.0, 25.0, 30.0, 35.0]"),
        ("ghi_w_m2", "[0.0, 75.0, 250.0, 450.0]"),
        ("door_open_frac", "[0.0, 0.07, 0.2]"),
        ("rh_amb_pct", "[40.0, 55.0, 70.0]"),
    ]
}

fn built(loaded: &LoadedGrid) -> Table {
    let f = build::build(loaded, false).unwrap();
    assert!(f.air.is_some(), "the cabin air's block");
    Table::from_bytes(&file::encode(&f)).unwrap()
}

fn axis(loaded: &LoadedGrid, name: AxisName) -> &[f64] {
    &loaded.grid.axes.iter().find(|a| a.name == name).unwrap().breakpoints
}

/// The direct solve of a table's inputs (B window), with its cabin air.
struct Direct {
    mode: Mode,
    p_tot_w: f64,
    v_fresh_m3_h: f64,
    rh_cab_pct: f64,
    co2_ppm: f64,
}

fn direct(loaded: &LoadedGrid, model: &BusModel, inputs: &TableInputs) -> Direct {
    let coords: Vec<f64> = loaded
        .grid
        .axes
        .iter()
        .map(|a| match a.name {
            AxisName::TAmbC => inputs.t_amb_c,
            AxisName::GhiWM2 => inputs.ghi_w_m2,
            AxisName::Passengers => inputs.passengers,
            AxisName::DoorOpenFrac => inputs.door_open_frac,
            AxisName::RhAmbPct => inputs.rh_amb_pct.unwrap(),
            other => panic!("{other:?} is no axis here"),
        })
        .collect();
    let sc = build::scenario_at(loaded, &coords);
    let outdoor = AirOverride::weather(inputs.rh_amb_pct, None);
    let window = PmvWindow::new(-0.5, 0.5).unwrap();
    let opts = SolveOptions {
        radiant: RadiantChoice::Auto,
        ..SolveOptions::default()
    };
    let best = solve_with_air(model, &sc, window, opts, outdoor).unwrap().best;
    let r = cabin_air_with(model, &sc, &best, &outdoor).unwrap();
    Direct {
        mode: best.mode,
        p_tot_w: best.p_tot_w,
        v_fresh_m3_h: best.v_fresh_m3_h,
        rh_cab_pct: r.rh_cab_pct,
        co2_ppm: r.co2_ppm.unwrap(),
    }
}

fn window_b(t: &Table) -> usize {
    t.window_index("B").unwrap()
}

#[test]
fn a_dry_bus_table_carries_no_cabin_air_and_keeps_its_format() {
    let bytes = std::fs::read(Path::new(ROOT).join("lookup/default.table")).unwrap();
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), DRY_FORMAT_VERSION);
    let t = Table::from_bytes(&bytes).unwrap();
    assert!(!t.has_cabin_air());
    let sp = t.query(&TableInputs::new(-10.0, 0.0, 80.0, 0.1), 0);
    assert_eq!(t.query_air(&TableInputs::new(-10.0, 0.0, 80.0, 0.1), 0, &sp), None);
}

#[test]
fn at_grid_points_the_cabin_air_is_the_direct_solves() {
    let loaded = load(grid_text(&small_axes(), |t| t)).unwrap();
    let t = built(&loaded);
    let model = build::table_model(&loaded).unwrap();
    let f = build::build(&loaded, false).unwrap();
    let mut bytes = file::encode(&f);
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), FORMAT_VERSION);
    // A flipped cabin air value is caught by the checksum, a bad one
    // (a negative flow, an RH above 100 %) by the checks, by name.
    let n = bytes.len();
    bytes[n - 2] ^= 0x40;
    assert!(Table::from_bytes(&bytes).is_err());
    for (k, v) in [(0, -1.0f32), (3, 101.0)] {
        let mut bad = f.clone();
        bad.air.as_mut().unwrap().data[7 + k] = v;
        let e = Table::from_bytes(&file::encode(&bad)).unwrap_err().to_string();
        assert!(e.contains("is not physical"), "{e}");
    }
    let w = window_b(&t);
    let mut checked = 0;
    let mut held = 0;
    for &t_amb_c in axis(&loaded, AxisName::TAmbC) {
        for &ghi in axis(&loaded, AxisName::GhiWM2) {
            for &passengers in [0.0, 35.0, 100.0, 160.0].iter() {
                for &door in axis(&loaded, AxisName::DoorOpenFrac) {
                    for &rh in axis(&loaded, AxisName::RhAmbPct) {
                        let inputs = TableInputs {
                            rh_amb_pct: Some(rh),
                            ..TableInputs::new(t_amb_c, ghi, passengers, door)
                        };
                        let sp = t.query(&inputs, w);
                        let a = t.query_air(&inputs, w, &sp).expect("cabin air");
                        let d = direct(&loaded, &model, &inputs);
                        let at = format!("{inputs:?}");
                        assert_eq!(sp.mode, d.mode, "{at}");
                        let close = |x: f64, y: f64, abs: f64| (x - y).abs() <= abs + 1e-5 * y.abs();
                        assert!(
                            close(sp.p_tot_w, d.p_tot_w, 0.5),
                            "{at}: P {} vs {}",
                            sp.p_tot_w,
                            d.p_tot_w
                        );
                        // (Demand control's search resolves a flow to
                        // 0.05 m³/h; the query's CO2 floor is exact.)
                        assert!(
                            close(a.v_fresh_m3_h, d.v_fresh_m3_h, 0.1),
                            "{at}: flow {} vs {}",
                            a.v_fresh_m3_h,
                            d.v_fresh_m3_h
                        );
                        assert!(
                            close(a.rh_cab_pct, d.rh_cab_pct, 1e-3),
                            "{at}: RH {} vs {}",
                            a.rh_cab_pct,
                            d.rh_cab_pct
                        );
                        // An empty bus with its doors shut takes no air
                        // (its CO2 is the outdoor air's, or undetermined).
                        if let Some(co2) = a.co2_ppm {
                            assert!(close(co2, d.co2_ppm, 0.1), "{at}: CO2 {co2} vs {}", d.co2_ppm);
                        } else {
                            assert!(passengers == 0.0 && door == 0.0, "{at}: no CO2");
                        }
                        if passengers > 0.0 && (d.co2_ppm - a.co2_limit_ppm).abs() < 1.0 {
                            held += 1;
                        }
                        checked += 1;
                    }
                }
            }
        }
    }
    println!("{checked} grid points, {held} held at the CO2 limit");
    assert!(held > 10, "demand control must meet the limit somewhere: {held}");
}

#[test]
fn between_grid_points_the_cabin_air_follows_the_solves() {
    let loaded = load(grid_text(&small_axes(), |t| t)).unwrap();
    let t = built(&loaded);
    let model = build::table_model(&loaded).unwrap();
    let w = window_b(&t);
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let (mut e_rh, mut e_co2, mut e_p, mut over) = (vec![], vec![], vec![], 0usize);
    let mut heating_flow_err_m3_h = 0.0f64;
    let range = |n: AxisName, rng: &mut ChaCha8Rng| {
        let bp = axis(&loaded, n);
        rng.gen_range(bp[0]..bp[bp.len() - 1])
    };
    let n = 300;
    for _ in 0..n {
        let t_amb_c = if rng.gen_bool(0.5) {
            rng.gen_range(-10.0..-5.0)
        } else {
            rng.gen_range(25.0..35.0)
        };
        let inputs = TableInputs {
            rh_amb_pct: Some(range(AxisName::RhAmbPct, &mut rng)),
            ..TableInputs::new(
                t_amb_c,
                range(AxisName::GhiWM2, &mut rng),
                rng.gen_range(1.0..160.0),
                range(AxisName::DoorOpenFrac, &mut rng),
            )
        };
        let sp = t.query(&inputs, w);
        let a = t.query_air(&inputs, w, &sp).unwrap();
        let d = direct(&loaded, &model, &inputs);
        if sp.mode != d.mode {
            continue;
        }
        e_rh.push((a.rh_cab_pct - d.rh_cab_pct).abs());
        let co2 = a.co2_ppm.unwrap();
        e_co2.push((co2 - d.co2_ppm).abs());
        e_p.push((sp.p_tot_w - d.p_tot_w).abs() / d.p_tot_w.max(1000.0));
        let v_max = loaded.bus.cabin_air.as_ref().unwrap().fresh_air_max_m3_h;
        if co2 > a.co2_limit_ppm + 1.0 && a.v_fresh_m3_h < v_max {
            over += 1;
        }
        if sp.mode == Mode::Heating {
            heating_flow_err_m3_h = heating_flow_err_m3_h.max((a.v_fresh_m3_h - d.v_fresh_m3_h).abs());
        }
    }
    let q = |v: &mut Vec<f64>, p: f64| {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * p).round() as usize]
    };
    let m = e_rh.len();
    let (rh50, rh99) = (q(&mut e_rh, 0.5), q(&mut e_rh, 0.99));
    let (c50, c99) = (q(&mut e_co2, 0.5), q(&mut e_co2, 0.99));
    let (p50, p99) = (q(&mut e_p, 0.5), q(&mut e_p, 0.99));
    println!(
        "{m} of {n} points in the same mode: |ΔRH| p50 {rh50:.2} p99 {rh99:.2} %-points; \
         |ΔCO2| p50 {c50:.0} p99 {c99:.0} ppm; |ΔP|/max(P, 1 kW) p50 {:.1} p99 {:.1} %; \
         CO2 above the limit at {over} points",
        100.0 * p50,
        100.0 * p99
    );
    assert!(m >= n * 9 / 10, "modes differ at {} of {n} points", n - m);
    // The query's flow holds the CO2 limit wherever the unit has air to
    // spare (the floor is worked out at the query, not interpolated), and
    // while heating it is that floor, as the direct search finds it.
    assert_eq!(over, 0, "CO2 above the limit with the unit below its most outdoor air");
    assert!(
        heating_flow_err_m3_h <= 5.0,
        "heating: flow off the direct solve's by {heating_flow_err_m3_h} m³/h"
    );
}

#[test]
fn a_fixed_fresh_air_table_gives_the_bus_files_flow() {
    let loaded = load(grid_text(&small_axes(), |t| {
        t.replace("fresh_air = \"demand\"", "fresh_air = \"fixed\"")
    }))
    .unwrap();
    let t = built(&loaded);
    let model = build::table_model(&loaded).unwrap();
    let w = window_b(&t);
    for passengers in [0.0, 20.0, 80.0, 160.0] {
        let inputs = TableInputs {
            rh_amb_pct: Some(70.0),
            ..TableInputs::new(-10.0, 0.0, passengers, 0.07)
        };
        let sp = t.query(&inputs, w);
        let a = t.query_air(&inputs, w, &sp).unwrap();
        let cfg = loaded.bus.cabin_air.as_ref().unwrap();
        let want = cfg.fresh_air_m3_h(passengers);
        assert!(
            (a.v_fresh_m3_h - want).abs() < 1e-3 * want.max(1.0),
            "{passengers}: {} vs {want}",
            a.v_fresh_m3_h
        );
        let d = direct(&loaded, &model, &inputs);
        assert!(
            (a.co2_ppm.unwrap() - d.co2_ppm).abs() < 1e-3 * d.co2_ppm,
            "{passengers}"
        );
    }
}

#[test]
fn grid_mistakes_of_the_cabin_air_are_refused_by_name() {
    // A humidity axis on the paper's dry cabin.
    let e = load(grid_text(&small_axes(), |t| {
        t.replace("humidity = \"balance\"", "humidity = \"fixed\"")
    }))
    .unwrap_err();
    assert!(
        e.contains("rh_amb_pct axis") && e.contains("humidity = \"balance\""),
        "{e}"
    );
    // A humidity that is none.
    let e = load(grid_text(&[("rh_amb_pct", "[40.0, 120.0]")], |t| t)).unwrap_err();
    assert!(e.contains("rh_amb_pct") && e.contains("120"), "{e}");
    // An unknown key.
    let e = load(grid_text(&[], |t| {
        t.replace("fresh_air = \"demand\"", "fresh_air = \"demand\"\nco2 = 1")
    }))
    .unwrap_err();
    assert!(e.contains("co2"), "{e}");
    // A bus without the numbers.
    let dir = tempdir();
    let bus = std::fs::read_to_string(Path::new(ROOT).join("config/bus.toml")).unwrap();
    let dry = &bus[..bus.find("[cabin_air]").unwrap()];
    std::fs::write(dir.join("bus.toml"), dry).unwrap();
    let text = grid_text(&[], |t| t);
    let e = GridConfig::load_text(text, &dir.join("grid.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no [cabin_air] section"), "{e}");
}

fn tempdir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("hvac-table-cabin-air-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn table_query_json_names_the_cabin_air_as_solve_does() {
    let loaded = load(grid_text(&small_axes(), |t| t)).unwrap();
    let dir = tempdir();
    let path = dir.join("cabin-air.table");
    std::fs::write(&path, file::encode(&build::build(&loaded, false).unwrap())).unwrap();
    let run = |table: &Path, extra: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"))
            .args([
                "table",
                "query",
                "--json",
                "--ambient",
                "-10",
                "--passengers",
                "80",
                "--door",
                "0.1",
            ])
            .arg("--table")
            .arg(table)
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let j = run(&path, &["--rh-amb", "70"]);
    for k in [
        "v_fresh_m3_h",
        "fresh_air_m3_h",
        "door_air_m3_h",
        "rh_cab_pct",
        "co2_ppm",
        "co2_limit_ppm",
    ] {
        assert!(j[k].as_f64().is_some_and(f64::is_finite), "{k}: {j}");
    }
    assert_eq!(j["inputs"]["rh_amb_pct"], 70.0);
    // Without --rh-amb: the bus file's outdoor humidity, not the axis' end.
    let default = run(&path, &[]);
    let rh_default = loaded.bus.cabin_air.as_ref().unwrap().rh_amb_pct;
    let at_default = run(&path, &["--rh-amb", &rh_default.to_string()]);
    assert_eq!(default["rh_cab_pct"], at_default["rh_cab_pct"], "{default}");
    assert_eq!(default["outside_grid"], serde_json::json!([]), "{default}");
    // More humid outdoor air, a more humid cabin.
    let summer = |rh: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"))
            .args([
                "table",
                "query",
                "--json",
                "--ambient",
                "30",
                "--passengers",
                "80",
                "--door",
                "0.1",
            ])
            .args(["--rh-amb", rh, "--table"])
            .arg(&path)
            .output()
            .unwrap();
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let (wet, dry) = (summer("70"), summer("40"));
    assert!(
        wet["rh_cab_pct"].as_f64() > dry["rh_cab_pct"].as_f64(),
        "{wet} vs {dry}"
    );
    // The dry table has none of the keys.
    let paper = run(&Path::new(ROOT).join("lookup/default.table"), &[]);
    assert!(
        paper.get("rh_cab_pct").is_none() && paper.get("co2_ppm").is_none(),
        "{paper}"
    );
    // A humidity the table has no axis for is refused, not ignored.
    let out = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"))
        .args(["table", "query", "--ambient", "0", "--rh-amb", "60", "--table"])
        .arg(Path::new(ROOT).join("lookup/default.table"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("no rh_amb_pct axis"), "{err}");
    // A humidity that is none is refused by its option.
    let out = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"))
        .args(["table", "query", "--ambient", "0", "--rh-amb", "140", "--table"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--rh-amb 140"));
}

#[test]
fn the_shipped_cabin_air_grid_builds_a_table_that_loads() {
    let loaded = GridConfig::load(Path::new(ROOT).join("config/grid-cabin-air.toml")).unwrap();
    let t = built(&loaded);
    assert!(t.has_cabin_air());
    // The humid corner of the grid, where the coil's latent load is largest.
    let inputs = TableInputs {
        rh_amb_pct: Some(85.0),
        ..TableInputs::new(40.0, 0.0, 160.0, 0.45)
    };
    let w = window_b(&t);
    let sp = t.query(&inputs, w);
    assert_eq!(sp.mode, Mode::Cooling);
    let a = t.query_air(&inputs, w, &sp).unwrap();
    assert!(a.rh_cab_pct > 0.0 && a.rh_cab_pct <= 100.0, "{a:?}");
}
