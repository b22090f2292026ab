//! The heat the cabin air exchanges with the reservoirs that store it
//! (the interior mass and the two shells), from the dynamic bus's own
//! reservoirs ([`crate::dynamic::reservoirs`], ROS2 steps of
//! [`crate::dynamic::integrate`]) driven minute by minute by the
//! *measured* cabin temperature, the ambient and the sun of the log.
//!
//! Why: a window's steady state puts the shells at the steady temperatures
//! of its mean conditions and the interior mass at the cabin's, so it
//! misses the heat they take up or give back as the ambient swings over
//! the day and as the doors' dips deepen and ease with the stop pattern
//! (the interior mass alone, 1.2 MJ/K with the bundled bus, moves about
//! 330 W per K of cabin change an hour). With the cabin temperature
//! measured, those reservoirs follow from it and the weather alone (their
//! rows of eq. 16 with the interior mass's exchange): no controller, no
//! state of the cabin air. What the shells send into the cabin air then
//! depends on the fitted shell conductance and solar aperture, so it is
//! simulated again at every evaluation of the fit (a week is ten thousand
//! minute steps). The cabin air's node is held at the measured minute mean
//! (its capacity taken as infinite for the step), so the reservoirs see the
//! cabin the log saw.
//!
//! The record's reservoirs start at the steady state of its first minute
//! (the shells) and at the cabin's temperature (the interior mass), and
//! again after a gap in the minutes; a window within [`SPIN_UP_S`] of a
//! start is left out, its reservoirs not yet known. The panels are not
//! simulated: a window with them on keeps the steady state's shells.

use crate::calibrate::logs::{MINUTE_S, Minute};
use crate::dynamic::integrate::ros2_step;
use crate::dynamic::reservoirs::{CAB, Capacities, Drive, INT, RH, SI, Temps5};
use crate::physics::ghi::{GhiDecomposition, Irradiance};
use crate::physics::heat::BalanceTerms;
use crate::physics::model::{BusModel, KELVIN_OFFSET, Scenario};
use crate::solver::ScenarioSolver;

/// ASSUMPTION: the reservoirs' state is known 2 h after a start (about
/// three of the interior mass's time constants, 43 min with the bundled
/// bus; the shells' are 5–15 min): 5 % of a starting error is left.
pub const SPIN_UP_S: f64 = 7200.0;

/// A gap (s) between two minutes beyond which the reservoirs start again.
const MAX_MINUTE_GAP_S: f64 = 2.0 * MINUTE_S + 1.0;

/// The record's minutes with what does not depend on the fitted scales.
pub struct Series {
    minutes: Vec<(Minute, Irradiance, f64)>,
    /// Whether minute `k` starts the reservoirs again.
    restart: Vec<bool>,
}

/// Per minute of the record: the mean heat (W) from the inner shell's
/// convection into the cabin air is `−q_h_si`, the interior mass's `q_int`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinuteHeat {
    /// h_si·A·(T_cab − T_si), the cabin air's loss to the inner shell (W).
    pub q_h_si_w: f64,
    /// h_int·A_int·(T_int − T_cab), the interior mass's gain to the cabin air (W).
    pub q_int_w: f64,
}

impl Series {
    /// The minutes of `windows` (in time order), the sun split by `ghi`,
    /// the shading of each minute's month.
    pub fn new<'a>(
        minutes: impl Iterator<Item = &'a Minute>,
        ghi: &GhiDecomposition,
        zeta_sh: impl Fn(f64) -> f64,
    ) -> Self {
        let mut out: Vec<(Minute, Irradiance, f64)> = Vec::new();
        let mut restart = Vec::new();
        for m in minutes {
            let gap = out
                .last()
                .is_none_or(|(p, _, _)| m.start_s - p.start_s > MAX_MINUTE_GAP_S || m.start_s <= p.start_s);
            restart.push(gap);
            out.push((*m, ghi.decompose(m.ghi_w_m2, None), zeta_sh(m.start_s)));
        }
        Series { minutes: out, restart }
    }

    pub fn len(&self) -> usize {
        self.minutes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.minutes.is_empty()
    }

    /// The time (s) since the reservoirs last started, at minute `k`.
    pub fn since_start_s(&self, k: usize) -> f64 {
        let start = (0..=k).rev().find(|&j| self.restart[j]).unwrap_or(0);
        self.minutes[k].0.start_s - self.minutes[start].0.start_s
    }

    /// The index of the minute starting at `start_s`, if the record has it.
    pub fn index_of(&self, start_s: f64) -> Option<usize> {
        let k = self.minutes.partition_point(|(m, _, _)| m.start_s < start_s - 0.5);
        (k < self.minutes.len() && (self.minutes[k].0.start_s - start_s).abs() < 0.5).then_some(k)
    }

    fn scenario(&self, k: usize) -> Scenario {
        let (m, irr, zeta_sh) = &self.minutes[k];
        Scenario {
            t_amb_c: m.t_amb_c,
            dni_w_m2: irr.dni_w_m2,
            dhi_w_m2: irr.dhi_w_m2,
            sun_altitude_deg: irr.sun_altitude_deg,
            passengers: 0.0,
            door_open_frac: 0.0,
            zeta_sh: *zeta_sh,
        }
    }

    /// Every minute's heat with `model` (the candidate bus) and the
    /// capacities of its `[dynamic]` section.
    pub fn heats(&self, model: &BusModel, cap: &Capacities) -> Result<Vec<MinuteHeat>, String> {
        let mut frozen = *cap;
        // The cabin air is the log's: its node does not move in a step.
        frozen.c_j_per_k[CAB] = 1e30;
        let mut x = Temps5::zeros();
        let mut out = Vec::with_capacity(self.minutes.len());
        for k in 0..self.minutes.len() {
            let m = &self.minutes[k].0;
            let sc = self.scenario(k);
            let t_cab_k = m.t_cab_c + KELVIN_OFFSET;
            if self.restart[k] {
                let s = ScenarioSolver::new(model, &sc)
                    .and_then(|solver| solver.at_t_cab(m.t_cab_c, false))
                    .map_err(|e| format!("the reservoirs' start at {} s: {e}", m.start_s))?;
                x = Temps5::new(
                    t_cab_k,
                    t_cab_k,
                    t_cab_k,
                    s.t_si_c + KELVIN_OFFSET,
                    s.t_so_c + KELVIN_OFFSET,
                );
            }
            x[CAB] = t_cab_k;
            x[RH] = t_cab_k;
            let drive = Drive {
                terms: BalanceTerms::new(model, &sc, false),
                q_hvac_w: 0.0,
                p_rh_w: 0.0,
            };
            let step = ros2_step(&frozen, &drive, &x, MINUTE_S)
                .ok_or_else(|| format!("the reservoirs' step at {} s is singular", m.start_s))?;
            let mut next = step.x;
            next[CAB] = t_cab_k;
            // The step's mean by the trapezoid (the cabin held).
            let t_si_k = 0.5 * (x[SI] + next[SI]);
            let t_int_k = 0.5 * (x[INT] + next[INT]);
            out.push(MinuteHeat {
                q_h_si_w: drive.terms.hsi_a_w_per_k * (t_cab_k - t_si_k),
                q_int_w: cap.h_int_a_w_per_k * (t_int_k - t_cab_k),
            });
            x = next;
        }
        Ok(out)
    }
}
