//! `study --cabin-air` (the dry cabin against the humid, ventilated one,
//! per climate): run on two bundled climates' quick subsets, its dry
//! variant is the paper's model hour for hour, demand control holds the
//! CO2 limit in every hour and costs less than the fixed rate, and the
//! command writes its files.

use std::process::Command;

use hvac_setpoint::physics::config::BusConfig;
use hvac_setpoint::study::cabin_air::{self, VARIANTS, report};
use hvac_setpoint::study::config::StudyConfig;

fn run_two() -> cabin_air::CabinAirStudy {
    let study = StudyConfig::load("config/study.toml").unwrap();
    let bus = BusConfig::load("config/bus.toml").unwrap();
    let files = [
        "data/weather/USA_IL_Chicago.OHare.Intl.AP.725300_TMY3.epw".into(),
        "data/weather/723170TYA.CSV".into(),
    ];
    cabin_air::run(
        "config/climates.toml".as_ref(),
        &files,
        true,
        &study,
        &bus,
        "config/bus.toml".as_ref(),
    )
    .unwrap()
}

#[test]
fn two_climates_dry_humid_fixed_and_demand() {
    let s = run_two();
    assert_eq!(s.climates.len(), 2);
    for c in &s.climates {
        let names: Vec<&str> = c.variants.iter().map(|v| v.variant.as_str()).collect();
        assert_eq!(names, VARIANTS);
        let [dry, fixed, demand] = [&c.variants[0], &c.variants[1], &c.variants[2]];
        // Both files give every hour's humidity; the dry cabin's is fixed.
        assert_eq!(fixed.rh_defaulted_h, 0, "{}", c.id);
        assert_eq!(dry.mean_rh_cab_pct, 40.0);
        // Fresh air is a load in heating and cooling alike …
        assert!(
            fixed.energy_kwh > 1.05 * dry.energy_kwh,
            "{}: {} vs {}",
            c.id,
            fixed.energy_kwh,
            dry.energy_kwh
        );
        // … which demand control cuts, holding CO2 in every hour, where the
        // paper's doors-only cabin does not.
        assert!(demand.energy_kwh < 0.97 * fixed.energy_kwh, "{}", c.id);
        assert_eq!(demand.co2_above_limit_h, 0, "{}", c.id);
        assert!(dry.co2_above_limit_h > 10, "{}: {}", c.id, dry.co2_above_limit_h);
        // A humid summer loads the coil.
        assert!(fixed.latent_heat_kwh > 10.0, "{}", c.id);
        assert_eq!(dry.latent_heat_kwh, 0.0);
        for v in &c.variants {
            assert!(
                v.hours > 300 && v.unmet_h == 0,
                "{} {}: {} h, {} unmet",
                c.id,
                v.variant,
                v.hours,
                v.unmet_h
            );
        }
    }
    let csv = report::table_csv(&s);
    assert_eq!(csv.lines().count(), 1 + 2 * VARIANTS.len());
    assert!(report::figure_svg(&s).unwrap().contains("<svg"));
}

#[test]
fn the_dry_variant_is_the_papers_model_hour_for_hour() {
    // The study's `dry` energy against the same hours solved on the bus
    // file without a [cabin_air] section.
    use hvac_setpoint::physics::model::BusModel;
    use hvac_setpoint::solver::{PmvWindow, SolveOptions, solve};
    let s = run_two();
    let study = StudyConfig::load("config/study.toml").unwrap();
    let mut bus = BusConfig::load("config/bus.toml").unwrap();
    bus.cabin_air = None;
    let model = BusModel::new(bus).unwrap();
    let cfg = hvac_setpoint::study::climates::config::ClimatesConfig::load("config/climates.toml").unwrap();
    let spec = cfg.climates.iter().find(|c| c.id == "chicago").unwrap();
    let (set, service_hours, ..) =
        hvac_setpoint::study::climates::climate_scenarios(spec, &study, &model, true).unwrap();
    let mut month = [(0.0f64, 0u32); 12];
    for h in &set.scenarios {
        let p = solve(&model, &h.scenario, PmvWindow::DEFAULT, SolveOptions::default())
            .unwrap()
            .best
            .p_tot_w;
        month[h.month as usize - 1].0 += p;
        month[h.month as usize - 1].1 += 1;
    }
    let means: Vec<f64> = month.iter().filter(|m| m.1 > 0).map(|m| m.0 / m.1 as f64).collect();
    let kwh = means.iter().sum::<f64>() / means.len() as f64 * service_hours as f64 / 1000.0;
    let dry = &s.climates.iter().find(|c| c.id == "chicago").unwrap().variants[0];
    assert!(
        (dry.energy_kwh - kwh).abs() <= 1e-9 * kwh,
        "{} vs {kwh}",
        dry.energy_kwh
    );
}

#[test]
fn the_command_writes_its_tables_summary_and_figure() {
    let out = tempfile::tempdir().unwrap();
    let st = Command::new(env!("CARGO_BIN_EXE_hvac-setpoint"))
        .args([
            "study",
            "--cabin-air",
            "--quick",
            "--weather",
            "data/weather/723170TYA.CSV",
            "--out",
        ])
        .arg(out.path())
        .output()
        .unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let text = String::from_utf8_lossy(&st.stdout);
    assert!(
        text.contains("Greensboro") && text.contains("dry / fixed / demand"),
        "{text}"
    );
    for f in [
        report::files::TABLE,
        report::files::MONTHLY,
        report::files::SUMMARY_MD,
        report::files::SUMMARY_JSON,
        report::files::FIGURE,
    ] {
        assert!(out.path().join(f).is_file(), "{f}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join(report::files::SUMMARY_JSON)).unwrap()).unwrap();
    assert!(json["climates"][0]["demand_vs_fixed_pct"].as_f64().unwrap() < 0.0);
}
