//! Clothing insulation of bus passengers as a function of the outdoor
//! temperature.
//!
//! Havenith, G., Fiala, D., Błazejczyk, K., et al. (2012). "The UTCI-clothing
//! model". Int. J. Biometeorol. 56, 461–470: the regression of the mean
//! clothing insulation of people outdoors on the air temperature,
//! I_cl = 1.372 − 0.01866·T − 0.0004849·T² − 0.000009333·T³ (clo, T in °C).
//! The paper (Sec. 2.2) floors it at 0.3 clo, the lightest summer clothing it
//! expects in a bus, after the examples of EN ISO 7730 Annex C.

/// Clothing insulation (clo) worn at outdoor air temperature `t_ambient_c`
/// (°C), floored at `floor_clo`.
///
/// Havenith et al. (2012), cubic fit; floor as in Sec. 2.2 of the paper.
///
/// At 0 °C the fit's intercept, 1.372 clo; at 10 °C 1.1276 clo; at 30 °C
/// the fit gives less than the 0.3 clo floor:
///
/// ```
/// use hvac_setpoint::comfort::clothing::clothing_insulation_clo;
///
/// assert_eq!(clothing_insulation_clo(0.0, 0.3), 1.372);
/// assert!((clothing_insulation_clo(10.0, 0.3) - 1.127_577).abs() < 1e-9);
/// assert!((clothing_insulation_clo(-25.0, 0.3) - 1.681_265_625).abs() < 1e-9);
/// assert_eq!(clothing_insulation_clo(30.0, 0.3), 0.3);
/// ```
pub fn clothing_insulation_clo(t_ambient_c: f64, floor_clo: f64) -> f64 {
    let t = t_ambient_c;
    let i_cl = 1.372 - 0.01866 * t - 0.0004849 * t * t - 0.000009333 * t * t * t;
    i_cl.max(floor_clo)
}

/// Derivative of [`clothing_insulation_clo`] with respect to the ambient
/// temperature (clo/K); zero where the floor is active.
///
/// ```
/// use hvac_setpoint::comfort::clothing::{clothing_insulation_clo, clothing_insulation_slope_clo_per_k};
///
/// // At 0 °C the slope is the linear coefficient of the fit.
/// assert_eq!(clothing_insulation_slope_clo_per_k(0.0, 0.3), -0.01866);
/// // It matches a central difference of the fit at 10 °C …
/// let h = 1e-4;
/// let fd = (clothing_insulation_clo(10.0 + h, 0.3) - clothing_insulation_clo(10.0 - h, 0.3)) / (2.0 * h);
/// assert!((clothing_insulation_slope_clo_per_k(10.0, 0.3) - fd).abs() < 1e-9);
/// // … and is zero on the floor.
/// assert_eq!(clothing_insulation_slope_clo_per_k(30.0, 0.3), 0.0);
/// ```
pub fn clothing_insulation_slope_clo_per_k(t_ambient_c: f64, floor_clo: f64) -> f64 {
    let t = t_ambient_c;
    if clothing_insulation_clo(t, floor_clo) <= floor_clo {
        return 0.0;
    }
    -0.01866 - 2.0 * 0.0004849 * t - 3.0 * 0.000009333 * t * t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn havenith_fit_values() {
        // Hand-evaluated polynomial: at 0 °C the intercept, at 10 °C
        // 1.372 − 0.1866 − 0.04849 − 0.009333 = 1.127577 clo.
        assert!((clothing_insulation_clo(0.0, 0.3) - 1.372).abs() < 1e-12);
        assert!((clothing_insulation_clo(10.0, 0.3) - 1.127577).abs() < 1e-9);
        // −25 °C: winter clothing of about 1.7 clo.
        let winter = clothing_insulation_clo(-25.0, 0.3); // 1.372 + 0.4665 − 0.3030625 + 0.145828125
        assert!((winter - 1.681_265_625).abs() < 1e-9, "{winter}");
    }

    #[test]
    fn floor_applies_in_summer() {
        assert_eq!(clothing_insulation_clo(30.0, 0.3), 0.3);
        assert_eq!(clothing_insulation_slope_clo_per_k(30.0, 0.3), 0.0);
    }

    #[test]
    fn decreasing_with_temperature() {
        let mut prev = f64::INFINITY;
        for i in -40..=40 {
            let clo = clothing_insulation_clo(i as f64, 0.3);
            assert!(clo <= prev);
            prev = clo;
        }
    }
}
