//! The setpoint curve derived from the table: between the table and the
//! worst baseline, the window kept on average, and as good from other
//! days.

use super::*;

#[test]
fn derived_curve_lies_between_the_table_and_the_worst_baseline() {
    let r = full();
    let b = savings(r);
    assert!(b.table_note.is_none(), "{:?}", b.table_note);
    let row = |kind: &str| b.side_by_side.iter().find(|x| x.kind == kind).unwrap();
    let (table, curve) = (row("table"), row("curve"));
    let baselines: Vec<_> = b.side_by_side.iter().filter(|x| x.kind == "baseline").collect();
    assert_eq!(baselines.len(), b.baselines.len());
    for (k, c) in curve.cells.iter().enumerate() {
        let t = &table.cells[k];
        let worst_excess = baselines
            .iter()
            .map(|x| x.cells[k].excess_over_front_pct)
            .fold(f64::NEG_INFINITY, f64::max);
        let worst_outside = baselines
            .iter()
            .map(|x| x.cells[k].mean_pmv_outside_window)
            .fold(f64::NEG_INFINITY, f64::max);
        let fam = c.family.label();
        // No worse than the worst shipped baseline: in energy at equal
        // annual mean PPD and in comfort hour by hour.
        assert!(
            c.excess_over_front_pct <= worst_excess,
            "{fam}: curve {} % over the front, worst baseline {worst_excess} %",
            c.excess_over_front_pct
        );
        assert!(c.mean_pmv_outside_window <= worst_outside, "{fam}");
        assert!(
            c.share_outside_window_by_0_1
                <= baselines
                    .iter()
                    .map(|x| x.cells[k].share_outside_window_by_0_1)
                    .fold(0.0, f64::max)
        );
        // No better than the table hour by hour: the table keeps each hour
        // closer to the window.
        assert!(
            t.mean_pmv_outside_window <= c.mean_pmv_outside_window,
            "{fam}: table {} vs curve {} mean PMV outside the window",
            t.mean_pmv_outside_window,
            c.mean_pmv_outside_window
        );
        assert!(t.share_outside_window_by_0_1 <= c.share_outside_window_by_0_1, "{fam}");
        eprintln!(
            "{fam}: over the front at equal PPD: table {:+.2} %, curve {:+.2} %, worst baseline {:+.2} %; \
             mean PMV outside window {}: table {:.4}, curve {:.4}, worst baseline {:.4}",
            t.excess_over_front_pct,
            c.excess_over_front_pct,
            worst_excess,
            b.window_name,
            t.mean_pmv_outside_window,
            c.mean_pmv_outside_window,
            worst_outside
        );
    }
}

#[test]
fn derived_curve_keeps_the_window_on_average_with_the_least_heating_and_cooling() {
    let r = quick();
    let b = savings(r);
    let model = &r.concepts[1].model;
    let scenarios = &r.set.scenarios;
    let w = b.window;
    let breakpoints: Vec<f64> = b.curve.bins.iter().map(|x| x.t_amb_c).collect();
    // Each bin again, by the definition: the hours nearest to its
    // breakpoint, the mean PMV of those the optimum heats (cools) with the
    // cabin held at a constant setpoint.
    let mut checked = 0;
    for bin in &b.curve.bins {
        let ks: Vec<usize> = (0..scenarios.len())
            .filter(|&k| {
                let t = scenarios[k].scenario.t_amb_c;
                let d = (t - bin.t_amb_c).abs();
                breakpoints
                    .iter()
                    .all(|&o| o == bin.t_amb_c || (t - o).abs() > d || ((t - o).abs() == d && o > bin.t_amb_c))
                    && b.window_hours[k].is_some()
            })
            .collect();
        assert_eq!(ks.len(), bin.hours, "bin {}", bin.t_amb_c);
        let mean = |t: f64, heat: bool| {
            let mut v = Vec::new();
            for &k in &ks {
                let wh = b.window_hours[k].as_ref().unwrap();
                let needs = if heat {
                    wh.passive.pmv < w.min
                } else {
                    wh.passive.pmv > w.max
                };
                if !needs {
                    continue;
                }
                let sv = ScenarioSolver::new(model, &scenarios[k].scenario).unwrap();
                let held = if heat {
                    wh.passive.t_cab_c < t
                } else {
                    wh.passive.t_cab_c > t
                };
                v.push(if held {
                    sv.at_t_cab(t, false).unwrap().pmv
                } else {
                    wh.passive.pmv
                });
            }
            v.iter().sum::<f64>() / v.len() as f64
        };
        if bin.heating_hours > 0 {
            assert!(
                mean(bin.heating_setpoint_c, true) >= w.min - 1e-9,
                "bin {}",
                bin.t_amb_c
            );
            assert!(
                mean(bin.heating_setpoint_c - 0.02, true) < w.min,
                "bin {}: not the least",
                bin.t_amb_c
            );
            checked += 1;
        }
        if bin.cooling_hours > 0 && !bin.clash {
            assert!(
                mean(bin.cooling_setpoint_c, false) <= w.max + 1e-9,
                "bin {}",
                bin.t_amb_c
            );
            assert!(
                mean(bin.cooling_setpoint_c + 0.02, false) > w.max,
                "bin {}: not the highest",
                bin.t_amb_c
            );
            checked += 1;
        }
    }
    assert!(checked >= 10, "{checked} bin sides checked");
    // The same derivation from scratch reproduces the study's curve.
    let again = curve::derive(
        model,
        scenarios,
        &curve::window_hours(model, scenarios, w),
        &b.window_name,
        w,
        &breakpoints,
    )
    .unwrap();
    assert_eq!(again.curve(), b.curve.curve());
}

#[test]
fn a_curve_derived_from_other_days_does_as_well_as_the_table() {
    // Derive the curve from the even days of the year, apply it on the odd
    // days, and compare there with the curve derived from the odd days
    // themselves, the exact optimum and the table (HP-AC, window B).
    use chrono::Datelike;
    use hvac_setpoint::study::savings::all_windows;
    use hvac_setpoint::study::savings::hourly::curve_hours;
    use hvac_setpoint::study::savings::policies::{PolicyStats, price};
    let r = full();
    let b = savings(r);
    let fi = family_index(b, Family::HpAc);
    let fam = &b.families[fi];
    let model = &r.concepts[1].model;
    let w = b.window;
    let breakpoints: Vec<f64> = (0..27).map(|i| -25.0 + 2.5 * i as f64).collect();
    let (even, odd): (Vec<usize>, Vec<usize>) =
        (0..r.set.scenarios.len()).partition(|&k| r.set.scenarios[k].local.ordinal().is_multiple_of(2));
    let pick = |ks: &[usize]| ks.iter().map(|&k| r.set.scenarios[k].clone()).collect::<Vec<_>>();
    let (sc_even, sc_odd) = (pick(&even), pick(&odd));
    let wh_even: Vec<_> = even.iter().map(|&k| b.window_hours[k].clone()).collect();
    let wh_odd: Vec<_> = odd.iter().map(|&k| b.window_hours[k].clone()).collect();
    let from_even = curve::derive(model, &sc_even, &wh_even, "B", w, &breakpoints).unwrap();
    let from_odd = curve::derive(model, &sc_odd, &wh_odd, "B", w, &breakpoints).unwrap();
    // The odd days' front over every window.
    let levels = &r.half_widths;
    let level_hours: Vec<_> = sc_odd
        .iter()
        .map(|s| all_windows::level_hour(&ScenarioSolver::new(model, &s.scenario).unwrap(), levels).ok())
        .collect();
    let front = all_windows::front(&all_windows::window_points(&sc_odd, &level_hours, levels, fam));
    let summary = |hours: &mut dyn Iterator<Item = (u32, hvac_setpoint::study::savings::policies::Hour)>| {
        let mut st = PolicyStats::default();
        let mut far = 0usize;
        for (month, h) in hours {
            st.add(month, &h);
            far += usize::from(h.pmv < w.min - 0.1 || h.pmv > w.max + 0.1);
        }
        let (p, ppd) = (st.p_tot_w.annual(), st.ppd_pct.annual());
        (p, ppd, all_windows::excess_over_front_pct(&front, p, ppd), far)
    };
    let applied = |c: &curve::DerivedCurve| {
        let hs = curve_hours(model, &c.curve(), std::slice::from_ref(fam), &sc_odd);
        summary(&mut sc_odd.iter().zip(hs).map(|(s, h)| (s.month, h.unwrap()[0])))
    };
    let (oos, ins) = (applied(&from_even), applied(&from_odd));
    let opt = summary(&mut sc_odd.iter().zip(&wh_odd).map(|(s, h)| {
        (
            s.month,
            price(&h.as_ref().unwrap().optimum, &fam.cop, s.scenario.t_amb_c),
        )
    }));
    eprintln!(
        "odd days, HP-AC: curve from the even days {:.1} W, {:.3} % PPD, {:+.2} % over the front; from the odd \
         days {:.1} W, {:.3} %, {:+.2} %; optimum {:.1} W, {:.3} %, {:+.2} %",
        oos.0, oos.1, oos.2, ins.0, ins.1, ins.2, opt.0, opt.1, opt.2
    );
    assert_eq!(
        oos.3, 0,
        "hours more than 0.1 PMV outside window B with the curve of the other days"
    );
    // Fitted to other days, the curve is still no further above the front
    // than the table (which is fitted to no year) on the same days.
    let table = summary(
        &mut odd
            .iter()
            .map(|&k| (r.set.scenarios[k].month, b.hours[k].table[fi].unwrap())),
    );
    eprintln!(
        "odd days, HP-AC: table {:.1} W, {:.3} %, {:+.2} %",
        table.0, table.1, table.2
    );
    assert!(
        oos.2 <= table.2,
        "curve {:+.2} % vs table {:+.2} % over the front",
        oos.2,
        table.2
    );
}
