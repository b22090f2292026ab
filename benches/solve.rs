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
    // The cabin's water and CO2 balances at one state (a humid summer
    // hour, wet coil): the cost a solve with them would add per
    // evaluation.
    c.bench_function("cabin_air_balance_wet_coil", |b| {
        let inp = hvac_setpoint::physics::cabin_air::AirInputs {
            t_amb_c: 30.0,
            rh_amb: 0.6,
            p_pa: 101_325.0,
            t_cab_c: 24.0,
            passengers: 50.0,
            met: 1.2,
            a_du_m2: 1.79,
            v_fresh_m3_h: 750.0,
            v_leak_m3_h: 50.0,
            v_door_m3_h: 300.0,
            v_coil_m3_h: 6000.0,
            q_hvac_w: -12_000.0,
            latent_into_hvac: false,
            bypass_factor: 0.1,
            rho_kg_per_m3: 1.25,
            c_p_j_per_kgk: 1005.0,
            co2_l_h_per_passenger: 17.0,
            co2_outdoor_ppm: 420.0,
        };
        b.iter(|| hvac_setpoint::physics::cabin_air::solve(black_box(&inp)))
    });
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
