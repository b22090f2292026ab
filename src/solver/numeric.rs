//! Scalar root finding for the solvers: Brent–Dekker on a bracket, and a
//! bracket search that widens outward from a first guess.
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

/// Brent–Dekker root of `f` in [a, b], with f(a) = `fa`, f(b) = `fb` known
/// and of opposite signs. Stops when the bracket is narrower than `xtol`
/// (absolute) or f is exactly zero.
pub fn brent<F: FnMut(f64) -> f64>(
    mut f: F,
    a: f64,
    fa: f64,
    b: f64,
    fb: f64,
    xtol: f64,
    max_evaluations: u32,
) -> Result<Root, RootError> {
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
        let r = brent(f, 0.0, -2.0, 2.0, 6.0, 1e-13, 100).unwrap();
        assert!((r.x - 2f64.cbrt()).abs() < 1e-12);
        assert!(r.evaluations < 20);
    }

    #[test]
    fn brent_rejects_no_sign_change() {
        let f = |x: f64| x * x + 1.0;
        assert!(matches!(
            brent(f, -1.0, 2.0, 1.0, 2.0, 1e-9, 50),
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
}
