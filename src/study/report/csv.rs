//! The study's CSV files: per-scenario results at the headline window,
//! monthly means, the Pareto points, savings by window, the sensitivity
//! table and the failed solves.

use std::fmt::Write as _;

use super::{headline_index, opt};
use crate::study::StudyResults;
use crate::study::headline::Headline;
use crate::study::sensitivity::SensitivityResult;

pub(super) fn scenario_results_csv(r: &StudyResults) -> String {
    let eval = r.evaluation.as_ref().expect("evaluated");
    let ptc = &eval.detail[0].1;
    let hp = &eval.detail[1].1;
    let mut s = String::from(
        "index,month,t_amb_c,passengers,door_open_frac,mode,t_cab_c,t_mr_c,pmv,ppd_pct,q_hvac_w,\
         p_hvac_hp_ac_w,p_hvac_ptc_ac_w\n",
    );
    for ((sc, h), p) in r.set.scenarios.iter().zip(hp).zip(ptc) {
        let c = &sc.scenario;
        match h {
            Some(h) => {
                let _ = writeln!(
                    s,
                    "{},{},{},{:.2},{:.6},{},{:.4},{:.4},{:.5},{:.4},{:.3},{:.3},{}",
                    sc.index,
                    sc.month,
                    c.t_amb_c,
                    c.passengers,
                    c.door_open_frac,
                    h.mode,
                    h.t_cab_c,
                    h.t_mr_c,
                    h.pmv,
                    h.ppd,
                    h.q_hvac_w,
                    h.p_hvac_w,
                    opt(p.map(|p| p.p_hvac_w), 3)
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "{},{},{},{:.2},{:.6},failed,,,,,,,",
                    sc.index, sc.month, c.t_amb_c, c.passengers, c.door_open_frac
                );
            }
        }
    }
    s
}

pub(super) fn monthly_csv(r: &StudyResults) -> String {
    let eval = r.evaluation.as_ref().expect("evaluated");
    let wi = headline_index(r);
    let (ptc, hp) = (&eval.stats[0][wi], &eval.stats[1][wi]);
    let mut t = crate::study::aggregate::MonthlyMean::default();
    for s in &r.set.scenarios {
        t.add(s.month, s.scenario.t_amb_c);
    }
    let mut s = String::from(
        "month,scenarios,t_amb_c,q_hvac_w,q_heat_w,q_cool_w,p_hvac_hp_ac_w,p_hvac_ptc_ac_w,\
         heating_share,cooling_share,passive_share,ppd_pct\n",
    );
    let m = |x: &crate::study::aggregate::MonthlyMean| x.monthly();
    let (tq, qh, qc, q, php, pptc) = (
        m(&t),
        m(&hp.q_heat_w),
        m(&hp.q_cool_w),
        m(&hp.q_hvac_w),
        m(&hp.p_hvac_w),
        m(&ptc.p_hvac_w),
    );
    let (sh, sc, sp, ppd) = (m(&hp.heating), m(&hp.cooling), m(&hp.passive), m(&hp.ppd_pct));
    for i in 0..12 {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            i + 1,
            hp.p_tot_w.count[i],
            opt(tq[i], 3),
            opt(q[i], 2),
            opt(qh[i], 2),
            opt(qc[i], 2),
            opt(php[i], 2),
            opt(pptc[i], 2),
            opt(sh[i], 4),
            opt(sc[i], 4),
            opt(sp[i], 4),
            opt(ppd[i], 4)
        );
    }
    let _ = writeln!(
        s,
        "annual,{},{:.3},{:.2},{:.2},{:.2},{:.2},{:.2},{:.4},{:.4},{:.4},{:.4}",
        r.set.scenarios.len(),
        t.annual(),
        hp.q_hvac_w.annual(),
        hp.q_heat_w.annual(),
        hp.q_cool_w.annual(),
        hp.p_hvac_w.annual(),
        ptc.p_hvac_w.annual(),
        hp.heating.annual(),
        hp.cooling.annual(),
        hp.passive.annual(),
        hp.ppd_pct.annual()
    );
    s
}

pub(super) fn pareto_csv(r: &StudyResults) -> String {
    let eval = r.evaluation.as_ref().expect("evaluated");
    let mut s = String::from(
        "family,concept,a_rh_m2,t_rh_c,pmv_half_width,mean_power_w,mean_ppd_pct,on_front,\
         mean_p_hvac_w,mean_p_rh_w,rh_on_share,heating_share,cooling_share,passive_share\n",
    );
    for p in &r.points {
        let wi = r.half_widths.iter().position(|&w| w == p.half_width).expect("window");
        let st = &eval.stats[p.concept][wi];
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.3},{:.4},{},{:.3},{:.3},{:.4},{:.4},{:.4},{:.4}",
            p.family.label(),
            p.label,
            opt(p.a_rh_m2, 4),
            opt(p.t_rh_c, 1),
            p.half_width,
            p.mean_power_w,
            p.mean_ppd_pct,
            p.on_front,
            st.p_hvac_w.annual(),
            st.p_rh_w.annual(),
            st.rh_on.annual(),
            st.heating.annual(),
            st.cooling.annual(),
            st.passive.annual()
        );
    }
    s
}

pub(super) fn savings_csv(h: &Headline) -> String {
    let mut s = String::from(
        "pmv_half_width,hp_vs_ptc_saving_pct,rh_with_ptc_saving_pct,rh_with_ptc_best_a_rh_m2,\
         rh_with_ptc_best_t_rh_c,rh_with_hp_saving_pct,rh_with_hp_best_a_rh_m2,rh_with_hp_best_t_rh_c\n",
    );
    for w in &h.by_window {
        let _ = writeln!(
            s,
            "{},{:.4},{:.4},{},{},{:.4},{},{}",
            w.half_width,
            w.hp_vs_ptc_pct,
            w.rh_with_ptc_pct,
            opt(w.rh_with_ptc_best.map(|r| r.a_rh_m2), 4),
            opt(w.rh_with_ptc_best.map(|r| r.t_rh_c), 1),
            w.rh_with_hp_pct,
            opt(w.rh_with_hp_best.map(|r| r.a_rh_m2), 4),
            opt(w.rh_with_hp_best.map(|r| r.t_rh_c), 1)
        );
    }
    s
}

pub(super) fn sensitivity_csv(sens: &SensitivityResult) -> String {
    let mut s = String::from("parameter,keys,design,up_pct,down_pct,up_p5_pct,up_p95_pct,down_p5_pct,down_p95_pct\n");
    for r in &sens.rows {
        let _ = writeln!(
            s,
            "\"{}\",{},{},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5}",
            r.parameter,
            r.keys.join(";"),
            r.design,
            r.up_pct,
            r.down_pct,
            r.up_p5_pct,
            r.up_p95_pct,
            r.down_p5_pct,
            r.down_p95_pct
        );
    }
    s
}

pub(super) fn failures_csv(r: &StudyResults) -> String {
    let mut s = String::from("scenario_index,concept,pmv_half_width,error\n");
    if let Some(e) = &r.evaluation {
        for f in &e.failures {
            let _ = writeln!(
                s,
                "{},{},{},\"{}\"",
                f.scenario_index,
                f.concept,
                f.half_width,
                f.error.replace('"', "'")
            );
        }
    }
    if let Some(first) = r.sensitivity.as_ref().and_then(|x| x.first_failure.as_ref()) {
        let _ = writeln!(s, ",sensitivity,,\"{}\"", first.replace('"', "'"));
    }
    s
}
