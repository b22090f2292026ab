//! The PMV kernel alone (issue 15): one `pmv_ppd` evaluation (ISO 7730
//! Clause 4, the clothing temperature by bracketed Newton) for a few
//! representative points, without the batch tool's parsing, formatting and
//! I/O, so that the kernel's share of a `pmv` batch row can be read off.
//! Run with `cargo bench --bench pmv`.

use criterion::{Criterion, black_box, criterion_group, criterion_main};
use hvac_setpoint::comfort::pmv::{PmvInputs, pmv_ppd};

/// Annex D Table D.1's first row (neutral, light clothing), a warm summer
/// cabin with air movement, a cold winter boarding point with heavy
/// clothing and a walking passenger outside the standard's ranges: the
/// Newton iteration takes different numbers of steps and both convection
/// branches of Clause 4 eq. (3) are taken.
const POINTS: [(f64, f64, f64, f64, f64, f64); 4] = [
    (22.0, 22.0, 0.1, 60.0, 1.2, 0.5),
    (28.0, 31.0, 0.4, 55.0, 1.1, 0.4),
    (12.0, 8.0, 0.05, 40.0, 1.4, 1.6),
    (30.0, 38.0, 1.2, 80.0, 3.5, 0.0),
];

fn benches(c: &mut Criterion) {
    let inputs: Vec<PmvInputs> = POINTS
        .iter()
        .map(|&(ta_c, tr_c, vel_m_s, rh_pct, met, clo)| PmvInputs::without_work(ta_c, tr_c, vel_m_s, rh_pct, met, clo))
        .collect();
    let mut i = 0usize;
    c.bench_function("pmv_ppd_one_evaluation", |b| {
        b.iter(|| {
            // Cycle through the points so no one branch pattern is learnt.
            i = (i + 1) % inputs.len();
            black_box(pmv_ppd(black_box(&inputs[i])).unwrap())
        })
    });
}

criterion_group! {
    name = pmv_benches;
    config = Criterion::default().sample_size(50).measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(pmv_benches);
