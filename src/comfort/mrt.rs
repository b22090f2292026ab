//! Mean radiant temperature of a passenger, eq. (18) of the paper (Sec. 2.2):
//!
//! T_mr⁴ = [T_s,i⁴·Σᵢ Aᵢ F_{i→s,i} + T_rh⁴·Σᵢ Aᵢ F_{i→rh}] / Σᵢ Aᵢ,
//!
//! over the five faces i of the passenger cuboid, in kelvin. With
//! w = Σᵢ Aᵢ F_{i→rh} / Σᵢ Aᵢ (from
//! [`cuboid_view_fraction_to_panels`](super::view_factor::cuboid_view_fraction_to_panels))
//! and the summation rule F_{i→s,i} = 1 − F_{i→rh} (the inner shell and the
//! coplanar ceiling panels close the enclosure), this is
//! T_mr⁴ = (1 − w)·T_s,i⁴ + w·T_rh⁴. The model converts °C to K with
//! +273.15 here (ISO 7730's own +273 applies inside the PMV only).
//!
//! Also the PMV averaged over the passengers (end of Sec. 2.2), each with
//! its own view fraction w.

use super::pmv::PmvContext;

/// Offset between °C and K used by the model's radiation terms.
pub const KELVIN_OFFSET_K: f64 = 273.15;

/// Mean radiant temperature (°C) of a passenger who sees the radiant heaters
/// at `t_rh_c` with the area-weighted view fraction `rh_view_fraction`
/// (clamped to 0…1) and the inner shell at `t_si_c` with the rest; eq. (18).
///
/// The mean is of the fourth powers in kelvin, so a panel at 70 °C that
/// fills a tenth of the view lifts a shell at 20 °C by more than a tenth of
/// the difference:
///
/// ```
/// use hvac_setpoint::comfort::mrt::mean_radiant_temperature_c;
///
/// assert!((mean_radiant_temperature_c(20.0, 70.0, 0.0) - 20.0).abs() < 1e-12);
/// let t_mr = mean_radiant_temperature_c(20.0, 70.0, 0.1);
/// let by_hand = (0.9 * 293.15f64.powi(4) + 0.1 * 343.15f64.powi(4)).powf(0.25) - 273.15;
/// assert!((t_mr - by_hand).abs() < 1e-9);
/// assert!((t_mr - 26.23).abs() < 0.01, "{t_mr}");
/// ```
pub fn mean_radiant_temperature_c(t_si_c: f64, t_rh_c: f64, rh_view_fraction: f64) -> f64 {
    mean_radiant_temperature_from_fourth_powers_c(fourth_power_k4(t_si_c), fourth_power_k4(t_rh_c), rh_view_fraction)
}

/// (t + 273.15)⁴ (K⁴) for a temperature `t_c` (°C), the term of eq. (18).
#[inline]
pub fn fourth_power_k4(t_c: f64) -> f64 {
    (t_c + KELVIN_OFFSET_K).powi(4)
}

/// [`mean_radiant_temperature_c`] from the surfaces' [`fourth_power_k4`]
/// (bit for bit the same), for many passengers facing the same surfaces.
#[inline]
pub fn mean_radiant_temperature_from_fourth_powers_c(t_si_k4: f64, t_rh_k4: f64, rh_view_fraction: f64) -> f64 {
    let w = rh_view_fraction.clamp(0.0, 1.0);
    let t4 = (1.0 - w) * t_si_k4 + w * t_rh_k4;
    t4.sqrt().sqrt() - KELVIN_OFFSET_K
}

/// [`mean_radiant_temperature_c`] and its derivative ∂T_mr/∂T_s,i
/// (K/K) = (1 − w)·T_s,i³ / T_mr³ (kelvin), for Newton iterations on the
/// shell temperature.
pub fn mean_radiant_temperature_derivs(t_si_c: f64, t_rh_c: f64, rh_view_fraction: f64) -> (f64, f64) {
    let g = mean_radiant_temperature_gradient(t_si_c, t_rh_c, rh_view_fraction);
    (g.t_mr_c, g.d_t_mr_d_t_si)
}

/// T_mr with both partial derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MrtGradient {
    /// Mean radiant temperature (°C).
    pub t_mr_c: f64,
    /// ∂T_mr/∂T_s,i (K/K).
    pub d_t_mr_d_t_si: f64,
    /// ∂T_mr/∂T_rh (K/K).
    pub d_t_mr_d_t_rh: f64,
}

/// [`mean_radiant_temperature_c`] with ∂T_mr/∂T_s,i and ∂T_mr/∂T_rh.
pub fn mean_radiant_temperature_gradient(t_si_c: f64, t_rh_c: f64, rh_view_fraction: f64) -> MrtGradient {
    let w = rh_view_fraction.clamp(0.0, 1.0);
    let t_si_k = t_si_c + KELVIN_OFFSET_K;
    let t_rh_k = t_rh_c + KELVIN_OFFSET_K;
    let t_mr_k = ((1.0 - w) * t_si_k.powi(4) + w * t_rh_k.powi(4)).sqrt().sqrt();
    let t_mr3 = t_mr_k.powi(3);
    let (d_si, d_rh) = if t_mr3 > 0.0 {
        ((1.0 - w) * t_si_k.powi(3) / t_mr3, w * t_rh_k.powi(3) / t_mr3)
    } else {
        (1.0 - w, w)
    };
    MrtGradient {
        t_mr_c: t_mr_k - KELVIN_OFFSET_K,
        d_t_mr_d_t_si: d_si,
        d_t_mr_d_t_rh: d_rh,
    }
}

/// Comfort of a group of passengers: the mean PMV of Sec. 2.2 and the mean
/// of their mean radiant temperatures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassengerComfort {
    /// PMV averaged over the passengers.
    pub mean_pmv: f64,
    /// Mean of the passengers' T_mr (°C).
    pub mean_t_mr_c: f64,
}

/// Mean PMV over passengers with heater view fractions `rh_view_fractions`
/// (one per passenger), in the cabin air described by `ctx`, with the inner
/// shell at `t_si_c` and the heaters at `t_rh_c`. `None` when there are no
/// passengers (the caller decides what an empty bus's comfort means).
///
/// Two passengers, one out of sight of the panels and one seeing them with
/// a fifth of its view: the mean of their two PMVs.
///
/// ```
/// use hvac_setpoint::comfort::mrt::{mean_radiant_temperature_c, passengers_mean_pmv};
/// use hvac_setpoint::comfort::pmv::PmvContext;
///
/// let cabin = PmvContext::new(22.0, 0.1, 40.0, 1.2, 1.0, 0.0);
/// let c = passengers_mean_pmv(&cabin, 20.0, 70.0, &[0.0, 0.2]).unwrap();
/// let (cold, warm) = (cabin.pmv(20.0), cabin.pmv(mean_radiant_temperature_c(20.0, 70.0, 0.2)));
/// assert!(warm > cold);
/// assert!((c.mean_pmv - 0.5 * (cold + warm)).abs() < 1e-12);
/// assert!(passengers_mean_pmv(&cabin, 20.0, 70.0, &[]).is_none());
/// ```
pub fn passengers_mean_pmv(
    ctx: &PmvContext,
    t_si_c: f64,
    t_rh_c: f64,
    rh_view_fractions: &[f64],
) -> Option<PassengerComfort> {
    if rh_view_fractions.is_empty() {
        return None;
    }
    let n = rh_view_fractions.len() as f64;
    let (mut pmv_sum, mut t_mr_sum) = (0.0, 0.0);
    for &w in rh_view_fractions {
        let t_mr_c = mean_radiant_temperature_c(t_si_c, t_rh_c, w);
        pmv_sum += ctx.pmv(t_mr_c);
        t_mr_sum += t_mr_c;
    }
    Some(PassengerComfort {
        mean_pmv: pmv_sum / n,
        mean_t_mr_c: t_mr_sum / n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_and_equal_temperatures() {
        assert!((mean_radiant_temperature_c(20.0, 70.0, 0.0) - 20.0).abs() < 1e-12);
        assert!((mean_radiant_temperature_c(20.0, 70.0, 1.0) - 70.0).abs() < 1e-12);
        assert!((mean_radiant_temperature_c(21.5, 21.5, 0.3) - 21.5).abs() < 1e-12);
    }

    #[test]
    fn fourth_power_mean() {
        // w = 0.1 between 293.15 K and 343.15 K by hand:
        // (0.9·293.15⁴ + 0.1·343.15⁴)^¼ = 299.3077… K.
        let t = mean_radiant_temperature_c(20.0, 70.0, 0.1);
        let expect = (0.9 * 293.15f64.powi(4) + 0.1 * 343.15f64.powi(4)).powf(0.25) - 273.15;
        assert!((t - expect).abs() < 1e-12);
        assert!(t > 25.0 && t < 26.5, "{t}");
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for &(tsi, trh, w) in &[(20.0, 70.0, 0.1), (-5.0, 90.0, 0.35), (30.0, 30.0, 0.5)] {
            let g = mean_radiant_temperature_gradient(tsi, trh, w);
            let h = 1e-5;
            let fd_si =
                (mean_radiant_temperature_c(tsi + h, trh, w) - mean_radiant_temperature_c(tsi - h, trh, w)) / (2.0 * h);
            let fd_rh =
                (mean_radiant_temperature_c(tsi, trh + h, w) - mean_radiant_temperature_c(tsi, trh - h, w)) / (2.0 * h);
            assert!((g.d_t_mr_d_t_si - fd_si).abs() < 1e-7);
            assert!((g.d_t_mr_d_t_rh - fd_rh).abs() < 1e-7);
            let (t, d) = mean_radiant_temperature_derivs(tsi, trh, w);
            assert_eq!((t, d), (g.t_mr_c, g.d_t_mr_d_t_si));
        }
    }

    #[test]
    fn mean_pmv_over_passengers() {
        let ctx = PmvContext::new(22.0, 0.1, 40.0, 1.2, 1.0, 0.0);
        assert!(passengers_mean_pmv(&ctx, 20.0, 70.0, &[]).is_none());
        let c = passengers_mean_pmv(&ctx, 20.0, 70.0, &[0.0, 0.2]).unwrap();
        let p0 = ctx.pmv(20.0);
        let p1 = ctx.pmv(mean_radiant_temperature_c(20.0, 70.0, 0.2));
        assert!((c.mean_pmv - 0.5 * (p0 + p1)).abs() < 1e-12);
        assert!(p1 > p0);
    }
}
