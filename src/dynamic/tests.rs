//! The dynamic bus against the steady state it is built on: the
//! Jacobian, the energy balance, the integrator's order, and convergence
//! on the solver's states.

use proptest::prelude::*;

use super::integrate::{Ros2, ros2_step};
use super::reservoirs::{CAB, Capacities, Drive, INT, RH, SI, SO, Temps5};
use super::run::{Constant, DynamicBus, Moment, Policy, RunOptions, Setpoints, Signals, Start, simulate};
use crate::hvac::HvacSystem;
use crate::physics::heat::BalanceTerms;
use crate::physics::model::{BusModel, KELVIN_OFFSET, Scenario};
use crate::solver::{PmvWindow, RadiantChoice, SolveOptions, solve};

fn scenario(t_amb_c: f64, dni: f64, passengers: f64, door: f64) -> Scenario {
    Scenario {
        t_amb_c,
        dni_w_m2: dni,
        dhi_w_m2: dni * 0.2,
        sun_altitude_deg: if dni > 0.0 { 40.0 } else { 0.0 },
        passengers,
        door_open_frac: door,
        zeta_sh: 0.4,
    }
}

/// Holds given setpoints.
struct Fixed(Setpoints);

impl Policy for Fixed {
    fn setpoints(&mut self, _: &Signals) -> Setpoints {
        self.0
    }
}

fn state(v: [f64; 5]) -> Temps5 {
    Temps5::from_fn(|i, _| v[i] + KELVIN_OFFSET)
}

#[test]
fn the_jacobian_is_the_derivative_of_the_right_hand_side() {
    let bus = BusModel::bundled();
    let cap = Capacities::new(bus.config.dynamic.as_ref().unwrap());
    for rh_on in [false, true] {
        let sc = scenario(-5.0, 300.0, 40.0, 0.2);
        let drive = Drive {
            terms: BalanceTerms::new(&bus, &sc, rh_on),
            q_hvac_w: 8000.0,
            p_rh_w: 2000.0,
        };
        let x = state([14.0, 10.0, 55.0, 6.0, -2.0]);
        let j = cap.jacobian(&drive, &x);
        for col in 0..5 {
            if col == RH && !rh_on {
                continue;
            }
            let d = 1e-4;
            let (mut a, mut b) = (x, x);
            a[col] += d;
            b[col] -= d;
            let num = (cap.derivative(&drive, &a) - cap.derivative(&drive, &b)) / (2.0 * d);
            for row in 0..5 {
                let (an, nu) = (j[(row, col)], num[row]);
                assert!(
                    (an - nu).abs() <= 1e-7 * an.abs().max(1e-6),
                    "rh_on {rh_on}: ∂f{row}/∂x{col} analytic {an:e}, numeric {nu:e}"
                );
            }
            // The boundary flow's gradient likewise.
            let g = cap.boundary_gradient(&drive, &x)[col];
            let gn = (cap.boundary_w(&drive, &a) - cap.boundary_w(&drive, &b)) / (2.0 * d);
            assert!(
                (g - gn).abs() <= 1e-6 * g.abs().max(1.0),
                "boundary ∂/∂x{col}: {g} vs {gn}"
            );
        }
    }
}

#[test]
fn the_rows_sum_to_the_boundary_flows() {
    // Every internal flow leaves one reservoir and enters another.
    let bus = BusModel::bundled();
    let cap = Capacities::new(bus.config.dynamic.as_ref().unwrap());
    for rh_on in [false, true] {
        let drive = Drive {
            terms: BalanceTerms::new(&bus, &scenario(3.0, 500.0, 70.0, 0.3), rh_on),
            q_hvac_w: -3000.0,
            p_rh_w: 1500.0,
        };
        let x = state([21.0, 18.0, 60.0, 12.0, 5.0]);
        let net = cap.net_heat_w(&drive, &x);
        let sum: f64 = (0..5).filter(|&i| i != RH || rh_on).map(|i| net[i]).sum();
        let b = cap.boundary_w(&drive, &x);
        assert!(
            (sum - b).abs() < 1e-9 * b.abs().max(1.0),
            "rh_on {rh_on}: rows {sum} W, boundary {b} W"
        );
    }
}

/// Open loop from a soaked bus for 2 h: the final state at step `h`,
/// with the exact Jacobian at every step or (`kept`) the W-method's kept
/// step matrix of [`Ros2`].
fn open_loop(h: f64) -> Temps5 {
    open_loop_with(h, false)
}

fn open_loop_with(h: f64, kept: bool) -> Temps5 {
    let bus = BusModel::bundled();
    let cap = Capacities::new(bus.config.dynamic.as_ref().unwrap());
    let drive = Drive {
        terms: BalanceTerms::new(&bus, &scenario(-10.0, 0.0, 30.0, 0.1), true),
        q_hvac_w: 12_000.0,
        p_rh_w: 2500.0,
    };
    let mut x = Temps5::repeat(-10.0 + KELVIN_OFFSET);
    let n = (7200.0 / h).round() as usize;
    let mut w = Ros2::new();
    for _ in 0..n {
        x = if kept {
            w.step(&cap, &drive, &x, h).unwrap().x
        } else {
            ros2_step(&cap, &drive, &x, h).unwrap().x
        };
    }
    x
}

#[test]
fn the_kept_step_matrix_keeps_second_order_and_the_exact_answer() {
    // ROS2 is a W-method: the matrix kept between refactorisations costs
    // no order. Against the exact-Jacobian reference at a fine step.
    let reference = open_loop(0.125);
    let err = |h: f64| (open_loop_with(h, true) - reference).abs().max();
    let e: Vec<f64> = [16.0, 8.0, 4.0, 2.0].iter().map(|&h| err(h)).collect();
    for w in e.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (1.7..2.4).contains(&order),
            "observed order {order:.2} from errors {e:?}"
        );
    }
    assert!(err(1.0) < 1e-3, "{}", err(1.0));
}

#[test]
fn the_integrator_converges_at_second_order() {
    let reference = open_loop(0.125);
    let err = |h: f64| (open_loop(h) - reference).abs().max();
    let e: Vec<f64> = [16.0, 8.0, 4.0, 2.0].iter().map(|&h| err(h)).collect();
    for w in e.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (1.8..2.3).contains(&order),
            "observed order {order:.2} from errors {e:?}"
        );
    }
    // At the controller's 1 s step the error is far below any sensor's.
    assert!(err(1.0) < 1e-3, "{}", err(1.0));
}

#[test]
fn a_run_s_energy_balance_closes() {
    let bus = BusModel::bundled();
    let hvac = HvacSystem::from_bus(&bus.config, bus.config.hvac.heating);
    let dynbus = DynamicBus::new(&bus, &hvac, PmvWindow::DEFAULT).unwrap();
    // Doors and panels switching, on a cold morning from a soaked bus.
    struct Stops;
    impl super::run::Conditions for Stops {
        fn at(&mut self, t_s: f64) -> Result<Moment, String> {
            let open = (t_s % 120.0) < 25.0;
            Ok(Moment {
                outdoor: Default::default(),
                scenario: scenario(
                    -8.0 + t_s / 3600.0,
                    200.0,
                    20.0 + (t_s / 600.0).floor(),
                    if open { 1.0 } else { 0.0 },
                ),
                ghi_w_m2: 100.0,
            })
        }
    }
    struct Switching;
    impl Policy for Switching {
        fn setpoints(&mut self, s: &Signals) -> Setpoints {
            Setpoints {
                heat_c: 19.0,
                cool_c: 24.0,
                panels: (s.t_s % 1800.0) < 1200.0,
            }
        }
    }
    let run = simulate(
        &dynbus,
        &mut Stops,
        &mut Switching,
        Start::Soaked,
        RunOptions {
            duration_s: 4.0 * 3600.0,
            record_every: None,
            step_s: None,
            ..RunOptions::default()
        },
    )
    .unwrap();
    let s = run.summary;
    assert!(
        s.balance_error() < 1e-9,
        "stored {} J, boundary {} J, moved {} J",
        s.stored_j,
        s.boundary_j,
        s.moved_j
    );
    assert!(s.moved_j > 1e8);
}

/// Run `sc` from a soaked bus at the solver's optimum, holding its cabin
/// temperature, until settled; the differences to the steady state.
///
/// The unit's changeover is set to 0 here: with the shipped 1 K, a fixed
/// setpoint becomes a band of ±0.5 K, and a cabin whose passive balance
/// lies within it rests there with the unit idle, which the steady state
/// (holding T_cab exactly) does not model;
/// `a_dead_band_rests_on_the_passive_state` checks that case.
fn converge(sc: &Scenario) -> Option<([f64; 5], f64)> {
    let mut cfg = BusModel::bundled().config;
    cfg.dynamic.as_mut().unwrap().controller.changeover_k = 0.0;
    let bus = BusModel::new(cfg).unwrap();
    let mut hvac = HvacSystem::from_bus(&bus.config, bus.config.hvac.heating);
    hvac.heat.q_rated_w = None;
    hvac.cool.q_rated_w = None;
    let opts = SolveOptions {
        radiant: RadiantChoice::Auto,
        ..SolveOptions::default()
    };
    let ss = solve(&bus, sc, PmvWindow::DEFAULT, opts).ok()?.best;
    // A passive state has no heat to converge on; a unit that idles is
    // checked by the controller's tests.
    if ss.q_hvac_w.abs() < 200.0 {
        return None;
    }
    let dynbus = DynamicBus::new(&bus, &hvac, PmvWindow::DEFAULT).unwrap();
    let mut policy = Fixed(Setpoints {
        heat_c: ss.t_cab_c,
        cool_c: ss.t_cab_c,
        panels: ss.rh_on,
    });
    let run = simulate(
        &dynbus,
        &mut Constant(Moment {
            outdoor: Default::default(),
            scenario: *sc,
            ghi_w_m2: 0.0,
        }),
        &mut policy,
        Start::Soaked,
        RunOptions {
            duration_s: 150.0 * 3600.0,
            record_every: None,
            step_s: Some(10.0),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let x = run.state;
    let f = run.summary.last;
    let d = [
        x[CAB] - KELVIN_OFFSET - ss.t_cab_c,
        x[INT] - KELVIN_OFFSET - ss.t_cab_c,
        ss.t_rh_c.map_or(0.0, |t| x[RH] - KELVIN_OFFSET - t),
        x[SI] - KELVIN_OFFSET - ss.t_si_c,
        x[SO] - KELVIN_OFFSET - ss.t_so_c,
    ];
    Some((d, (f.p_tot_w - ss.p_tot_w).abs() / ss.p_tot_w.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    #[test]
    fn the_closed_loop_settles_on_the_solver_s_steady_state(
        t_amb_c in -20.0..38.0f64,
        dni in 0.0..800.0f64,
        passengers in 0.0..120.0f64,
        door in 0.0..0.4f64,
    ) {
        let Some((d, p_rel)) = converge(&scenario(t_amb_c, dni, passengers, door)) else {
            return Err(TestCaseError::reject("a passive optimum or no solution"));
        };
        prop_assert!(d.iter().all(|v| v.abs() < 1e-6), "reservoirs off by {d:?} K");
        prop_assert!(p_rel < 1e-6, "power off by {p_rel:e} relative");
    }
}

#[test]
fn a_dead_band_rests_on_the_passive_state() {
    // Mild, sunny and full: the bus heats up from a soaked start, then
    // needs a little cooling at the steady state's cabin temperature. Its
    // passive balance lies within the ±0.5 K the shipped unit's 1 K dead
    // band makes of a fixed setpoint, so the unit idles there instead of
    // cooling: the cabin rests at the passive state.
    let sc = scenario(
        11.487601531140664,
        393.6099442253922,
        97.45312550827205,
        0.13796970060319974,
    );
    let bus = BusModel::bundled();
    let ss = solve(&bus, &sc, PmvWindow::DEFAULT, SolveOptions::default())
        .unwrap()
        .best;
    let passive = crate::solver::passive_state(&bus, &sc, ss.rh_on).unwrap();
    assert!(ss.q_hvac_w < 0.0 && passive.t_cab_c > ss.t_cab_c && passive.t_cab_c < ss.t_cab_c + 0.5);
    let hvac = HvacSystem::from_bus(&bus.config, bus.config.hvac.heating);
    let dynbus = DynamicBus::new(&bus, &hvac, PmvWindow::DEFAULT).unwrap();
    let run = simulate(
        &dynbus,
        &mut Constant(Moment {
            outdoor: Default::default(),
            scenario: sc,
            ghi_w_m2: 0.0,
        }),
        &mut Fixed(Setpoints {
            heat_c: ss.t_cab_c,
            cool_c: ss.t_cab_c,
            panels: ss.rh_on,
        }),
        Start::Soaked,
        RunOptions {
            duration_s: 150.0 * 3600.0,
            record_every: None,
            step_s: Some(10.0),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let f = run.summary.last;
    assert_eq!(f.p_tot_w, 0.0);
    assert!(
        (f.t_cab_c - passive.t_cab_c).abs() < 1e-6,
        "{} vs passive {}",
        f.t_cab_c,
        passive.t_cab_c
    );
}

#[test]
fn the_dominant_time_constant_is_tens_of_minutes() {
    // The default bus at a winter steady state with the unit's heat held:
    // the time constants of the linearised reservoirs, and a step of the
    // HVAC heat whose cabin response reaches 63 % after about the slowest.
    let bus = BusModel::bundled();
    let cap = Capacities::new(bus.config.dynamic.as_ref().unwrap());
    let sc = scenario(0.0, 0.0, 30.0, 0.1);
    let ss = crate::solver::state_at_t_cab(&bus, &sc, 20.0, false).unwrap();
    let x = state([ss.t_cab_c, ss.t_cab_c, ss.t_cab_c, ss.t_si_c, ss.t_so_c]);
    let mut drive = Drive {
        terms: BalanceTerms::new(&bus, &sc, false),
        q_hvac_w: ss.q_hvac_w,
        p_rh_w: 0.0,
    };
    let tau = cap.time_constants_s(&drive, &x);
    eprintln!(
        "time constants (min): {:?}",
        tau.iter().map(|t| t / 60.0).collect::<Vec<_>>()
    );
    let slowest_min = tau[0] / 60.0;
    assert!((10.0..100.0).contains(&slowest_min), "{slowest_min} min");
    // The step: +2 kW of heat, open loop.
    drive.q_hvac_w += 2000.0;
    let mut y = x;
    let mut t63 = None;
    let mut path = Vec::new();
    for k in 0..(12 * 3600) {
        y = ros2_step(&cap, &drive, &y, 1.0).unwrap().x;
        path.push(y[CAB]);
        let _ = k;
    }
    let end = *path.last().unwrap();
    for (k, v) in path.iter().enumerate() {
        if (v - x[CAB]) >= 0.632 * (end - x[CAB]) {
            t63 = Some(k as f64 / 60.0);
            break;
        }
    }
    eprintln!("cabin air: +{:.2} K after 12 h, 63 % after {:?} min", end - x[CAB], t63);
    let t63 = t63.unwrap();
    assert!((5.0..120.0).contains(&t63), "{t63} min");
}

#[test]
fn comfort_sampled_every_10_s_counts_as_every_second() {
    // A winter and a summer route, stops every 2 min: the summary's
    // comfort figures from a PMV every 10 s against one every second.
    let bus = BusModel::bundled();
    let hvac = HvacSystem::from_bus(&bus.config, bus.config.hvac.heating);
    let dynbus = DynamicBus::new(&bus, &hvac, PmvWindow::DEFAULT).unwrap();
    for (t_amb, dni, setpoint) in [(-5.0, 100.0, 21.0), (30.0, 600.0, 25.0)] {
        let run = |comfort_s: f64| {
            let mut route = super::service::Stops {
                moment: Moment {
                    outdoor: Default::default(),
                    scenario: scenario(t_amb, dni, 40.0, 0.0),
                    ghi_w_m2: 300.0,
                },
                door_open_frac: 0.2,
            };
            let mut policy = super::policy::Fixed {
                t_cab_c: setpoint,
                panels: super::policy::Panels::WhenHeating,
            };
            simulate(
                &dynbus,
                &mut route,
                &mut policy,
                Start::Soaked,
                RunOptions {
                    duration_s: 6.0 * 3600.0,
                    comfort_sample_s: Some(comfort_s),
                    ..RunOptions::default()
                },
            )
            .unwrap()
            .summary
        };
        let (every_s, every_10_s) = (run(1.0), run(10.0));
        let d_h = (every_s.outside_window_h - every_10_s.outside_window_h).abs();
        let d_pmv_h = (every_s.pmv_hours_outside - every_10_s.pmv_hours_outside).abs();
        eprintln!(
            "{t_amb} °C: outside {:.4} h vs {:.4} h, {:.4} vs {:.4} PMV·h, to the window {:?} vs {:?}",
            every_s.outside_window_h,
            every_10_s.outside_window_h,
            every_s.pmv_hours_outside,
            every_10_s.pmv_hours_outside,
            every_s.time_to_window_min,
            every_10_s.time_to_window_min
        );
        // The hours outside within 3 %, the PMV·h within 2 %.
        assert!(d_h <= 0.03 * every_s.outside_window_h.max(0.1), "{d_h} h");
        assert!(d_pmv_h <= 0.02 * every_s.pmv_hours_outside.max(0.05), "{d_pmv_h} PMV·h");
        assert_eq!(every_s.energy_kwh, every_10_s.energy_kwh);
    }
}

/// The bundled bus with the water balance, fixed fresh air and the
/// ambient at `rh_amb_pct`.
fn humid_bus(rh_amb_pct: f64, fresh: crate::physics::cabin_air_config::FreshAir) -> BusModel {
    use crate::physics::cabin_air_config::Humidity;
    let mut cfg = BusModel::bundled().config;
    cfg.dynamic.as_mut().unwrap().controller.changeover_k = 0.0;
    let a = cfg.cabin_air.as_mut().unwrap();
    a.humidity = Humidity::Balance;
    a.fresh_air = fresh;
    a.leakage_m3_h = 30.0;
    a.rh_amb_pct = rh_amb_pct;
    BusModel::new(cfg).unwrap()
}

/// Run `sc` from a soaked bus at the steady state's cabin temperature
/// until settled: (steady state, the run's final state).
fn settle_humid(bus: &BusModel, sc: &Scenario) -> (crate::solver::State, super::run::Final) {
    let mut hvac = HvacSystem::from_bus(&bus.config, bus.config.hvac.heating);
    hvac.heat.q_rated_w = None;
    hvac.cool.q_rated_w = None;
    let ss = solve(bus, sc, PmvWindow::DEFAULT, SolveOptions::default())
        .unwrap()
        .best;
    let dynbus = DynamicBus::new(bus, &hvac, PmvWindow::DEFAULT).unwrap();
    let mut policy = Fixed(Setpoints {
        heat_c: ss.t_cab_c,
        cool_c: ss.t_cab_c,
        panels: ss.rh_on,
    });
    let run = simulate(
        &dynbus,
        &mut Constant(Moment {
            outdoor: Default::default(),
            scenario: *sc,
            ghi_w_m2: 0.0,
        }),
        &mut policy,
        Start::Soaked,
        RunOptions {
            duration_s: 150.0 * 3600.0,
            record_every: None,
            step_s: Some(10.0),
            ..RunOptions::default()
        },
    )
    .unwrap();
    (ss, run.summary.last)
}

#[test]
fn the_cabin_air_settles_on_the_steady_state_s_rh_and_co2() {
    use crate::physics::cabin_air_config::FreshAir;
    // A winter day (heating, no condensation), a humid summer day (the
    // coil wet), a dry hot one (the coil dry).
    for (rh_amb, sc) in [
        (80.0, scenario(-10.0, 0.0, 80.0, 0.1)),
        (70.0, scenario(32.0, 600.0, 60.0, 0.1)),
        (15.0, scenario(38.0, 700.0, 30.0, 0.05)),
    ] {
        let bus = humid_bus(rh_amb, FreshAir::Fixed);
        let (ss, f) = settle_humid(&bus, &sc);
        let r = crate::solver::cabin_air(&bus, &sc, &ss).unwrap();
        let co2 = r.co2_ppm.unwrap();
        eprintln!(
            "{} °C / {rh_amb} %: RH {:.6} vs {:.6} %, CO2 {:.6} vs {:.6} ppm, latent {:.3} vs {:.3} W, P {:.4} vs {:.4} W, PMV {:.6} vs {:.6}",
            sc.t_amb_c,
            f.rh_cab_pct,
            r.rh_cab_pct,
            f.co2_ppm.unwrap(),
            co2,
            f.q_latent_w,
            r.q_latent_w,
            f.p_tot_w,
            ss.p_tot_w,
            f.pmv,
            ss.pmv
        );
        assert!(
            (f.rh_cab_pct - r.rh_cab_pct).abs() < 1e-6,
            "RH {} vs {}",
            f.rh_cab_pct,
            r.rh_cab_pct
        );
        assert!(
            (f.co2_ppm.unwrap() - co2).abs() < 1e-6 * co2,
            "CO2 {:?} vs {co2}",
            f.co2_ppm
        );
        assert!(
            (f.q_latent_w - r.q_latent_w).abs() < 1e-3,
            "latent {} vs {}",
            f.q_latent_w,
            r.q_latent_w
        );
        assert!(
            (f.p_tot_w - ss.p_tot_w).abs() < 1e-6 * ss.p_tot_w.abs(),
            "{} vs {}",
            f.p_tot_w,
            ss.p_tot_w
        );
        assert!((f.pmv - ss.pmv).abs() < 1e-6, "PMV {} vs {}", f.pmv, ss.pmv);
        assert!((f.t_cab_c - ss.t_cab_c).abs() < 1e-6);
    }
}

#[test]
fn the_humid_run_s_energy_balance_closes_and_the_damper_holds_the_co2() {
    use crate::physics::cabin_air_config::FreshAir;
    // Demand control on a winter route whose passengers grow from 10 to
    // 120 in steps: the damper follows, the CO2 stays within its limit.
    let bus = humid_bus(80.0, FreshAir::Demand);
    let hvac = HvacSystem::from_bus(&bus.config, bus.config.hvac.heating);
    let dynbus = DynamicBus::new(&bus, &hvac, PmvWindow::DEFAULT).unwrap();
    struct Boarding;
    impl super::run::Conditions for Boarding {
        fn at(&mut self, t_s: f64) -> Result<Moment, String> {
            let open = (t_s % 120.0) < 20.0;
            let n = (10.0 + 20.0 * (t_s / 1200.0).floor()).min(120.0);
            Ok(Moment {
                outdoor: Default::default(),
                scenario: scenario(-5.0, 100.0, n, if open { 1.0 } else { 0.0 }),
                ghi_w_m2: 100.0,
            })
        }
    }
    let mut policy = Fixed(Setpoints {
        heat_c: 20.0,
        cool_c: 24.0,
        panels: false,
    });
    let run = simulate(
        &dynbus,
        &mut Boarding,
        &mut policy,
        Start::Soaked,
        RunOptions {
            duration_s: 4.0 * 3600.0,
            record_every: Some(60),
            ..RunOptions::default()
        },
    )
    .unwrap();
    let s = run.summary;
    assert!(s.balance_error() < 1e-9, "{}", s.balance_error());
    let limit = bus.config.cabin_air.as_ref().unwrap().co2_limit_ppm;
    let max = s.co2_max_ppm.unwrap();
    eprintln!(
        "CO2 max {max:.1} ppm, RH {:?} … {:?} %, outdoor air {:.0} m³",
        s.rh_cab_min_pct, s.rh_cab_max_pct, s.fresh_air_m3
    );
    // The doors flush the cabin at every stop and the passengers refill
    // it between: the damper holds the mean at its setpoint 200 ppm below
    // the limit; the peaks, after a boarding, stay within 50 ppm of it.
    assert!(max <= limit + 50.0, "{max} ppm");
    // The damper opened above its floor (0 m³/h with no minimum set).
    assert!(run.samples.iter().any(|x| x.fresh_air_m3_h > 500.0));
}
