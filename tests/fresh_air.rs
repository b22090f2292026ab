//! Demand-controlled fresh air (`[cabin_air] fresh_air = "demand"`,
//! `solver::fresh_air`): the flow chosen with the setpoints is the least
//! power a sweep of the flow finds among the flows that keep CO2 within
//! its limit, root finding and optimisation choose the same, heating takes
//! no more outdoor air than CO2 asks, and dry, mild outdoor air cools a
//! sunny, full cabin for free.

use hvac_setpoint::dynamic::run::DynamicBus;
use hvac_setpoint::hvac::HvacSystem;
use hvac_setpoint::physics::cabin_air_config::AirOverride;
use hvac_setpoint::physics::cabin_air_config::{FreshAir, Humidity};
use hvac_setpoint::physics::config::BusConfig;
use hvac_setpoint::physics::model::{BusModel, Scenario};
use hvac_setpoint::solver::{self, Method, PmvWindow, RadiantChoice, SolveOptions, solve, solve_with_air};

fn fresh(v_m3_h: f64) -> AirOverride {
    AirOverride::default().with_fresh_air(v_m3_h)
}
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The bundled bus with the water balance and demand control, 5 m³/h per
/// passenger as the least (so that CO2, not the rate, is often the floor).
fn demand_bus(rh_amb_pct: f64) -> BusModel {
    let mut cfg = BusConfig::bundled();
    let a = cfg.cabin_air.as_mut().expect("the bundled bus has [cabin_air]");
    a.humidity = Humidity::Balance;
    a.fresh_air = FreshAir::Demand;
    a.fresh_air_demand_min_m3_h_per_passenger = 5.0;
    a.leakage_m3_h = 40.0;
    a.rh_amb_pct = rh_amb_pct;
    cfg.validate(std::path::Path::new("test")).unwrap();
    BusModel::new(cfg).unwrap()
}

fn opts(method: Method) -> SolveOptions {
    SolveOptions {
        method,
        radiant: RadiantChoice::Auto,
    }
}

fn random_scenario(rng: &mut ChaCha8Rng) -> Scenario {
    let altitude: f64 = rng.gen_range(-10.0..70.0);
    Scenario {
        t_amb_c: rng.gen_range(-15.0..36.0),
        dni_w_m2: if altitude > 0.0 { rng.gen_range(0.0..900.0) } else { 0.0 },
        dhi_w_m2: if altitude > 0.0 { rng.gen_range(0.0..300.0) } else { 0.0 },
        sun_altitude_deg: altitude,
        passengers: rng.gen_range(0.0..140.0f64).round(),
        door_open_frac: rng.gen_range(0.0..0.4),
        zeta_sh: rng.gen_range(0.0..0.8),
    }
}

fn co2_ppm(m: &BusModel, sc: &Scenario, s: &solver::State) -> f64 {
    solver::cabin_air(m, sc, s)
        .and_then(|r| r.co2_ppm)
        .unwrap_or(f64::INFINITY)
}

#[test]
fn the_chosen_flow_is_the_least_power_of_a_sweep_within_the_co2_limit() {
    let mut rng = ChaCha8Rng::seed_from_u64(24);
    let (mut co2_bound, mut free_cooling, mut checked) = (0, 0, 0);
    for _ in 0..60 {
        let m = demand_bus(rng.gen_range(20.0..80.0));
        let a = m.config.cabin_air.clone().unwrap();
        let sc = random_scenario(&mut rng);
        let Ok(chosen) = solve(&m, &sc, PmvWindow::DEFAULT, opts(Method::Root)) else {
            continue;
        };
        let best = chosen.best;
        let v_min = a.fresh_air_m3_h(sc.passengers);
        let co2 = co2_ppm(&m, &sc, &best);
        assert!(best.v_fresh_m3_h >= v_min - 1e-9 && best.v_fresh_m3_h <= a.fresh_air_max_m3_h + 1e-9);
        // The limit holds unless even the unit's most air cannot hold it.
        let at_max = (best.v_fresh_m3_h - a.fresh_air_max_m3_h).abs() < 1e-9;
        assert!(
            co2 <= a.co2_limit_ppm + 1e-9 || at_max,
            "{sc:?}: {co2} ppm at {} m³/h",
            best.v_fresh_m3_h
        );
        // Nothing in a 60-point sweep that keeps the limit is cheaper.
        let mut sweep_min_w = f64::INFINITY;
        for k in 0..=60 {
            let v = v_min + (a.fresh_air_max_m3_h - v_min) * k as f64 / 60.0;
            if let Ok(s) = solve_with_air(&m, &sc, PmvWindow::DEFAULT, opts(Method::Root), fresh(v))
                && co2_ppm(&m, &sc, &s.best) <= a.co2_limit_ppm
            {
                sweep_min_w = sweep_min_w.min(s.best.p_tot_w);
            }
        }
        assert!(
            best.p_tot_w <= sweep_min_w + 1e-6 * sweep_min_w.abs() + 1e-3,
            "{sc:?}: chose {} m³/h at {} W, a sweep found {} W",
            best.v_fresh_m3_h,
            best.p_tot_w,
            sweep_min_w
        );
        checked += 1;
        if best.v_fresh_m3_h > v_min + 1.0 && (co2 - a.co2_limit_ppm).abs() < 0.5 {
            co2_bound += 1;
        }
        if best.v_fresh_m3_h > v_min + 1.0 && co2 < a.co2_limit_ppm - 1.0 {
            free_cooling += 1;
        }
    }
    eprintln!("{checked} scenarios: {co2_bound} held at the CO2 limit, {free_cooling} with more air for free cooling");
    assert!(checked >= 50, "only {checked} of 60 scenarios solved");
    assert!(
        co2_bound >= 5 && free_cooling >= 1,
        "{co2_bound} at the CO2 limit, {free_cooling} free cooling"
    );
}

#[test]
fn root_finding_and_optimisation_choose_the_same_flow() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let m = demand_bus(50.0);
    let mut n = 0;
    for _ in 0..30 {
        let sc = random_scenario(&mut rng);
        let (Ok(r), Ok(o)) = (
            solve(&m, &sc, PmvWindow::DEFAULT, opts(Method::Root)),
            solve(&m, &sc, PmvWindow::DEFAULT, opts(Method::Optimize)),
        ) else {
            continue;
        };
        let (r, o) = (r.best, o.best);
        assert!(
            (r.p_tot_w - o.p_tot_w).abs() <= 1e-6 * r.p_tot_w.abs() + 1e-2,
            "{sc:?}: {} W vs {} W",
            r.p_tot_w,
            o.p_tot_w
        );
        // Where power does not depend on the flow (a passive stretch) two
        // flows may be equally good; otherwise the same flow.
        if r.p_tot_w > 1.0 {
            assert!(
                (r.v_fresh_m3_h - o.v_fresh_m3_h).abs() < 0.5,
                "{sc:?}: {} vs {}",
                r.v_fresh_m3_h,
                o.v_fresh_m3_h
            );
        }
        n += 1;
    }
    assert!(n >= 25, "{n}");
}

#[test]
fn heating_takes_the_least_air_that_holds_the_co2_limit() {
    let m = demand_bus(80.0);
    let a = m.config.cabin_air.clone().unwrap();
    let sc = Scenario {
        t_amb_c: -10.0,
        dni_w_m2: 0.0,
        dhi_w_m2: 0.0,
        sun_altitude_deg: -10.0,
        passengers: 80.0,
        door_open_frac: 0.05,
        zeta_sh: 0.5,
    };
    let demand = solve(&m, &sc, PmvWindow::DEFAULT, opts(Method::Root)).unwrap().best;
    let co2 = co2_ppm(&m, &sc, &demand);
    // 5 m³/h each leaves CO2 far above the limit: the flow rises until it
    // meets it, and not beyond (every m³ of winter air costs heat).
    let at_min = solve_with_air(&m, &sc, PmvWindow::DEFAULT, opts(Method::Root), fresh(400.0))
        .unwrap()
        .best;
    assert!(co2_ppm(&m, &sc, &at_min) > a.co2_limit_ppm + 300.0);
    assert!((co2 - a.co2_limit_ppm).abs() < 0.5, "{co2} ppm");
    assert!(demand.v_fresh_m3_h > 400.0 && demand.p_tot_w > at_min.p_tot_w);
    let more = solve_with_air(
        &m,
        &sc,
        PmvWindow::DEFAULT,
        opts(Method::Root),
        fresh(demand.v_fresh_m3_h + 50.0),
    )
    .unwrap()
    .best;
    assert!(more.p_tot_w > demand.p_tot_w);
    // 17 L/h · 80 / (1,500 − 420 ppm) = 1,259 m³/h of all outdoor air; the
    // unit's share is that less the leakage and the doors' exchange.
    let report = solver::cabin_air(&m, &sc, &demand).unwrap();
    let total_m3_h = report.fresh_air_m3_h + report.door_air_m3_h;
    assert!((total_m3_h - 17e-3 * 80.0 / 1080e-6).abs() < 1.0, "{total_m3_h} m³/h");
}

#[test]
fn dry_mild_air_cools_a_sunny_full_cabin_for_free() {
    let m = demand_bus(40.0);
    let sc = Scenario {
        t_amb_c: 20.0,
        dni_w_m2: 700.0,
        dhi_w_m2: 120.0,
        sun_altitude_deg: 50.0,
        passengers: 100.0,
        door_open_frac: 0.05,
        zeta_sh: 0.2,
    };
    let demand = solve(&m, &sc, PmvWindow::DEFAULT, opts(Method::Root)).unwrap().best;
    let a = m.config.cabin_air.clone().unwrap();
    let least = solve_with_air(
        &m,
        &sc,
        PmvWindow::DEFAULT,
        opts(Method::Root),
        fresh(a.fresh_air_m3_h(100.0)),
    )
    .unwrap()
    .best;
    assert!(least.p_tot_w > 500.0, "{}", least.p_tot_w);
    assert!(
        demand.v_fresh_m3_h > least.v_fresh_m3_h + 500.0,
        "{}",
        demand.v_fresh_m3_h
    );
    assert!(
        demand.p_tot_w < 0.7 * least.p_tot_w,
        "{} vs {} W",
        demand.p_tot_w,
        least.p_tot_w
    );
}

#[test]
fn the_dynamic_bus_runs_demand_control() {
    let mut cfg = BusConfig::bundled();
    cfg.cabin_air.as_mut().unwrap().fresh_air = FreshAir::Demand;
    let m = BusModel::new(cfg).unwrap();
    let hvac = HvacSystem::from_bus(&m.config, m.config.hvac.heating);
    assert!(DynamicBus::new(&m, &hvac, PmvWindow::DEFAULT).is_ok());
}

#[test]
fn demand_never_costs_more_than_a_fixed_rate_that_holds_the_co2_limit() {
    // Demand control may take any flow from its minimum up; where the
    // fixed rate (15 m³/h each) is within the CO2 limit it is one of them.
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let mut cfg = BusConfig::bundled();
    let a = cfg.cabin_air.as_mut().unwrap();
    a.humidity = Humidity::Balance;
    a.fresh_air = FreshAir::Fixed;
    let fixed = BusModel::new(cfg.clone()).unwrap();
    cfg.cabin_air.as_mut().unwrap().fresh_air = FreshAir::Demand;
    let demand = BusModel::new(cfg).unwrap();
    let (mut compared, mut cheaper) = (0, 0);
    for _ in 0..60 {
        let sc = random_scenario(&mut rng);
        let rh = AirOverride::weather(Some(rng.gen_range(10.0..95.0)), None);
        let (Ok(f), Ok(d)) = (
            solve_with_air(&fixed, &sc, PmvWindow::DEFAULT, opts(Method::Root), rh),
            solve_with_air(&demand, &sc, PmvWindow::DEFAULT, opts(Method::Root), rh),
        ) else {
            continue;
        };
        let co2 = solver::cabin_air_with(&fixed, &sc, &f.best, &rh).and_then(|r| r.co2_ppm);
        if co2.is_some_and(|c| c <= 1500.0) {
            assert!(
                d.best.p_tot_w <= f.best.p_tot_w * (1.0 + 1e-6) + 1e-3,
                "{sc:?}: demand {} W, fixed {} W",
                d.best.p_tot_w,
                f.best.p_tot_w
            );
            compared += 1;
            cheaper += usize::from(d.best.p_tot_w < 0.99 * f.best.p_tot_w);
        }
    }
    assert!(
        compared >= 30 && cheaper >= 10,
        "{compared} compared, {cheaper} cheaper by 1 %"
    );
}
