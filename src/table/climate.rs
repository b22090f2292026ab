//! A setpoint table for one climate (`table build --weather FILE`): the
//! GHI decomposition's representative sun altitudes are taken from that
//! weather year (the median altitude of its daylight hours in each GHI bin
//! of the grid's `[ghi]` table, the same method as the bundled year's
//! values in `config/grid.toml`), and the ambient axis is extended with
//! its end spacing to the year's coldest and hottest hour, so that no hour
//! of the year is clamped. The grid config's text stays as written; the
//! table's header records the climate, from which [`apply`] rebuilds the
//! same axes for `table query --grid`.

use std::path::Path;

use super::file::ClimateInfo;
use super::grid::{AxisName, LoadedGrid};
use crate::physics::ghi::GhiDecomposition;
use crate::weather::Weather;

/// The lowest sun altitude (°) a decomposition entry may take (the
/// decomposition needs sin β > 0).
const MIN_ALTITUDE_DEG: f64 = 0.5;

/// GHI of an hour: the file's value, else sin β·DNI + DHI (eq. 7).
fn ghi_of(h: &crate::weather::WeatherHour, altitude_deg: f64) -> f64 {
    h.ghi_w_m2
        .unwrap_or_else(|| altitude_deg.to_radians().sin().max(0.0) * h.dni_w_m2 + h.dhi_w_m2)
}

/// The median sun altitude of the daylight hours (GHI > 0) of `weather` in
/// the bins around each GHI value of `table` (bin edges half-way between
/// the values; the first entry, GHI 0, keeps its altitude). A bin without
/// hours keeps the table's altitude. Sun at each row's
/// [`crate::weather::WeatherHour::sun_time_utc`].
pub fn sun_altitude_medians(
    weather: &Weather,
    lat_deg: f64,
    lon_deg: f64,
    table: &[[f64; 2]],
) -> Result<Vec<[f64; 2]>, String> {
    let mut hours: Vec<(f64, f64)> = Vec::with_capacity(weather.hours.len());
    for h in &weather.hours {
        let alt = crate::physics::solar::sun_position(&h.sun_time_utc, lat_deg, lon_deg)
            .map_err(|e| e.to_string())?
            .altitude_deg;
        let ghi = ghi_of(h, alt);
        if ghi > 0.0 {
            hours.push((ghi, alt));
        }
    }
    let mut out = Vec::with_capacity(table.len());
    for (i, p) in table.iter().enumerate() {
        if i == 0 {
            out.push(*p);
            continue;
        }
        let lo = (table[i - 1][0] + p[0]) / 2.0;
        let hi = table.get(i + 1).map_or(f64::INFINITY, |n| (p[0] + n[0]) / 2.0);
        let mut alts: Vec<f64> = hours.iter().filter(|h| h.0 > lo && h.0 <= hi).map(|h| h.1).collect();
        if alts.is_empty() {
            out.push(*p);
            continue;
        }
        alts.sort_by(f64::total_cmp);
        let median = alts[alts.len() / 2];
        out.push([p[0], (median.clamp(MIN_ALTITUDE_DEG, 90.0) * 10.0).round() / 10.0]);
    }
    Ok(out)
}

/// Breakpoints extended below and above with the end spacings until they
/// cover `lo … hi`.
pub fn extend_axis(breakpoints: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    let mut b = breakpoints.to_vec();
    if b.len() < 2 || !lo.is_finite() || !hi.is_finite() {
        return b;
    }
    let step_lo = b[1] - b[0];
    while b[0] > lo {
        b.insert(0, b[0] - step_lo);
    }
    let n = b.len();
    let step_hi = b[n - 1] - b[n - 2];
    while b[b.len() - 1] < hi {
        let last = b[b.len() - 1];
        b.push(last + step_hi);
    }
    b
}

/// The grid as a climate table is built from it: the ambient axis
/// extended to the climate's range and, when given, the decomposition.
pub fn apply(loaded: &LoadedGrid, climate: &ClimateInfo, ghi: Option<&GhiDecomposition>) -> LoadedGrid {
    let mut g = loaded.clone();
    for a in &mut g.grid.axes {
        if a.name == AxisName::TAmbC {
            a.breakpoints = extend_axis(&a.breakpoints, climate.t_amb_min_c, climate.t_amb_max_c);
        }
    }
    if let Some(d) = ghi {
        g.grid.ghi = d.clone();
    }
    g
}

/// Read a weather year for a table: its climate record and decomposition.
pub fn prepare(
    loaded: &LoadedGrid,
    weather_path: &Path,
    lat_deg: Option<f64>,
    lon_deg: Option<f64>,
) -> Result<(ClimateInfo, GhiDecomposition), String> {
    let text =
        crate::bounded_io::read_text_capped(weather_path, crate::bounded_io::caps::WEATHER_BYTES, "weather file")
            .map_err(|e| format!("{}: {e}", weather_path.display()))?;
    let w = crate::weather::parse(&text, weather_path).map_err(|e| e.to_string())?;
    let (lat, lon) = match (lat_deg.or(w.lat_deg), lon_deg.or(w.lon_deg)) {
        (Some(a), Some(b)) => (a, b),
        _ => {
            return Err(format!(
                "{}: the weather file names no place; give --lat and --lon",
                weather_path.display()
            ));
        }
    };
    let (t_lo, t_hi) = w.t_amb_range_c();
    let info = ClimateInfo {
        weather_file: weather_path.display().to_string(),
        weather_sha256: super::file::sha256_hex(text.as_bytes()),
        format: w.format.as_str().to_string(),
        site: w.site.clone(),
        lat_deg: lat,
        lon_deg: lon,
        utc_offset_h: w.utc_offset_h,
        hours: w.hours.len() as u64,
        t_amb_min_c: t_lo,
        t_amb_max_c: t_hi,
    };
    let ghi = GhiDecomposition {
        sun_altitude_by_ghi: sun_altitude_medians(&w, lat, lon, &loaded.grid.ghi.sun_altitude_by_ghi)?,
        solar_constant_w_m2: loaded.grid.ghi.solar_constant_w_m2,
    };
    ghi.validate()
        .map_err(|m| format!("{}: decomposition: {m}", weather_path.display()))?;
    Ok((info, ghi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_extends_with_the_end_spacing() {
        let b = [-25.0, -22.5, -20.0, 0.0, 37.5, 40.0];
        assert_eq!(extend_axis(&b, -46.0, 35.0)[..4], [-47.5, -45.0, -42.5, -40.0]);
        assert_eq!(extend_axis(&b, -46.0, 35.0).len(), b.len() + 9);
        assert_eq!(extend_axis(&b, -10.0, 41.0).last(), Some(&42.5));
        assert_eq!(extend_axis(&b, -10.0, 30.0), b.to_vec());
    }
}
