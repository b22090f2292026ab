//! NREL TMY3 CSV (Wilcox & Marion 2008, "User's Manual for TMY3 Data
//! Sets", NREL/TP-581-43156): a site line `USAF,"Name",State,TZ,lat,lon,
//! elevation`, a column header line `Date (MM/DD/YYYY),Time (HH:MM),…`, and
//! one row per hour in local standard time, stamped at the end of the hour
//! (`01:00` … `24:00`). Used columns: `Dry-bulb (C)`, `GHI (W/m^2)`,
//! `DNI (W/m^2)`, `DHI (W/m^2)` (hourly sums in Wh/m², i.e. hourly mean
//! W/m²), and where present `RHum (%)`, `Dew-point (C)` and
//! `Pressure (mbar)` (−9900, the missing-value code, leaves them unknown). Fields are split by the `csv` crate (the site name is quoted).

use std::path::Path;

use chrono::NaiveDate;

use super::{
    Format, Weather, WeatherError, WeatherHour, checked_air, checked_place, checked_utc_offset, checked_values,
    hour_ending_to_utc, row_error,
};

const HINT: &str = "TMY3 files name Date (MM/DD/YYYY), Time (HH:MM), Dry-bulb (C), GHI, DNI and DHI (W/m^2)";

/// Parse TMY3 CSV text; `path` is only used in messages.
pub fn parse(text: &str, path: &Path) -> Result<Weather, WeatherError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut records = reader.records();
    let mut next = |expect: &str| -> Result<Option<(usize, csv::StringRecord)>, WeatherError> {
        match records.next() {
            None => Ok(None),
            Some(Ok(r)) => {
                let line = r.position().map_or(0, |p| p.line() as usize);
                Ok(Some((line, r)))
            }
            Some(Err(e)) => {
                let line = e.position().map_or(0, |p| p.line() as usize);
                Err(row_error(path, line, format!("{expect}: {e}")))
            }
        }
    };
    let Some((site_line, site)) = next("site line")? else {
        return Err(WeatherError::Empty { path: path.to_owned() });
    };
    let site_number = |i: usize, what: &str| -> Result<f64, WeatherError> {
        site.get(i).and_then(|s| s.trim().parse::<f64>().ok()).ok_or_else(|| {
            row_error(
                path,
                site_line,
                format!("site line: field {} ({what}) is missing or not a number", i + 1),
            )
        })
    };
    let utc_offset_h = checked_utc_offset(path, site_line, site_number(3, "time zone")?)?;
    let (lat, lon) = checked_place(
        path,
        site_line,
        site_number(4, "latitude")?,
        site_number(5, "longitude")?,
    )?;
    let name = site.get(1).map(|s| s.trim().to_string());
    let Some((header_line, header)) = next("column header line")? else {
        return Err(WeatherError::Empty { path: path.to_owned() });
    };
    let col = |name: &'static str| {
        header
            .iter()
            .position(|c| c.trim() == name)
            .ok_or(WeatherError::MissingColumn {
                path: path.to_owned(),
                line: header_line,
                column: name,
                hint: HINT,
            })
    };
    let (i_date, i_time) = (col("Date (MM/DD/YYYY)")?, col("Time (HH:MM)")?);
    let (i_t, i_ghi, i_dni, i_dhi) = (
        col("Dry-bulb (C)")?,
        col("GHI (W/m^2)")?,
        col("DNI (W/m^2)")?,
        col("DHI (W/m^2)")?,
    );
    // Humidity and pressure are read where the file has the columns
    // (-9900 is TMY3's missing-value code: unknown for that hour).
    let opt_col = |name: &str| header.iter().position(|c| c.trim() == name);
    let (i_dew, i_rh, i_p) = (
        opt_col("Dew-point (C)"),
        opt_col("RHum (%)"),
        opt_col("Pressure (mbar)"),
    );
    let mut hours = Vec::with_capacity(8760);
    while let Some((n, r)) = next("data row")? {
        if r.iter().all(|f| f.trim().is_empty()) {
            continue;
        }
        if r.len() != header.len() {
            return Err(row_error(
                path,
                n,
                format!("{} fields, but the header names {} columns", r.len(), header.len()),
            ));
        }
        let field = |i: usize| r.get(i).unwrap_or("").trim();
        let number = |i: usize| -> Result<f64, WeatherError> {
            field(i)
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| row_error(path, n, format!("{} = {:?} is not a number", &header[i], field(i))))
        };
        let date = NaiveDate::parse_from_str(field(i_date), "%m/%d/%Y").map_err(|_| {
            row_error(
                path,
                n,
                format!("date {:?} is not of the form MM/DD/YYYY", field(i_date)),
            )
        })?;
        let hour = field(i_time)
            .strip_suffix(":00")
            .and_then(|h| h.parse::<u32>().ok())
            .filter(|h| (1..=24).contains(h))
            .ok_or_else(|| {
                row_error(
                    path,
                    n,
                    format!("time {:?} is not an hour ending 01:00 … 24:00", field(i_time)),
                )
            })?;
        let (time_utc, sun_time_utc) =
            hour_ending_to_utc(date, hour, utc_offset_h).ok_or_else(|| row_error(path, n, "time out of range"))?;
        let (t_amb_c, dni_w_m2, dhi_w_m2) = checked_values(path, n, number(i_t)?, number(i_dni)?, number(i_dhi)?)?;
        let ghi = number(i_ghi)?;
        let known = |i: Option<usize>| -> Result<Option<f64>, WeatherError> {
            match i {
                Some(i) => number(i).map(|v| (v > -9900.0).then_some(v)),
                None => Ok(None),
            }
        };
        let p_pa = known(i_p)?.map(|mbar| mbar * 100.0);
        let air = checked_air(path, n, t_amb_c, known(i_rh)?, known(i_dew)?, p_pa)?;
        hours.push(WeatherHour::of_row(
            (time_utc, sun_time_utc),
            (t_amb_c, dni_w_m2, dhi_w_m2),
            ghi,
            air,
        ));
    }
    Weather::parsed_typical(Format::Tmy3, hours, name, (lat, lon, utc_offset_h), path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first lines of pvlib's 723170TYA.CSV (Greensboro, NC), cut to
    /// the columns up to dry bulb.
    const SAMPLE: &str = "723170,\"GREENSBORO PIEDMONT TRIAD INT\",NC,-5.0,36.100,-79.950,273\n\
        Date (MM/DD/YYYY),Time (HH:MM),ETR (W/m^2),ETRN (W/m^2),GHI (W/m^2),GHI source,GHI uncert (%),\
        DNI (W/m^2),DNI source,DNI uncert (%),DHI (W/m^2),DHI source,DHI uncert (%),Dry-bulb (C)\n\
        01/01/1976,01:00,0,0,0,1,0,0,1,0,0,1,0,10.0\n\
        01/01/1976,10:00,1023,1415,306,1,13,469,1,22,120,1,13,12.8\n\
        01/01/1976,24:00,0,0,0,1,0,0,1,0,0,1,0,8.9\n";

    #[test]
    fn parses_site_and_rows_in_local_standard_time() {
        let w = super::super::parse(SAMPLE, Path::new("g.csv")).unwrap();
        assert_eq!(w.format, Format::Tmy3);
        assert_eq!(w.site.as_deref(), Some("GREENSBORO PIEDMONT TRIAD INT"));
        assert_eq!(
            (w.lat_deg, w.lon_deg, w.utc_offset_h),
            (Some(36.1), Some(-79.95), Some(-5.0))
        );
        assert_eq!(w.hours.len(), 3);
        // 10:00 local standard (UTC−5) ends the hour 09:00–10:00 = 14:00–15:00 UTC.
        let h = &w.hours[1];
        assert_eq!(h.time_utc.to_rfc3339(), "1976-01-01T14:00:00+00:00");
        assert_eq!(h.sun_time_utc.to_rfc3339(), "1976-01-01T14:30:00+00:00");
        assert_eq!(
            (h.t_amb_c, h.dni_w_m2, h.dhi_w_m2, h.ghi_w_m2),
            (12.8, 469.0, 120.0, Some(306.0))
        );
        assert_eq!(w.hours[2].time_utc.to_rfc3339(), "1976-01-02T04:00:00+00:00");
    }

    #[test]
    fn malformed_lines_are_named_by_number() {
        crate::weather::assert_refusals(
            parse,
            SAMPLE,
            "g.csv",
            &[
                (",469,", ",x,", &["g.csv, line 4", "DNI (W/m^2)"]),
                ("01/01/1976,24:00", "01/01/1976,24:30", &["line 5", "24:30"]),
                ("01/01/1976,10:00", "13/01/1976,10:00", &["line 4", "MM/DD/YYYY"]),
                (",12.8\n", "\n", &["line 4", "13 fields"]),
                (",12.8\n", ",-9900\n", &["line 4", "missing-value"]),
                ("Dry-bulb (C)", "Temp", &["line 2", "Dry-bulb (C)"]),
                (",-5.0,", ",EST,", &["line 1", "time zone"]),
                ("36.100", "136.1", &["line 1", "latitude"]),
            ],
        );
    }
}
