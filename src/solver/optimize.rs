//! Optimisation-based solution (paper Sec. 3.1, problem 24):
//!
//!   minimise P_tot = Q_hp/γ_hp + Q_ac/γ_ac + P_rh over Q_hp, Q_ac ≥ 0
//!   s.t. eq. (16), Ψ_min ≤ PMV ≤ Ψ_max (20), Q_hvac = Q_hp − Q_ac (21),
//!        T_rh = T_rh,tgt (23),
//!
//! with P_rh eliminated through (23): for every candidate (Q_hp, Q_ac) the
//! four rows of eq. (16) are solved together for (T_cab, T_s,i, T_s,o, P_rh)
//! by Newton's method on the full 4×4 Jacobian (nalgebra LU), and COBYLA
//! (Powell's derivative-free constrained optimiser, the `cobyla` crate)
//! handles the PMV window. Unlike the paper we evaluate the exact ISO 7730
//! PMV rather than a polynomial fit of it, so both methods use the same
//! comfort model and must agree.

use std::cell::RefCell;

use cobyla::{Func, RhoBeg, StopTols, minimize};
use nalgebra::{Matrix4, Vector4};

use super::{Branch, PmvWindow, SolveError, State, finish_state};
use crate::physics::heat::{Temps, balance_residuals_w};
use crate::physics::model::{KELVIN_OFFSET, SIGMA_W_PER_M2K4};

/// A solved forward model: the state for given heat inputs.
#[derive(Clone, Copy)]
struct Forward {
    temps: Temps,
    p_rh_w: f64,
    pmv: f64,
    /// The coil's latent load (W), priced with the sensible.
    q_coil_latent_w: f64,
}

/// The cabin air at a forward solution (with the water balance): its
/// vapour pressure (Pa) and the coil's latent load (W); (NaN, 0) without.
type Moist = (f64, f64);

/// Solve eq. (16) for x = (T_cab, T_si, T_so, P_rh) at a given Q_hvac.
/// With the water balance, the cabin row gets the passengers' sensible
/// heat only, their latent heat taken at each iterate's cabin air (a
/// fixed point inside Newton's steps: it depends on T_cab only through
/// the coil's inlet and saturation, and the Jacobian leaves it out).
fn forward(b: &Branch, q_hvac_w: f64, start: &Vector4<f64>) -> Result<(Vector4<f64>, Moist), SolveError> {
    let t = &b.terms;
    let s_rh = SIGMA_W_PER_M2K4 * t.a_rh_m2;
    let mut x = *start;
    for _ in 0..100 {
        let temps = Temps {
            t_cab_k: x[0],
            t_rh_k: t.t_rh_k,
            t_si_k: x[1],
            t_so_k: x[2],
        };
        let mut f = t.flows(&temps);
        let mut moist = (f64::NAN, 0.0);
        if let Some(air) = &b.air {
            let a = air.at(t, x[0], q_hvac_w, false);
            f.q_pass_w -= a.q_latent_pass_w;
            moist = (a.p_a_pa, a.q_latent_coil_w);
        }
        let p_rh = if b.rh_on { x[3] } else { 0.0 };
        let r = balance_residuals_w(&f, q_hvac_w, p_rh);
        let (_, d_door) = t.exchange_loss_w(x[0]);
        // ∂(rows 1–4)/∂(T_cab, T_si, T_so, P_rh).
        let j = Matrix4::new(
            -t.hrh_a_w_per_k - t.hsi_a_w_per_k - d_door,
            t.hsi_a_w_per_k,
            0.0,
            0.0,
            t.hrh_a_w_per_k,
            4.0 * s_rh * x[1].powi(3),
            0.0,
            1.0,
            t.hsi_a_w_per_k,
            -4.0 * s_rh * x[1].powi(3) - t.hsi_a_w_per_k - t.k_a_w_per_k,
            t.k_a_w_per_k,
            0.0,
            0.0,
            t.k_a_w_per_k,
            -t.k_a_w_per_k - t.hso_a_w_per_k - 4.0 * t.sigma_a_body_w_per_k4 * x[2].powi(3),
            0.0,
        );
        let rv = Vector4::new(r[0], if b.rh_on { r[1] } else { 0.0 }, r[2], r[3]);
        let dx = j.lu().solve(&(-rv)).ok_or_else(|| SolveError::NotConverged {
            what: "coupled balance (Newton)",
            detail: "singular Jacobian".into(),
        })?;
        // Limit temperature steps to 30 K far from the root.
        let scale = (30.0 / dx.fixed_rows::<3>(0).amax()).min(1.0);
        x += dx * scale;
        if !x.iter().all(|v| v.is_finite()) || x[0] <= 0.0 || x[1] <= 0.0 || x[2] <= 0.0 {
            break;
        }
        if dx.fixed_rows::<3>(0).amax() < 1e-10 && scale == 1.0 {
            return Ok((x, moist));
        }
    }
    Err(SolveError::NotConverged {
        what: "coupled balance (Newton)",
        detail: format!("Q_hvac = {q_hvac_w:.1} W"),
    })
}

/// Minimum power within the window by COBYLA over (Q_hp, Q_ac) in kW.
pub(super) fn solve_branch(b: &Branch, window: PmvWindow) -> Result<State, SolveError> {
    let t = &b.terms;
    let t_inf = t.t_inf_k;
    let start = Vector4::new(t_inf + 10.0, t_inf + 5.0, t_inf + 1.0, 0.0);
    let cache: RefCell<Option<([f64; 2], Forward)>> = RefCell::new(None);
    let error: RefCell<Option<SolveError>> = RefCell::new(None);
    let last_x: RefCell<Vector4<f64>> = RefCell::new(start);
    let evaluations = RefCell::new(0u32);

    // The forward model at a candidate, memoised for the objective and the
    // two constraints that COBYLA evaluates at the same point.
    let eval = |u: &[f64]| -> Option<Forward> {
        let key = [u[0], u[1]];
        if let Some((k, fw)) = *cache.borrow()
            && k == key
        {
            return Some(fw);
        }
        let q_hvac = 1000.0 * (u[0] - u[1]);
        let x0 = *last_x.borrow();
        match forward(b, q_hvac, &x0) {
            Ok((x, (p_a_pa, q_coil_latent_w))) => {
                *last_x.borrow_mut() = x;
                *evaluations.borrow_mut() += 1;
                let fw = Forward {
                    temps: Temps {
                        t_cab_k: x[0],
                        t_rh_k: t.t_rh_k,
                        t_si_k: x[1],
                        t_so_k: x[2],
                    },
                    p_rh_w: if b.rh_on { x[3] } else { 0.0 },
                    pmv: b
                        .comfort_at_vapour_pressure(x[0] - KELVIN_OFFSET, x[1] - KELVIN_OFFSET, p_a_pa)
                        .0,
                    q_coil_latent_w,
                };
                *cache.borrow_mut() = Some((key, fw));
                Some(fw)
            }
            Err(e) => {
                error.borrow_mut().get_or_insert(e);
                None
            }
        }
    };
    let objective = |u: &[f64], _: &mut ()| -> f64 {
        match eval(u) {
            Some(fw) => {
                let dt = fw.temps.t_cab_k - t_inf;
                1000.0 * u[0] / b.model.cop.heating_cop(dt)
                    + (1000.0 * u[1] + fw.q_coil_latent_w) / b.model.cop.cooling_cop(dt)
                    + fw.p_rh_w
            }
            None => 1e12,
        }
    };
    // COBYLA keeps constraints c(u) ≥ 0.
    let above_min = |u: &[f64], _: &mut ()| eval(u).map_or(-1e3, |fw| fw.pmv - window.min);
    let below_max = |u: &[f64], _: &mut ()| eval(u).map_or(-1e3, |fw| window.max - fw.pmv);
    let cons: [&dyn Func<()>; 2] = [&above_min, &below_max];

    // The unit's capacity limits are not bounds here: the optimum is found
    // without them and then checked by `finish_state`, so that a scenario
    // beyond the limits reports the heat it would need. 10 MW only keeps
    // COBYLA's box finite.
    let bounds = [(0.0, 1e4), (0.0, 1e4)];
    let stop = StopTols {
        xtol_abs: vec![1e-9; 2],
        ..StopTols::default()
    };
    let result = minimize(
        objective,
        &[0.0, 0.0],
        &bounds,
        &cons,
        (),
        4000,
        RhoBeg::All(5.0),
        Some(stop),
    );
    if let Some(e) = error.borrow_mut().take() {
        return Err(e);
    }
    let (u, status) = match result {
        Ok((status, u, _)) => (u, format!("{status:?}")),
        Err((status, _, _)) => {
            return Err(SolveError::NotConverged {
                what: "COBYLA",
                detail: format!("{status:?}"),
            });
        }
    };
    let fw = eval(&u).ok_or_else(|| SolveError::NotConverged {
        what: "COBYLA",
        detail: "forward model failed at the optimum".into(),
    })?;
    let tol = 1e-6;
    if fw.pmv < window.min - tol || fw.pmv > window.max + tol {
        return Err(SolveError::Unreachable {
            what: format!(
                "PMV window [{}, {}] (COBYLA {status} ended at PMV {:.4})",
                window.min, window.max, fw.pmv
            ),
        });
    }
    let q_hvac = 1000.0 * (u[0] - u[1]);
    let n = *evaluations.borrow();
    finish_state(b, fw.temps, q_hvac, fw.p_rh_w, n)
}
