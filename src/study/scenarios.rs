//! The scenario set of the year-round study (paper Sec. 4.1): every hour of
//! the weather year that falls in the bus's service hours (local time)
//! becomes one [`Scenario`], with the sun's altitude at the row's time
//! (NREL SPA), the month's shading fraction from the bus file, and a
//! passenger count and door-open fraction from the documented models of
//! `config/study.toml` (fixed seed).
//!
//! Reproducibility: the set depends only on the input files. Quantities
//! computed with transcendental functions, whose last bit may differ
//! between platforms' math libraries, are rounded before use (passengers to
//! 0.01, sun altitude to 1e-4°), so the CSV export is byte-identical on
//! every machine.

use std::fmt::Write as _;
use std::path::PathBuf;

use chrono::{DateTime, Datelike, NaiveDateTime, Timelike, Utc};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use thiserror::Error;

use super::clock::{DayType, LocalClock};
use super::config::StudyConfig;
use super::passengers::{self, FitError, Gamma, PassengerFit};
use crate::physics::model::{BusModel, Scenario, ScenarioError};
use crate::physics::solar::{self, SolarError};
use crate::weather::Weather;

#[derive(Debug, Error)]
pub enum ScenarioSetError {
    #[error("weather row {time}: {source}")]
    Solar { time: String, source: SolarError },
    #[error("weather row {time}: {source}; check the weather file's units (°C, W/m²)")]
    Invalid { time: String, source: ScenarioError },
    #[error(transparent)]
    Fit(#[from] FitError),
    #[error("the weather file has no hour in the service hours {first:02}:00–{end:02}:00 local time")]
    NoServiceHours { first: u32, end: u32 },
}

/// Where the bus runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Place {
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub clock: LocalClock,
    pub weather_file: PathBuf,
}

/// One operating hour.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyScenario {
    /// Position in the full set (also in `--quick` runs).
    pub index: usize,
    pub time_utc: DateTime<Utc>,
    pub local: NaiveDateTime,
    /// Local calendar month, 1–12 (Sec. 4.3 averages by month).
    pub month: u32,
    pub hour_local: u32,
    pub day_type: DayType,
    /// Relative occupancy of the hour and day type (profile value).
    pub occupancy: f64,
    pub scenario: Scenario,
    /// The weather hour's relative humidity (%) and station pressure (Pa),
    /// where the file gives them (the cabin air's water balance).
    pub rh_amb_pct: Option<f64>,
    pub p_amb_pa: Option<f64>,
}

/// The scenarios with the fitted passenger model.
#[derive(Debug, Clone)]
pub struct ScenarioSet {
    pub scenarios: Vec<StudyScenario>,
    pub fit: PassengerFit,
    pub place: Place,
}

fn round_to(x: f64, step: f64) -> f64 {
    (x / step).round() * step
}

/// Build the full scenario set from a weather year.
pub fn build(
    weather: &Weather,
    place: &Place,
    study: &StudyConfig,
    model: &BusModel,
) -> Result<ScenarioSet, ScenarioSetError> {
    let op = &study.operation;
    let pm = &study.passengers;
    let mut rows = Vec::new();
    for h in &weather.hours {
        let local = place.clock.local(&h.time_utc);
        let hour = local.hour();
        if !(op.first_hour_local..op.end_hour_local).contains(&hour) {
            continue;
        }
        let day_type = DayType::of(local.date());
        let profile = match day_type {
            DayType::Weekday => &pm.weekday,
            DayType::Saturday => &pm.saturday,
            DayType::Sunday => &pm.sunday,
        };
        rows.push((h, local, day_type, profile[hour as usize]));
    }
    if rows.is_empty() {
        return Err(ScenarioSetError::NoServiceHours {
            first: op.first_hour_local,
            end: op.end_hour_local,
        });
    }
    // Distinct occupancy values with their counts, for the tercile fit.
    let mut counts: Vec<(f64, f64)> = Vec::new();
    for &(_, _, _, m) in &rows {
        match counts.iter_mut().find(|c| c.0 == m) {
            Some(c) => c.1 += 1.0,
            None => counts.push((m, 1.0)),
        }
    }
    counts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let fit = passengers::fit(&counts, pm)?;
    let capacity = model.capacity();
    // The random numbers are drawn in row order; the quantiles and the sun
    // positions (pure functions of their row) are computed on all cores.
    let mut rng = ChaCha8Rng::seed_from_u64(pm.seed);
    let draws: Vec<f64> = rows.iter().map(|_| rng.r#gen()).collect();
    let computed: Vec<Result<(f64, f64), ScenarioSetError>> = rows
        .par_iter()
        .zip(&draws)
        .map(|((h, _, _, m), &u)| {
            let drawn = Gamma {
                mean: fit.level * m,
                shape: fit.shape,
            }
            .quantile(u);
            let sun = solar::sun_position(&h.sun_time_utc, place.lat_deg, place.lon_deg).map_err(|source| {
                ScenarioSetError::Solar {
                    time: h.time_utc.format("%Y-%m-%dT%H:%M:%SZ").to_string(),
                    source,
                }
            })?;
            Ok((drawn, sun.altitude_deg))
        })
        .collect();
    let mut scenarios = Vec::with_capacity(rows.len());
    for (index, ((h, local, day_type, m), c)) in rows.into_iter().zip(computed).enumerate() {
        let (drawn, altitude_deg) = c?;
        let n = round_to(drawn.min(capacity as f64), 0.01);
        let month = local.month();
        let scenario = Scenario {
            t_amb_c: h.t_amb_c,
            dni_w_m2: h.dni_w_m2,
            dhi_w_m2: h.dhi_w_m2,
            sun_altitude_deg: round_to(altitude_deg, 1e-4),
            passengers: n,
            door_open_frac: passengers::door_open_frac(&study.doors, n),
            zeta_sh: model.zeta_sh(Some(month)),
        };
        scenario
            .validate(capacity)
            .map_err(|source| ScenarioSetError::Invalid {
                time: h.time_utc.format("%Y-%m-%dT%H:%M:%SZ").to_string(),
                source,
            })?;
        scenarios.push(StudyScenario {
            index,
            time_utc: h.time_utc,
            local,
            month,
            hour_local: local.hour(),
            day_type,
            occupancy: m,
            scenario,
            rh_amb_pct: h.rh_pct,
            p_amb_pa: h.p_pa,
        });
    }
    Ok(ScenarioSet {
        scenarios,
        fit,
        place: place.clone(),
    })
}

impl ScenarioSet {
    /// The `--quick` subset: every `stride`-th scenario of the full set.
    pub fn subset(&self, stride: usize) -> ScenarioSet {
        ScenarioSet {
            scenarios: self.scenarios.iter().step_by(stride.max(1)).cloned().collect(),
            fit: self.fit,
            place: self.place.clone(),
        }
    }

    /// The scenario set as CSV (one header line, one row per scenario).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "index,time_utc,local_time,month,hour_local,day_type,t_amb_c,dni_w_m2,dhi_w_m2,\
             sun_altitude_deg,passengers,door_open_frac,zeta_sh\n",
        );
        for x in &self.scenarios {
            let c = &x.scenario;
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{:.4},{:.2},{:.6},{}",
                x.index,
                x.time_utc.format("%Y-%m-%dT%H:%M:%SZ"),
                x.local.format("%Y-%m-%dT%H:%M"),
                x.month,
                x.hour_local,
                x.day_type.as_str(),
                c.t_amb_c,
                c.dni_w_m2,
                c.dhi_w_m2,
                c.sun_altitude_deg,
                c.passengers,
                c.door_open_frac,
                c.zeta_sh
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::aggregate::percentile_sorted;
    use crate::study::config::DstRule;
    use std::path::Path;

    fn bundled_set() -> ScenarioSet {
        let study = StudyConfig::bundled();
        let text = include_str!("../../data/weather/pvgis_tmy_45.000N_8.000E_2005_2016.csv");
        let w = crate::weather::parse(text, Path::new("bundled.csv")).unwrap();
        let place = Place {
            lat_deg: 45.0,
            lon_deg: 8.0,
            clock: LocalClock {
                utc_offset_h: 1.0,
                dst: DstRule::Eu,
            },
            weather_file: "bundled.csv".into(),
        };
        build(&w, &place, &study, &BusModel::bundled()).unwrap()
    }

    #[test]
    fn service_hours_and_terciles() {
        let set = bundled_set();
        // 365 days x 19 service hours.
        assert_eq!(set.scenarios.len(), 365 * 19);
        assert!(set.scenarios.iter().all(|s| (5..24).contains(&s.hour_local)));
        let mut n: Vec<f64> = set.scenarios.iter().map(|s| s.scenario.passengers).collect();
        n.sort_by(f64::total_cmp);
        let (t1, t2) = (percentile_sorted(&n, 100.0 / 3.0), percentile_sorted(&n, 200.0 / 3.0));
        assert!((t1 - 9.0).abs() < 0.6 && (t2 - 19.0).abs() < 0.8, "terciles {t1} {t2}");
        // Fuller at the weekday morning peak than late in the evening.
        let mean_at = |h: u32| {
            let v: Vec<f64> = set
                .scenarios
                .iter()
                .filter(|s| s.hour_local == h && s.day_type == DayType::Weekday)
                .map(|s| s.scenario.passengers)
                .collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        assert!(mean_at(8) > 2.5 * mean_at(23));
    }

    #[test]
    fn weather_irradiance_matches_sun_at_the_timestamp() {
        // PVGIS TMY: G(h) = sin β · Gb(n) + Gd(h) should hold with the sun at
        // the row's own time better than half an hour earlier or later.
        let text = include_str!("../../data/weather/pvgis_tmy_45.000N_8.000E_2005_2016.csv");
        let mut err = [0.0f64; 3];
        let start = text.find("time(UTC)").unwrap();
        for line in text[start..].lines().skip(1).take_while(|l| !l.trim().is_empty()) {
            let f: Vec<&str> = line.split(',').collect();
            let g: f64 = f[3].parse().unwrap();
            let dni: f64 = f[4].parse().unwrap();
            let dhi: f64 = f[5].parse().unwrap();
            if dni < 50.0 {
                continue;
            }
            let t = NaiveDateTime::parse_from_str(f[0], "%Y%m%d:%H%M").unwrap().and_utc();
            for (k, shift_min) in [-30i64, 0, 30].into_iter().enumerate() {
                let ts = t + chrono::Duration::minutes(shift_min);
                let beta = solar::sun_position(&ts, 45.0, 8.0).unwrap().altitude_deg;
                let model = beta.to_radians().sin().max(0.0) * dni + dhi;
                err[k] += (model - g).abs();
            }
        }
        assert!(err[1] < err[0] && err[1] < err[2], "{err:?}");
    }
}
