//! The shipped defaults built into the binary, and the order a command
//! looks its files up in (the flag, `./config/`, the system folder, the
//! built-in copy), run as an installed binary is: from a folder that is
//! not the repository's.

use std::path::Path;
use std::process::{Command, Output};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The binary in `dir`, with an empty system folder unless `system` says
/// otherwise.
fn bin_in(dir: &Path, system: Option<&Path>) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"));
    c.current_dir(dir);
    match system {
        Some(s) => c.env("HVAC_SETPOINT_CONFIG_DIR", s),
        None => c.env("HVAC_SETPOINT_CONFIG_DIR", dir.join("no-system-folder")),
    };
    c
}

fn ok(out: Output) -> (String, String) {
    let (o, e) = (
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    );
    assert!(out.status.success(), "exit {:?}\n{o}\n{e}", out.status.code());
    (o, e)
}

fn solve_json(dir: &Path, system: Option<&Path>, extra: &[&str]) -> serde_json::Value {
    let (o, _) = ok(bin_in(dir, system)
        .args(["solve", "--ambient", "5", "--json"])
        .args(extra)
        .output()
        .unwrap());
    serde_json::from_str(&o).unwrap()
}

/// The shipped bus file with one value changed (the shell's U-value, from
/// 6.9 to 9.9 W/m²K), which changes the power at 5 °C.
fn edited_bus() -> String {
    let text = std::fs::read_to_string(format!("{ROOT}/config/bus.toml")).unwrap();
    assert!(text.contains("\nk_body_w_per_m2k = 6.9\n"), "the line to change");
    text.replacen("\nk_body_w_per_m2k = 6.9\n", "\nk_body_w_per_m2k = 9.9\n", 1)
}

#[test]
fn solve_runs_from_any_folder_on_the_built_in_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let v = solve_json(dir.path(), None, &[]);
    assert_eq!(v["bus_file"], "embedded:/bus.toml", "{v}");
    let repo = {
        let out = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"))
            .current_dir(ROOT)
            .args(["solve", "--ambient", "5", "--json"])
            .output()
            .unwrap();
        serde_json::from_str::<serde_json::Value>(&ok(out).0).unwrap()
    };
    assert_eq!(repo["bus_file"], "config/bus.toml", "{repo}");
    assert_eq!(v["p_tot_w"], repo["p_tot_w"], "the built-in copy is the shipped file");

    // Without --json the info line on stderr names the file.
    let (_, err) = ok(bin_in(dir.path(), None)
        .args(["solve", "--ambient", "5"])
        .output()
        .unwrap());
    assert!(err.contains("embedded:/bus.toml") && err.contains("built in"), "{err}");

    // --ghi reads the grid config, and the bus it names, built in too.
    let v = solve_json(dir.path(), None, &["--ghi", "300"]);
    assert_eq!(v["grid_file"], "embedded:/grid.toml", "{v}");
}

#[test]
fn a_config_folder_wins_over_the_system_folder_which_wins_over_the_built_in_copy() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let built_in = solve_json(d, None, &[])["p_tot_w"].as_f64().unwrap();

    let system = d.join("etc");
    std::fs::create_dir(&system).unwrap();
    std::fs::write(system.join("bus.toml"), edited_bus()).unwrap();
    let v = solve_json(d, Some(&system), &[]);
    assert_eq!(v["bus_file"], system.join("bus.toml").to_str().unwrap(), "{v}");
    let from_system = v["p_tot_w"].as_f64().unwrap();
    assert!((from_system - built_in).abs() > 1.0, "{from_system} vs {built_in}");

    std::fs::create_dir(d.join("config")).unwrap();
    std::fs::write(d.join("config/bus.toml"), edited_bus()).unwrap();
    let v = solve_json(d, Some(&system), &[]);
    assert_eq!(v["bus_file"], "config/bus.toml", "{v}");
    assert_eq!(v["p_tot_w"].as_f64().unwrap(), from_system);

    // The flag wins over all, and a missing flag's file is an error, not a
    // fall-back.
    let v = solve_json(d, Some(&system), &["--bus", &format!("{ROOT}/config/bus.toml")]);
    assert_eq!(v["p_tot_w"].as_f64().unwrap(), built_in);
    // A flag may name the built-in copy, to pass over the folders.
    let v = solve_json(d, Some(&system), &["--bus", "embedded:/bus.toml"]);
    assert_eq!(v["bus_file"], "embedded:/bus.toml", "{v}");
    assert_eq!(v["p_tot_w"].as_f64().unwrap(), built_in);
    let out = bin_in(d, None)
        .args(["solve", "--bus", "nothing.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nothing.toml"));
}

#[test]
fn defaults_write_gives_the_shipped_files_and_keeps_existing_ones() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("cfg");
    let (_, err) = ok(bin_in(dir.path(), None)
        .args(["defaults", "write"])
        .arg(&target)
        .output()
        .unwrap());
    // Every shipped config file (config/*.toml, config/hvac/*.toml,
    // config/bus.dbc), byte for byte.
    let mut shipped = Vec::new();
    for sub in ["", "hvac/"] {
        for e in std::fs::read_dir(format!("{ROOT}/config/{sub}")).unwrap() {
            let name = e.unwrap().file_name().into_string().unwrap();
            if name.ends_with(".toml") || name.ends_with(".dbc") {
                shipped.push(format!("{sub}{name}"));
            }
        }
    }
    shipped.sort();
    assert!(shipped.len() >= 13, "{shipped:?}");
    for name in &shipped {
        let written = std::fs::read(target.join(name)).unwrap_or_else(|e| panic!("{name}: {e}\n{err}"));
        assert_eq!(
            written,
            std::fs::read(format!("{ROOT}/config/{name}")).unwrap(),
            "{name}"
        );
    }
    // `defaults list` names the same set.
    let (list, _) = ok(bin_in(dir.path(), None).args(["defaults", "list"]).output().unwrap());
    for name in &shipped {
        assert!(
            list.lines().any(|l| l.split_whitespace().next() == Some(name)),
            "{name} in:\n{list}"
        );
    }

    // A second write refuses to replace them, naming one and the way out.
    std::fs::write(target.join("bus.toml"), "edited\n").unwrap();
    let out = bin_in(dir.path(), None)
        .args(["defaults", "write"])
        .arg(&target)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(e.contains("bus.toml") && e.contains("--force"), "{e}");
    assert_eq!(std::fs::read_to_string(target.join("bus.toml")).unwrap(), "edited\n");
    ok(bin_in(dir.path(), None)
        .args(["defaults", "write", "--force"])
        .arg(&target)
        .output()
        .unwrap());
    assert_eq!(
        std::fs::read(target.join("bus.toml")).unwrap(),
        std::fs::read(format!("{ROOT}/config/bus.toml")).unwrap()
    );

    // The written folder is a system folder the commands use.
    let v = solve_json(dir.path(), Some(&target), &[]);
    assert_eq!(v["bus_file"], target.join("bus.toml").to_str().unwrap(), "{v}");
}

/// The study from any folder: its study, bus and (here left out)
/// baselines files built in; the weather year, which is not built in,
/// given by --weather.
#[test]
fn the_study_runs_from_any_folder_and_names_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let weather = format!("{ROOT}/data/weather/pvgis_tmy_45.000N_8.000E_2005_2016.csv");
    let (_, err) = ok(bin_in(dir.path(), None)
        .args([
            "study",
            "--scenarios-only",
            "--no-baselines",
            "--no-progress",
            "--weather",
            &weather,
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap());
    assert!(
        err.contains("embedded:/study.toml") && err.contains("embedded:/bus.toml"),
        "{err}"
    );
    assert!(out.join("scenarios.csv").exists());
    // Without --weather: the study file's weather file is not here, and the
    // message says what to do.
    let o = bin_in(dir.path(), None)
        .args(["study", "--scenarios-only", "--no-baselines", "--no-progress", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("--weather"), "{e}");
}
