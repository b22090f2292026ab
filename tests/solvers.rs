//! The two minimum-power methods (paper Sec. 3.1 and 3.2) against each
//! other and against the balance they must satisfy, plus physical sanity.

use hvac_setpoint::physics::config::Heating;
use hvac_setpoint::physics::model::{BusModel, Scenario};
use hvac_setpoint::solver::{
    Method, Mode, PmvWindow, RadiantChoice, SolveError, SolveOptions, State, passive_state, solve, state_at_pmv,
    state_at_t_cab,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::OnceLock;

fn model() -> &'static BusModel {
    static M: OnceLock<BusModel> = OnceLock::new();
    M.get_or_init(BusModel::bundled)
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
        t_amb_c: rng.gen_range(-25.0..40.0),
        dni_w_m2: if altitude > 0.0 { rng.gen_range(0.0..900.0) } else { 0.0 },
        dhi_w_m2: if altitude > 0.0 { rng.gen_range(0.0..400.0) } else { 0.0 },
        sun_altitude_deg: altitude,
        passengers: rng.gen_range(0.0..160.0f64).round(),
        door_open_frac: rng.gen_range(0.0..1.0),
        zeta_sh: rng.gen_range(0.0..0.8),
    }
}

fn assert_balanced(s: &State, what: &str) {
    for (row, r) in s.residuals_w.iter().enumerate() {
        assert!(r.abs() < 1e-6, "{what}: eq. (16) row {} residual {r} W", row + 1);
    }
}

#[test]
fn a_fixed_cabin_temperature_reproduces_the_passive_and_the_pmv_states() {
    // The balance at a given T_cab (what a thermostat holding a setpoint
    // reaches) against the two searches over T_cab: at the passive cabin
    // temperature it needs no heat, at the temperature of a PMV target it
    // needs that state's heat and gives its PMV.
    let mut rng = ChaCha8Rng::seed_from_u64(553);
    for _ in 0..300 {
        let sc = random_scenario(&mut rng);
        let rh_on = rng.gen_bool(0.3);
        let p = passive_state(model(), &sc, rh_on).unwrap();
        let held = state_at_t_cab(model(), &sc, p.t_cab_c, rh_on).unwrap();
        assert_balanced(&held, "held at the passive T_cab");
        assert!(held.q_hvac_w.abs() < 1e-5, "{sc:?}: {} W", held.q_hvac_w);
        assert!((held.pmv - p.pmv).abs() < 1e-9);
        let target: f64 = rng.gen_range(-1.5..1.5);
        let s = match state_at_pmv(model(), &sc, target, rh_on) {
            Ok(s) => s,
            Err(SolveError::RadiantCannotCool { .. }) => continue,
            Err(e) => panic!("{sc:?}: {e}"),
        };
        let held = match state_at_t_cab(model(), &sc, s.t_cab_c, rh_on) {
            Ok(h) => h,
            Err(e) => panic!("{sc:?} at {} °C: {e}", s.t_cab_c),
        };
        assert_balanced(&held, "held at a PMV's T_cab");
        assert!((held.pmv - target).abs() < 1e-6, "{sc:?}: PMV {} vs {target}", held.pmv);
        assert!((held.q_hvac_w - s.q_hvac_w).abs() <= 1e-6 * s.q_hvac_w.abs().max(1.0));
        assert!((held.p_tot_w - s.p_tot_w).abs() <= 1e-6 * s.p_tot_w.max(1.0));
        assert_eq!(held.mode, s.mode);
    }
    assert!(state_at_t_cab(model(), &winter(0.0, 0.0), f64::NAN, false).is_err());
    assert!(state_at_t_cab(model(), &winter(0.0, 0.0), 150.0, false).is_err());
}

#[test]
fn methods_agree_on_1000_random_scenarios() {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let mut worst_p = 0.0f64;
    let mut worst_t = 0.0f64;
    let mut n = 0;
    while n < 1000 {
        let sc = random_scenario(&mut rng);
        let lo: f64 = rng.gen_range(-1.5..0.0);
        let hi: f64 = rng.gen_range(0.0..1.5);
        let w = PmvWindow::new(lo, hi).unwrap();
        let heating = if rng.gen_bool(0.5) { Heating::Hp } else { Heating::Ptc };
        let m = model().with_heating(heating);
        let r = solve(&m, &sc, w, opts(Method::Root));
        let o = solve(&m, &sc, w, opts(Method::Optimize));
        let (r, o) = match (r, o) {
            (Ok(r), Ok(o)) => (r, o),
            (r, o) => panic!("{sc:?} {w:?}: root {r:?} vs optimize {o:?}"),
        };
        assert_balanced(&r.best, "root");
        assert_balanced(&o.best, "optimize");
        let dp = (r.best.p_tot_w - o.best.p_tot_w).abs();
        let dt = (r.best.t_cab_c - o.best.t_cab_c).abs();
        assert!(
            dp <= (1e-3 * r.best.p_tot_w).max(1.0),
            "P_tot root {} vs optimize {} for {sc:?} {w:?}",
            r.best.p_tot_w,
            o.best.p_tot_w
        );
        assert!(
            dt <= 0.01,
            "T_cab root {} vs optimize {} for {sc:?} {w:?}",
            r.best.t_cab_c,
            o.best.t_cab_c
        );
        worst_p = worst_p.max(dp);
        worst_t = worst_t.max(dt);
        n += 1;
    }
    eprintln!("1000 scenarios: worst |ΔP_tot| = {worst_p:.4} W, worst |ΔT_cab| = {worst_t:.2e} K");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn every_solved_state_balances(
        t_amb_c in -25.0..40.0f64,
        dni_w_m2 in 0.0..900.0f64,
        dhi_w_m2 in 0.0..400.0f64,
        sun_altitude_deg in 0.0..70.0f64,
        passengers in 0.0..160.0f64,
        door_open_frac in 0.0..1.0f64,
        lo in -2.0..0.0f64,
        hi in 0.0..2.0f64,
    ) {
        let sc = Scenario { t_amb_c, dni_w_m2, dhi_w_m2, sun_altitude_deg, passengers, door_open_frac, zeta_sh: 0.4 };
        let w = PmvWindow::new(lo, hi).unwrap();
        let sol = solve(model(), &sc, w, opts(Method::Root)).unwrap();
        for s in [Some(sol.best), sol.rh_off, sol.rh_on].into_iter().flatten() {
            for r in s.residuals_w {
                prop_assert!(r.abs() < 1e-6, "residual {} in {:?}", r, s);
            }
            prop_assert!(s.pmv >= lo - 1e-9 && s.pmv <= hi + 1e-9);
            prop_assert!(s.p_tot_w >= 0.0 && s.p_tot_w.is_finite());
        }
        let p = passive_state(model(), &sc, false).unwrap();
        prop_assert!(p.q_hvac_w == 0.0 && p.residuals_w.iter().all(|r| r.abs() < 1e-6));
        let s = state_at_pmv(model(), &sc, 0.0, true).unwrap();
        prop_assert!((s.pmv).abs() < 1e-7 && s.residuals_w.iter().all(|r| r.abs() < 1e-6));
    }
}

fn winter(t_amb_c: f64, passengers: f64) -> Scenario {
    Scenario {
        t_amb_c,
        dni_w_m2: 0.0,
        dhi_w_m2: 50.0,
        sun_altitude_deg: 10.0,
        passengers,
        door_open_frac: 0.1,
        zeta_sh: 0.5,
    }
}

/// Walk each series of scenarios (what varies, and the scenario there) for
/// both heating technologies while the bus heats: the power must never
/// rise. A series ends where the bus stops heating.
fn heating_power_never_rises(series: &[Vec<(String, Scenario)>]) {
    let w = PmvWindow::DEFAULT;
    for heating in [Heating::Hp, Heating::Ptc] {
        let m = model().with_heating(heating);
        for steps in series {
            let mut prev: Option<(&str, f64)> = None;
            for (what, sc) in steps {
                let s = solve(&m, sc, w, opts(Method::Root)).unwrap().best;
                if s.mode != Mode::Heating {
                    break;
                }
                if let Some((prev_what, prev_w)) = prev {
                    assert!(
                        s.p_tot_w <= prev_w + 1e-6,
                        "{heating:?}: {what} needs {} W > {prev_w} W at {prev_what}",
                        s.p_tot_w
                    );
                }
                prev = Some((what, s.p_tot_w));
            }
        }
    }
}

#[test]
fn in_heating_more_passengers_never_raise_power() {
    let series: Vec<_> = [-25.0, -10.0, 0.0, 8.0]
        .into_iter()
        .map(|t| {
            (0..=160)
                .map(|n| (format!("T∞ {t}, {n} passengers"), winter(t, n as f64)))
                .collect()
        })
        .collect();
    heating_power_never_rises(&series);
}

#[test]
fn in_heating_warmer_ambient_never_raises_power() {
    let series: Vec<_> = [0.0, 30.0, 100.0]
        .into_iter()
        .map(|n| {
            (0..=300)
                .map(|i| {
                    let t = -25.0 + 0.1 * i as f64;
                    (format!("{n} passengers, T∞ {t}"), winter(t, n))
                })
                .collect()
        })
        .collect();
    heating_power_never_rises(&series);
}

#[test]
fn ptc_never_needs_less_than_heat_pump() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let hp = model().with_heating(Heating::Hp);
    let ptc = model().with_heating(Heating::Ptc);
    for _ in 0..300 {
        let sc = random_scenario(&mut rng);
        let w = PmvWindow::new(-0.7, 0.7).unwrap();
        let a = solve(&hp, &sc, w, opts(Method::Root)).unwrap().best;
        let b = solve(&ptc, &sc, w, opts(Method::Root)).unwrap().best;
        assert!(
            b.p_tot_w >= a.p_tot_w - 1e-6,
            "{sc:?}: PTC {} W < HP {} W",
            b.p_tot_w,
            a.p_tot_w
        );
    }
}

#[test]
fn capacity_limit_is_a_typed_error() {
    let mut cfg = hvac_setpoint::physics::config::BusConfig::bundled();
    cfg.hvac.q_heat_max_w = Some(30_000.0);
    cfg.hvac.p_rh_max_w = Some(5_000.0);
    let m = BusModel::new(cfg).unwrap();
    let mut sc = winter(-25.0, 0.0);
    sc.door_open_frac = 1.0;
    let w = PmvWindow::new(-0.5, 0.5).unwrap();
    for method in [Method::Root, Method::Optimize] {
        match solve(&m, &sc, w, opts(method)) {
            Err(SolveError::Capacity { needed_w, limit_w, .. }) => {
                assert!(needed_w > limit_w, "{needed_w} vs {limit_w}")
            }
            other => panic!("{method:?}: expected a capacity error, got {other:?}"),
        }
    }
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let w = PmvWindow::new(-0.5, 0.5).unwrap();
    for sc in [
        Scenario {
            t_amb_c: f64::NAN,
            ..winter(0.0, 0.0)
        },
        Scenario {
            door_open_frac: 1.5,
            ..winter(0.0, 0.0)
        },
        Scenario {
            passengers: 500.0,
            ..winter(0.0, 0.0)
        },
        Scenario {
            dni_w_m2: -5.0,
            ..winter(0.0, 0.0)
        },
    ] {
        assert!(matches!(
            solve(model(), &sc, w, opts(Method::Root)),
            Err(SolveError::Scenario(_))
        ));
    }
    assert!(PmvWindow::new(0.5, -0.5).is_err());
    assert!(PmvWindow::new(f64::NAN, 0.5).is_err());
}
