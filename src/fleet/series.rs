//! The last hour of each bus for the depot page's plots: per vehicle the
//! setpoints, the measured cabin temperature and the power of its
//! messages, oldest dropped once they are an hour older than the newest,
//! and at most [`MAX_POINTS`] per bus. Pure.

use std::collections::{BTreeMap, VecDeque};

use serde::Serialize;

use super::row::Row;

/// How far back the plots go (s).
pub const SPAN_S: f64 = 3600.0;
/// Points per bus at most (1 Hz for an hour, and on-change bursts).
pub const MAX_POINTS: usize = 7200;

/// One message's numbers: `[time_unix_s, heating_c, cooling_c,
/// cabin_measured_c, p_tot_w]` (null where unknown), compact for the page.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Point(pub f64, pub f64, pub f64, pub Option<f64>, pub Option<f64>);

/// Every bus's last hour.
#[derive(Debug, Default, Serialize)]
#[serde(transparent)]
pub struct Series {
    buses: BTreeMap<String, VecDeque<Point>>,
}

impl Series {
    /// The row's latest message, if it has one newer than the last point.
    pub fn push(&mut self, row: &Row) {
        let (Some(t), Some(heat), Some(cool)) = (row.time_unix_s, row.heating_setpoint_c, row.cooling_setpoint_c)
        else {
            return;
        };
        let q = self.buses.entry(row.vehicle.clone()).or_default();
        if q.back().is_some_and(|p| p.0 >= t) {
            return;
        }
        q.push_back(Point(t, heat, cool, row.t_cab_measured_c, row.p_tot_w));
        while q.front().is_some_and(|p| p.0 < t - SPAN_S) || q.len() > MAX_POINTS {
            q.pop_front();
        }
    }

    pub fn of(&self, vehicle: &str) -> Option<&VecDeque<Point>> {
        self.buses.get(vehicle)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fleet::row::Fleet;
    use crate::wire::Template;

    #[test]
    fn an_hour_per_bus_in_time_order() {
        let mut f = Fleet::default();
        let mut s = Series::default();
        for (i, t) in [0.0, 10.0, 10.0, 3605.0, 3609.0].into_iter().enumerate() {
            let m = format!(
                r#"{{"schema":"hvac-setpoint/setpoint/1","seq":{i},"time_unix_s":{t},"status":"ok",
                "heating_setpoint_c":20.0,"cooling_setpoint_c":26.0,"mode":null,"t_cab_measured_c":21.5,"p_tot_w":null,"p_baseline_w":null}}"#
            );
            s.push(f.on_setpoint(&Template::SETPOINT.key("b"), m.as_bytes(), None).unwrap());
        }
        let times: Vec<f64> = s.of("b").unwrap().iter().map(|p| p.0).collect();
        assert_eq!(
            times,
            vec![10.0, 3605.0, 3609.0],
            "the repeat dropped, the first beyond the hour"
        );
        assert_eq!(
            serde_json::to_string(&s).unwrap(),
            r#"{"b":[[10.0,20.0,26.0,21.5,null],[3605.0,20.0,26.0,21.5,null],[3609.0,20.0,26.0,21.5,null]]}"#
        );
    }
}
