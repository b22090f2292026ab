//! Hourly weather from a PVGIS CSV file (typical meteorological year or
//! hourly series): the time (UTC), the 2-m air temperature T∞ (°C), the
//! direct normal irradiance I_dni and the diffuse horizontal irradiance
//! I_dhi (W/m²) of the paper's Sec. 4.1.
//!
//! The format is PVGIS's: free header lines (among them
//! `Latitude (decimal degrees): 45.000` and `Longitude …`), a column header
//! line starting with `time(UTC)` naming at least `T2m`, `Gb(n)` and
//! `Gd(h)`, data rows `20090101:0000,2.29,…`, and free footer lines after
//! the first blank line. Negative irradiances (PVGIS writes `-0.0`) are
//! read as 0.

use std::path::{Path, PathBuf};

use chrono::{DateTime, NaiveDateTime, Utc};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum WeatherError {
    #[error("cannot read weather file {path}: {source}; pass an existing PVGIS CSV with --weather")]
    Read { path: PathBuf, source: std::io::Error },
    #[error(
        "{path}: no column header line starting with `time(UTC)` was found; \
         the weather file must be a PVGIS CSV (time(UTC),T2m,…,Gb(n),Gd(h),…)"
    )]
    NoHeader { path: PathBuf },
    #[error("{path}: the column header has no `{column}` column; PVGIS hourly CSVs have T2m, Gb(n) and Gd(h)")]
    MissingColumn { path: PathBuf, column: &'static str },
    #[error("{path}, line {line}: {problem}")]
    Row {
        path: PathBuf,
        line: usize,
        problem: String,
    },
    #[error("{path}: no data rows after the column header")]
    Empty { path: PathBuf },
}

/// One hour of weather.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeatherHour {
    pub time_utc: DateTime<Utc>,
    /// T∞ (°C).
    pub t_amb_c: f64,
    /// I_dni (W/m²).
    pub dni_w_m2: f64,
    /// I_dhi (W/m²).
    pub dhi_w_m2: f64,
}

/// A weather file's rows and the place its header names, if any.
#[derive(Debug, Clone, PartialEq)]
pub struct Weather {
    pub hours: Vec<WeatherHour>,
    pub lat_deg: Option<f64>,
    pub lon_deg: Option<f64>,
}

/// Read a PVGIS CSV file.
pub fn load(path: &Path) -> Result<Weather, WeatherError> {
    let text = crate::bounded_io::read_text_capped(path, crate::bounded_io::caps::WEATHER_BYTES, "weather file")
        .map_err(|source| WeatherError::Read {
            path: path.to_owned(),
            source,
        })?;
    parse(&text, path)
}

fn header_number(line: &str, name: &str) -> Option<f64> {
    let rest = line.strip_prefix(name)?;
    rest.split(':').nth(1)?.trim().parse().ok()
}

/// Parse PVGIS CSV text; `path` is only used in messages.
pub fn parse(text: &str, path: &Path) -> Result<Weather, WeatherError> {
    let mut lat = None;
    let mut lon = None;
    let mut lines = text.lines().enumerate();
    let columns: Vec<String> = loop {
        let Some((_, line)) = lines.next() else {
            return Err(WeatherError::NoHeader { path: path.to_owned() });
        };
        let line = line.trim_start_matches('\u{feff}').trim();
        if let Some(v) = header_number(line, "Latitude") {
            lat = Some(v);
        }
        if let Some(v) = header_number(line, "Longitude") {
            lon = Some(v);
        }
        if line.starts_with("time(UTC)") {
            break line.split(',').map(|c| c.trim().to_string()).collect();
        }
    };
    let col = |name: &'static str| {
        columns
            .iter()
            .position(|c| c == name)
            .ok_or(WeatherError::MissingColumn {
                path: path.to_owned(),
                column: name,
            })
    };
    let (i_t, i_dni, i_dhi) = (col("T2m")?, col("Gb(n)")?, col("Gd(h)")?);
    let mut hours = Vec::with_capacity(8784);
    for (idx, line) in lines {
        let line = line.trim();
        if line.is_empty() {
            break;
        }
        let row_err = |problem: String| WeatherError::Row {
            path: path.to_owned(),
            line: idx + 1,
            problem,
        };
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != columns.len() {
            return Err(row_err(format!(
                "{} fields, but the header names {} columns",
                fields.len(),
                columns.len()
            )));
        }
        let time = NaiveDateTime::parse_from_str(fields[0], "%Y%m%d:%H%M")
            .map_err(|e| row_err(format!("time {:?} is not of the form 20090101:0000 ({e})", fields[0])))?
            .and_utc();
        let number = |i: usize| -> Result<f64, WeatherError> {
            let v: f64 = fields[i]
                .parse()
                .map_err(|_| row_err(format!("{} = {:?} is not a number", columns[i], fields[i])))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(row_err(format!("{} = {:?} is not finite", columns[i], fields[i])))
            }
        };
        // `+ 0.0` turns PVGIS's −0.0 into +0.0.
        hours.push(WeatherHour {
            time_utc: time,
            t_amb_c: number(i_t)?,
            dni_w_m2: number(i_dni)?.max(0.0) + 0.0,
            dhi_w_m2: number(i_dhi)?.max(0.0) + 0.0,
        });
    }
    if hours.is_empty() {
        return Err(WeatherError::Empty { path: path.to_owned() });
    }
    Ok(Weather {
        hours,
        lat_deg: lat,
        lon_deg: lon,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = "Latitude (decimal degrees): 45.000\nLongitude (decimal degrees): 8.000\n\
        Elevation (m): 250.0\nmonth,year\n1,2009\n\
        time(UTC),T2m,RH,G(h),Gb(n),Gd(h),IR(h),WS10m,WD10m,SP\n\
        20090101:0000,2.29,91.95,0.0,-0.0,0.0,322.99,2.3,334.0,99573.0\n\
        20090101:0800,2.68,89.76,117.0,599.45,33.0,337.75,3.7,10.0,99537.0\n\
        \nT2m: 2-m air temperature (degree Celsius)\n";

    #[test]
    fn parses_pvgis_rows_and_place() {
        let w = parse(SAMPLE, Path::new("x.csv")).unwrap();
        assert_eq!(w.hours.len(), 2);
        assert_eq!(w.lat_deg, Some(45.0));
        assert_eq!(w.lon_deg, Some(8.0));
        assert_eq!(w.hours[1].time_utc.to_rfc3339(), "2009-01-01T08:00:00+00:00");
        assert_eq!(w.hours[1].dni_w_m2, 599.45);
        assert!(w.hours[0].dni_w_m2.is_sign_positive());
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = parse(&SAMPLE.replace("2.68,", "x,"), Path::new("x.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 8") && e.contains("T2m"), "{e}");
        let e = parse(&SAMPLE.replace("Gb(n)", "DNI"), Path::new("x.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("Gb(n)"), "{e}");
        let e = parse("a,b\n1,2\n", Path::new("x.csv")).unwrap_err().to_string();
        assert!(e.contains("time(UTC)"), "{e}");
    }
}
