//! The fit: least squares on the periods' HVAC energy by Levenberg–Marquardt
//! (the `levenberg-marquardt` crate, MINPACK's algorithm), the standard
//! errors and correlations from the Jacobian at the optimum, and the
//! identifiability rule that decides which parameters the data determine.
//!
//! Residuals r_i = E_model,i(s) − E_measured,i (kWh), unweighted. The
//! solver works on u with s = lo + (hi − lo)/(1 + e^−u) per parameter (a
//! logistic transform), so the bounds hold at every step. The Jacobian is
//! by central differences in u (the model is a solver, not a formula).
//! At the optimum, in the scales themselves: J = ∂r/∂s, σ² = RSS/(n − p),
//! cov = σ²·(JᵀJ)⁻¹, standard error √cov_jj, correlation
//! cov_jk/√(cov_jj·cov_kk).
//!
//! Identifiability (the criterion, applied until it holds):
//! 1. a parameter whose column of J is zero (the record has no column that
//!    moves it: no `door_frac`, no `ghi_w_m2`) is not identifiable;
//! 2. with the columns of J scaled to unit length, a singular value below
//!    [`MIN_SINGULAR`] of the largest is a direction the data cannot see:
//!    the parameter with the largest share of it is not identifiable;
//! 3. a parameter whose standard error exceeds [`MAX_REL_STD_ERROR`] of its
//!    estimate, or that ends at a bound, is not identifiable.
//!
//! A parameter found not identifiable is held at its prior (scale 1) and
//! the rest are fitted again. Its estimate is never reported as a number.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra_lm::storage::Owned;
use nalgebra_lm::{DMatrix, DVector, Dyn};
use serde::Serialize;

use crate::calibrate::params::{Param, dscale_du, scale_from_u, u_from_scale};

/// ASSUMPTION: 1e-6 of the largest singular value of the column-scaled
/// Jacobian: a direction 10⁶ times less visible than the best one is
/// numerically flat (the standard error along it would be 10⁶ times
/// larger).
pub const MIN_SINGULAR: f64 = 1e-6;
/// ASSUMPTION: a scale known to no better than ±10 % (one standard error)
/// is not known better than the bus file's own value, whose assumptions
/// (insulation, door losses, COP) are uncertain by about that much.
pub const MAX_REL_STD_ERROR: f64 = 0.10;
/// A scale within this (relative to its range) of a bound ends at the bound.
const AT_BOUND: f64 = 1e-3;
/// Starts of the fit (the prior and Halton points).
const STARTS: usize = 5;
/// Step of the central differences in u.
const DIFF_STEP_U: f64 = 1e-5;

/// A model the fit calibrates: the energy (kWh) of records `which` (indices)
/// with the parameters at `scales` (in the order of [`Param::ALL`]). The
/// aggregate record's energy signature and the time series' quasi-stationary
/// windows are two.
pub trait EnergyModel {
    fn energies_kwh(&self, scales: &[f64; 4], which: &[usize]) -> Result<Vec<f64>, String>;
}

/// What the fit says about one parameter.
#[derive(Debug, Clone, Serialize)]
pub struct ParamFit {
    pub param: Param,
    /// The estimate of the scale; `None` when not identifiable.
    pub estimate: Option<f64>,
    pub std_error: Option<f64>,
    pub identifiable: bool,
    /// Why not, when not identifiable.
    pub reason: Option<String>,
}

/// The fit's result.
#[derive(Debug, Clone, Serialize)]
pub struct Fit {
    /// The scales of the calibrated bus (1 for those not identifiable).
    pub scales: [f64; 4],
    pub params: Vec<ParamFit>,
    /// The fitted parameters (in the order of `params`) and their
    /// correlation matrix.
    pub correlation_names: Vec<&'static str>,
    pub correlation: Vec<Vec<f64>>,
    /// Periods fitted, parameters fitted, residual sum of squares (kWh²).
    pub n: usize,
    pub p: usize,
    pub rss_kwh2: f64,
    /// Model evaluations (each the whole record) over all refits.
    pub evaluations: usize,
}

/// The least-squares problem in u for the free parameters.
struct Problem<'a> {
    sig: &'a dyn EnergyModel,
    which: &'a [usize],
    y_kwh: &'a [f64],
    free: Vec<Param>,
    u: DVector<f64>,
    residuals: Option<DVector<f64>>,
    evaluations: std::cell::Cell<usize>,
}

impl Problem<'_> {
    fn scales(&self, u: &DVector<f64>) -> [f64; 4] {
        let mut s = [1.0; 4];
        for (j, p) in self.free.iter().enumerate() {
            s[Param::ALL.iter().position(|q| q == p).expect("a parameter of ALL")] = scale_from_u(*p, u[j]);
        }
        s
    }

    fn residuals_at(&self, u: &DVector<f64>) -> Option<DVector<f64>> {
        self.evaluations.set(self.evaluations.get() + 1);
        let e = self.sig.energies_kwh(&self.scales(u), self.which).ok()?;
        Some(DVector::from_iterator(
            e.len(),
            e.iter().zip(self.y_kwh).map(|(m, y)| m - y),
        ))
    }

    /// ∂r/∂u by central differences.
    fn jacobian_u(&self) -> Option<DMatrix<f64>> {
        let mut j = DMatrix::zeros(self.which.len(), self.free.len());
        for k in 0..self.free.len() {
            let (mut up, mut dn) = (self.u.clone(), self.u.clone());
            up[k] += DIFF_STEP_U;
            dn[k] -= DIFF_STEP_U;
            let col = (self.residuals_at(&up)? - self.residuals_at(&dn)?) / (2.0 * DIFF_STEP_U);
            j.set_column(k, &col);
        }
        Some(j)
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, u: &DVector<f64>) {
        self.u.copy_from(u);
        self.residuals = self.residuals_at(u);
    }

    fn params(&self) -> DVector<f64> {
        self.u.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.residuals.clone()
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.jacobian_u()
    }
}

/// Fit the periods `which` (indices into the signature) to the measured
/// energies `y_kwh`. `not_identifiable_from_data` names parameters already
/// known not to be (with the reason), e.g. for too little variation.
pub fn fit(
    sig: &dyn EnergyModel,
    which: &[usize],
    y_kwh: &[f64],
    not_identifiable_from_data: &[(Param, String)],
) -> Result<Fit, String> {
    let mut reasons: Vec<(Param, String)> = not_identifiable_from_data.to_vec();
    let mut evaluations = 0;
    // Rule 1, at the prior: no sensitivity at all.
    {
        let free: Vec<Param> = Param::ALL
            .into_iter()
            .filter(|p| !reasons.iter().any(|(q, _)| q == p))
            .collect();
        for p in free {
            let mut up = [1.0; 4];
            let mut dn = [1.0; 4];
            let i = Param::ALL.iter().position(|q| *q == p).expect("in ALL");
            up[i] += 1e-3;
            dn[i] -= 1e-3;
            let (a, b) = (sig.energies_kwh(&up, which)?, sig.energies_kwh(&dn, which)?);
            evaluations += 2;
            let col: f64 = a.iter().zip(&b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
            let y_norm = y_kwh.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-12);
            if col <= 1e-9 * y_norm {
                reasons.push((
                    p,
                    "the record does not move it (no column of the CSV carries it)".into(),
                ));
            }
        }
    }
    loop {
        let free: Vec<Param> = Param::ALL
            .into_iter()
            .filter(|p| !reasons.iter().any(|(q, _)| q == p))
            .collect();
        // Several starts, the best kept: the controller's switch between
        // heating, idle and cooling puts kinks in the energy, and a descent
        // from the prior alone can end on one (the property test found
        // such a record). The starts: the prior, then the points of a
        // Halton sequence (bases 2, 3, 5, 7) in the box of the bounds.
        let mut best: Option<Problem> = None;
        let mut spent = 0;
        for start in 0..STARTS {
            let scale0 = |k: usize, p: Param| {
                if start == 0 {
                    1.0
                } else {
                    let (lo, hi) = p.bounds();
                    lo + (hi - lo) * (0.1 + 0.8 * halton(start, [2, 3, 5, 7][k % 4]))
                }
            };
            let mut problem = Problem {
                sig,
                which,
                y_kwh,
                u: DVector::from_iterator(
                    free.len(),
                    free.iter().enumerate().map(|(k, p)| u_from_scale(*p, scale0(k, *p))),
                ),
                free: free.clone(),
                residuals: None,
                evaluations: std::cell::Cell::new(0),
            };
            if free.is_empty() {
                best = Some(problem);
                break;
            }
            let u0 = problem.u.clone();
            problem.set_params(&u0);
            if problem.residuals.is_none() {
                return Err(sig
                    .energies_kwh(&[1.0; 4], which)
                    .err()
                    .unwrap_or_else(|| "the model failed".into()));
            }
            problem = minimize(problem)?;
            // The logistic transform flattens near a bound: a long step can
            // leave a scale there with no gradient to bring it back. Such a
            // scale starts again from its prior, once, the others kept.
            let stuck: Vec<usize> = (0..problem.free.len())
                .filter(|&k| at_bound(problem.free[k], scale_from_u(problem.free[k], problem.u[k])))
                .collect();
            if !stuck.is_empty() {
                let mut u = problem.u.clone();
                for k in stuck {
                    u[k] = u_from_scale(problem.free[k], 1.0);
                }
                problem.set_params(&u);
                problem = minimize(problem)?;
            }
            spent += problem.evaluations.get();
            let rss_of = |p: &Problem| p.residuals.as_ref().map_or(f64::INFINITY, |r| r.norm_squared());
            if best.as_ref().is_none_or(|b| rss_of(&problem) < rss_of(b)) {
                best = Some(problem);
            }
        }
        let problem = best.ok_or("no start")?;
        evaluations += spent;
        let r = match &problem.residuals {
            Some(r) => r.clone(),
            None => problem
                .residuals_at(&problem.u)
                .ok_or_else(|| "the model failed at the prior".to_string())?,
        };
        let scales = problem.scales(&problem.u);
        let (n, p) = (which.len(), problem.free.len());
        let rss = r.norm_squared();
        if p == 0 {
            return Ok(finish(
                scales,
                &reasons,
                &[],
                &DMatrix::zeros(0, 0),
                n,
                rss,
                evaluations,
            ));
        }
        let mut j = problem.jacobian_u().ok_or("the model failed near the optimum")?;
        evaluations += 2 * p;
        for (k, param) in problem.free.iter().enumerate() {
            let d = dscale_du(*param, problem.u[k]);
            j.column_mut(k).unscale_mut(d);
        }
        // A scale that ends at a bound (rule 3, first: its column in s
        // is meaningless there).
        if let Some(k) = (0..p).find(|&k| at_bound(problem.free[k], scale_from_u(problem.free[k], problem.u[k]))) {
            let s = scale_from_u(problem.free[k], problem.u[k]);
            reasons.push((
                problem.free[k],
                format!(
                    "the fit pushes it to a bound ({s:.3} of {:?})",
                    problem.free[k].bounds()
                ),
            ));
            continue;
        }
        // Rule 2: a flat direction.
        let norms: Vec<f64> = (0..p).map(|k| j.column(k).norm()).collect();
        let mut jn = j.clone();
        for (k, nk) in norms.iter().enumerate() {
            jn.column_mut(k).unscale_mut(*nk);
        }
        let svd = jn.clone().svd(false, true);
        let v_t = svd.v_t.as_ref().ok_or("SVD failed")?;
        let (imax, imin) = (svd.singular_values.imax(), svd.singular_values.imin());
        if svd.singular_values[imin] < MIN_SINGULAR * svd.singular_values[imax] {
            let row = v_t.row(imin);
            let k = (0..p)
                .max_by(|&a, &b| row[a].abs().total_cmp(&row[b].abs()))
                .expect("p > 0");
            reasons.push((
                problem.free[k],
                format!(
                    "the data see it only together with others (JᵀJ near-singular: singular value ratio {:.1e} < {MIN_SINGULAR:.0e})",
                    svd.singular_values[imin] / svd.singular_values[imax]
                ),
            ));
            continue;
        }
        // Rule 3: standard errors and bounds.
        let sigma2 = if n > p { rss / (n - p) as f64 } else { f64::INFINITY };
        let jtj_n = jn.transpose() * &jn;
        let inv_n = jtj_n.try_inverse().ok_or("JᵀJ is singular")?;
        let mut cov = DMatrix::zeros(p, p);
        for a in 0..p {
            for b in 0..p {
                cov[(a, b)] = sigma2 * inv_n[(a, b)] / (norms[a] * norms[b]);
            }
        }
        let worst = (0..p)
            .map(|k| {
                let param = problem.free[k];
                let s = scales[Param::ALL.iter().position(|q| *q == param).expect("in ALL")];
                let at_bound = at_bound(param, s);
                let rel = cov[(k, k)].sqrt() / s;
                (k, rel, at_bound, s)
            })
            .filter(|(_, rel, at_bound, _)| *at_bound || !rel.is_finite() || *rel > MAX_REL_STD_ERROR)
            .max_by(|a, b| (a.2, a.1).partial_cmp(&(b.2, b.1)).unwrap_or(std::cmp::Ordering::Equal));
        if let Some((k, rel, at_bound, s)) = worst {
            let why = if at_bound {
                format!(
                    "the fit pushes it to a bound ({s:.3} of {:?})",
                    problem.free[k].bounds()
                )
            } else {
                format!(
                    "its standard error is {:.0} % of the estimate (more than {:.0} %)",
                    100.0 * rel,
                    100.0 * MAX_REL_STD_ERROR
                )
            };
            reasons.push((problem.free[k], why));
            continue;
        }
        return Ok(finish(scales, &reasons, &problem.free, &cov, n, rss, evaluations));
    }
}

/// The `i`-th point of the van der Corput sequence in base `b` (in (0, 1)).
fn halton(mut i: usize, b: usize) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while i > 0 {
        f /= b as f64;
        r += f * (i % b) as f64;
        i /= b;
    }
    r
}

/// Whether scale `s` of `p` ends at one of its bounds.
fn at_bound(p: Param, s: f64) -> bool {
    let (lo, hi) = p.bounds();
    (s - lo) < AT_BOUND * (hi - lo) || (hi - s) < AT_BOUND * (hi - lo)
}

/// One Levenberg–Marquardt run from the problem's current parameters.
fn minimize(problem: Problem<'_>) -> Result<Problem<'_>, String> {
    let (p, report) = LevenbergMarquardt::new()
        .with_ftol(1e-12)
        .with_xtol(1e-12)
        .with_gtol(1e-12)
        .minimize(problem);
    if !report.termination.was_successful() {
        return Err(format!(
            "the least-squares fit did not converge: {:?}",
            report.termination
        ));
    }
    Ok(p)
}

fn finish(
    scales: [f64; 4],
    reasons: &[(Param, String)],
    free: &[Param],
    cov: &DMatrix<f64>,
    n: usize,
    rss: f64,
    evaluations: usize,
) -> Fit {
    let params = Param::ALL
        .into_iter()
        .enumerate()
        .map(|(i, param)| match free.iter().position(|q| *q == param) {
            Some(k) => ParamFit {
                param,
                estimate: Some(scales[i]),
                std_error: Some(cov[(k, k)].sqrt()),
                identifiable: true,
                reason: None,
            },
            None => ParamFit {
                param,
                estimate: None,
                std_error: None,
                identifiable: false,
                reason: reasons.iter().find(|(q, _)| *q == param).map(|(_, r)| r.clone()),
            },
        })
        .collect();
    let p = free.len();
    let correlation = (0..p)
        .map(|a| {
            (0..p)
                .map(|b| cov[(a, b)] / (cov[(a, a)] * cov[(b, b)]).sqrt())
                .collect()
        })
        .collect();
    Fit {
        scales,
        params,
        correlation_names: free.iter().map(|p| p.name()).collect(),
        correlation,
        n,
        p,
        rss_kwh2: rss,
        evaluations,
    }
}
