//! Service days on a weather year: the study's own hourly scenarios
//! (weather, sun, shading, the hour's mean passengers and door fraction,
//! `study::scenarios`), played hour by hour through the dynamic bus with
//! the doors opening at stops instead of as a mean.
//!
//! Within an hour the doors open at a stop every `STOP_PERIOD_S` for the
//! hour's door fraction of that period (ASSUMPTION: a stop every 2 min,
//! the rhythm of a city route; the study's door fraction fixes how long
//! they stay open), and the passengers are the hour's mean. So a day's
//! dynamic run and the steady state see the same hourly means, and what
//! differs between them is what the dynamics do: the cold start, the
//! warm-up of the masses, the stops.

use super::run::{Conditions, Moment};
use crate::physics::cabin_air_config::AirOverride;
use crate::physics::model::Scenario;
use crate::study::scenarios::StudyScenario;

/// ASSUMPTION: seconds between stops.
pub const STOP_PERIOD_S: f64 = 120.0;

/// One service day: consecutive hours from pull-out.
pub struct ServiceDay<'a> {
    pub hours: &'a [StudyScenario],
}

impl Conditions for ServiceDay<'_> {
    fn at(&mut self, t_s: f64) -> Result<Moment, String> {
        let i = ((t_s / 3600.0).floor() as usize).min(self.hours.len().saturating_sub(1));
        let h = self
            .hours
            .get(i)
            .ok_or_else(|| "a service day needs at least one hour".to_string())?;
        let mut sc = h.scenario;
        let since_stop_s = t_s - (t_s / STOP_PERIOD_S).floor() * STOP_PERIOD_S;
        let open = since_stop_s < sc.door_open_frac * STOP_PERIOD_S;
        sc.door_open_frac = if open { 1.0 } else { 0.0 };
        Ok(Moment {
            outdoor: AirOverride::weather(h.rh_amb_pct, h.p_amb_pa),
            ghi_w_m2: ghi_w_m2(&sc),
            scenario: sc,
        })
    }
}

/// Constant conditions on a route: the doors open at a stop every
/// [`STOP_PERIOD_S`] for `door_open_frac` of it.
pub struct Stops {
    pub moment: Moment,
    pub door_open_frac: f64,
}

impl Conditions for Stops {
    fn at(&mut self, t_s: f64) -> Result<Moment, String> {
        let since_stop_s = t_s - (t_s / STOP_PERIOD_S).floor() * STOP_PERIOD_S;
        let mut m = self.moment;
        m.scenario.door_open_frac = if since_stop_s < self.door_open_frac * STOP_PERIOD_S {
            1.0
        } else {
            0.0
        };
        Ok(m)
    }
}

/// What a horizontal roof sensor reads (W/m²): DNI·sin(altitude) + DHI.
pub fn ghi_w_m2(sc: &Scenario) -> f64 {
    sc.dni_w_m2 * sc.sun_altitude_deg.to_radians().sin().max(0.0) + sc.dhi_w_m2
}

/// Split a year's service hours into days: runs of consecutive hours on
/// one local date.
pub fn days(hours: &[StudyScenario]) -> Vec<&[StudyScenario]> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=hours.len() {
        let split = i == hours.len()
            || hours[i].local.date() != hours[start].local.date()
            || (hours[i].local - hours[i - 1].local).num_minutes() != 60;
        if split {
            if i > start {
                out.push(&hours[start..i]);
            }
            start = i;
        }
    }
    out
}
