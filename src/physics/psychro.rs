//! Psychrometrics of moist air: saturation vapour pressure, humidity
//! ratio, relative humidity, dew point and enthalpy, after the 2017 ASHRAE
//! Handbook — Fundamentals, chapter 1 (SI), the formulas PsychroLib
//! implements (Meyer & Thevenard 2019, doi 10.21105/joss.01137).
//!
//! The cabin's moisture balance ([`crate::physics::cabin_air`]) needs only
//! these five relations, on its hot path. Written here rather than taken
//! from the `psychrometry` crate (0.3, a port of PsychroLib): that crate
//! has had no release since July 2022, covers a part of PsychroLib, and
//! wraps every value in a typed unit, a conversion per call. These
//! functions are checked against PsychroLib itself (its Python package in
//! the test venv) on 2,000 random states by `tests/psychrometrics.rs`.
//!
//! Temperatures in °C, pressures in Pa, humidity ratios in kg of water per
//! kg of dry air, enthalpies in J per kg of dry air, relative humidity as a
//! fraction 0…1 (the `_pct` names take percent).

/// Standard atmospheric pressure at sea level (Pa), ASHRAE 2017 ch. 1
/// eq. (3) at Z = 0.
pub const P_STD_PA: f64 = 101_325.0;

/// Ratio of the molar masses of water and dry air, ASHRAE 2017 ch. 1
/// eq. (20): W = 0.621945·p_w/(p − p_w).
pub const MOLAR_RATIO: f64 = 0.621_945;

/// The triple point of water (°C): below it the saturation pressure is over
/// ice (eq. 5), above it over liquid water (eq. 6), as PsychroLib switches.
pub const TRIPLE_POINT_C: f64 = 0.01;

/// Latent heat of vaporisation at 0 °C (J/kg), the 2501 kJ/kg of ASHRAE
/// 2017 ch. 1 eq. (30); the enthalpy of the vapour is h_g = 2501 + 1.86·t
/// kJ/kg.
pub const H_FG0_J_PER_KG: f64 = 2_501_000.0;

/// Specific heat of water vapour (J/kg·K), eq. (30).
pub const C_P_VAPOUR_J_PER_KGK: f64 = 1_860.0;

/// Specific heat of dry air (J/kg·K) in the enthalpy of eq. (30).
pub const C_P_DRY_AIR_J_PER_KGK: f64 = 1_006.0;

/// The range of temperatures eqs. (5)–(6) hold for (°C).
pub const T_MIN_C: f64 = -100.0;
pub const T_MAX_C: f64 = 200.0;

/// Saturation vapour pressure (Pa) over ice below the triple point (eq. 5)
/// and over liquid water above it (eq. 6), Hyland & Wexler (1983) as
/// ASHRAE 2017 ch. 1 gives them; valid −100…200 °C.
///
/// ```
/// use hvac_setpoint::physics::psychro::saturation_pressure_pa;
///
/// // ASHRAE 2017 ch. 1 Table 3: 20 °C → 2.3392 kPa, −20 °C (ice) → 0.10326 kPa.
/// assert!((saturation_pressure_pa(20.0) - 2339.2).abs() < 0.5);
/// assert!((saturation_pressure_pa(-20.0) - 103.26).abs() < 0.05);
/// ```
pub fn saturation_pressure_pa(t_c: f64) -> f64 {
    ln_saturation_pressure(t_c).0.exp()
}

/// ln p_ws and its derivative in t (1/K).
fn ln_saturation_pressure(t_c: f64) -> (f64, f64) {
    let t = t_c + 273.15;
    if t_c <= TRIPLE_POINT_C {
        // eq. (5), over ice.
        const C1: f64 = -5.674_535_9e3;
        const C2: f64 = 6.392_524_7;
        const C3: f64 = -9.677_843e-3;
        const C4: f64 = 6.221_570_1e-7;
        const C5: f64 = 2.074_782_5e-9;
        const C6: f64 = -9.484_024e-13;
        const C7: f64 = 4.163_501_9;
        let ln = C1 / t + C2 + t * (C3 + t * (C4 + t * (C5 + t * C6))) + C7 * t.ln();
        let d = -C1 / (t * t) + C3 + t * (2.0 * C4 + t * (3.0 * C5 + t * 4.0 * C6)) + C7 / t;
        (ln, d)
    } else {
        // eq. (6), over liquid water.
        const C8: f64 = -5.800_220_6e3;
        const C9: f64 = 1.391_499_3;
        const C10: f64 = -4.864_023_9e-2;
        const C11: f64 = 4.176_476_8e-5;
        const C12: f64 = -1.445_209_3e-8;
        const C13: f64 = 6.545_967_3;
        let ln = C8 / t + C9 + t * (C10 + t * (C11 + t * C12)) + C13 * t.ln();
        let d = -C8 / (t * t) + C10 + t * (2.0 * C11 + t * 3.0 * C12) + C13 / t;
        (ln, d)
    }
}

/// Humidity ratio (kg/kg) of air with vapour partial pressure `p_w_pa` at
/// total pressure `p_pa`, eq. (20).
pub fn humidity_ratio_from_vapour_pressure(p_w_pa: f64, p_pa: f64) -> f64 {
    MOLAR_RATIO * p_w_pa / (p_pa - p_w_pa)
}

/// Vapour partial pressure (Pa) of air with humidity ratio `w`, eq. (20)
/// solved for p_w.
pub fn vapour_pressure_from_humidity_ratio(w: f64, p_pa: f64) -> f64 {
    p_pa * w / (MOLAR_RATIO + w)
}

/// Humidity ratio (kg/kg) at temperature `t_c` and relative humidity
/// `rh` (0…1), eqs. (22) and (20).
///
/// ```
/// use hvac_setpoint::physics::psychro::{humidity_ratio, P_STD_PA};
///
/// // Saturated air at 20 °C and 101.325 kPa: 14.70 g/kg. (ASHRAE 2017
/// // ch. 1 Table 2 gives 14.76 g/kg: its values include the enhancement
/// // factor of real moist air, about 1.004, which eqs. (20)–(23), like
/// // PsychroLib, leave out.)
/// let w_s = humidity_ratio(20.0, 1.0, P_STD_PA);
/// assert!((w_s - 0.014_695).abs() < 1e-6, "{w_s}");
/// assert!((0.014_758 / w_s - 1.0).abs() < 0.005);
/// ```
pub fn humidity_ratio(t_c: f64, rh: f64, p_pa: f64) -> f64 {
    humidity_ratio_from_vapour_pressure(rh * saturation_pressure_pa(t_c), p_pa)
}

/// Saturation humidity ratio (kg/kg) at `t_c`, eq. (23).
pub fn saturation_humidity_ratio(t_c: f64, p_pa: f64) -> f64 {
    humidity_ratio(t_c, 1.0, p_pa)
}

/// Relative humidity (0…1) of air at `t_c` with humidity ratio `w`,
/// eqs. (20) and (22). Above 1 the air is supersaturated (fog): the caller
/// decides what that means.
pub fn relative_humidity(t_c: f64, w: f64, p_pa: f64) -> f64 {
    vapour_pressure_from_humidity_ratio(w, p_pa) / saturation_pressure_pa(t_c)
}

/// Moist-air specific enthalpy (J per kg of dry air), eq. (32):
/// h = 1.006·t + W·(2501 + 1.86·t) kJ/kg.
pub fn enthalpy_j_per_kg(t_c: f64, w: f64) -> f64 {
    C_P_DRY_AIR_J_PER_KGK * t_c + w * (H_FG0_J_PER_KG + C_P_VAPOUR_J_PER_KGK * t_c)
}

/// Dew-point temperature (°C) of air with vapour partial pressure
/// `p_w_pa`: the root of p_ws(t_d) = p_w (eqs. 5–6), by Newton's method on
/// ln p_ws, clamped to −100…200 °C. `None` for p_w ≤ 0 or above the
/// saturation pressure at 200 °C. Solved to 1e-10 K (PsychroLib stops at
/// 1e-3 K, its stated precision).
///
/// ```
/// use hvac_setpoint::physics::psychro::{dew_point_c, saturation_pressure_pa};
///
/// let p_w = 0.5 * saturation_pressure_pa(20.0);
/// let t_d = dew_point_c(p_w).unwrap();
/// assert!((t_d - 9.27).abs() < 0.01, "{t_d}");
/// assert!((saturation_pressure_pa(t_d) / p_w - 1.0).abs() < 1e-12);
/// ```
pub fn dew_point_c(p_w_pa: f64) -> Option<f64> {
    if p_w_pa.is_nan() || p_w_pa <= 0.0 || p_w_pa > saturation_pressure_pa(T_MAX_C) {
        return None;
    }
    let target = p_w_pa.ln();
    // Below the minimum of the ice curve the root is at the bound.
    if target <= ln_saturation_pressure(T_MIN_C).0 {
        return Some(T_MIN_C);
    }
    // Magnus-form start, then Newton; the function is monotone and convex
    // enough that this converges in 3–5 steps everywhere in range.
    let g = (p_w_pa / 611.2).ln();
    let mut t = (243.12 * g / (17.62 - g)).clamp(T_MIN_C, T_MAX_C);
    for _ in 0..50 {
        let (ln, d) = ln_saturation_pressure(t);
        let next = (t - (ln - target) / d).clamp(T_MIN_C, T_MAX_C);
        if (next - t).abs() < 1e-10 {
            return Some(next);
        }
        t = next;
    }
    Some(t)
}

/// Dew point (°C) of air with humidity ratio `w` at total pressure `p_pa`.
pub fn dew_point_from_humidity_ratio_c(w: f64, p_pa: f64) -> Option<f64> {
    dew_point_c(vapour_pressure_from_humidity_ratio(w, p_pa))
}

/// Moist-air density (kg of moist air per m³), ASHRAE 2017 ch. 1 eq. (28):
/// v = 0.287042·(t + 273.15)·(1 + 1.607858·W)/p (m³ per kg dry air);
/// ρ = (1 + W)/v.
pub fn moist_air_density_kg_per_m3(t_c: f64, w: f64, p_pa: f64) -> f64 {
    let v = 287.042 * (t_c + 273.15) * (1.0 + 1.607_858 * w) / p_pa;
    (1.0 + w) / v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivative_of_ln_saturation_pressure_is_exact() {
        for t in [-60.0, -10.0, -0.5, 0.5, 15.0, 40.0, 90.0] {
            let h = 1e-5;
            let num = (ln_saturation_pressure(t + h).0 - ln_saturation_pressure(t - h).0) / (2.0 * h);
            let (_, d) = ln_saturation_pressure(t);
            assert!((num - d).abs() < 1e-7 * d.abs(), "{t}: {num} vs {d}");
        }
    }

    #[test]
    fn dew_point_inverts_saturation_pressure_over_the_range() {
        let mut t = -99.0;
        while t < 199.0 {
            let p = saturation_pressure_pa(t);
            let back = dew_point_c(p).unwrap();
            assert!((back - t).abs() < 1e-8, "{t}: {back}");
            t += 0.37;
        }
        assert_eq!(dew_point_c(0.0), None);
        assert_eq!(dew_point_c(-1.0), None);
        assert_eq!(dew_point_c(f64::NAN), None);
    }

    #[test]
    fn humidity_ratio_and_vapour_pressure_are_inverse() {
        for p_w in [1.0, 100.0, 1_000.0, 5_000.0, 20_000.0] {
            let w = humidity_ratio_from_vapour_pressure(p_w, P_STD_PA);
            let back = vapour_pressure_from_humidity_ratio(w, P_STD_PA);
            assert!((back - p_w).abs() < 1e-9 * p_w);
        }
        let w = humidity_ratio(24.0, 0.5, P_STD_PA);
        assert!((relative_humidity(24.0, w, P_STD_PA) - 0.5).abs() < 1e-12);
    }
}
