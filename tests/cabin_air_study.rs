//! `study --cabin-air` (the dry cabin against the humid, ventilated one,
//! per climate): run on two bundled climates' quick subsets, its dry
//! variant is the paper's model hour for hour, demand control holds the
//! CO2 limit in every hour and costs less than the fixed rate, the
//! baselines run on the same dry and fixed-air buses, and the command
//! writes its files.

use std::process::Command;

use hvac_setpoint::physics::config::BusConfig;
use hvac_setpoint::study::cabin_air::{self, VARIANTS, report};
use hvac_setpoint::study::config::StudyConfig;

fn run_two() -> cabin_air::CabinAirStudy {
    let study = StudyConfig::load("config/study.toml").unwrap();
    let bus = BusConfig::load("config/bus.toml").unwrap();
    let all = hvac_setpoint::baseline::BaselinesConfig::load("config/baselines.toml").unwrap();
    let baselines: Vec<_> = all
        .baselines
        .into_iter()
        .filter(|b| b.name == "fixed 22 °C" || b.name == "daemon fallback")
        .collect();
    assert_eq!(baselines.len(), 2);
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
        &baselines,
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
    assert_eq!(csv.lines().count(), 1 + 2 * (VARIANTS.len() + 2 * 2));
    assert!(report::figure_svg(&s).unwrap().contains("<svg"));
}

#[test]
fn the_baselines_run_on_the_same_dry_and_fixed_air_buses() {
    let s = run_two();
    for c in &s.climates {
        assert_eq!(c.baselines.len(), 2);
        let fixed = &c.variants[1];
        for b in &c.baselines {
            let what = format!("{} {}", c.id, b.name);
            // The same hours, the same fresh air per passenger: the fixed
            // rate does not depend on the controller (summed in the same
            // order, so equal to the bit).
            assert_eq!(b.fixed.hours, fixed.hours, "{what}");
            assert_eq!(b.fixed.mean_fresh_air_m3_h, fixed.mean_fresh_air_m3_h, "{what}");
            assert_eq!(b.dry.mean_rh_cab_pct, 40.0, "{what}");
            // Under a baseline too the fresh air is a load and clears the CO2.
            assert!(b.fixed.energy_kwh > 1.05 * b.dry.energy_kwh, "{what}");
            assert!(b.fixed.co2_above_limit_h < b.dry.co2_above_limit_h, "{what}");
        }
        // The fixed 22 °C curve costs more than the optimum, dry and ventilated.
        let b22 = c.baselines.iter().find(|b| b.name == "fixed 22 °C").unwrap();
        let (dry_pct, demand_pct) = report::baseline_savings(c)[0];
        assert!(dry_pct < 0.0 && demand_pct < 0.0, "{}: {dry_pct} {demand_pct}", c.id);
        assert!(c.variants[2].energy_kwh < b22.fixed.energy_kwh);
    }
    let md = report::summary_md(&s);
    assert!(
        md.contains("Against today's controllers") && md.contains("daemon fallback"),
        "{md}"
    );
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
    // The bundled baselines, each with the optimum's saving against it.
    let b = json["climates"][0]["baselines"].as_array().unwrap();
    assert!(b.len() >= 5 && b.iter().all(|x| x["demand_vs_baseline_fixed_pct"].is_number()));
    assert!(text.contains("against fixed 22 °C"), "{text}");
}
