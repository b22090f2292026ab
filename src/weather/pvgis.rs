//! PVGIS CSV (typical meteorological year or hourly series, European
//! Commission JRC): free header lines (among them
//! `Latitude (decimal degrees): 45.000` and `Longitude …`), a column header
//! line starting with `time(UTC)` naming at least `T2m`, `Gb(n)` and
//! `Gd(h)` (and usually `G(h)`), data rows `20090101:0000,2.29,…` stamped in
//! UTC, and free footer lines after the first blank line. Negative
//! irradiances (PVGIS writes `-0.0`) are read as 0. The TMY's `RH` (%)
//! and `SP` (station pressure, Pa) are read where the header names them.

use std::path::Path;

use chrono::NaiveDateTime;

use super::{Format, Weather, WeatherError, WeatherHour, checked_values, row_error};

fn header_number(line: &str, name: &str) -> Option<f64> {
    let rest = line.strip_prefix(name)?;
    rest.split(':').nth(1)?.trim().parse().ok()
}

/// Parse PVGIS CSV text; `path` is only used in messages.
pub fn parse(text: &str, path: &Path) -> Result<Weather, WeatherError> {
    let mut lat = None;
    let mut lon = None;
    let mut lines = text.lines().enumerate();
    let (header_line, columns): (usize, Vec<String>) = loop {
        let Some((idx, line)) = lines.next() else {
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
            break (idx + 1, line.split(',').map(|c| c.trim().to_string()).collect());
        }
    };
    if let (Some(a), Some(b)) = (lat, lon) {
        super::checked_place(path, header_line, a, b)?;
    }
    let col = |name: &'static str| {
        columns
            .iter()
            .position(|c| c == name)
            .ok_or(WeatherError::MissingColumn {
                path: path.to_owned(),
                line: header_line,
                column: name,
                hint: "PVGIS hourly CSVs have T2m, Gb(n) and Gd(h)",
            })
    };
    let (i_t, i_dni, i_dhi) = (col("T2m")?, col("Gb(n)")?, col("Gd(h)")?);
    let i_ghi = columns.iter().position(|c| c == "G(h)");
    let (i_rh, i_sp) = (
        columns.iter().position(|c| c == "RH"),
        columns.iter().position(|c| c == "SP"),
    );
    let mut hours = Vec::with_capacity(8784);
    for (idx, line) in lines {
        let line = line.trim();
        if line.is_empty() {
            break;
        }
        let n = idx + 1;
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != columns.len() {
            return Err(row_error(
                path,
                n,
                format!(
                    "{} fields, but the header names {} columns",
                    fields.len(),
                    columns.len()
                ),
            ));
        }
        let time = NaiveDateTime::parse_from_str(fields[0], "%Y%m%d:%H%M")
            .map_err(|e| {
                row_error(
                    path,
                    n,
                    format!("time {:?} is not of the form 20090101:0000 ({e})", fields[0]),
                )
            })?
            .and_utc();
        let number = |i: usize| -> Result<f64, WeatherError> {
            let v: f64 = fields[i]
                .parse()
                .map_err(|_| row_error(path, n, format!("{} = {:?} is not a number", columns[i], fields[i])))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(row_error(
                    path,
                    n,
                    format!("{} = {:?} is not finite", columns[i], fields[i]),
                ))
            }
        };
        let (t_amb_c, dni_w_m2, dhi_w_m2) = checked_values(path, n, number(i_t)?, number(i_dni)?, number(i_dhi)?)?;
        let ghi_w_m2 = match i_ghi {
            Some(i) => Some(number(i)?.max(0.0) + 0.0),
            None => None,
        };
        let optional = |i: Option<usize>| i.map(number).transpose();
        let (rh_pct, p_pa) = super::checked_air(path, n, t_amb_c, optional(i_rh)?, None, optional(i_sp)?)?;
        hours.push(WeatherHour {
            time_utc: time,
            sun_time_utc: time,
            t_amb_c,
            dni_w_m2,
            dhi_w_m2,
            ghi_w_m2,
            rh_pct,
            p_pa,
        });
    }
    Weather::parsed(Format::Pvgis, hours, None, (lat, lon), None, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Edit;

    const SAMPLE: &str = "Latitude (decimal degrees): 45.000\nLongitude (decimal degrees): 8.000\n\
        Elevation (m): 250.0\nmonth,year\n1,2009\n\
        time(UTC),T2m,RH,G(h),Gb(n),Gd(h),IR(h),WS10m,WD10m,SP\n\
        20090101:0000,2.29,91.95,0.0,-0.0,0.0,322.99,2.3,334.0,99573.0\n\
        20090101:0800,2.68,89.76,117.0,599.45,33.0,337.75,3.7,10.0,99537.0\n\
        \nT2m: 2-m air temperature (degree Celsius)\n";

    #[test]
    fn parses_pvgis_rows_and_place() {
        let w = super::super::parse(SAMPLE, Path::new("x.csv")).unwrap();
        assert_eq!(w.format, Format::Pvgis);
        assert_eq!(w.hours.len(), 2);
        assert_eq!(w.lat_deg, Some(45.0));
        assert_eq!(w.lon_deg, Some(8.0));
        assert_eq!(w.utc_offset_h, None);
        assert_eq!(w.hours[1].time_utc.to_rfc3339(), "2009-01-01T08:00:00+00:00");
        assert_eq!(w.hours[1].sun_time_utc, w.hours[1].time_utc);
        assert_eq!(w.hours[1].dni_w_m2, 599.45);
        assert_eq!(w.hours[1].ghi_w_m2, Some(117.0));
        assert!(w.hours[0].dni_w_m2.is_sign_positive());
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = parse(&SAMPLE.edit("2.68,", "x,"), Path::new("x.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.csv, line 8") && e.contains("T2m"), "{e}");
        let e = parse(&SAMPLE.edit("Gb(n)", "DNI"), Path::new("x.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("Gb(n)") && e.contains("line 6"), "{e}");
        let e = parse(&SAMPLE.edit(",99537.0\n", "\n"), Path::new("x.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 8") && e.contains("9 fields"), "{e}");
        let e = parse(&SAMPLE.edit("20090101:0800", "2009-01-01 08:00"), Path::new("x.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 8") && e.contains("time"), "{e}");
        let e = parse("a,b\n1,2\n", Path::new("x.csv")).unwrap_err().to_string();
        assert!(e.contains("time(UTC)"), "{e}");
    }
}
