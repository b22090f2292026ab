//! The savings at equal annual PPD and with no hour worse, over every
//! shipped baseline and concept on the bundled year.

use super::*;

#[test]
fn optimal_setpoints_never_draw_more_at_equal_ppd_nor_with_no_hour_worse() {
    let r = full();
    let b = savings(r);
    assert!(b.failures.is_empty(), "{:?}", &b.failures[..b.failures.len().min(3)]);
    let shipped = BaselinesConfig::load(root().join("config/baselines.toml")).unwrap();
    assert_eq!(b.baselines.len(), shipped.baselines.len());
    assert_eq!(b.families.len(), 4);
    for base in &b.baselines {
        assert_eq!(base.families.len(), 4);
        for f in &base.families {
            let what = format!("{} / {}", base.name, f.family.label());
            let e = &f.equal_ppd;
            assert!(!e.beyond_front, "{what}: beyond the front");
            assert!(
                e.optimal_power_w <= f.baseline.mean_power_w,
                "{what}: at equal PPD the optimum draws {} W, the baseline {} W",
                e.optimal_power_w,
                f.baseline.mean_power_w
            );
            assert!(e.saving_pct >= 0.0 && e.saving_kwh_per_bus_year >= 0.0, "{what}");
            let n = &f.no_hour_worse;
            assert!(
                n.max_pmv_excess <= 1e-6,
                "{what}: an hour worse by {} PMV",
                n.max_pmv_excess
            );
            assert!(n.optimal_ppd_pct <= f.baseline.mean_ppd_pct + 1e-9, "{what}");
            assert!(n.saving_pct >= -1e-6, "{what}: {}", n.saving_pct);
            assert_eq!(f.baseline.hours as usize, r.set.scenarios.len(), "{what}");
        }
    }
    // Hour by hour: the optimum at the baseline's |PMV| never draws more.
    for (bi, base) in b.baselines.iter().enumerate() {
        for fi in 0..4 {
            for h in &b.hours {
                let (opt, bl) = (h.no_worse[bi][fi].unwrap(), h.baselines[bi][fi].unwrap());
                assert!(
                    opt.p_tot_w <= bl.p_tot_w + 1e-6 * bl.p_tot_w + 1e-3,
                    "{} / {fi}: {} W vs {} W",
                    base.name,
                    opt.p_tot_w,
                    bl.p_tot_w
                );
                assert!(opt.pmv.abs() <= bl.pmv.abs() + 1e-6);
            }
        }
    }
    // The heat pump's COP enters only the heating: where no baseline hour
    // heats past neutral, no heating can be saved with no hour worse, and
    // the saving is the same in watts for PTC-AC and HP-AC.
    let (fp, fh) = (family_index(b, Family::PtcAc), family_index(b, Family::HpAc));
    for (bi, base) in b.baselines.iter().enumerate() {
        let warm_heating = b
            .hours
            .iter()
            .filter(|h| h.baselines[bi][fh].is_some_and(|x| x.mode == Mode::Heating && x.pmv > 0.0))
            .count();
        let cooled_past_neutral = b
            .hours
            .iter()
            .filter(|h| h.baselines[bi][fh].is_some_and(|x| x.mode == Mode::Cooling && x.pmv < 0.0))
            .count();
        let watts = |f: usize| {
            let x = &base.families[f];
            x.baseline.mean_power_w - x.no_hour_worse.optimal_power_w
        };
        eprintln!(
            "{}: {warm_heating} heating hours above neutral, {cooled_past_neutral} cooling hours below; \
             saved with no hour worse {:.1} W (PTC-AC), {:.1} W (HP-AC)",
            base.name,
            watts(fp),
            watts(fh)
        );
        if warm_heating == 0 {
            assert!(
                (watts(fp) - watts(fh)).abs() <= 1e-6 * watts(fh).abs().max(1.0),
                "{}",
                base.name
            );
        }
    }
    // The energy per month adds up to the sum over the year's hours.
    for (bi, base) in b.baselines.iter().enumerate() {
        for f in &base.families {
            let months: f64 = f
                .baseline
                .heating_kwh_by_month
                .iter()
                .chain(&f.baseline.cooling_kwh_by_month)
                .sum();
            let fi = family_index(b, f.family);
            let direct: f64 = b
                .hours
                .iter()
                .map(|h| h.baselines[bi][fi].unwrap().p_tot_w)
                .sum::<f64>()
                / 1000.0;
            assert!(
                (months - direct).abs() <= 1e-6 * direct,
                "{}: {months} vs {direct} kWh",
                base.name
            );
        }
    }
}
