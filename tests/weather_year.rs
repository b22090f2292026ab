//! A weather file is a year, and every row is whole: a half year, one hour
//! short or over, an EPW row that lost a field are refused with the file
//! and the line, where they used to pass (a half year gave "3465 of 3465
//! service hours … over the year"); values beyond a missing-value code are
//! named as such. And the humidity every format carries is read (RH, dew
//! point, station pressure), checked against each bundled file's own
//! first rows.

use std::path::{Path, PathBuf};

use hvac_setpoint::study::config::StudyConfig;
use hvac_setpoint::study::{self, StudyOptions};
use hvac_setpoint::weather;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/weather").join(name)
}

const PVGIS: &str = "pvgis_tmy_45.000N_8.000E_2005_2016.csv";

/// The bundled PVGIS year with its data rows cut to `keep` (or one
/// repeated to make more), written to a temp file.
fn pvgis_with_rows(dir: &Path, keep: usize) -> PathBuf {
    let text = std::fs::read_to_string(data(PVGIS)).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let header = lines.iter().position(|l| l.starts_with("time(UTC)")).unwrap();
    let rows: Vec<&str> = lines[header + 1..]
        .iter()
        .take_while(|l| !l.trim().is_empty())
        .copied()
        .collect();
    assert_eq!(rows.len(), 8760);
    let mut out: Vec<String> = lines[..=header].iter().map(|s| s.to_string()).collect();
    for i in 0..keep {
        out.push(rows[i.min(rows.len() - 1)].to_string());
    }
    let path = dir.join(format!("pvgis_{keep}.csv"));
    std::fs::write(&path, out.join("\n") + "\n").unwrap();
    path
}

fn scenarios(weather_file: &Path, partial_year: bool) -> Result<usize, String> {
    let opts = StudyOptions {
        weather_file: Some(weather_file.to_owned()),
        partial_year,
        baselines_file: None,
        ..StudyOptions::default()
    };
    let study_cfg = StudyConfig::load(&opts.study_file).unwrap();
    let model = hvac_setpoint::physics::model::BusModel::bundled();
    study::scenarios(&opts, &study_cfg, &model)
        .map(|(_, n, _)| n)
        .map_err(|e| e.to_string())
}

#[test]
fn a_year_that_is_not_a_year_is_refused_unless_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    for (rows, says) in [(4380, "4380 short"), (8759, "1 short"), (8761, "1 more")] {
        let f = pvgis_with_rows(dir.path(), rows);
        let e = scenarios(&f, false).expect_err(&format!("{rows} rows refused"));
        assert!(
            e.contains(&f.display().to_string())
                && e.contains(&format!("{rows} hourly rows"))
                && e.contains(says.split(' ').next().unwrap())
                && e.contains("--partial-year"),
            "{rows}: {e}"
        );
        // Asked for, the rows are used as they are.
        assert!(scenarios(&f, true).unwrap() > 0, "{rows} rows with --partial-year");
    }
    // The whole year passes.
    assert!(scenarios(&data(PVGIS), false).unwrap() > 3000);
}

/// The Chicago EPW with data row `n` (1-based line) edited.
fn epw_edited(n: usize, edit: impl Fn(&mut Vec<String>)) -> Result<weather::Weather, String> {
    let f = "USA_IL_Chicago.OHare.Intl.AP.725300_TMY3.epw";
    let text = std::fs::read_to_string(data(f)).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut fields: Vec<String> = lines[n - 1].split(',').map(str::to_string).collect();
    edit(&mut fields);
    lines[n - 1] = fields.join(",");
    weather::parse(&lines.join("\n"), Path::new(f)).map_err(|e| e.to_string())
}

#[test]
fn an_epw_row_that_lost_a_field_is_named_by_its_line() {
    // Without the data-source flags every value moves one field left: the
    // dew point becomes the temperature, the RH the dew point… and all of
    // them still pass the range checks.
    let e = epw_edited(500, |f| {
        f.remove(5);
    })
    .unwrap_err();
    assert!(
        e.contains("line 500") && e.contains("34 fields") && e.contains("35"),
        "{e}"
    );
    let e = epw_edited(501, |f| f.push("0".into())).unwrap_err();
    assert!(e.contains("line 501") && e.contains("36 fields"), "{e}");
}

#[test]
fn values_beyond_a_missing_value_code_are_not_called_the_code() {
    let e = epw_edited(600, |f| f[6] = "1e30".into()).unwrap_err();
    assert!(
        e.contains("line 600") && e.contains("1e30") && !e.contains("is the missing-value code"),
        "{e}"
    );
    assert!(e.contains("above the missing-value code 99.9"), "{e}");
    let e = epw_edited(601, |f| f[14] = "92900".into()).unwrap_err();
    assert!(
        e.contains("line 601") && e.contains("92900") && !e.contains("is the missing-value code"),
        "{e}"
    );
    // The code itself is still named as the code.
    let e = epw_edited(602, |f| f[6] = "99.9".into()).unwrap_err();
    assert!(e.contains("is the missing-value code 99.9"), "{e}");
}

#[test]
fn every_format_reads_its_humidity_and_pressure() {
    // (file, hour index, RH %, station pressure Pa), from the files' first
    // rows as printed (the TMY2's second row: dew point 15.6 °C at 20.6 °C
    // and RH 73 %).
    let cases: [(&str, usize, f64, f64); 5] = [
        (PVGIS, 0, 91.95, 99_573.0),
        ("723170TYA.CSV", 0, 77.0, 99_300.0),
        ("12839.tm2", 1, 73.0, 101_700.0),
        ("USA_IL_Chicago.OHare.Intl.AP.725300_TMY3.epw", 0, 73.0, 99_500.0),
        ("USA_CA_Mount.Shasta.725957_TMYx.epw", 0, 79.0, 90_117.0),
    ];
    for (f, i, rh, p) in cases {
        let w = weather::load(&data(f)).unwrap();
        let h = &w.hours[i];
        assert_eq!(h.rh_pct, Some(rh), "{f} hour {i}");
        assert_eq!(h.p_pa, Some(p), "{f} hour {i}");
        // Every hour of every bundled year has a humidity.
        let known = w.hours.iter().filter(|h| h.rh_pct.is_some()).count();
        assert_eq!(known, w.hours.len(), "{f}: {known} of {} hours with RH", w.hours.len());
        assert!(w.hours.iter().all(|h| (0.0..=100.0).contains(&h.rh_pct.unwrap())));
    }
}

#[test]
fn a_dew_point_above_the_air_or_rh_beyond_100_is_refused() {
    let e = epw_edited(700, |f| f[8] = "140".into()).unwrap_err();
    assert!(e.contains("line 700") && e.contains("relative humidity 140"), "{e}");
    // Without an RH the dew point is used, and must be below the air.
    let e = epw_edited(701, |f| {
        f[8] = "999".into();
        f[7] = format!("{}", f[6].parse::<f64>().unwrap() + 5.0);
    })
    .unwrap_err();
    assert!(e.contains("line 701") && e.contains("dew point"), "{e}");
    let w = epw_edited(702, |f| f[8] = "999".into()).unwrap();
    let h = &w.hours[702 - 9];
    let rh = h.rh_pct.expect("RH from the dew point");
    assert!((0.0..=100.0).contains(&rh), "{rh}");
}
