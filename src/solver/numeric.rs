//! Scalar root finding for the solvers: Brent–Dekker on a bracket, a
//! bracket search that widens outward from a first guess, and one that
//! steps by secants to a narrow bracket (fewer evaluations when the
//! function is smooth and a second point or a slope is known).
//!
//! Written here rather than taken from a crate: the `roots` crate's Brent
//! returns a stale point (not the best iterate) when the bracket converges
//! and stops silently at 30 iterations, and argmin's BrentRoot allocates an
//! executor per call, too slow for a solve budget of microseconds. This is
//! the textbook algorithm (Brent 1973, ch. 4), returning its iteration count.

/// A root of `f` and the number of function evaluations it took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Root {
    pub x: f64,
    pub f_x: f64,
    pub evaluations: u32,
}

/// Why a scalar search failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RootError {
    /// f(a) and f(b) have the same sign.
    NoSignChange { a: f64, fa: f64, b: f64, fb: f64 },
    /// The function returned NaN or ±inf at `x`.
    NotFinite { x: f64 },
    /// No convergence within the evaluation budget.
    MaxEvaluations { x: f64, f_x: f64 },
}

/// Overshoot of a secant step (fraction of the step, at least
/// [`SECANT_MIN_OVERSHOOT`]): the predicted root is passed a little so that
/// the new point falls on the root's other side and closes a bracket much
/// narrower than the step.
const SECANT_OVERSHOOT: f64 = 0.1;
/// Least overshoot (in x units: K for the solvers).
const SECANT_MIN_OVERSHOOT: f64 = 1e-6;
/// Secant steps tried before giving up (then the caller widens outward).
const SECANT_STEPS: u32 = 6;

/// A bracket [a, b] of a root of the increasing `f`, with f(a) ≤ 0 ≤ f(b),
/// found by secant steps from `x0`: the first secant goes through `anchor`
/// (a point with its value, e.g. a nearby solved state) when it gives a
/// positive slope, else it is a Newton step on the estimated slope
/// `slope` (if positive and finite; else a step of `probe` toward the
/// root), never longer than `probe` × 10; each step
/// passes the predicted root by [`SECANT_OVERSHOOT`] of itself, so that a
/// smooth, nearly linear `f` is bracketed in two or three evaluations with
/// one end close to the root (within the overshoot and the secant's
/// error), where Brent's interpolation then starts. `None` (with the
/// evaluations made) when the secants do not bracket a root within
/// [`SECANT_STEPS`] or leave [min, max]: the caller then searches outward
/// ([`bracket_increasing`]). Returns (a, f(a), b, f(b), evaluations).
#[allow(clippy::type_complexity)]
pub fn bracket_secant<F: FnMut(f64) -> f64>(
    mut f: F,
    x0: f64,
    anchor: Option<(f64, f64)>,
    slope: f64,
    probe: f64,
    min: f64,
    max: f64,
) -> (Option<(f64, f64, f64, f64)>, u32) {
    let mut x = x0.clamp(min, max);
    let mut fx = f(x);
    let mut evals = 1;
    if !fx.is_finite() {
        return (None, evals);
    }
    if fx == 0.0 {
        return (Some((x, fx, x, fx)), evals);
    }
    // The previous point: the anchor if it makes an increasing secant.
    let mut prev = anchor.filter(|&(xa, fa)| xa.is_finite() && fa.is_finite() && xa != x && (fx - fa) / (x - xa) > 0.0);
    for _ in 0..SECANT_STEPS {
        let step = match prev {
            Some((xp, fp)) => -fx * (x - xp) / (fx - fp),
            None if slope > 0.0 && slope.is_finite() => (-fx / slope).clamp(-10.0 * probe.abs(), 10.0 * probe.abs()),
            None => -probe.abs().copysign(fx),
        };
        let step = step + (SECANT_OVERSHOOT * step.abs()).max(SECANT_MIN_OVERSHOOT).copysign(step);
        let xn = (x + step).clamp(min, max);
        if !xn.is_finite() || xn == x {
            return (None, evals);
        }
        let fn_ = f(xn);
        evals += 1;
        if !fn_.is_finite() {
            return (None, evals);
        }
        if fn_ == 0.0 || fn_.signum() != fx.signum() {
            let b = if x < xn { (x, fx, xn, fn_) } else { (xn, fn_, x, fx) };
            return (Some(b), evals);
        }
        // Same side: the next secant is through these two, if it rises.
        if (fn_ - fx) / (xn - x) <= 0.0 {
            return (None, evals);
        }
        prev = Some((x, fx));
        (x, fx) = (xn, fn_);
    }
    (None, evals)
}

/// When [`brent`] stops (absolute, in x units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// The bracket is narrower than this.
    pub x: f64,
    /// An interpolation step is below this (0: never), see [`brent`].
    pub step: f64,
}

/// Brent–Dekker root of `f` in [a, b], with f(a) = `fa`, f(b) = `fb` known
/// and of opposite signs. Stops when the bracket is narrower than `tol.x`
/// or f is exactly zero; or, if `tol.step` > 0, when an interpolation step
/// below `tol.step` follows one below 10⁸ × `tol.step`:
/// the interpolation then converges superlinearly and its step is the
/// error of the best point, so the last evaluation Brent spends to close
/// the bracket around it (a step of `xtol` to the root's other side) is
/// saved.
///
/// √2 as the root of x² − 2 on [0, 2], in a handful of evaluations:
///
/// ```
/// use hvac_setpoint::solver::numeric::{RootError, Tolerance, brent};
///
/// let f = |x: f64| x * x - 2.0;
/// let tol = Tolerance { x: 1e-12, step: 0.0 };
/// let r = brent(f, 0.0, f(0.0), 2.0, f(2.0), tol, 100).unwrap();
/// assert!((r.x - 2f64.sqrt()).abs() < 1e-11);
/// assert!(r.evaluations < 15, "{}", r.evaluations);
/// // No sign change, no root.
/// assert!(matches!(
///     brent(f, 2.0, f(2.0), 3.0, f(3.0), tol, 100),
///     Err(RootError::NoSignChange { .. })
/// ));
/// ```
pub fn brent<F: FnMut(f64) -> f64>(
    mut f: F,
    a: f64,
    fa: f64,
    b: f64,
    fb: f64,
    tol: Tolerance,
    max_evaluations: u32,
) -> Result<Root, RootError> {
    let Tolerance {
        x: xtol,
        step: step_tol,
    } = tol;
    let (mut a, mut fa, mut b, mut fb) = (a, fa, b, fb);
    if fa == 0.0 {
        return Ok(Root {
            x: a,
            f_x: 0.0,
            evaluations: 0,
        });
    }
    if fb == 0.0 {
        return Ok(Root {
            x: b,
            f_x: 0.0,
            evaluations: 0,
        });
    }
    if fa.signum() == fb.signum() {
        return Err(RootError::NoSignChange { a, fa, b, fb });
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    let mut evaluations = 0;
    loop {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5 * xtol;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return Ok(Root {
                x: b,
                f_x: fb,
                evaluations,
            });
        }
        if evaluations >= max_evaluations {
            return Err(RootError::MaxEvaluations { x: b, f_x: fb });
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            // Inverse quadratic interpolation or secant.
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
                if d.abs() < step_tol && e.abs() < 1e8 * step_tol {
                    return Ok(Root {
                        x: b,
                        f_x: fb,
                        evaluations,
                    });
                }
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b);
        evaluations += 1;
        if !fb.is_finite() {
            return Err(RootError::NotFinite { x: b });
        }
    }
}

/// Find [a, b] with a sign change of an increasing function `f`, starting
/// from [lo, hi] and widening by `step` (doubling each time) on the side
/// that lacks it, never beyond [min, max]. Returns (a, f(a), b, f(b), evals).
///
/// The root of x − 10 from a first guess of [0, 1], by steps of 1, 2, 4, …:
///
/// ```
/// use hvac_setpoint::solver::numeric::bracket_increasing;
///
/// let (a, fa, b, fb, evals) = bracket_increasing(|x| x - 10.0, 0.0, 1.0, 1.0, -100.0, 100.0).unwrap();
/// assert!(a <= 10.0 && 10.0 <= b && fa <= 0.0 && fb >= 0.0);
/// assert_eq!((b, evals), (16.0, 6));
/// // Not within the limits: an error, not a loop.
/// assert!(bracket_increasing(|x| x - 1000.0, 0.0, 1.0, 1.0, -100.0, 100.0).is_err());
/// ```
pub fn bracket_increasing<F: FnMut(f64) -> f64>(
    mut f: F,
    lo: f64,
    hi: f64,
    step: f64,
    min: f64,
    max: f64,
) -> Result<(f64, f64, f64, f64, u32), RootError> {
    let (mut a, mut b) = (lo.max(min), hi.min(max));
    let mut fa = f(a);
    let mut fb = f(b);
    let mut evals = 2;
    let mut step_a = step;
    let mut step_b = step;
    loop {
        if !fa.is_finite() {
            return Err(RootError::NotFinite { x: a });
        }
        if !fb.is_finite() {
            return Err(RootError::NotFinite { x: b });
        }
        if fa <= 0.0 && fb >= 0.0 {
            return Ok((a, fa, b, fb, evals));
        }
        if fa > 0.0 {
            if a <= min {
                return Err(RootError::NoSignChange { a, fa, b, fb });
            }
            // The root is below a: the old a becomes the upper end.
            b = a;
            fb = fa;
            a = (a - step_a).max(min);
            step_a *= 2.0;
            fa = f(a);
        } else {
            if b >= max {
                return Err(RootError::NoSignChange { a, fa, b, fb });
            }
            a = b;
            fa = fb;
            b = (b + step_b).min(max);
            step_b *= 2.0;
            fb = f(b);
        }
        evals += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_cube_root() {
        let f = |x: f64| x * x * x - 2.0;
        let r = brent(f, 0.0, -2.0, 2.0, 6.0, Tolerance { x: 1e-13, step: 0.0 }, 100).unwrap();
        assert!((r.x - 2f64.cbrt()).abs() < 1e-12);
        assert!(r.evaluations < 20);
    }

    #[test]
    fn brent_rejects_no_sign_change() {
        let f = |x: f64| x * x + 1.0;
        assert!(matches!(
            brent(f, -1.0, 2.0, 1.0, 2.0, Tolerance { x: 1e-9, step: 0.0 }, 50),
            Err(RootError::NoSignChange { .. })
        ));
    }

    #[test]
    fn bracket_widens_both_ways() {
        let (a, fa, b, fb, _) = bracket_increasing(|x| x - 100.0, 0.0, 1.0, 1.0, -1e3, 1e3).unwrap();
        assert!(a <= 100.0 && b >= 100.0 && fa <= 0.0 && fb >= 0.0);
        let (a, _, b, _, _) = bracket_increasing(|x| x + 50.0, 0.0, 1.0, 1.0, -1e3, 1e3).unwrap();
        assert!(a <= -50.0 && b >= -50.0);
        assert!(bracket_increasing(|x| x - 5e3, 0.0, 1.0, 1.0, -1e3, 1e3).is_err());
    }

    /// A smooth increasing function like the solvers' (nearly linear,
    /// a little curved): the secants bracket its root in a few evaluations,
    /// one end close to it, from an anchor or from a slope; where they cannot (a
    /// falling secant, the range's end), they say so.
    #[test]
    fn secants_bracket_narrowly_or_give_up() {
        // About the mean PMV of a heated winter cabin against T_cab: 0.137
        // per K at the root, the slope 4 % lower 18 K below it.
        let f = |x: f64| 0.137 * (x - 20.0) + 0.0005 * (x - 20.0).powi(2);
        let (b, evals) = bracket_secant(f, 12.0, Some((2.0, f(2.0))), 1.0, 2.0, -60.0, 100.0);
        let (a, fa, c, fc) = b.expect("a bracket");
        assert!(fa <= 0.0 && fc >= 0.0 && a <= 20.0 && c >= 20.0, "{a} {c}");
        // (The near end: the 10 % overshoot of the step plus the secant's
        // error.)
        let near = |a: f64, c: f64| (a - 20.0).abs().min((c - 20.0).abs());
        assert!(near(a, c) < 0.25 * 8.0, "an end near the root: [{a}, {c}]");
        assert!(evals <= 3, "{evals} evaluations");
        let (b, _) = bracket_secant(f, 30.0, None, 0.137, 2.0, -60.0, 100.0);
        let (a, _, c, _) = b.expect("a bracket from the slope");
        assert!(a <= 20.0 && c >= 20.0 && near(a, c) < 0.25 * 10.0, "[{a}, {c}]");
        // No root in range: the secants run into the end and give up.
        let (b, _) = bracket_secant(|x| x - 500.0, 0.0, None, 1.0, 2.0, -60.0, 100.0);
        assert!(b.is_none());
        // A falling function is not theirs.
        let (b, _) = bracket_secant(|x| 20.0 - x, 0.0, None, 1.0, 2.0, -60.0, 100.0);
        assert!(b.is_none());
    }

    /// The step criterion saves the evaluation that closes the bracket and
    /// loses no accuracy on a smooth function.
    #[test]
    fn step_tolerance_saves_the_closing_evaluation() {
        let f = |x: f64| x * x * x - 2.0;
        let closed = brent(f, 0.0, -2.0, 2.0, 6.0, Tolerance { x: 1e-9, step: 0.0 }, 100).unwrap();
        let stepped = brent(f, 0.0, -2.0, 2.0, 6.0, Tolerance { x: 1e-9, step: 1e-11 }, 100).unwrap();
        assert!(stepped.evaluations < closed.evaluations, "{stepped:?} {closed:?}");
        assert!((stepped.x - 2f64.cbrt()).abs() < 1e-11, "{stepped:?}");
    }
}
