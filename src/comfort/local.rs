//! Local thermal discomfort after EN ISO 7730:2005 clause 6 and Annex A:
//! draught (6.2), vertical air temperature difference (6.3) and radiant
//! temperature asymmetry (6.5), with the category limits of Table A.1; and
//! the plane radiant temperature of ISO 7726:1998 Annex B, the input of
//! the radiant asymmetry, from the view factor of a small plane element
//! to the ceiling's radiant panels.
//!
//! The PMV of [`crate::comfort::pmv`] is the body as a whole; a passenger
//! can be neutral on the whole and still dissatisfied by a warm ceiling
//! above the head or cold air on the neck. The radiant panels run at
//! 70–90 °C a metre above the passengers, so their saving is only real if
//! the warm-ceiling asymmetry stays inside the category's limit.
//!
//! Each percentage dissatisfied (PD) is one of the standard's equations,
//! evaluated as written (the clause's validity range is given with it; the
//! caller may evaluate outside it, as the solvers cross ranges while
//! searching).

use serde::Serialize;

use crate::comfort::view_factor::CeilingRect;

/// Local discomfort at a solved state: the worst passenger's warm-ceiling
/// asymmetry among those counted, its PD, the draught rate in the cabin
/// air, and whether both are inside the configured category's limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LocalDiscomfort {
    pub radiant_asymmetry_k: f64,
    pub pd_radiant_asymmetry_pct: f64,
    pub draught_rate_pct: f64,
    /// Inside Table A.1's limits of the category for both.
    pub within_category: bool,
}

impl LocalDiscomfort {
    /// From the cabin air's turbulence intensity (%) and the category's
    /// limits, the passengers' upward view factors to the panels (empty or
    /// all 0 with the panels off), the panels' and the inner shell's
    /// temperatures, and the cabin air's temperature and speed.
    pub fn evaluate(
        turbulence_pct: f64,
        limits: LocalLimits,
        up_view_factors: impl Iterator<Item = f64>,
        t_rh_c: Option<f64>,
        t_si_c: f64,
        t_cab_c: f64,
        v_cab_m_s: f64,
    ) -> LocalDiscomfort {
        let asym = match t_rh_c {
            Some(t_rh) => up_view_factors
                .map(|f| warm_ceiling_asymmetry_k(f, t_rh, t_si_c))
                .fold(0.0, f64::max),
            None => 0.0,
        };
        let pd = pd_radiant_asymmetry_pct(Asymmetry::WarmCeiling, asym);
        let dr = draught_rate_pct(t_cab_c, v_cab_m_s, turbulence_pct);
        let lim = limits;
        LocalDiscomfort {
            radiant_asymmetry_k: asym,
            pd_radiant_asymmetry_pct: pd,
            draught_rate_pct: dr,
            within_category: pd < lim.pd_radiant_asymmetry_pct && dr < lim.draught_rate_pct,
        }
    }
}

/// Draught rate DR (%), ISO 7730:2005 clause 6.2, eq. (6):
/// DR = (34 − t_a,l)·(v̄_a,l − 0.05)^0.62·(0.37·v̄_a,l·Tu + 3.14),
/// with v̄ < 0.05 m/s taken as 0.05 and DR capped at 100 %; t_a above
/// 34 °C gives 0 (no draught can be felt as cold). Valid for t_a 20–26 °C,
/// v̄ < 0.5 m/s, Tu 10–60 %.
///
/// ```
/// use hvac_setpoint::comfort::local::draught_rate_pct;
///
/// // 20 °C, 0.15 m/s, Tu 40 %: 14 · 0.1^0.62 · (0.37·0.15·40 + 3.14) = 18.00 %.
/// assert!((draught_rate_pct(20.0, 0.15, 40.0) - 18.00).abs() < 0.01);
/// // Still air: no draught.
/// assert_eq!(draught_rate_pct(22.0, 0.03, 40.0), 0.0);
/// ```
// 3.14 is the standard's coefficient, not π.
#[allow(clippy::approx_constant)]
pub fn draught_rate_pct(t_a_c: f64, v_m_s: f64, tu_pct: f64) -> f64 {
    let v = v_m_s.max(0.05);
    let dr = (34.0 - t_a_c).max(0.0) * (v - 0.05).powf(0.62) * (0.37 * v * tu_pct + 3.14);
    dr.min(100.0)
}

/// PD (%) from the vertical air temperature difference between head and
/// ankles `dt_k` (head warmer), ISO 7730:2005 clause 6.3, eq. (7):
/// PD = 100/(1 + exp(5.76 − 0.856·Δt_a,v)); valid for Δt < 8 K.
///
/// ```
/// use hvac_setpoint::comfort::local::pd_vertical_difference_pct;
///
/// // Table A.1's category B: PD < 5 % holds up to Δt ≈ 3 K.
/// assert!(pd_vertical_difference_pct(3.0) < 5.0 && pd_vertical_difference_pct(3.5) > 5.0);
/// ```
pub fn pd_vertical_difference_pct(dt_k: f64) -> f64 {
    100.0 / (1.0 + (5.76 - 0.856 * dt_k).exp())
}

/// Which surface makes the radiant asymmetry, ISO 7730:2005 clause 6.5.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Asymmetry {
    WarmCeiling,
    CoolWall,
    CoolCeiling,
    WarmWall,
}

/// PD (%) from a radiant temperature asymmetry `dt_pr_k` (K, ≥ 0), ISO
/// 7730:2005 clause 6.5, eqs. (9)–(12):
/// - warm ceiling: 100/(1 + exp(2.84 − 0.174·Δt)) − 5.5, Δt < 23 K;
/// - cool wall: 100/(1 + exp(6.61 − 0.345·Δt)), Δt < 15 K;
/// - cool ceiling: 100/(1 + exp(9.93 − 0.50·Δt)), Δt < 15 K;
/// - warm wall: 100/(1 + exp(3.72 − 0.052·Δt)) − 3.5, Δt < 35 K.
///
/// The warm ceiling's and warm wall's offsets make PD about 0 at Δt = 0
/// (0.02 % for the ceiling; a negative value would be floored at 0). A
/// warm ceiling reaches Table A.1's 5 % (categories A and B) at 4.0 K and
/// 10 % (category C) at 6.6 K; Table A.4 rounds these to 5 K and 7 K.
///
/// ```
/// use hvac_setpoint::comfort::local::{Asymmetry, pd_radiant_asymmetry_pct};
///
/// let pd = |dt| pd_radiant_asymmetry_pct(Asymmetry::WarmCeiling, dt);
/// assert!((pd(4.0) - 5.0).abs() < 0.05, "{}", pd(4.0));
/// assert!((pd(6.6) - 10.0).abs() < 0.1, "{}", pd(6.6));
/// assert!(pd(0.0) < 0.05);
/// ```
pub fn pd_radiant_asymmetry_pct(kind: Asymmetry, dt_pr_k: f64) -> f64 {
    let dt = dt_pr_k.max(0.0);
    let pd = match kind {
        Asymmetry::WarmCeiling => 100.0 / (1.0 + (2.84 - 0.174 * dt).exp()) - 5.5,
        Asymmetry::CoolWall => 100.0 / (1.0 + (6.61 - 0.345 * dt).exp()),
        Asymmetry::CoolCeiling => 100.0 / (1.0 + (9.93 - 0.50 * dt).exp()),
        Asymmetry::WarmWall => 100.0 / (1.0 + (3.72 - 0.052 * dt).exp()) - 3.5,
    };
    pd.max(0.0)
}

/// The limits of one category of EN ISO 7730:2005 Annex A, Table A.1 (%).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LocalLimits {
    pub draught_rate_pct: f64,
    pub pd_vertical_pct: f64,
    pub pd_floor_pct: f64,
    pub pd_radiant_asymmetry_pct: f64,
}

/// Table A.1's local-discomfort limits for category "A", "B" or "C".
///
/// ```
/// use hvac_setpoint::comfort::local::category_limits;
///
/// let b = category_limits("B").unwrap();
/// assert_eq!((b.draught_rate_pct, b.pd_radiant_asymmetry_pct), (20.0, 5.0));
/// assert!(category_limits("D").is_none());
/// ```
pub fn category_limits(category: &str) -> Option<LocalLimits> {
    let (dr, vert, floor, asym) = match category {
        "A" => (10.0, 3.0, 10.0, 5.0),
        "B" => (20.0, 5.0, 10.0, 5.0),
        "C" => (30.0, 10.0, 15.0, 10.0),
        _ => return None,
    };
    Some(LocalLimits {
        draught_rate_pct: dr,
        pd_vertical_pct: vert,
        pd_floor_pct: floor,
        pd_radiant_asymmetry_pct: asym,
    })
}

/// View factor from a small horizontal plane element at (x, y), facing up,
/// to a ceiling rectangle `c_m` above it: Howell's catalogue B-3 (element
/// to a parallel rectangle whose corner lies on the element's normal),
/// F(a, b) = 1/(2π)·[A/√(1+A²)·atan(B/√(1+A²)) + B/√(1+B²)·atan(A/√(1+B²))]
/// with A = a/c, B = b/c, summed over the four corners with signs (F is
/// odd in a and in b, so this covers a rectangle anywhere overhead).
///
/// ```
/// use hvac_setpoint::comfort::local::element_view_factor_up;
/// use hvac_setpoint::comfort::view_factor::CeilingRect;
///
/// // An infinite ceiling fills the upper hemisphere.
/// let sky = CeilingRect { x0_m: -1e6, x1_m: 1e6, y0_m: -1e6, y1_m: 1e6 };
/// assert!((element_view_factor_up(0.0, 0.0, 1.0, &sky) - 1.0).abs() < 1e-5);
/// // A small panel straight above: F ≈ A/(π·c²).
/// let p = CeilingRect { x0_m: -0.01, x1_m: 0.01, y0_m: -0.01, y1_m: 0.01 };
/// let f = element_view_factor_up(0.0, 0.0, 1.0, &p);
/// assert!((f / (0.0004 / std::f64::consts::PI) - 1.0).abs() < 1e-3);
/// ```
pub fn element_view_factor_up(x_m: f64, y_m: f64, c_m: f64, rect: &CeilingRect) -> f64 {
    let corner = |a: f64, b: f64| {
        let (a, b) = (a / c_m, b / c_m);
        let ra = (1.0 + a * a).sqrt();
        let rb = (1.0 + b * b).sqrt();
        (a / ra * (b / ra).atan() + b / rb * (a / rb).atan()) / (2.0 * std::f64::consts::PI)
    };
    let (x0, x1) = (rect.x0_m - x_m, rect.x1_m - x_m);
    let (y0, y1) = (rect.y0_m - y_m, rect.y1_m - y_m);
    corner(x1, y1) - corner(x0, y1) - corner(x1, y0) + corner(x0, y0)
}

/// Radiant temperature asymmetry (K) between the upper and the lower half
/// space of a horizontal element that sees the panels at `t_rh_c` with
/// view factor `f_up` and the inner shell at `t_si_c` everywhere else:
/// the plane radiant temperatures of ISO 7726:1998 Annex B,
/// T_pr⁴ = Σ F_i·T_i⁴, up: F·T_rh⁴ + (1 − F)·T_si⁴; down: T_si⁴ (floor
/// and walls are the one inner shell of the model).
pub fn warm_ceiling_asymmetry_k(f_up: f64, t_rh_c: f64, t_si_c: f64) -> f64 {
    let k = |t: f64| t + crate::comfort::mrt::KELVIN_OFFSET_K;
    let up4 = f_up * k(t_rh_c).powi(4) + (1.0 - f_up) * k(t_si_c).powi(4);
    up4.powf(0.25) - k(t_si_c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_factor_sums_to_one_over_a_tiled_ceiling() {
        // Tiles of a large ceiling add up to the whole: corner summation
        // is consistent.
        let (x, y, c) = (0.3, -0.2, 1.3);
        let mut sum = 0.0;
        for i in -20..20 {
            for j in -20..20 {
                let r = CeilingRect {
                    x0_m: i as f64 * 0.5,
                    x1_m: (i + 1) as f64 * 0.5,
                    y0_m: j as f64 * 0.5,
                    y1_m: (j + 1) as f64 * 0.5,
                };
                let f = element_view_factor_up(x, y, c, &r);
                assert!(f >= 0.0);
                sum += f;
            }
        }
        let whole = CeilingRect {
            x0_m: -10.0,
            x1_m: 10.0,
            y0_m: -10.0,
            y1_m: 10.0,
        };
        assert!((sum - element_view_factor_up(x, y, c, &whole)).abs() < 1e-12);
    }

    #[test]
    fn view_factor_matches_a_monte_carlo_ray_count() {
        use rand::{Rng, SeedableRng};
        let rect = CeilingRect {
            x0_m: 0.4,
            x1_m: 0.9,
            y0_m: -0.25,
            y1_m: 0.25,
        };
        let c = 1.29;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7726);
        let n = 400_000;
        let mut hits = 0;
        for _ in 0..n {
            // Cosine-weighted direction in the upper hemisphere.
            let (u1, u2): (f64, f64) = (rng.r#gen(), rng.r#gen());
            let r = u1.sqrt();
            let phi = 2.0 * std::f64::consts::PI * u2;
            let (dx, dy, dz) = (r * phi.cos(), r * phi.sin(), (1.0 - u1).sqrt());
            let t = c / dz;
            let (x, y) = (dx * t, dy * t);
            if x >= rect.x0_m && x <= rect.x1_m && y >= rect.y0_m && y <= rect.y1_m {
                hits += 1;
            }
        }
        let mc = hits as f64 / n as f64;
        let f = element_view_factor_up(0.0, 0.0, c, &rect);
        let sigma = (f * (1.0 - f) / n as f64).sqrt();
        assert!((mc - f).abs() < 4.0 * sigma, "{mc} vs {f} (σ {sigma})");
    }

    #[test]
    fn asymmetry_is_zero_without_panels_and_grows_with_them() {
        assert_eq!(warm_ceiling_asymmetry_k(0.0, 70.0, 18.0), 0.0);
        let a = warm_ceiling_asymmetry_k(0.05, 70.0, 18.0);
        let b = warm_ceiling_asymmetry_k(0.05, 90.0, 18.0);
        assert!(a > 0.0 && b > a);
        // By hand: (0.05·343.15⁴ + 0.95·291.15⁴)^¼ − 291.15.
        let by_hand = (0.05 * 343.15f64.powi(4) + 0.95 * 291.15f64.powi(4)).powf(0.25) - 291.15;
        assert!((a - by_hand).abs() < 1e-9);
    }
}
