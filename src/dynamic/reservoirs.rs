//! The five reservoirs of the dynamic bus and their right-hand side:
//! `C_i dT_i/dt = Σ flows_i`, where the flows are the steady state's own
//! (`physics::heat`, eqs. 1–14) and the rows of eq. (16) are the net heat
//! into the cabin air, the panels and the two shells. The fifth reservoir,
//! the interior mass, exchanges heat with the cabin air alone, so at a
//! steady state it sits at the cabin's temperature and changes nothing.
//!
//! Also the analytic Jacobian the stiff integrator needs (checked against
//! finite differences in the tests), and the heat that crosses the bus's
//! boundary, for the energy balance.

use nalgebra::{SMatrix, SVector};

use crate::physics::dynamics::Dynamics;
use crate::physics::heat::{BalanceTerms, HeatFlows, Temps, balance_residuals_w};
use crate::physics::model::SIGMA_W_PER_M2K4;

/// Number of reservoirs.
pub const N: usize = 5;
/// Reservoir temperatures (K), indexed by [`CAB`] … [`SO`].
pub type Temps5 = SVector<f64, N>;
pub type Mat5 = SMatrix<f64, N, N>;

/// Cabin air.
pub const CAB: usize = 0;
/// Interior mass.
pub const INT: usize = 1;
/// Radiant panels.
pub const RH: usize = 2;
/// Inner shell.
pub const SI: usize = 3;
/// Outer shell.
pub const SO: usize = 4;

/// The heat inputs held over one step: the scenario's balance constants
/// (weather, passengers, doors, panels on or off) and the two heaters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    pub terms: BalanceTerms,
    /// HVAC heat into the cabin air (W; negative cools).
    pub q_hvac_w: f64,
    /// Electric power of the panels (W).
    pub p_rh_w: f64,
}

impl Drive {
    fn panels_on(&self) -> bool {
        self.terms.a_rh_m2 > 0.0
    }
}

/// The capacities of a bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capacities {
    /// C_i (J/K), indexed like [`Temps5`].
    pub c_j_per_k: [f64; N],
    /// h_int·A_int (W/K).
    pub h_int_a_w_per_k: f64,
}

impl Capacities {
    pub fn new(d: &Dynamics) -> Self {
        Capacities {
            c_j_per_k: [
                d.c_cab_j_per_k,
                d.c_int_j_per_k,
                d.c_rh_j_per_k,
                d.c_si_j_per_k,
                d.c_so_j_per_k,
            ],
            h_int_a_w_per_k: d.h_int_a_w_per_k,
        }
    }

    /// The steady state's flows at `x`; the panels radiate at their own
    /// temperature (the steady state holds them at the target).
    pub fn flows(&self, drive: &Drive, x: &Temps5) -> HeatFlows {
        let mut terms = drive.terms;
        if drive.panels_on() {
            terms.t_rh_k = x[RH];
        }
        terms.flows(&temps(x))
    }

    /// Net heat into each reservoir (W): eq. (16)'s rows, and the interior
    /// mass's exchange with the cabin air.
    pub fn net_heat_w(&self, drive: &Drive, x: &Temps5) -> Temps5 {
        self.net_heat_from(&self.flows(drive, x), drive, x)
    }

    fn net_heat_from(&self, f: &HeatFlows, drive: &Drive, x: &Temps5) -> Temps5 {
        let [cab, rh, si, so] = balance_residuals_w(f, drive.q_hvac_w, drive.p_rh_w);
        let q_int_w = self.h_int_a_w_per_k * (x[INT] - x[CAB]);
        // With the panels off the steady state has no panel reservoir
        // (A_rh = 0, eq. 16's row is P_rh = 0); the node then stands still.
        let rh = if drive.panels_on() { rh } else { 0.0 };
        Temps5::new(cab + q_int_w, -q_int_w, rh, si, so)
    }

    /// dT/dt (K/s).
    pub fn derivative(&self, drive: &Drive, x: &Temps5) -> Temps5 {
        let q = self.net_heat_w(drive, x);
        Temps5::from_fn(|i, _| q[i] / self.c_j_per_k[i])
    }

    /// dT/dt (K/s) and the boundary flow (W) from one evaluation of the
    /// flows: what a step needs at each stage.
    pub fn derivative_and_boundary(&self, drive: &Drive, x: &Temps5) -> (Temps5, f64) {
        let f = self.flows(drive, x);
        let q = self.net_heat_from(&f, drive, x);
        (
            Temps5::from_fn(|i, _| q[i] / self.c_j_per_k[i]),
            Self::boundary_from(&f, drive),
        )
    }

    /// ∂(dT_i/dt)/∂T_j (1/s), analytic.
    pub fn jacobian(&self, drive: &Drive, x: &Temps5) -> Mat5 {
        let t = &drive.terms;
        let mut j = Mat5::zeros();
        let door_w_per_k = t.exchange_loss_w(x[CAB]).1;
        let h_int = self.h_int_a_w_per_k;
        let (hrh, hsi, hso, k) = if drive.panels_on() {
            (t.hrh_a_w_per_k, t.hsi_a_w_per_k, t.hso_a_w_per_k, t.k_a_w_per_k)
        } else {
            (0.0, t.hsi_a_w_per_k, t.hso_a_w_per_k, t.k_a_w_per_k)
        };
        // Eq. (14) linearised: 4σA_rh·T³ at each end.
        let r_rh = |tk: f64| 4.0 * SIGMA_W_PER_M2K4 * t.a_rh_m2 * tk.powi(3);
        // Eq. (13): 4σA_body·T_so³.
        let r_so = 4.0 * t.sigma_a_body_w_per_k4 * x[SO].powi(3);
        // Cabin air: Q_pass + Q_h,rh − Q_h,si − Q_door − Q_vent + Q_sol,cab + Q_hvac + Q_int.
        j[(CAB, CAB)] = -hrh - hsi - door_w_per_k - h_int;
        j[(CAB, INT)] = h_int;
        j[(CAB, RH)] = hrh;
        j[(CAB, SI)] = hsi;
        // Interior mass.
        j[(INT, CAB)] = h_int;
        j[(INT, INT)] = -h_int;
        if drive.panels_on() {
            // Panels: P_rh − Q_r,rh − Q_h,rh.
            j[(RH, CAB)] = hrh;
            j[(RH, RH)] = -r_rh(x[RH]) - hrh;
            j[(RH, SI)] = r_rh(x[SI]);
            j[(SI, RH)] = r_rh(x[RH]);
        }
        // Inner shell: Q_r,rh + Q_h,si + Q_sol,si − Q_k.
        j[(SI, CAB)] = hsi;
        j[(SI, SI)] = -r_rh(x[SI]) - hsi - k;
        j[(SI, SO)] = k;
        // Outer shell: Q_k − Q_h,so − Q_r,so + Q_sol,so.
        j[(SO, SI)] = k;
        j[(SO, SO)] = -k - hso - r_so;
        for i in 0..N {
            let c = self.c_j_per_k[i];
            for col in 0..N {
                j[(i, col)] /= c;
            }
        }
        j
    }

    /// Heat crossing the bus's boundary (W, into the bus), written out from
    /// the flows, not summed from the rows: passengers, sun, HVAC and
    /// panels in; doors, outdoor air, the outer shell's convection and
    /// radiation out.
    /// Every internal flow leaves one reservoir and enters another, so the
    /// stored heat changes by exactly this; the tests hold the rows to it.
    pub fn boundary_w(&self, drive: &Drive, x: &Temps5) -> f64 {
        Self::boundary_from(&self.flows(drive, x), drive)
    }

    fn boundary_from(f: &HeatFlows, drive: &Drive) -> f64 {
        let p_rh_w = if drive.panels_on() { drive.p_rh_w } else { 0.0 };
        f.q_pass_w + f.q_sol_cab_w + f.q_sol_si_w + f.q_sol_so_w + drive.q_hvac_w + p_rh_w
            - f.q_door_w
            - f.q_vent_w
            - f.q_h_so_w
            - f.q_r_so_w
    }

    /// ∂(boundary_w)/∂T_j (W/K): only the doors and outdoor air (T_cab) and the outer
    /// shell (T_so) depend on the state.
    pub fn boundary_gradient(&self, drive: &Drive, x: &Temps5) -> Temps5 {
        let t = &drive.terms;
        let mut g = Temps5::zeros();
        g[CAB] = -t.exchange_loss_w(x[CAB]).1;
        g[SO] = -t.hso_a_w_per_k - 4.0 * t.sigma_a_body_w_per_k4 * x[SO].powi(3);
        g
    }

    /// The time constants (s) of the bus linearised at `x` with the heat
    /// inputs held (the unit off or at a fixed output): −1/λ of the
    /// Jacobian's eigenvalues, slowest first. The slowest is the dominant
    /// time constant of a step response.
    pub fn time_constants_s(&self, drive: &Drive, x: &Temps5) -> Vec<f64> {
        let j = self.jacobian(drive, x);
        let mut tau: Vec<f64> = j
            .complex_eigenvalues()
            .iter()
            .filter(|l| l.re < -1e-12)
            .map(|l| -1.0 / l.re)
            .collect();
        tau.sort_by(|a, b| b.total_cmp(a));
        tau
    }

    /// Heat stored relative to 0 K (J): Σ C_i·T_i over the reservoirs in
    /// use (the panels only while on).
    pub fn stored_j(&self, x: &Temps5, panels_on: bool) -> f64 {
        (0..N)
            .filter(|&i| i != RH || panels_on)
            .map(|i| self.c_j_per_k[i] * x[i])
            .sum()
    }
}

/// The steady state's four temperatures from the five.
pub fn temps(x: &Temps5) -> Temps {
    Temps {
        t_cab_k: x[CAB],
        t_rh_k: x[RH],
        t_si_k: x[SI],
        t_so_k: x[SO],
    }
}
