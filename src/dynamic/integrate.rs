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

use super::reservoirs::{Capacities, Drive, Mat5, Temps5};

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
