//! Turning a global horizontal irradiance (what a roof solar sensor
//! measures, eq. 7 of the paper) into the direct normal and diffuse
//! horizontal irradiance and sun altitude the model needs (eqs. 7–9).
//!
//! The sun altitude is a representative one for the GHI value, read from a
//! table (`[ghi] sun_altitude_by_ghi` in `config/grid.toml`, medians of the
//! bundled weather year); the direct/diffuse split is the Erbs, Klein &
//! Duffie (1982) diffuse-fraction correlation, Solar Energy 28(4), 293–302,
//! on the clearness index k_t = GHI / (I_sc · sin β).

use serde::{Deserialize, Serialize};

/// The decomposition's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GhiDecomposition {
    /// (GHI W/m², sun altitude °) pairs, GHI strictly increasing.
    pub sun_altitude_by_ghi: Vec<[f64; 2]>,
    /// Solar constant I_sc (W/m²).
    pub solar_constant_w_m2: f64,
}

/// DNI, DHI (W/m²) and sun altitude (°) for one GHI value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Irradiance {
    pub dni_w_m2: f64,
    pub dhi_w_m2: f64,
    pub sun_altitude_deg: f64,
}

/// Erbs et al. (1982) diffuse fraction of GHI for clearness index `kt`.
///
/// Overcast skies (k_t ≤ 0.22) are almost all diffuse, clear skies
/// (k_t > 0.8) 16.5 %; the three pieces join continuously:
///
/// ```
/// use hvac_setpoint::physics::ghi::erbs_diffuse_fraction;
///
/// assert!((erbs_diffuse_fraction(0.1) - 0.991).abs() < 1e-12);
/// assert_eq!(erbs_diffuse_fraction(0.9), 0.165);
/// let join = |kt: f64| (erbs_diffuse_fraction(kt - 1e-9) - erbs_diffuse_fraction(kt + 1e-9)).abs();
/// assert!(join(0.22) < 2e-3 && join(0.80) < 2e-3);
/// ```
pub fn erbs_diffuse_fraction(kt: f64) -> f64 {
    if kt <= 0.22 {
        1.0 - 0.09 * kt
    } else if kt <= 0.80 {
        0.9511 - 0.1604 * kt + 4.388 * kt.powi(2) - 16.638 * kt.powi(3) + 12.336 * kt.powi(4)
    } else {
        0.165
    }
}

impl GhiDecomposition {
    /// Check the table; returns what is wrong, for the caller to name.
    pub fn validate(&self) -> Result<(), String> {
        if self.sun_altitude_by_ghi.len() < 2 {
            return Err("sun_altitude_by_ghi needs at least two [ghi, altitude] pairs".into());
        }
        for w in self.sun_altitude_by_ghi.windows(2) {
            if w[1][0] <= w[0][0] || w[1][0].is_nan() {
                return Err(format!(
                    "sun_altitude_by_ghi GHI values must increase ({} then {})",
                    w[0][0], w[1][0]
                ));
            }
        }
        for p in &self.sun_altitude_by_ghi {
            if !p[0].is_finite() || !(0.0..=90.0).contains(&p[1]) || p[1] <= 0.0 {
                return Err(format!("sun_altitude_by_ghi pair {p:?}: altitude must lie in (0, 90]°"));
            }
        }
        if !self.solar_constant_w_m2.is_finite() || self.solar_constant_w_m2 <= 0.0 {
            return Err("solar_constant_w_m2 must be positive".into());
        }
        Ok(())
    }

    /// Representative sun altitude (°) for a GHI value: linear in the table,
    /// held constant beyond its ends.
    pub fn sun_altitude_deg(&self, ghi_w_m2: f64) -> f64 {
        let t = &self.sun_altitude_by_ghi;
        let i = t.partition_point(|p| p[0] <= ghi_w_m2);
        if i == 0 {
            return t[0][1];
        }
        if i == t.len() {
            return t[t.len() - 1][1];
        }
        let (a, b) = (t[i - 1], t[i]);
        a[1] + (b[1] - a[1]) * (ghi_w_m2 - a[0]) / (b[0] - a[0])
    }

    /// Split GHI into DNI and DHI at the representative altitude, or at
    /// `altitude_deg` when given.
    ///
    /// The parts add up to the GHI again (eq. 7 on a horizontal surface):
    ///
    /// ```
    /// use hvac_setpoint::physics::ghi::GhiDecomposition;
    ///
    /// let d = GhiDecomposition {
    ///     sun_altitude_by_ghi: vec![[0.0, 5.0], [1000.0, 65.0]],
    ///     solar_constant_w_m2: 1361.0,
    /// };
    /// let irr = d.decompose(600.0, None);
    /// assert_eq!(irr.sun_altitude_deg, 41.0);
    /// let ghi = irr.dni_w_m2 * irr.sun_altitude_deg.to_radians().sin() + irr.dhi_w_m2;
    /// assert!((ghi - 600.0).abs() < 1e-9);
    /// assert!(irr.dhi_w_m2 > 0.0 && irr.dhi_w_m2 < 600.0);
    /// // The sun on the horizon: all of it is diffuse.
    /// assert_eq!(d.decompose(50.0, Some(0.0)).dhi_w_m2, 50.0);
    /// ```
    pub fn decompose(&self, ghi_w_m2: f64, altitude_deg: Option<f64>) -> Irradiance {
        let beta = altitude_deg.unwrap_or_else(|| self.sun_altitude_deg(ghi_w_m2));
        let sin_beta = beta.to_radians().sin();
        if ghi_w_m2 <= 0.0 {
            return Irradiance {
                dni_w_m2: 0.0,
                dhi_w_m2: 0.0,
                sun_altitude_deg: beta,
            };
        }
        if sin_beta <= 1e-3 {
            // Sun at or below the horizon: all light is diffuse.
            return Irradiance {
                dni_w_m2: 0.0,
                dhi_w_m2: ghi_w_m2,
                sun_altitude_deg: beta,
            };
        }
        let kt = (ghi_w_m2 / (self.solar_constant_w_m2 * sin_beta)).min(1.0);
        let dhi = erbs_diffuse_fraction(kt) * ghi_w_m2;
        Irradiance {
            dni_w_m2: (ghi_w_m2 - dhi) / sin_beta,
            dhi_w_m2: dhi,
            sun_altitude_deg: beta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn d() -> GhiDecomposition {
        GhiDecomposition {
            sun_altitude_by_ghi: vec![[0.0, 5.0], [500.0, 35.0], [1000.0, 65.0]],
            solar_constant_w_m2: 1361.0,
        }
    }

    #[test]
    fn decomposition_closes_eq7() {
        // GHI = sin β · DNI + DHI, which is eq. (7), must be recovered.
        for ghi in [10.0, 120.0, 400.0, 800.0, 1000.0] {
            let i = d().decompose(ghi, None);
            let back = i.sun_altitude_deg.to_radians().sin() * i.dni_w_m2 + i.dhi_w_m2;
            assert!((back - ghi).abs() < 1e-9, "{ghi}: {i:?}");
            assert!(i.dni_w_m2 >= 0.0 && i.dhi_w_m2 > 0.0);
        }
    }

    #[test]
    fn erbs_is_continuous() {
        for k in [0.22, 0.80] {
            let (a, b) = (erbs_diffuse_fraction(k - 1e-9), erbs_diffuse_fraction(k + 1e-9));
            assert!((a - b).abs() < 2e-3, "{k}: {a} vs {b}");
        }
    }

    #[test]
    fn altitude_interpolates_and_clamps() {
        assert_eq!(d().sun_altitude_deg(250.0), 20.0);
        assert_eq!(d().sun_altitude_deg(-5.0), 5.0);
        assert_eq!(d().sun_altitude_deg(2000.0), 65.0);
    }
}
