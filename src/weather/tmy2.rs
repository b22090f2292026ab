//! NREL TMY2 (Marion & Urban 1995, "User's Manual for TMY2s",
//! NREL/TP-463-7668): fixed columns, no separators. A 59-character site
//! line (WBAN number, city, state, time zone, latitude and longitude in
//! degrees and minutes with N/S and E/W, elevation), then one 142-character
//! line per hour in local standard time, stamped at the end of the hour
//! (hour 1–24), with a two-digit year (the data are 1961–1990). Used
//! fields: global, direct normal and diffuse horizontal radiation (Wh/m²
//! over the hour, i.e. hourly mean W/m²), dry-bulb temperature (0.1 °C),
//! and dew point (0.1 °C), relative humidity (%) and station pressure
//! (mbar), whose missing-value codes (9999 / 999 / 9999) leave them
//! unknown.
//! Columns are those of the manual's Table 3-2 (1-based there, 0-based
//! byte ranges here).

use std::ops::Range;
use std::path::Path;

use chrono::NaiveDate;

use super::{
    Format, Weather, WeatherError, WeatherHour, checked_place, checked_utc_offset, checked_values, hour_ending_to_utc,
    row_error,
};

/// Length of a data line.
const DATA_LEN: usize = 142;
/// Byte ranges of the data fields used.
const YEAR: Range<usize> = 1..3;
const MONTH: Range<usize> = 3..5;
const DAY: Range<usize> = 5..7;
const HOUR: Range<usize> = 7..9;
const GHI: Range<usize> = 17..21;
const DNI: Range<usize> = 23..27;
const DHI: Range<usize> = 29..33;
const DRY_BULB: Range<usize> = 67..71;
const DEW_POINT: Range<usize> = 73..77;
const RH: Range<usize> = 79..82;
const PRESSURE: Range<usize> = 84..88;

/// Whether two first lines look like TMY2 (a site line and a data line).
pub fn looks_like(first: &str, second: &str) -> bool {
    let digits = |s: &str, r: Range<usize>| s.get(r).is_some_and(|x| x.bytes().all(|b| b.is_ascii_digit()));
    first.len() >= 56
        && first.len() <= 64
        && digits(first, 1..6)
        && matches!(first.get(37..38), Some("N" | "S"))
        && second.len() == DATA_LEN
        && digits(second, 1..9)
}

/// Parse TMY2 text; `path` is only used in messages.
pub fn parse(text: &str, path: &Path) -> Result<Weather, WeatherError> {
    let mut lines = text.lines().enumerate();
    let Some((_, site)) = lines.next() else {
        return Err(WeatherError::Empty { path: path.to_owned() });
    };
    let site = site.trim_start_matches('\u{feff}');
    let field = |s: &str, r: Range<usize>, n: usize, what: &str| -> Result<i64, WeatherError> {
        s.get(r.clone())
            .and_then(|x| x.trim().parse::<i64>().ok())
            .ok_or_else(|| {
                row_error(
                    path,
                    n,
                    format!(
                        "columns {}–{} ({what}) = {:?} are not a number",
                        r.start + 1,
                        r.end,
                        s.get(r.clone()).unwrap_or("")
                    ),
                )
            })
    };
    let tz = field(site, 33..36, 1, "time zone")? as f64;
    let utc_offset_h = checked_utc_offset(path, 1, tz)?;
    let hemisphere = |r: Range<usize>, pos: &str, neg: &str| match site.get(r) {
        Some(x) if x == pos => Ok(1.0),
        Some(x) if x == neg => Ok(-1.0),
        other => Err(row_error(
            path,
            1,
            format!("site line: {:?} where {pos} or {neg} belongs", other.unwrap_or("")),
        )),
    };
    let lat = hemisphere(37..38, "N", "S")?
        * (field(site, 39..41, 1, "latitude degrees")? as f64
            + field(site, 42..44, 1, "latitude minutes")? as f64 / 60.0);
    let lon = hemisphere(45..46, "E", "W")?
        * (field(site, 47..50, 1, "longitude degrees")? as f64
            + field(site, 51..53, 1, "longitude minutes")? as f64 / 60.0);
    let (lat, lon) = checked_place(path, 1, lat, lon)?;
    let name = site.get(7..29).map(|s| s.trim().to_string());
    let mut hours = Vec::with_capacity(8760);
    for (idx, line) in lines {
        let n = idx + 1;
        if line.trim().is_empty() {
            continue;
        }
        if line.len() != DATA_LEN {
            return Err(row_error(
                path,
                n,
                format!("{} characters; a TMY2 data line has {DATA_LEN}", line.len()),
            ));
        }
        let year = 1900 + field(line, YEAR, n, "year")?;
        let (month, day, hour) = (
            field(line, MONTH, n, "month")?,
            field(line, DAY, n, "day")?,
            field(line, HOUR, n, "hour")?,
        );
        let date = NaiveDate::from_ymd_opt(year as i32, month as u32, day as u32)
            .ok_or_else(|| row_error(path, n, format!("{year}-{month:02}-{day:02} is no date")))?;
        let (time_utc, sun_time_utc) = u32::try_from(hour)
            .ok()
            .and_then(|h| hour_ending_to_utc(date, h, utc_offset_h))
            .ok_or_else(|| row_error(path, n, format!("hour {hour} is not an hour ending 1 … 24")))?;
        let ghi = field(line, GHI, n, "global horizontal radiation")? as f64;
        let (t_amb_c, dni_w_m2, dhi_w_m2) = checked_values(
            path,
            n,
            field(line, DRY_BULB, n, "dry-bulb temperature")? as f64 / 10.0,
            field(line, DNI, n, "direct normal radiation")? as f64,
            field(line, DHI, n, "diffuse horizontal radiation")? as f64,
        )?;
        let known = |r: Range<usize>, what: &str, code: i64| -> Result<Option<f64>, WeatherError> {
            Ok(Some(field(line, r, n, what)?).filter(|v| *v != code).map(|v| v as f64))
        };
        let air = super::checked_air(
            path,
            n,
            t_amb_c,
            known(RH, "relative humidity", 999)?,
            known(DEW_POINT, "dew point", 9999)?.map(|t| t / 10.0),
            known(PRESSURE, "station pressure", 9999)?.map(|mbar| mbar * 100.0),
        )?;
        hours.push(WeatherHour::of_row(
            (time_utc, sun_time_utc),
            (t_amb_c, dni_w_m2, dhi_w_m2),
            ghi,
            air,
        ));
    }
    Weather::parsed_typical(Format::Tmy2, hours, name, (lat, lon, utc_offset_h), path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Edit;

    /// The site line and two hours of pvlib's 12839.tm2 (Miami, FL): the
    /// first hour of the year and the overcast 13:00 of 1 January.
    const SAMPLE: &str = " 12839 MIAMI                  FL  -5 N 25 48 W  80 16     2\n \
        62010101000000000000?00000?00000?00000?00000?00000?00000?007A703A70200A70150A7073A71017A7158A7067A70161A777777A70999999999013F8062F8000A788E7\n \
        62010113093114150145C40009E40137E50171I40005I40168I50675I510A710A70189A70183A7097A71015A7203A7041A70064A702438A70909999099020F8062F8000A788E7\n";

    #[test]
    fn parses_fixed_columns() {
        let w = super::super::parse(SAMPLE, Path::new("m.tm2")).unwrap();
        assert_eq!(w.format, Format::Tmy2);
        assert_eq!(w.site.as_deref(), Some("MIAMI"));
        assert!((w.lat_deg.unwrap() - 25.8).abs() < 1e-12);
        assert!((w.lon_deg.unwrap() - -(80.0 + 16.0 / 60.0)).abs() < 1e-12);
        assert_eq!(w.utc_offset_h, Some(-5.0));
        assert_eq!(w.hours.len(), 2);
        assert_eq!(w.hours[0].t_amb_c, 20.0);
        // 1962-01-01 13:00 local standard (UTC−5): 12:00–13:00, 17:00 UTC.
        let h = &w.hours[1];
        assert_eq!(h.time_utc.to_rfc3339(), "1962-01-01T17:00:00+00:00");
        assert_eq!(
            (h.ghi_w_m2, h.dni_w_m2, h.dhi_w_m2, h.t_amb_c),
            (Some(145.0), 9.0, 137.0, 18.9)
        );
    }

    #[test]
    fn malformed_lines_are_named_by_number() {
        let p = Path::new("m.tm2");
        let lines: Vec<&str> = SAMPLE.lines().collect();
        let with = |i: usize, new: String| {
            let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            l[i] = new;
            l.join("\n")
        };
        // A letter in the dry-bulb field of line 3.
        let mut bad = lines[2].to_string();
        bad.replace_range(67..71, "02x9");
        let e = parse(&with(2, bad), p).unwrap_err().to_string();
        assert!(e.contains("m.tm2, line 3") && e.contains("dry-bulb"), "{e}");
        // A short line.
        let e = parse(&with(2, lines[2][..100].to_string()), p).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("142"), "{e}");
        // Hour 25.
        let mut bad = lines[1].to_string();
        bad.replace_range(7..9, "25");
        let e = parse(&with(1, bad), p).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("hour 25"), "{e}");
        // Missing-value 9999 radiation.
        let mut bad = lines[2].to_string();
        bad.replace_range(23..27, "9999");
        let e = parse(&with(2, bad), p).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("DNI"), "{e}");
        // A multi-byte character where a number belongs is an error, not a panic.
        let mut bad = lines[2].to_string();
        bad.replace_range(66..68, "é");
        assert!(parse(&with(2, bad), p).is_err());
        // A bad hemisphere letter on the site line.
        let e = parse(&with(0, lines[0].edit(" N ", " X ")), p).unwrap_err().to_string();
        assert!(e.contains("line 1"), "{e}");
    }
}
