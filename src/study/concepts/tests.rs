//! Tests of the concept study (`mod.rs`).

use super::*;
use crate::physics::model::Scenario;
use crate::solver::{RadiantChoice, ScenarioSolver};

#[test]
fn shared_solve_prices_ptc_like_a_direct_ptc_solve() {
    let concepts = build_concepts(&BusModel::bundled(), &[1.0, 2.0], &[90.0]).unwrap();
    let hp_with_panels = concepts
        .iter()
        .find(|c| c.family == Family::HpAcRh && c.radiant.unwrap().edge_scale == 2.0)
        .unwrap();
    let ptc_with_panels = concepts
        .iter()
        .find(|c| c.family == Family::PtcAcRh && c.radiant.unwrap().edge_scale == 2.0)
        .unwrap();
    let mut n_on = 0;
    for (t, dni, pass) in [
        (-8.0, 0.0, 60.0),
        (2.0, 300.0, 10.0),
        (12.0, 500.0, 30.0),
        (30.0, 700.0, 50.0),
    ] {
        let sc = Scenario {
            t_amb_c: t,
            dni_w_m2: dni,
            dhi_w_m2: 100.0,
            sun_altitude_deg: 35.0,
            passengers: pass,
            door_open_frac: 0.1,
            zeta_sh: 0.4,
        };
        for w in [0.0, 0.5, 1.0, 2.0] {
            let win = PmvWindow::new(-w, w).unwrap();
            let shared = ScenarioSolver::new(&hp_with_panels.model, &sc)
                .unwrap()
                .min_power(win, RadiantChoice::Auto, true)
                .unwrap();
            let direct = ScenarioSolver::new(&ptc_with_panels.model, &sc)
                .unwrap()
                .min_power(win, RadiantChoice::Auto, true)
                .unwrap()
                .best;
            let derived = Outcome::choose(&shared, &ptc_with_panels.model.cop, t);
            assert!(
                (derived.p_tot_w - direct.p_tot_w).abs() <= 1e-9 * direct.p_tot_w.max(1.0),
                "T {t}, ±{w}: {} vs {}",
                derived.p_tot_w,
                direct.p_tot_w
            );
            assert_eq!(derived.rh_on, direct.rh_on);
            n_on += direct.rh_on as u32;
            let hp = Outcome::choose(&shared, &hp_with_panels.model.cop, t);
            assert!((hp.p_tot_w - shared.best.p_tot_w).abs() <= 1e-9 * shared.best.p_tot_w.max(1.0));
        }
    }
    assert!(n_on > 0, "the test should include states with the panels on");
}

/// The two shortcuts of [`evaluate`] change no result: the panels-off
/// branch solved on the bus without panels is the panels' bus's own,
/// bit for bit, and pruning the panels where the bus without them cools
/// or is passive keeps the state the full solve keeps.
#[test]
fn shared_off_branch_and_pruning_change_no_state() {
    let concepts = build_concepts(&BusModel::bundled(), &[0.5, 1.0, 2.0], &[60.0, 90.0]).unwrap();
    let bare = &concepts[0].model;
    let (mut cooling_checked, mut heating_checked) = (0, 0);
    for t in [-15.0, -5.0, 5.0, 15.0, 22.0, 28.0, 35.0] {
        for (dni, pass) in [(0.0, 5.0), (400.0, 35.0), (800.0, 70.0)] {
            let sc = Scenario {
                t_amb_c: t,
                dni_w_m2: dni,
                dhi_w_m2: 80.0,
                sun_altitude_deg: 40.0,
                passengers: pass,
                door_open_frac: 0.15,
                zeta_sh: 0.4,
            };
            for c in concepts
                .iter()
                .filter(|c| c.radiant.is_some() && c.heating == concepts[0].heating)
            {
                // Fresh solvers, each run through the windows in order
                // as `evaluate` does (a solver's PMV evaluations start
                // from its previous ones, which moves the last bits).
                let (bare_solver, sv_full, sv) = (
                    ScenarioSolver::new(bare, &sc).unwrap(),
                    ScenarioSolver::new(&c.model, &sc).unwrap(),
                    ScenarioSolver::new(&c.model, &sc).unwrap(),
                );
                for w in [0.0, 0.3, 1.0] {
                    let win = PmvWindow::new(-w, w).unwrap();
                    let full = sv_full.min_power(win, RadiantChoice::Auto, false).unwrap();
                    let shared = sv
                        .min_power_given_off(win, bare_solver.min_power_off(win), true)
                        .unwrap();
                    assert_eq!(shared.rh_off, full.rh_off, "T {t}, ±{w}: the off branch differs");
                    assert_eq!(
                        shared.best,
                        full.best,
                        "T {t}, ±{w}, {}: pruning changed the state",
                        c.label()
                    );
                    match full.rh_off.map(|s| s.mode) {
                        Some(Mode::Cooling) if full.rh_on.is_some() => cooling_checked += 1,
                        Some(Mode::Heating) => heating_checked += 1,
                        _ => {}
                    }
                }
            }
        }
    }
    assert!(
        cooling_checked > 20 && heating_checked > 20,
        "the grid should cover cooling with the panels' branch solved ({cooling_checked}) and heating ({heating_checked})"
    );
}
