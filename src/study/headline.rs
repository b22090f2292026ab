//! The study's headline numbers (HP over PTC, radiant heaters added to
//! each, the heating-to-cooling heat ratio, comfort, counts) computed from
//! the evaluation, and the paper's claims they are set beside in
//! `summary.md` and `summary.json`.

use serde::Serialize;

use super::aggregate::{MonthlyMean, percentile_sorted};
use super::concepts::{Concept, Evaluation, Family, RadiantConfig};
use super::pareto::{ParetoPoint, family_front, power_at_ppd, saving_pct};
use super::scenarios::ScenarioSet;

/// What the paper claims (Widmer et al., abstract, Secs. 4–6).
pub mod paper {
    /// Scenarios of the paper's dataset (Sec. 4, Fig. 3).
    pub const SCENARIOS: usize = 7500;
    /// HP over PTC: "50% to 60%" (Sec. 5.2, Sec. 6), "up to 60%" (abstract).
    pub const HP_VS_PTC_SAVING_PCT: (f64, f64) = (50.0, 60.0);
    /// RH added to PTC-AC: "5% to 10% depending on the comfort requirements".
    pub const RH_WITH_PTC_SAVING_PCT: (f64, f64) = (5.0, 10.0);
    /// RH added to HP-AC: "limited to around 0.3%".
    pub const RH_WITH_HP_SAVING_PCT: f64 = 0.3;
    /// Heating demand "about 8 times larger than the cooling demand".
    pub const HEATING_TO_COOLING_HEAT_RATIO: f64 = 8.0;
    /// "a value below 5% can never be reached in practice" (PPD).
    pub const MIN_PPD_PCT: f64 = 5.0;

    /// How `summary.md` quotes each claim, written from the numbers above
    /// (the JSON carries the numbers), so the two never disagree.
    pub mod quoted {
        use super::*;

        pub fn hp_vs_ptc_saving() -> String {
            let (lo, hi) = HP_VS_PTC_SAVING_PCT;
            format!("{lo:.0} … {hi:.0} % (\"up to {hi:.0} %\")")
        }

        pub fn rh_with_ptc_saving() -> String {
            let (lo, hi) = RH_WITH_PTC_SAVING_PCT;
            format!("{lo:.0} … {hi:.0} %")
        }

        /// The same ranges in running text: "50–60 %".
        pub fn hp_vs_ptc_saving_short() -> String {
            let (lo, hi) = HP_VS_PTC_SAVING_PCT;
            format!("{lo:.0}–{hi:.0} %")
        }

        pub fn rh_with_ptc_saving_short() -> String {
            let (lo, hi) = RH_WITH_PTC_SAVING_PCT;
            format!("{lo:.0}–{hi:.0} %")
        }

        pub fn min_ppd() -> String {
            format!("never below {MIN_PPD_PCT:.0} %")
        }

        pub fn rh_with_hp_saving() -> String {
            format!("about {RH_WITH_HP_SAVING_PCT} %")
        }

        pub fn heating_to_cooling_heat_ratio() -> String {
            format!("about {HEATING_TO_COOLING_HEAT_RATIO}")
        }
    }
}

/// A saving of one concept over another at one window.
#[derive(Debug, Clone, Serialize)]
pub struct Saving {
    pub pct: f64,
    pub reference_power_w: f64,
    pub improved_power_w: f64,
    pub reference_ppd_pct: f64,
    pub improved_ppd_pct: f64,
    /// The best radiant configuration of the sweep; `None` if none saves
    /// anything (the panels are then never switched on).
    pub radiant: Option<RadiantConfig>,
    pub improved_label: String,
}

/// Savings at each window (the per-window best radiant configuration).
#[derive(Debug, Clone, Serialize)]
pub struct SavingsByWindow {
    pub half_width: f64,
    pub hp_vs_ptc_pct: f64,
    pub rh_with_ptc_pct: f64,
    pub rh_with_ptc_best: Option<RadiantConfig>,
    pub rh_with_hp_pct: f64,
    pub rh_with_hp_best: Option<RadiantConfig>,
}

/// The headline numbers.
#[derive(Debug, Clone, Serialize)]
pub struct Headline {
    pub scenarios: usize,
    pub half_width: f64,
    pub hp_vs_ptc: Saving,
    pub rh_with_ptc: Saving,
    pub rh_with_hp: Saving,
    /// Savings with radiant heaters at the PPD of the concept without them
    /// at the headline window, read off the Pareto fronts (`None` outside
    /// the front's PPD range).
    pub rh_with_ptc_equal_ppd_pct: Option<f64>,
    pub rh_with_hp_equal_ppd_pct: Option<f64>,
    pub by_window: Vec<SavingsByWindow>,
    /// Annual heating heat over annual cooling heat (HP-AC, no panels,
    /// headline window), and the same for the electric energy.
    pub heating_to_cooling_heat_ratio: f64,
    pub heating_to_cooling_electric_ratio: f64,
    /// Annual heating heat over heating electricity of HP-AC.
    pub hp_seasonal_heating_cop: f64,
    /// Annual mean of the cooling COP of HP-AC's AC.
    pub ac_seasonal_cooling_cop: f64,
    /// Lowest heating COP of HP-AC at the headline window.
    pub hp_min_heating_cop: f64,
    /// Over every panel configuration at the headline window: the largest
    /// and the mean HVAC heat saved per watt of panel power (where the bus
    /// without panels heats); panels pay only where it beats the COP.
    pub panel_heat_ratio_max: f64,
    pub panel_heat_ratio_mean: f64,
    /// Shares of heating, cooling and passive scenarios (Sec. 4.3 means).
    pub heating_share: f64,
    pub cooling_share: f64,
    pub passive_share: f64,
    /// Lowest annual mean PPD over all concepts and windows (%).
    pub min_mean_ppd_pct: f64,
    /// Sec. 4.3 annual mean of T∞ over the scenarios (°C).
    pub mean_t_amb_c: f64,
    pub mean_passengers: f64,
    pub passenger_terciles: (f64, f64),
    pub mean_door_open_frac: f64,
    pub solves: u64,
    pub failed_solves: u64,
    pub max_abs_residual_w: f64,
}

fn point(points: &[ParetoPoint], concept: usize, half_width: f64) -> &ParetoPoint {
    points
        .iter()
        .find(|p| p.concept == concept && p.half_width == half_width)
        .expect("every concept has every window")
}

fn best_of(points: &[ParetoPoint], family: Family, half_width: f64) -> Option<&ParetoPoint> {
    points
        .iter()
        .filter(|p| p.family == family && p.half_width == half_width && p.mean_power_w.is_finite())
        .min_by(|a, b| a.mean_power_w.total_cmp(&b.mean_power_w))
}

fn saving(reference: &ParetoPoint, improved: Option<&ParetoPoint>, concepts: &[Concept]) -> Saving {
    match improved {
        Some(i) => Saving {
            pct: saving_pct(reference.mean_power_w, i.mean_power_w),
            reference_power_w: reference.mean_power_w,
            improved_power_w: i.mean_power_w,
            reference_ppd_pct: reference.mean_ppd_pct,
            improved_ppd_pct: i.mean_ppd_pct,
            // A configuration that saves nothing is no "best" configuration.
            radiant: concepts[i.concept]
                .radiant
                .filter(|_| i.mean_power_w < reference.mean_power_w),
            improved_label: i.label.clone(),
        },
        None => Saving {
            pct: f64::NAN,
            reference_power_w: reference.mean_power_w,
            improved_power_w: f64::NAN,
            reference_ppd_pct: reference.mean_ppd_pct,
            improved_ppd_pct: f64::NAN,
            radiant: None,
            improved_label: "(none in the sweep)".into(),
        },
    }
}

/// Compute the headline numbers. `concepts[0]` is PTC-AC and
/// `concepts[1]` HP-AC (as [`super::concepts::build_concepts`] orders them).
pub fn compute(
    set: &ScenarioSet,
    concepts: &[Concept],
    eval: &Evaluation,
    points: &[ParetoPoint],
    half_widths: &[f64],
    headline_half_width: f64,
    extra_solves: (u64, u64, f64),
) -> Headline {
    let (ptc, hp) = (0usize, 1usize);
    let hw = headline_half_width;
    let wi = half_widths
        .iter()
        .position(|&w| w == hw)
        .expect("headline window is in the list");
    let p_ptc = point(points, ptc, hw);
    let p_hp = point(points, hp, hw);
    let hp_vs_ptc = saving(p_ptc, Some(p_hp), concepts);
    let rh_with_ptc = saving(p_ptc, best_of(points, Family::PtcAcRh, hw), concepts);
    let rh_with_hp = saving(p_hp, best_of(points, Family::HpAcRh, hw), concepts);
    let equal_ppd = |fam: Family, reference: &ParetoPoint| {
        power_at_ppd(&family_front(points, fam), reference.mean_ppd_pct).map(|p| saving_pct(reference.mean_power_w, p))
    };
    let by_window = half_widths
        .iter()
        .map(|&w| {
            let (a, b) = (point(points, ptc, w), point(points, hp, w));
            let r_ptc = best_of(points, Family::PtcAcRh, w);
            let r_hp = best_of(points, Family::HpAcRh, w);
            SavingsByWindow {
                half_width: w,
                hp_vs_ptc_pct: saving_pct(a.mean_power_w, b.mean_power_w),
                rh_with_ptc_pct: r_ptc.map_or(f64::NAN, |r| saving_pct(a.mean_power_w, r.mean_power_w)),
                rh_with_ptc_best: r_ptc
                    .filter(|r| r.mean_power_w < a.mean_power_w)
                    .and_then(|r| concepts[r.concept].radiant),
                rh_with_hp_pct: r_hp.map_or(f64::NAN, |r| saving_pct(b.mean_power_w, r.mean_power_w)),
                rh_with_hp_best: r_hp
                    .filter(|r| r.mean_power_w < b.mean_power_w)
                    .and_then(|r| concepts[r.concept].radiant),
            }
        })
        .collect();
    let st = &eval.stats[hp][wi];
    let ratio = |a: &MonthlyMean, b: &MonthlyMean| a.annual() / b.annual();
    // Seasonal cooling COP: cooling heat over cooling electricity.
    let mut t_amb = MonthlyMean::default();
    let mut door = MonthlyMean::default();
    let mut pass = MonthlyMean::default();
    for s in &set.scenarios {
        t_amb.add(s.month, s.scenario.t_amb_c);
        door.add(s.month, s.scenario.door_open_frac);
        pass.add(s.month, s.scenario.passengers);
    }
    let mut n: Vec<f64> = set.scenarios.iter().map(|s| s.scenario.passengers).collect();
    n.sort_by(f64::total_cmp);
    let (extra_solves_n, extra_failures, extra_resid) = extra_solves;
    let max_resid = eval
        .stats
        .iter()
        .flatten()
        .map(|s| s.max_abs_residual_w)
        .fold(extra_resid, f64::max);
    let panel_stats: Vec<_> = concepts
        .iter()
        .zip(&eval.stats)
        .filter(|(c, _)| c.family == Family::PtcAcRh)
        .map(|(_, st)| &st[wi])
        .collect();
    let ratio_n: u64 = panel_stats.iter().map(|s| s.panel_heat_ratio_n).sum();
    Headline {
        hp_min_heating_cop: st.min_heating_cop,
        panel_heat_ratio_max: panel_stats
            .iter()
            .map(|s| s.panel_heat_ratio_max)
            .fold(f64::NEG_INFINITY, f64::max),
        panel_heat_ratio_mean: panel_stats.iter().map(|s| s.panel_heat_ratio_sum).sum::<f64>() / ratio_n as f64,
        scenarios: set.scenarios.len(),
        half_width: hw,
        rh_with_ptc_equal_ppd_pct: equal_ppd(Family::PtcAcRh, p_ptc),
        rh_with_hp_equal_ppd_pct: equal_ppd(Family::HpAcRh, p_hp),
        hp_vs_ptc,
        rh_with_ptc,
        rh_with_hp,
        by_window,
        heating_to_cooling_heat_ratio: ratio(&st.q_heat_w, &st.q_cool_w),
        heating_to_cooling_electric_ratio: ratio(&st.p_heat_w, &st.p_cool_w),
        hp_seasonal_heating_cop: ratio(&st.q_heat_w, &st.p_heat_w),
        ac_seasonal_cooling_cop: ratio(&st.q_cool_w, &st.p_cool_w),
        heating_share: st.heating.annual(),
        cooling_share: st.cooling.annual(),
        passive_share: st.passive.annual(),
        min_mean_ppd_pct: points.iter().map(|p| p.mean_ppd_pct).fold(f64::INFINITY, f64::min),
        mean_t_amb_c: t_amb.annual(),
        mean_passengers: pass.annual(),
        passenger_terciles: (percentile_sorted(&n, 100.0 / 3.0), percentile_sorted(&n, 200.0 / 3.0)),
        mean_door_open_frac: door.annual(),
        solves: eval.solves + extra_solves_n,
        failed_solves: eval.failures.len() as u64 + extra_failures,
        max_abs_residual_w: max_resid,
    }
}
