//! The cabin's moist air and fresh air inside the solvers (the bus file's
//! `[cabin_air]`): the paper's dry model is the special case of no fresh
//! air, no leakage and a fixed humidity, to the bit; with the water balance
//! the two minimum-power methods still agree, and every solved state's
//! energy, water and CO2 balances close.

use hvac_setpoint::dynamic::run::DynamicBus;
use hvac_setpoint::hvac::HvacSystem;
use hvac_setpoint::physics::cabin_air_config::{CabinAirConfig, FreshAir, Humidity};
use hvac_setpoint::physics::config::BusConfig;
use hvac_setpoint::physics::model::{BusModel, Scenario};
use hvac_setpoint::solver::{self, Method, PmvWindow, RadiantChoice, SolveOptions, State, solve};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn bus_with(edit: impl FnOnce(&mut BusConfig)) -> BusModel {
    let mut cfg = BusConfig::bundled();
    edit(&mut cfg);
    cfg.validate(std::path::Path::new("test")).unwrap();
    BusModel::new(cfg).unwrap()
}

fn section(cfg: &mut BusConfig) -> &mut CabinAirConfig {
    cfg.cabin_air.as_mut().expect("the bundled bus has [cabin_air]")
}

fn humid(rh_amb_pct: f64) -> BusModel {
    bus_with(|c| {
        let a = section(c);
        a.humidity = Humidity::Balance;
        a.fresh_air = FreshAir::Fixed;
        a.leakage_m3_h = 40.0;
        a.rh_amb_pct = rh_amb_pct;
    })
}

fn random_scenario(rng: &mut ChaCha8Rng) -> Scenario {
    let altitude: f64 = rng.gen_range(-10.0..70.0);
    Scenario {
        t_amb_c: rng.gen_range(-20.0..38.0),
        dni_w_m2: if altitude > 0.0 { rng.gen_range(0.0..900.0) } else { 0.0 },
        dhi_w_m2: if altitude > 0.0 { rng.gen_range(0.0..400.0) } else { 0.0 },
        sun_altitude_deg: altitude,
        passengers: rng.gen_range(0.0..140.0f64).round(),
        door_open_frac: rng.gen_range(0.0..0.6),
        zeta_sh: rng.gen_range(0.0..0.8),
    }
}

fn opts(method: Method) -> SolveOptions {
    SolveOptions {
        method,
        radiant: RadiantChoice::Auto,
    }
}

#[test]
fn the_papers_dry_cabin_is_the_special_case_to_the_bit() {
    // The bundled section is the paper's (fixed humidity, no fresh air, no
    // leakage); its other numbers changed must not matter, and neither
    // must the section's absence.
    let without = bus_with(|c| c.cabin_air = None);
    let shipped = BusModel::bundled();
    let other_numbers = bus_with(|c| {
        let a = section(c);
        a.bypass_factor = 0.3;
        a.coil_air_m3_h = 9000.0;
        a.rh_amb_pct = 95.0;
        a.fresh_air_m3_h_per_passenger = 30.0;
    });
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    for i in 0..400 {
        let sc = random_scenario(&mut rng);
        let method = if i % 4 == 0 { Method::Optimize } else { Method::Root };
        let reference = solve(&without, &sc, PmvWindow::DEFAULT, opts(method));
        for (name, m) in [("shipped", &shipped), ("other numbers", &other_numbers)] {
            let s = solve(m, &sc, PmvWindow::DEFAULT, opts(method));
            match (&reference, &s) {
                (Ok(a), Ok(b)) => assert_eq!(a, b, "{name}: {sc:?}"),
                (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{name}: {sc:?}"),
                _ => panic!("{name}: {sc:?}: {reference:?} vs {s:?}"),
            }
        }
    }
}

fn assert_closes(m: &BusModel, sc: &Scenario, s: &State, what: &str) {
    for (row, r) in s.residuals_w.iter().enumerate() {
        assert!(
            r.abs() < 1e-6,
            "{what}: eq. (16) row {} residual {r} W at {sc:?}",
            row + 1
        );
    }
    let a = solver::cabin_air(m, sc, s).expect("a [cabin_air] bus reports its air");
    assert!(
        a.water_residual_kg_s.abs() <= 1e-9 * a.water_scale_kg_s.max(1e-12),
        "{what}: water residual {} of {} kg/s at {sc:?}",
        a.water_residual_kg_s,
        a.water_scale_kg_s
    );
    let co2_scale = sc.passengers * 0.017;
    assert!(
        a.co2_residual_m3_h.abs() <= 1e-9 * co2_scale.max(1e-12),
        "{what}: CO2 {a:?}"
    );
    assert!((0.0..=100.0 + 1e-9).contains(&a.rh_cab_pct), "{what}: {a:?}");
    // The fresh air's sensible loss is ρ∞·c_p·V·(T_cab − T∞) at the state.
    let c = &m.config;
    let vent = c.air.rho_inf_kg_per_m3 * c.air.c_p_air_j_per_kgk * a.fresh_air_m3_h / 3600.0 * (s.t_cab_c - sc.t_amb_c);
    assert!(
        (s.flows.q_vent_w - vent).abs() <= 1e-9 * vent.abs().max(1.0),
        "{what}: {}",
        s.flows.q_vent_w
    );
}

#[test]
fn with_the_water_balance_root_and_optimisation_agree_and_every_balance_closes() {
    let mut rng = ChaCha8Rng::seed_from_u64(24);
    let (mut worst_p, mut worst_t, mut wet) = (0.0f64, 0.0f64, 0);
    let mut n = 0;
    while n < 150 {
        let sc = random_scenario(&mut rng);
        let m = humid(rng.gen_range(10.0..95.0));
        let r = solve(&m, &sc, PmvWindow::DEFAULT, opts(Method::Root));
        let o = solve(&m, &sc, PmvWindow::DEFAULT, opts(Method::Optimize));
        let (r, o) = match (r, o) {
            (Ok(r), Ok(o)) => (r.best, o.best),
            // Beyond the unit (no limits in the bundled bus) or the
            // searched range: both must say so.
            (Err(_), Err(_)) => continue,
            (r, o) => panic!("{sc:?}: root {r:?} vs optimize {o:?}"),
        };
        assert_closes(&m, &sc, &r, "root");
        assert_closes(&m, &sc, &o, "optimize");
        let dp = (r.p_tot_w - o.p_tot_w).abs();
        let dt = (r.t_cab_c - o.t_cab_c).abs();
        assert!(
            dp <= (1e-3 * r.p_tot_w).max(1.0),
            "P_tot {} vs {} at {sc:?}",
            r.p_tot_w,
            o.p_tot_w
        );
        assert!(dt <= 0.01, "T_cab {} vs {} at {sc:?}", r.t_cab_c, o.t_cab_c);
        if solver::cabin_air(&m, &sc, &r).unwrap().q_latent_w > 0.0 {
            wet += 1;
        }
        worst_p = worst_p.max(dp);
        worst_t = worst_t.max(dt);
        n += 1;
    }
    eprintln!("150 humid scenarios ({wet} with a wet coil): worst |ΔP_tot| {worst_p:.4} W, |ΔT_cab| {worst_t:.2e} K");
    assert!(wet >= 10, "the sample must hold condensing coils: {wet}");
}

fn winter(passengers: f64) -> Scenario {
    Scenario {
        t_amb_c: -10.0,
        dni_w_m2: 0.0,
        dhi_w_m2: 0.0,
        sun_altitude_deg: 0.0,
        passengers,
        door_open_frac: 0.1,
        zeta_sh: 0.0,
    }
}

#[test]
fn winter_fresh_air_costs_heat_and_dries_the_cabin() {
    let sc = winter(80.0);
    let m = humid(80.0);
    let shut = bus_with(|c| {
        let a = section(c);
        a.humidity = Humidity::Balance;
        a.rh_amb_pct = 80.0;
    });
    let with = solve(&m, &sc, PmvWindow::DEFAULT, opts(Method::Root)).unwrap().best;
    let without = solve(&shut, &sc, PmvWindow::DEFAULT, opts(Method::Root)).unwrap().best;
    let (aw, ao) = (
        solver::cabin_air(&m, &sc, &with).unwrap(),
        solver::cabin_air(&shut, &sc, &without).unwrap(),
    );
    // 80 × 15 m³/h + 40 m³/h leakage at ΔT ≈ 32 K: about 13.8 kW more heat.
    assert!(
        with.q_hvac_w - without.q_hvac_w > 12_000.0,
        "{} vs {}",
        with.q_hvac_w,
        without.q_hvac_w
    );
    assert!(aw.rh_cab_pct < ao.rh_cab_pct, "{aw:?} {ao:?}");
    assert!(aw.co2_ppm.unwrap() < ao.co2_ppm.unwrap());
    assert!(aw.co2_ppm.unwrap() < aw.co2_limit_ppm, "{aw:?}");
    // Heating: the coil is dry, and the passengers' vapour is the latent heat.
    assert_eq!(aw.q_latent_w, 0.0);
    assert!((35.0..55.0).contains(&(aw.q_latent_pass_w / 80.0)), "{aw:?}");
}

#[test]
fn a_humid_summer_loads_the_coil_and_a_dry_one_does_not() {
    let sc = Scenario {
        t_amb_c: 33.0,
        dni_w_m2: 600.0,
        dhi_w_m2: 120.0,
        sun_altitude_deg: 55.0,
        passengers: 80.0,
        door_open_frac: 0.1,
        zeta_sh: 0.3,
    };
    let latent = |rh: f64| {
        let m = humid(rh);
        let s = solve(&m, &sc, PmvWindow::DEFAULT, opts(Method::Root)).unwrap().best;
        (solver::cabin_air(&m, &sc, &s).unwrap(), s)
    };
    let (wet, s_wet) = latent(60.0);
    let (dry, s_dry) = latent(10.0);
    assert!(wet.q_latent_w > 3000.0, "{wet:?}");
    assert_eq!(dry.q_latent_w, 0.0, "{dry:?}");
    // The latent load is paid for.
    assert!(s_wet.p_tot_w > s_dry.p_tot_w, "{} vs {}", s_wet.p_tot_w, s_dry.p_tot_w);
}

#[test]
fn the_dynamic_bus_carries_the_water_balance() {
    let m = humid(60.0);
    let hvac = HvacSystem::from_bus(&m.config, m.config.hvac.heating);
    let bus = DynamicBus::new(&m, &hvac, PmvWindow::DEFAULT).expect("accepted");
    assert!(bus.air_capacity.m_air_kg > 100.0, "{:?}", bus.air_capacity);
}
