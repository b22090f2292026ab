//! Unit tests of `mod.rs`: the clothing temperature against Clause 4
//! eq. (2), its lockstep and air-temperature-swap variants bit for bit
//! against the scalar code, and the refusal of bad inputs.

use super::*;

#[test]
fn tcl_satisfies_clause4_eq2() {
    let ctx = PmvContext::new(22.0, 0.1, 60.0, 1.2, 0.5, 0.0);
    let tcl = ctx.clothing_surface_temperature_c(22.0);
    let icl = 0.155 * 0.5;
    // I_cl = 0.0775 m²K/W ≤ 0.078: the first branch of Clause 4, eq. (4).
    let fcl = 1.0 + 1.29 * icl;
    let hc = (2.38 * (tcl - 22.0f64).abs().powf(0.25)).max(12.1 * 0.1f64.sqrt());
    let rhs = 35.7
        - 0.028 * 1.2 * 58.15
        - icl * (3.96e-8 * fcl * ((tcl + 273.0).powi(4) - 295.0f64.powi(4)) + fcl * hc * (tcl - 22.0));
    assert!((tcl - rhs).abs() < 1e-9, "{tcl} vs {rhs}");
}

#[test]
fn skipping_natural_convection_only_where_it_cannot_win() {
    // Around the forced/natural threshold (h_cf/2.38)⁴ ≈ 6.68 K at
    // 0.1 m/s the shortcut must give the exact h_c of Clause 4 eq. (3)
    // (|d|^0.25 as √√|d|, as `natural_hc` takes it).
    let ctx = PmvContext::new(22.0, 0.1, 40.0, 1.2, 1.0, 0.0);
    let d0 = (12.1 * 0.1f64.sqrt() / 2.38).powi(4);
    let mut skipped = 0;
    for i in -2000..=2000 {
        let d = d0 * (1.0 + f64::from(i) * 1e-7);
        for sign in [1.0, -1.0] {
            let tcl = 22.0 + sign * d;
            let exact = (2.38 * (tcl - 22.0f64).abs().sqrt().sqrt()).max(ctx.hcf_w_m2k);
            assert_eq!(ctx.hc(tcl).to_bits(), exact.to_bits(), "d = {d}");
            if ctx.natural_hc(sign * d).is_none() {
                skipped += 1;
                assert!(2.38 * d.sqrt().sqrt() < ctx.hcf_w_m2k);
                assert!(2.38 * d.powf(0.25) < ctx.hcf_w_m2k);
            }
        }
    }
    assert!(skipped > 0);
}

#[test]
fn air_temperature_swap_and_lockstep_tcl_are_bit_exact() {
    let base = PmvContext::new(f64::NAN, 0.1, 40.0, 1.2, 1.45, 0.0);
    for ta in [-20.0, 3.3, 17.0, 19.600310013639614, 22.0, 29.9, 45.0] {
        let fresh = PmvContext::new(ta, 0.1, 40.0, 1.2, 1.45, 0.0);
        let swapped = base.with_air_temperature(ta);
        assert_eq!(format!("{fresh:?}"), format!("{swapped:?}"));
        for n in 1..=TCL_LANES {
            let tr: Vec<f64> = (0..n).map(|i| ta - 15.0 + 9.0 * i as f64).collect();
            let guesses = [f64::NAN, ta, 30.0, -5.0];
            let mut tcl: Vec<f64> = (0..n).map(|i| guesses[i % 4]).collect();
            let scalar: Vec<f64> = (0..n)
                .map(|i| fresh.clothing_surface_temperature_from_c(tr[i], tcl[i]))
                .collect();
            swapped.clothing_surface_temperatures_from_c(&tr, &mut tcl);
            for i in 0..n {
                assert_eq!(scalar[i].to_bits(), tcl[i].to_bits(), "ta {ta} lane {i}");
            }
        }
    }
}

#[test]
fn rejects_bad_inputs() {
    assert!(pmv_ppd(&PmvInputs::without_work(f64::NAN, 22.0, 0.1, 50.0, 1.2, 0.5)).is_err());
    assert!(pmv_ppd(&PmvInputs::without_work(22.0, 22.0, -0.1, 50.0, 1.2, 0.5)).is_err());
    assert!(pmv_ppd(&PmvInputs::without_work(22.0, 22.0, 0.1, 150.0, 1.2, 0.5)).is_err());
}

#[test]
fn ppd_minimum_is_five_percent() {
    assert!((ppd_from_pmv(0.0) - 5.0).abs() < 1e-12);
    assert!(ppd_from_pmv(1.0) > 25.0 && ppd_from_pmv(-1.0) > 25.0);
}

#[test]
fn still_air_and_no_clothing_are_finite() {
    for clo in [0.0, 0.05, 1.0, 2.5] {
        let r = pmv_ppd(&PmvInputs::without_work(20.0, 30.0, 0.0, 50.0, 1.2, clo)).unwrap();
        assert!(r.pmv.is_finite() && r.ppd_pct.is_finite());
    }
}
