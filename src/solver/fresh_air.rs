//! Demand-controlled fresh air: the unit's outdoor-air flow as a decision
//! of the minimum-power problem, where the bus file's `[cabin_air]` says
//! `fresh_air = "demand"`.
//!
//! The flow V_fresh is chosen with the setpoints: the least total power
//! P_tot(V) of the solve at that flow (the inner problem, [`super::solve`]
//! at a fixed flow, by either method), subject to
//! - V_min ≤ V ≤ V_max, V_min the least flow for the passengers on board
//!   (`fresh_air_demand_min_m3_h_per_passenger` each, at least
//!   `fresh_air_min_m3_h`) and V_max the unit's most outdoor air
//!   (`fresh_air_max_m3_h`);
//! - the cabin's CO2 at or below `co2_limit_ppm` (the steady CO2 balance
//!   of [`crate::physics::cabin_air`], which falls as V rises);
//! - the PMV window, which the inner problem holds.
//!
//! The search has two steps. First the CO2 floor: if V_min leaves the CO2
//! above its limit, the flow where it meets the limit, by Brent's root
//! search (the door exchange follows the cabin temperature, so CO2(V) is
//! solved, not written down). Where even V_max cannot hold the limit, the
//! unit takes V_max and the report shows the CO2 above the limit. Then the
//! power: P_tot(V) is taken as quasi-convex on [V_floor, V_max] — heating,
//! or cooling an outdoor air warmer or more humid than the cabin, it rises
//! with V (every m³ of outdoor air is a load); cooling a cabin warmer than
//! dry enough outdoor air, it falls as outdoor air replaces the unit's
//! cooling (free cooling), until the cabin needs no cooling or heating
//! starts, and then rises. So one step above the floor tells whether more
//! air pays; only then is the optimum searched, by golden section.
//! `tests/fresh_air.rs` checks the choice against a sweep of the flow.
//!
//! The golden section is written here (a dozen lines) rather than taken
//! from argmin: one bounded scalar minimisation of an expensive function
//! does not need a solver framework's executor and its dependencies.

use crate::physics::cabin_air_config::{AirOverride, FreshAir};
use crate::physics::model::{BusModel, Scenario};
use crate::solver::numeric::{Tolerance, brent};
use crate::solver::{PmvWindow, Solution, SolveError, SolveOptions, cabin_air_with, solve_with_air};

/// The flow resolution of both searches (m³/h): a tenth of a person's
/// share, far below what a damper sets.
const FLOW_TOL_M3_H: f64 = 0.05;
/// The step above the floor that tells whether more air pays (m³/h).
const PROBE_STEP_M3_H: f64 = 1.0;
/// Powers closer than this (W) are equal: the smaller flow is kept.
const POWER_TIE_W: f64 = 1e-3;

/// Whether the bus file asks for demand-controlled fresh air.
pub fn is_demand(model: &BusModel) -> bool {
    model
        .config
        .cabin_air
        .as_ref()
        .is_some_and(|a| a.fresh_air == FreshAir::Demand)
}

/// One flow of the search, solved.
struct Point {
    v_m3_h: f64,
    solution: Solution,
    co2_ppm: f64,
}

/// The minimum-power solution with the unit's outdoor air chosen by
/// demand (see the module's text); the states carry the chosen flow
/// ([`super::State::v_fresh_m3_h`]).
/// `outdoor` gives the outdoor air's humidity and pressure (its flow is
/// ignored: that is what is chosen).
pub fn solve_demand(
    model: &BusModel,
    sc: &Scenario,
    window: PmvWindow,
    opts: SolveOptions,
    outdoor: AirOverride,
) -> Result<Solution, SolveError> {
    sc.validate(model.capacity())?;
    let Some(a) = model.config.cabin_air.as_ref() else {
        return solve_with_air(model, sc, window, opts, outdoor.with_fresh_air(0.0));
    };
    let v_min = a.fresh_air_m3_h(sc.passengers);
    let v_max = a.fresh_air_max_m3_h;
    let eval = |v_m3_h: f64| -> Result<Point, SolveError> {
        let solution = solve_with_air(model, sc, window, opts, outdoor.with_fresh_air(v_m3_h))?;
        let co2_ppm = cabin_air_with(model, sc, &solution.best, &outdoor)
            .and_then(|r| r.co2_ppm)
            .unwrap_or(f64::INFINITY);
        Ok(Point {
            v_m3_h,
            solution,
            co2_ppm,
        })
    };
    let floor = co2_floor(&eval, v_min, v_max, a.co2_limit_ppm)?;
    Ok(least_power(&eval, floor, v_max).solution)
}

/// The least flow in [v_min, v_max] whose CO2 is within the limit, or
/// v_max where none is.
fn co2_floor(
    eval: &dyn Fn(f64) -> Result<Point, SolveError>,
    v_min: f64,
    v_max: f64,
    limit_ppm: f64,
) -> Result<Point, SolveError> {
    let low = eval(v_min)?;
    if low.co2_ppm <= limit_ppm || v_min >= v_max {
        return Ok(low);
    }
    let high = eval(v_max)?;
    if high.co2_ppm > limit_ppm {
        return Ok(high);
    }
    // A flow the inner solve cannot serve is treated as "CO2 held" so
    // the search keeps to flows below it (and finds the floor there).
    let excess = |v: f64| eval(v).map_or(-1.0, |p| (p.co2_ppm - limit_ppm).min(1e9));
    let tol = Tolerance {
        x: FLOW_TOL_M3_H,
        step: FLOW_TOL_M3_H,
    };
    let root = brent(
        excess,
        v_min,
        low.co2_ppm - limit_ppm,
        v_max,
        high.co2_ppm - limit_ppm,
        tol,
        60,
    );
    let v = root.map_or(v_max, |r| r.x);
    // The root to within the tolerance, taken on its feasible side.
    let mut v_ok = v;
    for _ in 0..4 {
        let p = eval(v_ok)?;
        if p.co2_ppm <= limit_ppm {
            return Ok(p);
        }
        v_ok = (v_ok + FLOW_TOL_M3_H).min(v_max);
    }
    Ok(high)
}

/// The least-power flow of [floor, v_max], P_tot quasi-convex in the flow.
fn least_power(eval: &dyn Fn(f64) -> Result<Point, SolveError>, floor: Point, v_max: f64) -> Point {
    let power = |p: &Result<Point, SolveError>| p.as_ref().map_or(f64::INFINITY, |p| p.solution.best.p_tot_w);
    let step = PROBE_STEP_M3_H.min(v_max - floor.v_m3_h);
    if step <= 0.0 {
        return floor;
    }
    let p_floor = floor.solution.best.p_tot_w;
    let probe = eval(floor.v_m3_h + step);
    if power(&probe) >= p_floor - POWER_TIE_W {
        return floor;
    }
    // Golden section on [a, b], keeping the best point seen.
    let mut best = floor;
    let keep = |p: Result<Point, SolveError>, best: &mut Point| {
        if let Ok(p) = p {
            let (pp, pb) = (p.solution.best.p_tot_w, best.solution.best.p_tot_w);
            if pp < pb - POWER_TIE_W || (pp <= pb + POWER_TIE_W && p.v_m3_h < best.v_m3_h) {
                *best = p;
            }
        }
    };
    keep(probe, &mut best);
    const INV_PHI: f64 = 0.618_033_988_749_894_9;
    let (mut a, mut b) = (best.v_m3_h, v_max);
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut pc, mut pd) = (eval(c), eval(d));
    while b - a > FLOW_TOL_M3_H {
        if power(&pc) <= power(&pd) {
            b = d;
            d = c;
            keep(std::mem::replace(&mut pd, pc), &mut best);
            c = b - INV_PHI * (b - a);
            pc = eval(c);
        } else {
            a = c;
            c = d;
            keep(std::mem::replace(&mut pc, pd), &mut best);
            d = a + INV_PHI * (b - a);
            pd = eval(d);
        }
    }
    keep(pc, &mut best);
    keep(pd, &mut best);
    // The section never evaluates its ends: the unit's most air is often
    // the answer of free cooling.
    if v_max - best.v_m3_h <= 2.0 * FLOW_TOL_M3_H {
        keep(eval(v_max), &mut best);
    }
    best
}
