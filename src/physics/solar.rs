//! The sun: its altitude for a time and place, the irradiance on the bus's
//! roof and walls (paper eqs. 7–9) and the solar heat gains of the outer
//! shell, the cabin air and the inner shell (eqs. 10–12).
//!
//! The solar position is NREL's Solar Position Algorithm (Reda & Andreas
//! 2003, ±0.0003°) from the `solar-positioning` crate, with ΔT from its
//! Espenak–Meeus estimate and the standard atmospheric refraction.

use chrono::{DateTime, Datelike, Utc};
use solar_positioning::{Location, RefractionCorrection, SolarPositions};
use thiserror::Error;

use crate::physics::config::Shell;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum SolarError {
    #[error("latitude {0}° is outside −90…90°")]
    Latitude(f64),
    #[error("longitude {0}° is outside −180…180°")]
    Longitude(f64),
    #[error("solar position for {time}: {message}")]
    Position { time: String, message: String },
}

/// Where the sun stands, in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SunPosition {
    /// Altitude angle β above the horizon, refraction-corrected.
    pub altitude_deg: f64,
    /// Azimuth φ, clockwise from north.
    pub azimuth_deg: f64,
}

/// The sun's position at `time` seen from `lat_deg`, `lon_deg` (east
/// positive) at sea level, by NREL SPA.
///
/// Zürich at solar noon of the June solstice: the sun stands in the south
/// at 90° − 47.37° + 23.44° (the declination) = 66.07°.
///
/// ```
/// use chrono::{TimeZone, Utc};
/// use hvac_setpoint::physics::solar::sun_position;
///
/// let noon = Utc.with_ymd_and_hms(2024, 6, 20, 11, 27, 0).unwrap();
/// let sun = sun_position(&noon, 47.37, 8.54)?;
/// assert!((sun.altitude_deg - 66.07).abs() < 0.1, "{sun:?}");
/// assert!((sun.azimuth_deg - 180.0).abs() < 1.0, "{sun:?}");
/// # Ok::<(), hvac_setpoint::physics::solar::SolarError>(())
/// ```
pub fn sun_position(time: &DateTime<Utc>, lat_deg: f64, lon_deg: f64) -> Result<SunPosition, SolarError> {
    if !(-90.0..=90.0).contains(&lat_deg) {
        return Err(SolarError::Latitude(lat_deg));
    }
    if !(-180.0..=180.0).contains(&lon_deg) {
        return Err(SolarError::Longitude(lon_deg));
    }
    let err = |e: solar_positioning::Error| SolarError::Position {
        time: time.to_rfc3339(),
        message: e.to_string(),
    };
    let delta_t = solar_positioning::delta_t::estimate_from_date_like(time).map_err(err)?;
    let pos = SolarPositions::new()
        .at(
            time,
            Location {
                latitude: lat_deg,
                longitude: lon_deg,
            },
            0.0,
            delta_t,
            Some(RefractionCorrection::standard()),
        )
        .map_err(err)?;
    Ok(SunPosition {
        altitude_deg: pos.elevation_angle(),
        azimuth_deg: pos.azimuth(),
    })
}

/// Calendar month (1–12) of a UTC time, for the seasonal shading fraction.
pub fn month_of(time: &DateTime<Utc>) -> u32 {
    time.month()
}

/// Irradiance on the roof, eq. (7): I_roof = cos(π/2 − β)·I_dni + I_dhi.
/// The direct part is zero with the sun below the horizon.
///
/// ```
/// use hvac_setpoint::physics::solar::roof_irradiance_w_m2;
///
/// // The sun at 30°: half the direct beam falls on the roof.
/// assert!((roof_irradiance_w_m2(800.0, 100.0, 30.0) - 500.0).abs() < 1e-9);
/// assert_eq!(roof_irradiance_w_m2(800.0, 10.0, -5.0), 10.0);
/// ```
pub fn roof_irradiance_w_m2(dni_w_m2: f64, dhi_w_m2: f64, altitude_deg: f64) -> f64 {
    let sin_beta = altitude_deg.to_radians().sin().max(0.0);
    sin_beta * dni_w_m2 + dhi_w_m2
}

/// Mean irradiance on the walls of a bus driving in all directions with
/// equal probability, eq. (9): Ī_wall = cos β/π · I_dni + I_dhi/2.
///
/// ```
/// use hvac_setpoint::physics::solar::mean_wall_irradiance_w_m2;
///
/// // The sun at 60°: cos 60° / π of the beam, half the diffuse light.
/// let w = mean_wall_irradiance_w_m2(800.0, 100.0, 60.0);
/// assert!((w - (0.5 / std::f64::consts::PI * 800.0 + 50.0)).abs() < 1e-9);
/// ```
pub fn mean_wall_irradiance_w_m2(dni_w_m2: f64, dhi_w_m2: f64, altitude_deg: f64) -> f64 {
    let direct = if altitude_deg > 0.0 {
        altitude_deg.to_radians().cos() / std::f64::consts::PI * dni_w_m2
    } else {
        0.0
    };
    direct + 0.5 * dhi_w_m2
}

/// The three solar heat gains of eqs. (10)–(12), W.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct SolarGains {
    pub i_roof_w_m2: f64,
    pub i_wall_w_m2: f64,
    /// Q_sol,s,o, absorbed by the outer shell, eq. (10).
    pub q_sol_so_w: f64,
    /// Q_sol,cab, transmitted and absorbed by the cabin air, eq. (11).
    pub q_sol_cab_w: f64,
    /// Q_sol,s,i, transmitted and absorbed by the inner shell, eq. (12).
    pub q_sol_si_w: f64,
}

/// Solar gains for a shading fraction `zeta_sh` (eqs. 10–12).
///
/// Shading scales all three gains; a bus always in the shade gains nothing:
///
/// ```
/// use hvac_setpoint::physics::config::BusConfig;
/// use hvac_setpoint::physics::solar::solar_gains;
///
/// let shell = BusConfig::bundled().shell;
/// let sun = solar_gains(&shell, 600.0, 150.0, 45.0, 0.0);
/// let half = solar_gains(&shell, 600.0, 150.0, 45.0, 0.5);
/// assert!((half.q_sol_so_w - 0.5 * sun.q_sol_so_w).abs() < 1e-9);
/// assert!((half.q_sol_cab_w - 0.5 * sun.q_sol_cab_w).abs() < 1e-9);
/// let shade = solar_gains(&shell, 600.0, 150.0, 45.0, 1.0);
/// assert_eq!(shade.q_sol_so_w + shade.q_sol_cab_w + shade.q_sol_si_w, 0.0);
/// ```
pub fn solar_gains(shell: &Shell, dni_w_m2: f64, dhi_w_m2: f64, altitude_deg: f64, zeta_sh: f64) -> SolarGains {
    let i_roof = roof_irradiance_w_m2(dni_w_m2, dhi_w_m2, altitude_deg);
    let i_wall = mean_wall_irradiance_w_m2(dni_w_m2, dhi_w_m2, altitude_deg);
    let sun = 1.0 - zeta_sh;
    // Eq. (10).
    let q_sol_so = sun
        * (shell.a_roof_m2 * i_roof * shell.alpha_paint * (1.0 - shell.zeta_roof)
            + shell.a_wall_m2 * i_wall * (1.0 - shell.zeta_win) * shell.alpha_paint);
    // Eqs. (11)–(12).
    let transmitted = sun * shell.a_wall_m2 * i_wall * shell.zeta_win * shell.tau_win;
    SolarGains {
        i_roof_w_m2: i_roof,
        i_wall_w_m2: i_wall,
        q_sol_so_w: q_sol_so,
        q_sol_cab_w: transmitted * shell.zeta_cab,
        q_sol_si_w: transmitted * (1.0 - shell.zeta_cab),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use chrono::TimeZone;

    #[test]
    fn nrel_spa_reference_case() {
        // Reda & Andreas (2003), Table A5.1: 2003-10-17 12:30:30 local
        // (UTC−7), 39.742476 N, 105.1786 W: topocentric zenith 50.11162°
        // at 1830 m and 820 mbar, 11 °C. At sea level with the standard
        // refraction the zenith differs by only a few 0.001°.
        let t = Utc.with_ymd_and_hms(2003, 10, 17, 19, 30, 30).unwrap();
        let p = sun_position(&t, 39.742476, -105.1786).unwrap();
        assert!((90.0 - p.altitude_deg - 50.11162).abs() < 0.02, "{p:?}");
        assert!((p.azimuth_deg - 194.34024).abs() < 0.02, "{p:?}");
    }

    #[test]
    fn eq7_and_eq9() {
        // Sun at 30°: roof sees sin 30° = 0.5 of DNI, the walls cos 30°/π.
        assert!((roof_irradiance_w_m2(800.0, 100.0, 30.0) - 500.0).abs() < 1e-9);
        let w = mean_wall_irradiance_w_m2(800.0, 100.0, 30.0);
        assert!((w - (0.75f64.sqrt() / std::f64::consts::PI * 800.0 + 50.0)).abs() < 1e-9);
        // Below the horizon only diffuse light counts.
        assert_eq!(roof_irradiance_w_m2(800.0, 10.0, -5.0), 10.0);
        assert_eq!(mean_wall_irradiance_w_m2(800.0, 10.0, -5.0), 5.0);
    }

    #[test]
    fn gains_split_by_zeta_cab() {
        let shell = crate::physics::config::BusConfig::bundled().shell;
        let g = solar_gains(&shell, 600.0, 150.0, 45.0, 0.3);
        assert!((g.q_sol_cab_w - g.q_sol_si_w).abs() < 1e-9); // ζ_cab = 0.5
        let full = solar_gains(&shell, 600.0, 150.0, 45.0, 1.0);
        assert_eq!(full.q_sol_so_w + full.q_sol_cab_w + full.q_sol_si_w, 0.0);
    }
}
