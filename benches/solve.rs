//! Solve-time benchmarks (issue: one scenario, root method, radiant heaters
//! off ≤ 20 µs median; on with 30 passengers ≤ 200 µs; the paper's Matlab
//! takes 0.2 s). Run with `cargo bench --bench solve`.

use criterion::{Criterion, black_box, criterion_group, criterion_main};
use hvac_setpoint::cli::bench::winter;
use hvac_setpoint::comfort::pmv::PmvContext;
use hvac_setpoint::physics::model::BusModel;
use hvac_setpoint::solver::{Method, PmvWindow, RadiantChoice, SolveOptions, solve};

fn benches(c: &mut Criterion) {
    let model = BusModel::bundled();
    let window = PmvWindow::new(-0.5, 0.5).unwrap();
    let sc = winter();
    let mut g = c.benchmark_group("solve");
    for (name, radiant, method) in [
        ("root_rh_off", RadiantChoice::Off, Method::Root),
        ("root_rh_on_30pass", RadiantChoice::On, Method::Root),
        ("root_auto_30pass", RadiantChoice::Auto, Method::Root),
        ("optimize_auto_30pass", RadiantChoice::Auto, Method::Optimize),
    ] {
        let opts = SolveOptions { method, radiant };
        g.bench_function(name, |b| {
            b.iter(|| solve(&model, black_box(&sc), window, opts).unwrap())
        });
    }
    g.finish();
    c.bench_function("pmv_one_person", |b| {
        let ctx = PmvContext::new(21.0, 0.1, 40.0, 1.2, 1.2, 0.0);
        b.iter(|| ctx.pmv(black_box(17.0)))
    });
}

criterion_group! {
    name = solve_benches;
    config = Criterion::default().sample_size(50).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benches
}
criterion_main!(solve_benches);
