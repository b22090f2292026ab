//! One step of the dynamic bus: the two-stage Rosenbrock method ROS2 of
//! Verwer, Spee, Blom and Hundsdorfer (SIAM J. Sci. Comput. 20, 1999),
//! second order and L-stable, with the inputs held over the step (the
//! controllers are sampled; see `controller`).
//!
//! Written here rather than taken from an ODE crate: the bus is five
//! reservoirs whose inputs change at every controller sample, so a step
//! is one sample; an adaptive multistep solver (diffsol's BDF, for one)
//! would restart at every sample and gain nothing, and the explicit
//! crates (ode_solvers) are not stable at the cabin air's time constant
//! with steps of seconds. ROS2 needs one Jacobian (analytic,
//! `reservoirs`) and one 5×5 LU per step and no Newton iteration.
//!
//! The heat that crosses the boundary is integrated by the same stages,
//! so that, with an exact Jacobian, Σ C_i·ΔT_i equals it to rounding: the
//! energy balance of a run closes whatever the step.
//!
//! ROS2 is a W-method: it keeps its second order with any matrix in
//! place of the Jacobian (Verwer et al. 1999, sect. 2; Hundsdorfer &
//! Verwer 2003, IV.5). [`Ros2`] uses that: it factors `I − γhJ` once and
//! keeps its inverse while the balance constants (weather, passengers, doors,
//! panels) stay and the state stays within [`REFACTOR_K`] of where it
//! was factored (only the radiation's T³ and the door flow's density
//! move J). A run then factors at its events, not at every second. The
//! boundary heat is integrated with the same matrix's weighted column
//! sums (`Jᵀc`, which is the boundary flow's gradient when J is exact),
//! so the balance still closes to rounding.

use super::reservoirs::{Capacities, Drive, Mat5, Temps5};

/// The state's distance (K, any reservoir) from where `I − γhJ` was
/// factored beyond which [`Ros2`] factors it again.
pub const REFACTOR_K: f64 = 0.5;

/// γ = 1 + 1/√2.
const GAMMA: f64 = 1.0 + std::f64::consts::FRAC_1_SQRT_2;

/// A step's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub x: Temps5,
    /// Heat into the bus across its boundary over the step (J).
    pub boundary_j: f64,
}

/// Advance `x` by `h_s` under `drive`. `None` if the step's matrix is
/// singular (it is not for positive capacities and conductances).
pub fn ros2_step(cap: &Capacities, drive: &Drive, x: &Temps5, h_s: f64) -> Option<Step> {
    let jac = cap.jacobian(drive, x);
    let w = Mat5::identity() - jac * (GAMMA * h_s);
    let lu = w.lu();
    let f1 = cap.derivative(drive, x);
    let k1 = lu.solve(&f1)?;
    let x1 = x + k1 * h_s;
    let f2 = cap.derivative(drive, &x1);
    let k2 = lu.solve(&(f2 - k1 * 2.0))?;
    let x_new = x + (k1 * 1.5 + k2 * 0.5) * h_s;
    // The boundary heat as one more (non-stiff, non-feeding-back)
    // component: its stages solve the same rows of W.
    let g = cap.boundary_gradient(drive, x);
    let e1 = cap.boundary_w(drive, x) + GAMMA * h_s * g.dot(&k1);
    let e2 = cap.boundary_w(drive, &x1) - 2.0 * e1 + GAMMA * h_s * g.dot(&k2);
    Some(Step {
        x: x_new,
        boundary_j: (1.5 * e1 + 0.5 * e2) * h_s,
    })
}

/// ROS2 with the step matrix kept between events (see the module
/// comment).
pub struct Ros2 {
    factored: Option<Factored>,
    /// False once the balance constants changed (see [`Ros2::invalidate`]).
    valid: bool,
    /// Factorisations so far (for the benchmarks and tests).
    pub factorisations: usize,
}

struct Factored {
    /// (I − γhJ)⁻¹: kept for many steps, a 5×5 product is cheaper than
    /// two triangular solves with pivoting.
    w_inv: Mat5,
    /// Jᵀ·C: the boundary flow's gradient under this J (W/K).
    g: Temps5,
    x_k: Temps5,
    h_s: f64,
}

impl Default for Ros2 {
    fn default() -> Self {
        Self::new()
    }
}

impl Ros2 {
    pub fn new() -> Self {
        Ros2 {
            factored: None,
            valid: false,
            factorisations: 0,
        }
    }

    /// The drive's balance constants changed (weather, passengers, doors,
    /// panels): factor again at the next step. The caller says so rather
    /// than the stepper comparing the constants at every step.
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Advance `x` by `h_s` under `drive`; `None` if the step's matrix is
    /// singular.
    pub fn step(&mut self, cap: &Capacities, drive: &Drive, x: &Temps5, h_s: f64) -> Option<Step> {
        let stale = match &self.factored {
            None => true,
            Some(f) => !self.valid || f.h_s != h_s || (x - f.x_k).amax() > REFACTOR_K,
        };
        if stale {
            let jac = cap.jacobian(drive, x);
            let w = Mat5::identity() - jac * (GAMMA * h_s);
            let w_inv = w.try_inverse()?;
            let c = Temps5::from_column_slice(&cap.c_j_per_k);
            self.factored = Some(Factored {
                w_inv,
                g: jac.transpose() * c,
                x_k: *x,
                h_s,
            });
            self.factorisations += 1;
            self.valid = true;
        }
        let f = self.factored.as_ref()?;
        let (f1, b1) = cap.derivative_and_boundary(drive, x);
        let k1 = f.w_inv * f1;
        let x1 = x + k1 * h_s;
        let (f2, b2) = cap.derivative_and_boundary(drive, &x1);
        let k2 = f.w_inv * (f2 - k1 * 2.0);
        let x_new = x + (k1 * 1.5 + k2 * 0.5) * h_s;
        let e1 = b1 + GAMMA * h_s * f.g.dot(&k1);
        let e2 = b2 - 2.0 * e1 + GAMMA * h_s * f.g.dot(&k2);
        Some(Step {
            x: x_new,
            boundary_j: (1.5 * e1 + 0.5 * e2) * h_s,
        })
    }
}
