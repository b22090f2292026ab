//! Hourly weather years in the common typical-year formats, read into one
//! form: for each hour the time (UTC) the row stands for, the instant at
//! which the sun's position is to be taken, the air temperature T∞ (°C),
//! the direct normal and diffuse horizontal irradiance I_dni, I_dhi of the
//! paper's Sec. 4.1 (W/m²) and, where the file has it, the global
//! horizontal irradiance; and the place the file names (latitude,
//! longitude, standard time zone).
//!
//! One parser per format, each in its own module, chosen by the file's
//! content ([`detect`]): PVGIS TMY/hourly CSV ([`pvgis`]), NREL TMY3 CSV
//! ([`tmy3`]), NREL TMY2 fixed columns ([`tmy2`]) and EnergyPlus EPW
//! ([`epw`]). Every error names the file and, for a bad header or row, the
//! line (1-based); no input makes a parser panic. Values beyond any
//! weather on Earth (|T∞| beyond [`T_AMB_RANGE_C`], irradiances beyond
//! [`DNI_MAX_W_M2`] / [`DHI_MAX_W_M2`], the formats' missing-value codes)
//! are errors naming the line, not silently used.
//!
//! Times: PVGIS rows are stamped in UTC at the instant their irradiance
//! belongs to (the row's own time, checked by the study's tests). TMY2,
//! TMY3 and EPW rows are stamped in local standard time at the end of the
//! hour they integrate (hour 1 = 00:00–01:00); such a row stands for the
//! hour starting at H − 1 and its sun is taken at the middle of that hour
//! by the formats' definitions. Not every producer's irradiances agree
//! with that: the sun instant of these formats is therefore checked
//! against the file itself ([`align_sun`]): of the start, the middle and
//! the end of the stamped hour, the one at which the file's three
//! irradiances close eq. (7), GHI = sin β·DNI + DHI, best is used (the
//! bundled TMYx year closes at the start of its hours, every other file at
//! the middle).
//!
//! Hand-written: crates.io has no reader for TMY2 or TMY3, and its one EPW
//! reader (`epw-rs` 0.1, alpha, a single author's week of releases in
//! January 2025) panics on malformed rows and headers, gives no line
//! numbers and truncates fractional time zones, which this module must not
//! do. Fields are split with the `csv` crate where a format allows quoted
//! text (TMY3).

pub mod epw;
pub mod pvgis;
pub mod tmy2;
pub mod tmy3;

use std::path::{Path, PathBuf};

use chrono::{DateTime, Duration, NaiveDate, Utc};
use thiserror::Error;

/// Air temperatures a weather file may give (°C): the lowest and highest
/// ever measured on Earth (−89.2 °C, 56.7 °C) with a little room.
pub const T_AMB_RANGE_C: (f64, f64) = (-90.0, 60.0);
/// The largest direct normal irradiance (W/m²) at the ground: the solar
/// constant is 1361 W/m².
pub const DNI_MAX_W_M2: f64 = 1400.0;
/// The largest diffuse horizontal irradiance (W/m²) at the ground.
pub const DHI_MAX_W_M2: f64 = 1000.0;

#[derive(Debug, Error)]
pub enum WeatherError {
    #[error("cannot read weather file {path}: {source}; pass an existing weather file with --weather")]
    Read { path: PathBuf, source: std::io::Error },
    #[error(
        "{path}: not a weather file this program reads; it reads PVGIS CSV (a column header line \
         starting with `time(UTC)`), NREL TMY3 CSV (site line, then `Date (MM/DD/YYYY),Time (HH:MM),…`), \
         NREL TMY2 (fixed columns, a 59-character site line) and EnergyPlus EPW (first line `LOCATION,…`)"
    )]
    UnknownFormat { path: PathBuf },
    #[error(
        "{path}: no column header line starting with `time(UTC)` was found; \
         the weather file must be a PVGIS CSV (time(UTC),T2m,…,Gb(n),Gd(h),…)"
    )]
    NoHeader { path: PathBuf },
    #[error("{path}, line {line}: the column header has no `{column}` column; {hint}")]
    MissingColumn {
        path: PathBuf,
        line: usize,
        column: &'static str,
        hint: &'static str,
    },
    #[error("{path}, line {line}: {problem}")]
    Row {
        path: PathBuf,
        line: usize,
        problem: String,
    },
    #[error("{path}: no data rows after the header")]
    Empty { path: PathBuf },
    #[error(
        "{path}: {rows} hourly rows{detail}; a year has 8,760 (8,784 with a leap day), so the \
         results would not be a year's. {hint}"
    )]
    NotAYear {
        path: PathBuf,
        rows: usize,
        detail: String,
        hint: &'static str,
    },
}

/// A weather file's format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Pvgis,
    Tmy3,
    Tmy2,
    Epw,
}

impl Format {
    pub fn as_str(self) -> &'static str {
        match self {
            Format::Pvgis => "PVGIS CSV",
            Format::Tmy3 => "NREL TMY3 CSV",
            Format::Tmy2 => "NREL TMY2",
            Format::Epw => "EnergyPlus EPW",
        }
    }
}

/// One hour of weather.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeatherHour {
    /// The hour the row stands for (PVGIS: its own stamp; TMY2, TMY3,
    /// EPW: the start of the hour it integrates), UTC.
    pub time_utc: DateTime<Utc>,
    /// When the sun's position is taken for this row (PVGIS: its stamp;
    /// the others: the middle of their hour), UTC.
    pub sun_time_utc: DateTime<Utc>,
    /// T∞ (°C).
    pub t_amb_c: f64,
    /// I_dni (W/m²).
    pub dni_w_m2: f64,
    /// I_dhi (W/m²).
    pub dhi_w_m2: f64,
    /// Global horizontal irradiance as the file gives it (W/m²), if it does.
    pub ghi_w_m2: Option<f64>,
    /// Relative humidity (%): the file's own, or from its dew point;
    /// `None` where the file has neither (or its missing-value code).
    pub rh_pct: Option<f64>,
    /// Station pressure (Pa), where the file gives it.
    pub p_pa: Option<f64>,
}

impl WeatherHour {
    /// An hour-ending row of a typical-year file: its (start, sun) times
    /// ([`hour_ending_to_utc`]), its values as [`checked_values`] passed
    /// them (T∞, I_dni, I_dhi), its GHI clipped at 0 (a −0 as +0), and its
    /// humidity and pressure as [`checked_air`] passed them.
    pub(crate) fn of_row(
        (time_utc, sun_time_utc): (DateTime<Utc>, DateTime<Utc>),
        (t_amb_c, dni_w_m2, dhi_w_m2): (f64, f64, f64),
        ghi_w_m2: f64,
        (rh_pct, p_pa): (Option<f64>, Option<f64>),
    ) -> WeatherHour {
        WeatherHour {
            time_utc,
            sun_time_utc,
            t_amb_c,
            dni_w_m2,
            dhi_w_m2,
            ghi_w_m2: Some(ghi_w_m2.max(0.0) + 0.0),
            rh_pct,
            p_pa,
        }
    }
}

/// A weather file's rows and the place its header names, if any.
#[derive(Debug, Clone, PartialEq)]
pub struct Weather {
    pub format: Format,
    pub hours: Vec<WeatherHour>,
    /// The station or site name of the header.
    pub site: Option<String>,
    pub lat_deg: Option<f64>,
    pub lon_deg: Option<f64>,
    /// The standard time zone of the file's local times (h east of UTC);
    /// `None` when its times are UTC (PVGIS).
    pub utc_offset_h: Option<f64>,
    /// Where the sun is taken relative to the format's own instant
    /// (minutes; 0 = as defined, −30 = the start of an hour-ending row's
    /// hour), and the mean |GHI − sin β·DNI − DHI| there over the hours
    /// with DNI > 100 W/m² (W/m²), from [`align_sun`].
    pub sun_shift_min: i64,
    pub closure_w_m2: Option<f64>,
}

impl Weather {
    /// [`Weather::parsed`] for a typical-year file (TMY2, TMY3, EPW), whose
    /// header gives its place and time zone: `(lat_deg, lon_deg,
    /// utc_offset_h)`.
    pub(crate) fn parsed_typical(
        format: Format,
        hours: Vec<WeatherHour>,
        site: Option<String>,
        (lat_deg, lon_deg, utc_offset_h): (f64, f64, f64),
        path: &Path,
    ) -> Result<Weather, WeatherError> {
        Weather::parsed(
            format,
            hours,
            site,
            (Some(lat_deg), Some(lon_deg)),
            Some(utc_offset_h),
            path,
        )
    }

    /// A year as a reader parsed it (the sun not yet aligned: shift 0, no
    /// closure), or `Empty` naming `path` when it has no hour. The one
    /// place the four readers finish.
    pub(crate) fn parsed(
        format: Format,
        hours: Vec<WeatherHour>,
        site: Option<String>,
        (lat_deg, lon_deg): (Option<f64>, Option<f64>),
        utc_offset_h: Option<f64>,
        path: &Path,
    ) -> Result<Weather, WeatherError> {
        if hours.is_empty() {
            return Err(WeatherError::Empty { path: path.to_owned() });
        }
        Ok(Weather {
            format,
            hours,
            site,
            lat_deg,
            lon_deg,
            utc_offset_h,
            sun_shift_min: 0,
            closure_w_m2: None,
        })
    }

    /// Lowest and highest T∞ of the year (°C).
    pub fn t_amb_range_c(&self) -> (f64, f64) {
        self.hours
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| {
                (lo.min(h.t_amb_c), hi.max(h.t_amb_c))
            })
    }
}

/// Which format `text` is in, from its first lines.
pub fn detect(text: &str) -> Option<Format> {
    let mut lines = text.lines().map(|l| l.trim_start_matches('\u{feff}'));
    let first = lines.next()?;
    let second = lines.next().unwrap_or("");
    if first.starts_with("LOCATION,") {
        Some(Format::Epw)
    } else if second.starts_with("Date (MM/DD/YYYY)") {
        Some(Format::Tmy3)
    } else if tmy2::looks_like(first, second) {
        Some(Format::Tmy2)
    } else if text
        .lines()
        .any(|l| l.trim_start_matches('\u{feff}').trim().starts_with("time(UTC)"))
    {
        Some(Format::Pvgis)
    } else {
        None
    }
}

/// Read a weather file of any supported format.
pub fn load(path: &Path) -> Result<Weather, WeatherError> {
    let text = crate::bounded_io::read_text_capped(path, crate::bounded_io::caps::WEATHER_BYTES, "weather file")
        .map_err(|source| WeatherError::Read {
            path: path.to_owned(),
            source,
        })?;
    parse(&text, path)
}

/// Parse weather-file text of any supported format; `path` is only used in
/// messages. The sun instant of hour-ending formats is checked against the
/// file ([`align_sun`]).
pub fn parse(text: &str, path: &Path) -> Result<Weather, WeatherError> {
    let mut w = match detect(text) {
        Some(Format::Pvgis) => pvgis::parse(text, path),
        Some(Format::Tmy3) => tmy3::parse(text, path),
        Some(Format::Tmy2) => tmy2::parse(text, path),
        Some(Format::Epw) => epw::parse(text, path),
        None if !text.lines().any(|l| !l.trim().is_empty()) => Err(WeatherError::Empty { path: path.to_owned() }),
        None => Err(WeatherError::UnknownFormat { path: path.to_owned() }),
    }?;
    if w.format != Format::Pvgis {
        align_sun(&mut w);
    }
    Ok(w)
}

/// Hours with at least this DNI (W/m²) judge the sun instant.
const ALIGN_MIN_DNI_W_M2: f64 = 100.0;
/// Fewest such hours for a judgement; with fewer the format's instant stays.
const ALIGN_MIN_HOURS: usize = 50;

/// Move every row's sun instant by −30, 0 or +30 minutes, whichever makes
/// the file's irradiances close eq. (7) best (mean absolute error over the
/// hours with DNI ≥ 100 W/m² and a GHI; at the file's own latitude and
/// longitude). Ties and files with too few such hours keep the format's
/// instant. Records the shift and the closure error in the weather.
pub fn align_sun(w: &mut Weather) {
    let (Some(lat), Some(lon)) = (w.lat_deg, w.lon_deg) else {
        return;
    };
    let judged: Vec<&WeatherHour> = w
        .hours
        .iter()
        .filter(|h| h.dni_w_m2 >= ALIGN_MIN_DNI_W_M2 && h.ghi_w_m2.is_some())
        .collect();
    if judged.len() < ALIGN_MIN_HOURS {
        return;
    }
    let closure = |shift_min: i64| -> Option<f64> {
        let mut e = 0.0;
        for h in &judged {
            let t = h.sun_time_utc + Duration::minutes(shift_min);
            let beta = crate::physics::solar::sun_position(&t, lat, lon).ok()?.altitude_deg;
            e += (beta.to_radians().sin().max(0.0) * h.dni_w_m2 + h.dhi_w_m2 - h.ghi_w_m2?).abs();
        }
        Some(e / judged.len() as f64)
    };
    let Some(at_0) = closure(0) else { return };
    let (mut best, mut best_e) = (0i64, at_0);
    for shift in [-30i64, 30] {
        if let Some(e) = closure(shift)
            && e < best_e
        {
            (best, best_e) = (shift, e);
        }
    }
    if best != 0 {
        for h in &mut w.hours {
            h.sun_time_utc += Duration::minutes(best);
        }
    }
    w.sun_shift_min = best;
    w.closure_w_m2 = Some(best_e);
}

/// A row error at 1-based `line` of `path`.
pub(crate) fn row_error(path: &Path, line: usize, problem: impl Into<String>) -> WeatherError {
    WeatherError::Row {
        path: path.to_owned(),
        line,
        problem: problem.into(),
    }
}

/// Check one row's values against [`T_AMB_RANGE_C`], [`DNI_MAX_W_M2`] and
/// [`DHI_MAX_W_M2`]; irradiances from −1 W/m² to 0 (PVGIS's −0.0,
/// rounding) read as 0, lower ones (missing-value codes such as −9900) are
/// errors.
/// Returns (T∞, DNI, DHI).
pub(crate) fn checked_values(
    path: &Path,
    line: usize,
    t_amb_c: f64,
    dni_w_m2: f64,
    dhi_w_m2: f64,
) -> Result<(f64, f64, f64), WeatherError> {
    let (lo, hi) = T_AMB_RANGE_C;
    if !(lo..=hi).contains(&t_amb_c) {
        return Err(row_error(
            path,
            line,
            format!("air temperature {t_amb_c} °C is outside {lo} … {hi} °C (a missing-value code?)"),
        ));
    }
    for (name, v, max) in [("DNI", dni_w_m2, DNI_MAX_W_M2), ("DHI", dhi_w_m2, DHI_MAX_W_M2)] {
        if !v.is_finite() || v > max || v < -1.0 {
            return Err(row_error(
                path,
                line,
                format!("{name} {v} W/m² is outside −1 … {max} W/m² (a missing-value code?)"),
            ));
        }
    }
    // `+ 0.0` turns −0.0 into +0.0.
    Ok((t_amb_c, dni_w_m2.max(0.0) + 0.0, dhi_w_m2.max(0.0) + 0.0))
}

/// Relative humidity (%) and station pressure (Pa) of a row, checked:
/// the RH the file gives (0 … 100 %), else the one its dew point implies
/// at T∞ (ASHRAE Fundamentals ch. 1, [`crate::physics::psychro`]; a dew
/// point up to 0.5 K above T∞ is rounding and gives 100 %), and a pressure
/// between [`P_RANGE_PA`]. Missing-value codes are the reader's to turn
/// into `None` before this.
pub(crate) fn checked_air(
    path: &Path,
    line: usize,
    t_amb_c: f64,
    rh_pct: Option<f64>,
    dew_point_c: Option<f64>,
    p_pa: Option<f64>,
) -> Result<(Option<f64>, Option<f64>), WeatherError> {
    use crate::physics::psychro::saturation_pressure_pa;
    let rh = match (rh_pct, dew_point_c) {
        (Some(rh), _) if !(0.0..=100.0).contains(&rh) => {
            return Err(row_error(
                path,
                line,
                format!("relative humidity {rh} % is outside 0 … 100 % (a missing-value code?)"),
            ));
        }
        (Some(rh), _) => Some(rh),
        (None, Some(td)) if !(td.is_finite() && td <= t_amb_c + 0.5 && td >= T_AMB_RANGE_C.0) => {
            return Err(row_error(
                path,
                line,
                format!("dew point {td} °C is above the air temperature {t_amb_c} °C or beyond any weather"),
            ));
        }
        (None, Some(td)) => Some((100.0 * saturation_pressure_pa(td) / saturation_pressure_pa(t_amb_c)).min(100.0)),
        (None, None) => None,
    };
    if let Some(p) = p_pa
        && !(P_RANGE_PA.0..=P_RANGE_PA.1).contains(&p)
    {
        return Err(row_error(
            path,
            line,
            format!(
                "station pressure {p} Pa is outside {} … {} Pa (a missing-value code, or not in Pa?)",
                P_RANGE_PA.0, P_RANGE_PA.1
            ),
        ));
    }
    Ok((rh, p_pa))
}

/// Station pressures a weather file may give (Pa): above the highest
/// sea-level pressure ever measured (108.4 kPa) and below the pressure at
/// 7,000 m, higher than any town.
pub const P_RANGE_PA: (f64, f64) = (40_000.0, 110_000.0);

impl Weather {
    /// Whether the rows make a year: 8,760 hours, or 8,784 with a 29
    /// February among them. A typical year's months come from different
    /// years, so the rows are counted, not their dates compared. `hint`
    /// ends the error: what the user can do.
    pub fn check_year(&self, path: &Path, hint: &'static str) -> Result<(), WeatherError> {
        use chrono::Datelike;
        let rows = self.hours.len();
        let leap_days = self
            .hours
            .iter()
            .filter(|h| h.time_utc.month() == 2 && h.time_utc.day() == 29)
            .count();
        let detail = match rows {
            8760 => return Ok(()),
            8784 if leap_days > 0 => return Ok(()),
            8784 => " with no 29 February among them".to_string(),
            n if n < 8760 => format!(", {} short of a year", 8760 - n),
            n => format!(", {} more than a year", n - 8760),
        };
        Err(WeatherError::NotAYear {
            path: path.to_owned(),
            rows,
            detail,
            hint,
        })
    }
}

/// The hour that a local-standard-time row stamped at the end of hour
/// `hour_ending` (1–24) of `date` integrates: its start and its middle, in
/// UTC, for a standard time zone `utc_offset_h` hours east of UTC.
pub(crate) fn hour_ending_to_utc(
    date: NaiveDate,
    hour_ending: u32,
    utc_offset_h: f64,
) -> Option<(DateTime<Utc>, DateTime<Utc>)> {
    if !(1..=24).contains(&hour_ending) {
        return None;
    }
    let offset = Duration::seconds((utc_offset_h * 3600.0).round() as i64);
    let start = date.and_hms_opt(0, 0, 0)? + Duration::hours(i64::from(hour_ending) - 1) - offset;
    let start = start.and_utc();
    Some((start, start + Duration::minutes(30)))
}

/// A standard time zone from a header field (h east of UTC), checked.
pub(crate) fn checked_utc_offset(path: &Path, line: usize, v: f64) -> Result<f64, WeatherError> {
    if v.is_finite() && (-12.0..=14.0).contains(&v) {
        Ok(v)
    } else {
        Err(row_error(
            path,
            line,
            format!("time zone {v} h is no UTC offset (−12 … +14 h)"),
        ))
    }
}

/// Latitude and longitude from a header, checked.
pub(crate) fn checked_place(path: &Path, line: usize, lat: f64, lon: f64) -> Result<(f64, f64), WeatherError> {
    if !(lat.is_finite() && (-90.0..=90.0).contains(&lat)) {
        return Err(row_error(path, line, format!("latitude {lat}° is outside −90 … 90°")));
    }
    if !(lon.is_finite() && (-180.0..=180.0).contains(&lon)) {
        return Err(row_error(
            path,
            line,
            format!("longitude {lon}° is outside −180 … 180°"),
        ));
    }
    Ok((lat, lon))
}

/// For the readers' tests: each `(from, to, says)` edit of `sample` is
/// refused by `parse`, with an error that says every one of `says`.
#[cfg(test)]
pub(crate) fn assert_refusals(
    parse: fn(&str, &Path) -> Result<Weather, WeatherError>,
    sample: &str,
    path: &str,
    cases: &[(&str, &str, &[&str])],
) {
    use crate::testing::Edit;
    for (from, to, says) in cases {
        let e = parse(&sample.edit(from, to), Path::new(path))
            .expect_err(&format!("{from:?} → {to:?} refused"))
            .to_string();
        assert!(says.iter().all(|w| e.contains(w)), "{from:?} → {to:?}: {e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hour_ending_is_the_hour_before_in_utc() {
        let d = NaiveDate::from_ymd_opt(1997, 1, 1).unwrap();
        // 01:00 local standard at UTC−5 ends 00:00–01:00 local = 05:00–06:00 UTC.
        let (start, mid) = hour_ending_to_utc(d, 1, -5.0).unwrap();
        assert_eq!(start.to_rfc3339(), "1997-01-01T05:00:00+00:00");
        assert_eq!(mid.to_rfc3339(), "1997-01-01T05:30:00+00:00");
        // 24:00 is the last hour of the same day.
        let (start, _) = hour_ending_to_utc(d, 24, 5.5).unwrap();
        assert_eq!(start.to_rfc3339(), "1997-01-01T17:30:00+00:00");
        assert!(hour_ending_to_utc(d, 0, 0.0).is_none());
        assert!(hour_ending_to_utc(d, 25, 0.0).is_none());
    }

    #[test]
    fn unknown_and_empty_text_are_named() {
        let e = parse("a,b\n1,2\n", Path::new("x.csv")).unwrap_err().to_string();
        assert!(
            e.contains("x.csv") && e.contains("time(UTC)") && e.contains("EPW"),
            "{e}"
        );
        let e = parse("\n\n", Path::new("e.csv")).unwrap_err().to_string();
        assert!(e.contains("e.csv") && e.contains("no data rows"), "{e}");
    }

    #[test]
    fn values_beyond_any_weather_are_refused() {
        let p = Path::new("x");
        assert!(
            checked_values(p, 3, 99.9, 0.0, 0.0)
                .unwrap_err()
                .to_string()
                .contains("line 3")
        );
        assert!(checked_values(p, 3, 10.0, 9999.0, 0.0).is_err());
        assert!(checked_values(p, 3, 10.0, f64::NAN, 0.0).is_err());
        assert!(checked_values(p, 3, 10.0, 0.0, -9900.0).is_err());
        let (_, dni, _) = checked_values(p, 3, 10.0, -0.0, 0.0).unwrap();
        assert!(dni == 0.0 && dni.is_sign_positive());
    }
}
