//! Root-finding solution (paper Sec. 3.2) by a nested reduction of eq. (16).
//!
//! For a given cabin temperature the shell rows (inner and outer shell) fix
//! T_si and T_so: row 3 gives T_so explicitly from T_si,
//!   T_so = T_si − [Q_r,rh(T_si) + h_si A (T_cab − T_si) + Q_sol,s,i]/(k A),
//! and row 4 is then a strictly decreasing scalar function of T_si, solved
//! by Newton. Row 1 gives Q_hvac and row 2 gives P_rh explicitly. What is
//! left is one equation in T_cab: Q_hvac(T_cab) = 0 (passive) or
//! PMV(T_cab) = Ψ_tgt (eq. 25), both increasing in T_cab, solved by Brent
//! on a bracket that secant steps make narrow (issue 15: about 11
//! evaluations for a heated winter hour, where a bracket widened outward
//! from the guess took 16). The first secant of a PMV search goes through
//! the passive state, that of the passive search is a Newton step on the
//! shell's series conductance; each search hands the state it evaluated
//! at its root back, rather than evaluating it again.

use std::cell::Cell;

use super::{Branch, PmvWindow, SolveError, State, finish_state};
use crate::physics::heat::{BalanceTerms, Temps};
use crate::physics::model::{KELVIN_OFFSET, SIGMA_W_PER_M2K4};
use crate::solver::numeric::{RootError, Tolerance, bracket_increasing, bracket_secant, brent};

/// Cabin temperatures searched (°C).
const T_CAB_MIN_C: f64 = -60.0;
const T_CAB_MAX_C: f64 = 100.0;
/// Brent tolerance on T_cab (K): the bracket's width …
const T_CAB_TOL_K: f64 = 1e-9;
/// … or the interpolation step, the error of the result (see
/// [`brent`]).
const T_CAB_STEP_TOL_K: f64 = 1e-11;

/// Shell temperatures (K) for a cabin temperature, with Newton iterations.
fn shell(b: &Branch, t_cab_k: f64, t_si_guess_k: f64) -> Result<(f64, f64, u32), SolveError> {
    let t = &b.terms;
    let s_rh = SIGMA_W_PER_M2K4 * t.a_rh_m2;
    let t_rh4 = t.t_rh_k.powi(4);
    let t_inf4 = t.t_inf_k.powi(4);
    let mut t_si = t_si_guess_k;
    for it in 1..=60 {
        let t_si3 = t_si.powi(3);
        let q_k = s_rh * (t_rh4 - t_si3 * t_si) + t.hsi_a_w_per_k * (t_cab_k - t_si) + t.gains.q_sol_si_w;
        let dq_k = -4.0 * s_rh * t_si3 - t.hsi_a_w_per_k;
        let t_so = t_si - q_k / t.k_a_w_per_k;
        let dt_so = 1.0 - dq_k / t.k_a_w_per_k;
        let t_so3 = t_so.powi(3);
        let g = q_k - t.hso_a_w_per_k * (t_so - t.t_inf_k) - t.sigma_a_body_w_per_k4 * (t_so3 * t_so - t_inf4)
            + t.gains.q_sol_so_w;
        let dg = dq_k - (t.hso_a_w_per_k + 4.0 * t.sigma_a_body_w_per_k4 * t_so3) * dt_so;
        // dg < 0 always: Newton on a strictly decreasing smooth function,
        // with the step limited to 50 K while far from the root.
        let step = (-g / dg).clamp(-50.0, 50.0);
        t_si += step;
        if !t_si.is_finite() || t_si <= 0.0 {
            break;
        }
        if step.abs() < 1e-11 * t_si {
            let q_k = s_rh * (t_rh4 - t_si.powi(4)) + t.hsi_a_w_per_k * (t_cab_k - t_si) + t.gains.q_sol_si_w;
            return Ok((t_si, t_si - q_k / t.k_a_w_per_k, it));
        }
    }
    Err(SolveError::NotConverged {
        what: "inner/outer shell balance (eq. 16 rows 3-4)",
        detail: format!("T_cab = {:.3} °C", t_cab_k - KELVIN_OFFSET),
    })
}

/// The resistance (K/W) of the shell's conductances in series, cabin air
/// to ambient (the outer radiation linearised at T∞, the panels ignored).
fn series_r_k_per_w(b: &Branch) -> f64 {
    let t = &b.terms;
    let h_out = t.hso_a_w_per_k + 4.0 * t.sigma_a_body_w_per_k4 * t.t_inf_k.powi(3);
    1.0 / t.hsi_a_w_per_k + 1.0 / t.k_a_w_per_k + 1.0 / h_out
}

/// A first guess of T_si from the conductances in series.
fn t_si_guess(b: &Branch, t_cab_k: f64) -> f64 {
    let t = &b.terms;
    t_cab_k - (t_cab_k - t.t_inf_k) / (t.hsi_a_w_per_k * series_r_k_per_w(b))
}

/// dT_si/dT_cab of [`t_si_guess`].
fn t_si_slope(b: &Branch) -> f64 {
    1.0 - 1.0 / (b.terms.hsi_a_w_per_k * series_r_k_per_w(b))
}

/// An estimate of dQ_hvac/dT_cab (W/K) at `t_cab_k` from row 1 with the
/// shell's conductances in series (as [`t_si_guess`]): the first step of
/// the Q_hvac searches.
fn q_hvac_slope_w_per_k(b: &Branch, t_cab_k: f64) -> f64 {
    let t = &b.terms;
    1.0 / series_r_k_per_w(b) + t.exchange_loss_w(t_cab_k).1 + t.hrh_a_w_per_k
}

/// Everything that follows from a cabin temperature by rows 1–4.
#[derive(Clone, Copy)]
struct Reduced {
    temps: Temps,
    q_hvac_w: f64,
    p_rh_w: f64,
    /// The cabin's water vapour pressure (Pa) from the water balance, NaN
    /// without it.
    p_a_pa: f64,
}

/// The unit's heat and the cabin's vapour pressure at `t_cab_k` from the
/// dry balance's `q_hvac_dry_w` (kept out of line: the dry model's
/// evaluation stays as small as it was).
#[inline(never)]
fn with_latent(air: &super::humid::AirBalance, t: &BalanceTerms, t_cab_k: f64, q_hvac_dry_w: f64) -> (f64, f64) {
    let a = air.at(t, t_cab_k, q_hvac_dry_w, true);
    (a.q_hvac_w, a.p_a_pa)
}

/// Points kept of a search: the root a search returns is one of the
/// points it evaluated, most often one of the last few.
const KEPT: usize = 4;

struct Reducer<'b, 'a> {
    b: &'b Branch<'a>,
    /// The last two solved shells (T_cab, T_si), K: the next shell's
    /// Newton starts on the line through them (T_si is close to linear in
    /// T_cab), which saves an iteration or two when T_cab jumps.
    last: Cell<[(f64, f64); 2]>,
    /// The last [`KEPT`] evaluations (T_cab K, what followed), newest at
    /// `kept_next - 1`.
    kept: [Cell<Option<(f64, Reduced)>>; KEPT],
    kept_next: Cell<usize>,
    evaluations: Cell<u32>,
}

impl<'b, 'a> Reducer<'b, 'a> {
    fn new(b: &'b Branch<'a>) -> Self {
        Reducer {
            b,
            last: Cell::new([(f64::NAN, f64::NAN); 2]),
            kept: Default::default(),
            kept_next: Cell::new(0),
            evaluations: Cell::new(0),
        }
    }

    /// What an earlier evaluation at exactly `t_cab_k` gave.
    fn kept_at(&self, t_cab_k: f64) -> Option<Reduced> {
        self.kept
            .iter()
            .filter_map(Cell::get)
            .find(|(x, _)| *x == t_cab_k)
            .map(|(_, r)| r)
    }

    /// A reducer whose first shell starts from that of a solved state
    /// `p` of the same branch (a search from the passive state).
    fn from_state(b: &'b Branch<'a>, p: &State) -> Self {
        let r = Reducer::new(b);
        r.last.set([
            (f64::NAN, f64::NAN),
            (p.t_cab_c + KELVIN_OFFSET, p.t_si_c + KELVIN_OFFSET),
        ]);
        r
    }

    /// The shell Newton's first T_si: on the line through the last two
    /// shells, else from the last one along the series-conductance slope,
    /// else the series-conductance guess.
    fn t_si_start(&self, t_cab_k: f64) -> f64 {
        let [(c0, s0), (c1, s1)] = self.last.get();
        let guess = if !s1.is_finite() {
            return t_si_guess(self.b, t_cab_k);
        } else if s0.is_finite() && c1 != c0 {
            s1 + (s1 - s0) / (c1 - c0) * (t_cab_k - c1)
        } else {
            s1 + t_si_slope(self.b) * (t_cab_k - c1)
        };
        if guess.is_finite() && guess > 0.0 { guess } else { s1 }
    }

    fn at(&self, t_cab_k: f64) -> Result<Reduced, SolveError> {
        let b = self.b;
        let t = &b.terms;
        let (t_si, t_so, _) = shell(b, t_cab_k, self.t_si_start(t_cab_k))?;
        let [_, newest] = self.last.get();
        self.last.set([newest, (t_cab_k, t_si)]);
        self.evaluations.set(self.evaluations.get() + 1);
        let q_h_rh = t.hrh_a_w_per_k * (t.t_rh_k - t_cab_k);
        let q_h_si = t.hsi_a_w_per_k * (t_cab_k - t_si);
        let (q_exchange, _) = t.exchange_loss_w(t_cab_k);
        // Row 1 of eq. (16) solved for Q_hvac; row 2 for P_rh.
        let mut q_hvac = q_h_si + q_exchange - t.q_pass_w - t.gains.q_sol_cab_w - q_h_rh;
        // With the water balance, the passengers' latent heat is not the
        // cabin air's: the unit makes up for it, and the coil it cools
        // condenses water by the heat it then moves.
        let mut p_a_pa = f64::NAN;
        if let Some(air) = &b.air {
            (q_hvac, p_a_pa) = with_latent(air, t, t_cab_k, q_hvac);
        }
        let p_rh = if b.rh_on { t.q_r_rh_w(t_si) + q_h_rh } else { 0.0 };
        let r = Reduced {
            temps: Temps {
                t_cab_k,
                t_rh_k: t.t_rh_k,
                t_si_k: t_si,
                t_so_k: t_so,
            },
            q_hvac_w: q_hvac,
            p_rh_w: p_rh,
            p_a_pa,
        };
        let i = self.kept_next.get();
        self.kept[i % KEPT].set(Some((t_cab_k, r)));
        self.kept_next.set(i + 1);
        Ok(r)
    }

    /// Root in T_cab (°C) of the increasing function `f`, searched from
    /// `guess_c` and, if given, a point `anchor` = (T_cab °C, f) already
    /// known; the first error of an inner solve is kept and returned.
    ///
    /// Secant steps bracket the root narrowly (`bracket_secant`), else the
    /// bracket is widened outward from the guess (`bracket_increasing`);
    /// Brent then closes it to [`T_CAB_TOL_K`].
    fn solve_t_cab(
        &self,
        guess_c: f64,
        anchor: Option<(f64, f64)>,
        slope: f64,
        what: impl Fn() -> String,
        f: impl Fn(&Reduced) -> f64,
    ) -> Result<Reduced, SolveError> {
        let inner_error: Cell<Option<SolveError>> = Cell::new(None);
        let eval = |t_cab_c: f64| match self.at(t_cab_c + KELVIN_OFFSET) {
            Ok(r) => f(&r),
            Err(e) => {
                inner_error.set(Some(e));
                f64::NAN
            }
        };
        let map_err = |e: RootError| match inner_error.take() {
            Some(inner) => inner,
            None => match e {
                RootError::NoSignChange { .. } => SolveError::Unreachable { what: what() },
                other => SolveError::NotConverged {
                    what: "cabin temperature search",
                    detail: format!("{} ({other:?})", what()),
                },
            },
        };
        let (a, fa, c, fc) = match bracket_secant(eval, guess_c, anchor, slope, 2.0, T_CAB_MIN_C, T_CAB_MAX_C) {
            (Some(bracket), _) => bracket,
            (None, _) => {
                // (An inner failure where a secant strayed is not the
                // search's: the outward search decides.)
                inner_error.set(None);
                let (a, fa, c, fc, _) =
                    bracket_increasing(eval, guess_c - 2.0, guess_c + 2.0, 5.0, T_CAB_MIN_C, T_CAB_MAX_C)
                        .map_err(map_err)?;
                (a, fa, c, fc)
            }
        };
        let root = brent(
            eval,
            a,
            fa,
            c,
            fc,
            Tolerance {
                x: T_CAB_TOL_K,
                step: T_CAB_STEP_TOL_K,
            },
            200,
        )
        .map_err(map_err)?;
        let t_cab_k = root.x + KELVIN_OFFSET;
        match self.kept_at(t_cab_k) {
            Some(r) => Ok(r),
            None => self.at(t_cab_k),
        }
    }
}

/// The passive state (Q_hvac = 0).
pub(super) fn passive(b: &Branch) -> Result<State, SolveError> {
    let r = Reducer::new(b);
    let guess_c = b.terms.t_inf_k - KELVIN_OFFSET + 5.0;
    let s = r.solve_t_cab(
        guess_c,
        None,
        q_hvac_slope_w_per_k(b, guess_c + KELVIN_OFFSET),
        || "Q_hvac = 0".to_string(),
        |x| x.q_hvac_w,
    )?;
    finish_state(b, s.temps, 0.0, s.p_rh_w, r.evaluations.get())
}

/// The state at mean PMV = `target` (eq. 25), whatever Q_hvac it takes,
/// searched from the passive state `p` (about 3 K per PMV unit away).
pub(super) fn state_at_pmv(b: &Branch, p: &State, target: f64) -> Result<State, SolveError> {
    let r = Reducer::from_state(b, p);
    let guess_c = (p.t_cab_c + 3.0 * (target - p.pmv)).clamp(T_CAB_MIN_C + 3.0, T_CAB_MAX_C - 3.0);
    let s = r.solve_t_cab(
        guess_c,
        Some((p.t_cab_c, p.pmv - target)),
        1.0 / 3.0,
        || format!("mean PMV = {target}"),
        |x| {
            let (t_cab_c, t_si_c) = (x.temps.t_cab_k - KELVIN_OFFSET, x.temps.t_si_k - KELVIN_OFFSET);
            let pmv = if b.air.is_none() {
                b.comfort(t_cab_c, t_si_c).0
            } else {
                b.comfort_at_vapour_pressure(t_cab_c, t_si_c, x.p_a_pa).0
            };
            pmv - target
        },
    )?;
    finish_state(b, s.temps, s.q_hvac_w, s.p_rh_w, r.evaluations.get() + p.iterations)
}

/// The state at a fixed cabin air temperature (°C), whatever Q_hvac it
/// takes: rows 3–4 of eq. (16) give the shell, row 1 the HVAC heat and row
/// 2 the panels' power, with no search in T_cab. This is where a
/// controller that holds the cabin at a setpoint ends up.
pub(super) fn state_at_t_cab(b: &Branch, t_cab_c: f64) -> Result<State, SolveError> {
    if !(T_CAB_MIN_C..=T_CAB_MAX_C).contains(&t_cab_c) {
        return Err(SolveError::Unreachable {
            what: format!("a cabin temperature of {t_cab_c} °C (searched range {T_CAB_MIN_C}…{T_CAB_MAX_C} °C)"),
        });
    }
    let r = Reducer::new(b);
    let s = r.at(t_cab_c + KELVIN_OFFSET)?;
    finish_state(b, s.temps, s.q_hvac_w, s.p_rh_w, r.evaluations.get())
}

/// The state whose HVAC heat is `q_hvac_w` (eq. 16 row 1 solved for
/// T_cab): where a unit at full capacity leaves the cabin when the comfort
/// window needs more. Q_hvac rises with T_cab, so the root is unique; the
/// search starts between the passive state `p` (Q_hvac = 0) and `toward`,
/// a state that needed more heat than `q_hvac_w`.
pub(super) fn state_at_q_hvac(b: &Branch, p: &State, toward: &State, q_hvac_w: f64) -> Result<State, SolveError> {
    let r = Reducer::from_state(b, p);
    let share = if toward.q_hvac_w != 0.0 {
        (q_hvac_w / toward.q_hvac_w).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let guess_c = (p.t_cab_c + share * (toward.t_cab_c - p.t_cab_c)).clamp(T_CAB_MIN_C + 3.0, T_CAB_MAX_C - 3.0);
    let s = r.solve_t_cab(
        guess_c,
        Some((p.t_cab_c, -q_hvac_w)),
        q_hvac_slope_w_per_k(b, guess_c + KELVIN_OFFSET),
        || format!("Q_hvac = {q_hvac_w:.0} W"),
        |x| x.q_hvac_w - q_hvac_w,
    )?;
    finish_state(b, s.temps, s.q_hvac_w, s.p_rh_w, r.evaluations.get() + p.iterations)
}

/// Minimum power within the window given the passive state `p`: passive if
/// it complies, else the state at the violated limit (Sec. 3.2).
pub(super) fn solve_branch(b: &Branch, p: &State, window: PmvWindow) -> Result<State, SolveError> {
    if p.pmv < window.min {
        state_at_pmv(b, p, window.min)
    } else if p.pmv > window.max {
        state_at_pmv(b, p, window.max)
    } else {
        Ok(*p)
    }
}
