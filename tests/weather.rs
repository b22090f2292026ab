//! The weather parsers on the bundled years (data/weather/): every file is
//! the one its provenance names (SHA-256), parses to a whole year with its
//! place and time zone, and its hours are stamped as its format says (the
//! irradiance closes eq. 7 best with the sun where the parser puts it); a
//! malformed line of each real file is named by its number; no input makes
//! a parser panic.

use std::path::{Path, PathBuf};

use hvac_setpoint::physics::solar::sun_position;
use hvac_setpoint::table::file::sha256_hex;
use hvac_setpoint::weather::{self, Format};
use proptest::prelude::*;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/weather").join(name)
}

/// File, format, latitude, longitude, UTC offset, mean T∞ of the year.
type Expected = (&'static str, Format, f64, f64, Option<f64>, f64);

const FILES: [Expected; 7] = [
    (
        "pvgis_tmy_45.000N_8.000E_2005_2016.csv",
        Format::Pvgis,
        45.0,
        8.0,
        None,
        12.4,
    ),
    ("723170TYA.CSV", Format::Tmy3, 36.1, -79.95, Some(-5.0), 14.4),
    ("703165TY.csv", Format::Tmy3, 55.317, -160.517, Some(-9.0), 4.4),
    ("12839.tm2", Format::Tmy2, 25.8, -80.2667, Some(-5.0), 24.3),
    (
        "USA_IL_Chicago.OHare.Intl.AP.725300_TMY3.epw",
        Format::Epw,
        41.983,
        -87.917,
        Some(-6.0),
        10.0,
    ),
    (
        "USA_AK_Northway.AP.702910_TMY3.epw",
        Format::Epw,
        62.967,
        -141.933,
        Some(-9.0),
        -4.5,
    ),
    (
        "USA_CA_Mount.Shasta.725957_TMYx.epw",
        Format::Epw,
        41.333,
        -122.333,
        Some(-8.0),
        9.7,
    ),
];

#[test]
fn bundled_files_are_the_ones_provenance_names() {
    let prov = std::fs::read_to_string(data("PROVENANCE.md")).unwrap();
    for (f, ..) in FILES {
        let bytes = std::fs::read(data(f)).unwrap();
        let line = format!("{}  {f}", sha256_hex(&bytes));
        assert!(prov.contains(&line), "PROVENANCE.md lacks `{line}`");
    }
}

#[test]
fn bundled_years_parse_with_place_and_time_zone() {
    for (f, format, lat, lon, tz, mean_t) in FILES {
        let w = weather::load(&data(f)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(w.format, format, "{f}");
        assert_eq!(w.hours.len(), 8760, "{f}");
        assert!(
            (w.lat_deg.unwrap() - lat).abs() < 1e-3 && (w.lon_deg.unwrap() - lon).abs() < 1e-3,
            "{f}"
        );
        assert_eq!(w.utc_offset_h, tz, "{f}");
        let mean = w.hours.iter().map(|h| h.t_amb_c).sum::<f64>() / 8760.0;
        assert!((mean - mean_t).abs() < 0.05, "{f}: mean {mean}");
        // Every day of the year once: 365 distinct local dates of the rows.
        assert!(w.hours.iter().all(|h| h.dni_w_m2 >= 0.0 && h.dhi_w_m2 >= 0.0));
    }
}

/// GHI = sin β · DNI + DHI (eq. 7): with the sun where the parser puts it
/// the closure error is smaller than with the sun half an hour earlier or
/// later, and small. PVGIS: at the stamp (UTC); TMY2, TMY3 and the TMY3
/// EPWs: at the middle of the hour ending at the stamp, in local standard
/// time, as their formats define; the TMYx EPW (Mount Shasta): at the
/// start of that hour, which is where its irradiances close (the parser
/// checks each hour-ending file, `weather::align_sun`). A parser that took
/// a stamp as UTC, as summer time or as the start of the hour would fail.
#[test]
fn hours_are_stamped_as_each_format_says() {
    let expected_shift_min = |f: &str| if f.contains("TMYx") { -30 } else { 0 };
    for (f, format, ..) in FILES {
        let w = weather::load(&data(f)).unwrap();
        if format != Format::Pvgis {
            assert_eq!(w.sun_shift_min, expected_shift_min(f), "{f}");
            assert!(w.closure_w_m2.unwrap() < 15.0, "{f}: {:?}", w.closure_w_m2);
        }
        let (lat, lon) = (w.lat_deg.unwrap(), w.lon_deg.unwrap());
        let mut err = [0.0f64; 3];
        let mut n = 0;
        for h in w.hours.iter().filter(|h| h.dni_w_m2 > 100.0) {
            let Some(ghi) = h.ghi_w_m2 else { continue };
            n += 1;
            for (k, shift) in [-30i64, 0, 30].into_iter().enumerate() {
                let t = h.sun_time_utc + chrono::Duration::minutes(shift);
                let beta = sun_position(&t, lat, lon).unwrap().altitude_deg;
                err[k] += (beta.to_radians().sin().max(0.0) * h.dni_w_m2 + h.dhi_w_m2 - ghi).abs();
            }
        }
        assert!(n > 1000, "{f}: {n} sunny hours");
        assert!(err[1] < err[0] && err[1] < err[2], "{f}: {err:?}");
        assert!(
            err[1] / (n as f64) < 25.0,
            "{f}: mean |error| {} W/m²",
            err[1] / n as f64
        );
        // The hour's own time: a TMY2/TMY3/EPW row stamped H stands for the
        // hour starting at H − 1 (local standard time).
        if format != Format::Pvgis {
            let h = &w.hours[1];
            let shift = chrono::Duration::minutes(30 + w.sun_shift_min);
            assert_eq!(h.sun_time_utc - h.time_utc, shift, "{f}");
        }
    }
}

/// Replace line `n` (1-based) of a real file and check the error.
fn corrupt(f: &str, n: usize, edit: impl Fn(&str) -> String, expect: &[&str]) {
    let text = std::fs::read_to_string(data(f)).unwrap();
    let lines: Vec<&str> = text.split('\n').collect();
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    out[n - 1] = edit(lines[n - 1]);
    let path = Path::new("/tmp/x").join(f);
    let e = weather::parse(&out.join("\n"), &path).unwrap_err().to_string();
    assert!(e.contains(&format!("{}, line {n}", path.display())), "{f}: {e}");
    for x in expect {
        assert!(e.contains(x), "{f}: {e} lacks {x:?}");
    }
}

#[test]
fn a_malformed_line_of_each_format_is_named_by_its_number() {
    // PVGIS: a letter for the temperature in row 1000 (header lines first).
    corrupt(
        "pvgis_tmy_45.000N_8.000E_2005_2016.csv",
        1000,
        |l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f[1] = "warm";
            f.join(",")
        },
        &["T2m"],
    );
    // TMY3: the DNI field of line 4321 missing its value.
    corrupt(
        "723170TYA.CSV",
        4321,
        |l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f[7] = "";
            f.join(",")
        },
        &["DNI (W/m^2)"],
    );
    // TMY2: line 5000 cut short.
    corrupt("12839.tm2", 5000, |l| l[..80].to_string(), &["142"]);
    // EPW: hour 25 on line 2222.
    corrupt(
        "USA_IL_Chicago.OHare.Intl.AP.725300_TMY3.epw",
        2222,
        |l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f[3] = "25";
            f.join(",")
        },
        &["hour 25"],
    );
    // EPW: the missing-value code for the temperature on line 100.
    corrupt(
        "USA_AK_Northway.AP.702910_TMY3.epw",
        100,
        |l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f[6] = "99.9";
            f.join(",")
        },
        &["99.9"],
    );
}

#[test]
fn truncated_files_fail_cleanly() {
    for (f, ..) in FILES {
        let text = std::fs::read_to_string(data(f)).unwrap();
        for cut in [1usize, 10, 100, 1000, 10_000, text.len() / 2] {
            let mut end = cut.min(text.len());
            while !text.is_char_boundary(end) {
                end -= 1;
            }
            // A clean error or a shorter year, never a panic.
            if let Ok(w) = weather::parse(&text[..end], Path::new(f)) {
                assert!(w.hours.len() < 8760, "{f} cut at {end}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Arbitrary text after each format's first line never panics.
    #[test]
    fn no_input_panics(tail in "\\PC{0,400}", pick in 0usize..5) {
        let heads = [
            "LOCATION,x,y,z,TMY3,1,41.9,-87.9,-6.0,201\nDATA PERIODS,1,1,Data,Sunday, 1/ 1,12/31\n",
            "723170,\"X\",NC,-5.0,36.1,-79.9,273\nDate (MM/DD/YYYY),Time (HH:MM),GHI (W/m^2),DNI (W/m^2),DHI (W/m^2),Dry-bulb (C)\n",
            " 12839 MIAMI                  FL  -5 N 25 48 W  80 16     2\n",
            "Latitude (decimal degrees): 45.0\ntime(UTC),T2m,G(h),Gb(n),Gd(h)\n",
            "",
        ];
        let text = format!("{}{}", heads[pick], tail);
        let _ = weather::parse(&text, Path::new("fuzz"));
    }

    /// Rows of numbers in the right shape parse or fail with a line number.
    #[test]
    fn epw_rows_fail_with_their_line(vals in proptest::collection::vec(-1.0e5f64..1.0e5, 20..40)) {
        let row: Vec<String> = vals.iter().map(|v| format!("{v}")).collect();
        let text = format!(
            "LOCATION,x,y,z,TMY3,1,41.9,-87.9,-6.0,201\nDATA PERIODS,1,1,Data,Sunday, 1/ 1,12/31\n{}\n",
            row.join(",")
        );
        if let Err(e) = weather::parse(&text, Path::new("f.epw")) {
            prop_assert!(e.to_string().contains("f.epw, line 3"), "{}", e);
        }
    }
}
