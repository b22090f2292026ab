//! `summary.json`: the study's headline numbers, the paper's claims as
//! numbers, and the run's provenance, for machines.

use serde_json::json;

use crate::study::StudyResults;
use crate::study::headline::{Headline, paper};
use crate::study::sensitivity::SensitivityResult;

pub(super) fn summary_json(r: &StudyResults, h: &Headline, sens: &SensitivityResult) -> serde_json::Value {
    let sensitivity: Vec<_> = sens
        .rows
        .iter()
        .map(|x| {
            json!({
                "parameter": x.parameter,
                "keys": x.keys,
                "design": x.design,
                "up_pct": x.up_pct,
                "down_pct": x.down_pct,
                "up_p5_pct": x.up_p5_pct,
                "up_p95_pct": x.up_p95_pct,
                "down_p5_pct": x.down_p5_pct,
                "down_p95_pct": x.down_p95_pct,
            })
        })
        .collect();
    json!({
        "scenarios": h.scenarios,
        "quick": r.quick,
        "pmv_half_width": h.half_width,
        "hp_vs_ptc_saving_pct": h.hp_vs_ptc.pct,
        "rh_with_ptc_saving_pct": h.rh_with_ptc.pct,
        "rh_with_hp_saving_pct": h.rh_with_hp.pct,
        "rh_with_ptc_best": h.rh_with_ptc.radiant,
        "rh_with_hp_best": h.rh_with_hp.radiant,
        "rh_with_ptc_equal_ppd_saving_pct": h.rh_with_ptc_equal_ppd_pct,
        "rh_with_hp_equal_ppd_saving_pct": h.rh_with_hp_equal_ppd_pct,
        "savings_by_window": h.by_window,
        "heating_to_cooling_heat_ratio": h.heating_to_cooling_heat_ratio,
        "heating_to_cooling_electric_ratio": h.heating_to_cooling_electric_ratio,
        "hp_seasonal_heating_cop": h.hp_seasonal_heating_cop,
        "hp_min_heating_cop": h.hp_min_heating_cop,
        "panel_heat_saved_per_panel_watt": {"max": h.panel_heat_ratio_max, "mean": h.panel_heat_ratio_mean},
        "ac_seasonal_cooling_cop": h.ac_seasonal_cooling_cop,
        "shares": {"heating": h.heating_share, "cooling": h.cooling_share, "passive": h.passive_share},
        "annual_means": {
            "ptc_ac": {"power_w": h.hp_vs_ptc.reference_power_w, "ppd_pct": h.hp_vs_ptc.reference_ppd_pct},
            "hp_ac": {"power_w": h.hp_vs_ptc.improved_power_w, "ppd_pct": h.hp_vs_ptc.improved_ppd_pct},
            "ptc_ac_rh_best": {"power_w": h.rh_with_ptc.improved_power_w, "ppd_pct": h.rh_with_ptc.improved_ppd_pct},
            "hp_ac_rh_best": {"power_w": h.rh_with_hp.improved_power_w, "ppd_pct": h.rh_with_hp.improved_ppd_pct},
        },
        "min_mean_ppd_pct": h.min_mean_ppd_pct,
        "sensitivity": sensitivity,
        "sensitivity_base_mean_power_w": sens.base_mean_power_w,
        "sensitivity_step_pct": sens.step_pct,
        "scenario_stats": {
            "mean_t_amb_c": h.mean_t_amb_c,
            "mean_passengers": h.mean_passengers,
            "passenger_terciles": [h.passenger_terciles.0, h.passenger_terciles.1],
            "mean_door_open_frac": h.mean_door_open_frac,
            "passenger_fit": r.set.fit,
        },
        "solves": h.solves,
        "failed_solves": h.failed_solves,
        "max_abs_residual_w": h.max_abs_residual_w,
        "paper": {
            "scenarios": paper::SCENARIOS,
            "hp_vs_ptc_saving_pct": [paper::HP_VS_PTC_SAVING_PCT.0, paper::HP_VS_PTC_SAVING_PCT.1],
            "rh_with_ptc_saving_pct": [paper::RH_WITH_PTC_SAVING_PCT.0, paper::RH_WITH_PTC_SAVING_PCT.1],
            "rh_with_hp_saving_pct": paper::RH_WITH_HP_SAVING_PCT,
            "heating_to_cooling_heat_ratio": paper::HEATING_TO_COOLING_HEAT_RATIO,
            "min_ppd_pct": paper::MIN_PPD_PCT,
        },
        "runtime_s": r.runtime_s,
        "timings_s": r.timings,
        "threads": rayon::current_num_threads(),
    })
}
