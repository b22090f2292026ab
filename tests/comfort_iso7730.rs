//! Acceptance tests of the PMV/PPD implementation against EN ISO 7730:2005:
//! the worked values of Annex D, Table D.1, an independent implementation
//! (the `thermalcomfort` crate, a port of pythermalcomfort, with its output
//! rounding and its NaN-outside-the-ranges behaviour turned off), and the
//! physics of Clause 4 (PMV rises with the air and the mean radiant
//! temperature). The same table also goes through the `pmv` batch tool.

use hvac_setpoint::comfort::batch::run_pmv_batch;
use hvac_setpoint::comfort::pmv::{PmvInputs, pmv_ppd, ppd_from_pmv, within_iso_ranges};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thermalcomfort::models::pmv::{Iso7730Model, PmvPpdInputs, PmvPpdIsoOptions, pmv_ppd_iso};
use thermalcomfort::{ClothingInsulation, Humidity, MetabolicRate, Speed, Temperature};

/// EN ISO 7730:2005 Table D.1 rows: (t_a °C, t_r °C, v_ar m/s, RH %, met,
/// clo, PMV, PPD %). Row 7 is printed as PMV 0.50 in the standard, a known
/// misprint: independent codes (pythermalcomfort, the CBE comfort tool) and
/// the table's own PPD of 8 % give 0.36.
const TABLE_D1: [[f64; 8]; 13] = [
    [22.0, 22.0, 0.1, 60.0, 1.2, 0.5, -0.75, 17.0],
    [27.0, 27.0, 0.1, 60.0, 1.2, 0.5, 0.77, 17.0],
    [27.0, 27.0, 0.3, 60.0, 1.2, 0.5, 0.44, 9.0],
    [23.5, 25.5, 0.1, 60.0, 1.2, 0.5, -0.01, 5.0],
    [23.5, 25.5, 0.3, 60.0, 1.2, 0.5, -0.55, 11.0],
    [19.0, 19.0, 0.1, 40.0, 1.2, 1.0, -0.60, 13.0],
    [23.5, 23.5, 0.1, 40.0, 1.2, 1.0, 0.36, 8.0],
    [23.5, 23.5, 0.3, 40.0, 1.2, 1.0, 0.12, 5.0],
    [23.0, 21.0, 0.1, 40.0, 1.2, 1.0, 0.05, 5.0],
    [23.0, 21.0, 0.3, 40.0, 1.2, 1.0, -0.16, 6.0],
    [22.0, 22.0, 0.1, 60.0, 1.6, 0.5, 0.05, 5.0],
    [27.0, 27.0, 0.1, 60.0, 1.6, 0.5, 1.17, 34.0],
    [27.0, 27.0, 0.3, 60.0, 1.6, 0.5, 0.95, 24.0],
];

#[test]
fn reproduces_iso7730_table_d1() {
    let mut failures = Vec::new();
    for (n, row) in TABLE_D1.iter().enumerate() {
        let [ta, tr, v, rh, met, clo, pmv_table, ppd_table] = *row;
        let r = pmv_ppd(&PmvInputs::without_work(ta, tr, v, rh, met, clo)).unwrap();
        let d_pmv = r.pmv - pmv_table;
        let d_ppd = r.ppd_pct - ppd_table;
        // The table's PPD is that of its printed, rounded PMV, to integer
        // percent; show how far each is from the standard's own eq. (5).
        println!(
            "row {:2}: PMV {:+.4} (table {:+.2}, Δ {:+.4}), PPD {:6.3} (table {:2}, Δ {:+.3}; \
             eq. 5 of the printed PMV {:.3})",
            n + 1,
            r.pmv,
            pmv_table,
            d_pmv,
            r.ppd_pct,
            ppd_table,
            d_ppd,
            ppd_from_pmv(pmv_table)
        );
        if d_pmv.abs() > 0.01 || d_ppd.abs() > 0.5 {
            failures.push(n + 1);
        }
    }
    assert!(failures.is_empty(), "rows outside ±0.01 PMV / ±0.5 PPD: {failures:?}");
}

#[test]
fn batch_tool_reproduces_table_d1() {
    let mut csv = String::from("ta,tr,vel,rh,met,clo\n");
    for row in &TABLE_D1 {
        let f: Vec<String> = row[..6].iter().map(f64::to_string).collect();
        csv.push_str(&f.join(","));
        csv.push('\n');
    }
    let mut out = Vec::new();
    let summary = run_pmv_batch(csv.as_bytes(), &mut out).unwrap();
    assert_eq!(summary.rows, TABLE_D1.len());
    assert_eq!(summary.outside_iso_ranges, 0);
    let out = String::from_utf8(out).unwrap();
    let mut lines = out.lines();
    assert_eq!(lines.next(), Some("pmv,ppd"));
    for (row, line) in TABLE_D1.iter().zip(lines) {
        let v: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        assert!((v[0] - row[6]).abs() <= 0.01, "{line} vs {row:?}");
        assert!((v[1] - row[7]).abs() <= 0.5, "{line} vs {row:?}");
        // Unrounded: the exact value of the library, bit for bit.
        let r = pmv_ppd(&PmvInputs::without_work(row[0], row[1], row[2], row[3], row[4], row[5])).unwrap();
        assert_eq!((v[0], v[1]), (r.pmv, r.ppd_pct));
    }
}

/// The oracle: `thermalcomfort` 4.6 `pmv_ppd_iso` (pythermalcomfort's
/// `pmv_ppd_iso`), unrounded and without its range limits.
fn oracle_pmv(inp: &PmvInputs) -> f64 {
    pmv_ppd_iso(
        PmvPpdInputs {
            tdb: Temperature::from_celsius(inp.ta_c),
            tr: Temperature::from_celsius(inp.tr_c),
            vr: Speed::from_meters_per_second(inp.vel_m_s),
            rh: Humidity::from_percent(inp.rh_pct),
            met: MetabolicRate::from_met(inp.met),
            clo: ClothingInsulation::from_clo(inp.clo),
        },
        PmvPpdIsoOptions {
            wme: MetabolicRate::from_met(0.0),
            model: Iso7730Model::Iso77302005,
            limit_inputs: false,
            round_output: false,
        },
    )
    .pmv
}

/// Random points inside the ISO 7730 Clause 4 ranges (and −2 ≤ PMV ≤ 2).
fn random_iso_points(n: usize, seed: u64) -> Vec<PmvInputs> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut points = Vec::with_capacity(n);
    while points.len() < n {
        let inp = PmvInputs::without_work(
            rng.gen_range(10.0..=30.0),
            rng.gen_range(10.0..=40.0),
            rng.gen_range(0.0..=1.0),
            rng.gen_range(0.0..=100.0),
            rng.gen_range(0.8..=4.0),
            rng.gen_range(0.0..=2.0),
        );
        let pmv = pmv_ppd(&inp).unwrap().pmv;
        if within_iso_ranges(&inp, pmv) {
            points.push(inp);
        }
    }
    points
}

/// ISO 7730:2005 Annex D, the BASIC program transcribed line by line (a
/// damped fixed-point iteration for x = (t_cl + 273)/100), with its stopping
/// threshold `eps` (the standard's is 0.00015) and a choice of first guess:
/// the 2005 listing's t_cla = t_aa + (35.5 − t_a)/(3.5·I_cl + 0.1), or the
/// corrected 2025 one, t_aa + (35.5 − t_a)/(3.5·(6.45·I_cl + 0.1)), which
/// the oracle uses.
fn annex_d_pmv(inp: &PmvInputs, eps: f64, start_2025: bool) -> f64 {
    let (ta, tr, var, rh, met, clo) = (inp.ta_c, inp.tr_c, inp.vel_m_s, inp.rh_pct, inp.met, inp.clo);
    let pa = rh * 10.0 * (16.6536 - 4030.183 / (ta + 235.0)).exp();
    let icl = 0.155 * clo;
    let m = met * 58.15;
    let mw = m; // W = 0
    let fcl = if icl <= 0.078 {
        1.0 + 1.29 * icl
    } else {
        1.05 + 0.645 * icl
    };
    let hcf = 12.1 * var.sqrt();
    let taa = ta + 273.0;
    let tra = tr + 273.0;
    let tcla = if start_2025 {
        taa + (35.5 - ta) / (3.5 * (6.45 * icl + 0.1))
    } else {
        taa + (35.5 - ta) / (3.5 * icl + 0.1)
    };
    let p1 = icl * fcl;
    let p2 = p1 * 3.96;
    let p3 = p1 * 100.0;
    let p4 = p1 * taa;
    let p5 = 308.7 - 0.028 * mw + p2 * (tra / 100.0).powi(4);
    let mut xn = tcla / 100.0;
    let mut xf = tcla / 50.0;
    let mut hc;
    let mut n = 0;
    loop {
        xf = (xf + xn) / 2.0;
        let hcn = 2.38 * (100.0 * xf - taa).abs().powf(0.25);
        hc = if hcf > hcn { hcf } else { hcn };
        xn = (p5 + p4 * hc - p2 * xf.powi(4)) / (100.0 + p3 * hc);
        n += 1;
        assert!(n < 100_000, "Annex D iteration did not converge for {inp:?}");
        if (xn - xf).abs() <= eps {
            break;
        }
    }
    let tcl = 100.0 * xn - 273.0;
    let hl1 = 3.05 * 0.001 * (5733.0 - 6.99 * mw - pa);
    let hl2 = if mw > 58.15 { 0.42 * (mw - 58.15) } else { 0.0 };
    let hl3 = 1.7 * 0.00001 * m * (5867.0 - pa);
    let hl4 = 0.0014 * m * (34.0 - ta);
    let hl5 = 3.96 * fcl * (xn.powi(4) - (tra / 100.0).powi(4));
    let hl6 = fcl * hc * (tcl - ta);
    let ts = 0.303 * (-0.036 * m).exp() + 0.028;
    ts * (mw - hl1 - hl2 - hl3 - hl4 - hl5 - hl6)
}

/// Agreement with the independent implementation, and where the remaining
/// difference comes from.
///
/// The oracle, like Annex D, stops its damped iteration for t_cl/100 once
/// two iterates differ by less than 0.00015, i.e. 0.015 K. The iteration
/// map's slope g′ lies in (−1, 0), so the last iterate can still be up to
/// |g′|/(1 − g′)·0.015 K < 0.0075 K from the root, and PMV changes with t_cl
/// at ts·f_cl·(h_r + h_c), up to 0.085·1.25·(4.7 + 12.1) ≈ 1.8 per K at
/// 0.8 met, 2 clo and 1 m/s: an a-priori bound of ~0.013 PMV. Observed over
/// the ISO ranges: max ≈ 5e-3 (at low met, high clo, fast air), mean ≈ 1e-3.
/// The test therefore allows 0.01 (the resolution of Table D.1), and then
/// shows that the whole difference is that stopping rule: a transcription of
/// Annex D with the oracle's settings reproduces the oracle to 1e-9, and the
/// same transcription iterated to convergence (eps = 1e-13) reproduces our
/// full-precision Newton solution to 1e-9.
#[test]
fn agrees_with_thermalcomfort_oracle() {
    let points = random_iso_points(4000, 0x7730);
    let mut max_diff: f64 = 0.0;
    let mut worst = points[0];
    let mut sum_diff = 0.0;
    let mut max_mirror_vs_oracle: f64 = 0.0;
    let mut max_converged_vs_ours: f64 = 0.0;
    for inp in &points {
        let ours = pmv_ppd(inp).unwrap().pmv;
        let theirs = oracle_pmv(inp);
        assert!(theirs.is_finite(), "oracle gave {theirs} for {inp:?}");
        let d = (ours - theirs).abs();
        sum_diff += d;
        if d > max_diff {
            max_diff = d;
            worst = *inp;
        }
        max_mirror_vs_oracle = max_mirror_vs_oracle.max((annex_d_pmv(inp, 0.00015, true) - theirs).abs());
        max_converged_vs_ours = max_converged_vs_ours.max((annex_d_pmv(inp, 1e-13, false) - ours).abs());
    }
    println!(
        "oracle: max |ΔPMV| = {max_diff:.3e} at {worst:?}, mean {:.3e} over {} points; \
         Annex D transcription vs oracle {max_mirror_vs_oracle:.1e}, \
         converged Annex D vs ours {max_converged_vs_ours:.1e}",
        sum_diff / points.len() as f64,
        points.len()
    );
    assert!(max_diff <= 0.01, "max |ΔPMV| = {max_diff} at {worst:?}");
    assert!(sum_diff / (points.len() as f64) < 2e-3);
    assert!(max_mirror_vs_oracle < 1e-9, "{max_mirror_vs_oracle}");
    assert!(max_converged_vs_ours < 1e-9, "{max_converged_vs_ours}");
}

/// The oracle reproduces the table as well (so the table rows and the
/// oracle are consistent references, and the crate is set up right).
#[test]
fn oracle_on_table_d1() {
    for row in &TABLE_D1 {
        let inp = PmvInputs::without_work(row[0], row[1], row[2], row[3], row[4], row[5]);
        let ours = pmv_ppd(&inp).unwrap().pmv;
        let theirs = oracle_pmv(&inp);
        assert!((ours - theirs).abs() < 0.01, "{row:?}: {ours} vs {theirs}");
        assert!((theirs - row[6]).abs() <= 0.01, "{row:?}: oracle {theirs}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Clause 4: a warmer air or a warmer radiant environment lowers every
    /// dry heat loss, so the PMV rises strictly with t_a and with t_r.
    #[test]
    fn pmv_increases_with_air_and_radiant_temperature(
        ta in 10.0f64..30.0,
        tr in 10.0f64..40.0,
        vel in 0.0f64..1.0,
        rh in 0.0f64..100.0,
        met in 0.8f64..4.0,
        clo in 0.0f64..2.0,
        dt in 0.01f64..5.0,
    ) {
        let p = |ta: f64, tr: f64| pmv_ppd(&PmvInputs::without_work(ta, tr, vel, rh, met, clo)).unwrap().pmv;
        let base = p(ta, tr);
        prop_assert!(p(ta + dt, tr) > base, "t_a: {} -> {}", base, p(ta + dt, tr));
        prop_assert!(p(ta, tr + dt) > base, "t_r: {} -> {}", base, p(ta, tr + dt));
    }
}
