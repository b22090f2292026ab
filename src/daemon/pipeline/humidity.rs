//! The setpoints' correction for the cabin's measured humidity.
//!
//! The table's setpoints hold the PMV at the window's limits for the
//! humidity the table's model gives the cabin (`rh_table_pct`, or the
//! water balance's `cabin_air.rh_cab_pct`). Where the cabin's humidity
//! sensor (`[feedback.cabin_humidity]`) reads another, the same comfort
//! needs another air temperature: the daemon moves both setpoints by the
//! shift the table's own model gives at the inputs (`table::humidity`),
//! held within ± `max_shift_k` (a shift that reaches it is a status
//! reason: a cabin that humid or that dry is a sensor or a unit to look
//! at) and worked out again at most every `period_s` (the humidity and
//! the inputs move over minutes; a correction, four root searches, costs about 8 µs). A stale
//! or absent reading, or a model that cannot answer, leaves the table's
//! setpoints as they are. Pure, on an injected clock.

use std::sync::Arc;

use crate::daemon::config::HumidityCorrectionConfig;
use crate::table::humidity::HumidityModel;
use crate::table::{Table, TableInputs};
use crate::wire::setpoint::HumidityShiftUsed;

/// The correction's state.
#[derive(Debug, Clone, Default)]
pub struct HumidityShift {
    /// The table's model; `None` while the correction is off, or where the
    /// table's bus file cannot be modelled (then the reason is kept).
    model: Option<Arc<HumidityModel>>,
    /// Why there is no model although the correction is on.
    pub unavailable: Option<String>,
    last: Option<Computed>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Computed {
    at_s: f64,
    window: usize,
    rh_on: bool,
    used: HumidityShiftUsed,
}

impl HumidityShift {
    /// The correction for `table` (none when `cfg` turns it off).
    pub fn for_table(table: &Table, cfg: &HumidityCorrectionConfig) -> Self {
        if !cfg.enabled {
            return HumidityShift::default();
        }
        match HumidityModel::of_table(table) {
            Ok(m) => HumidityShift {
                model: Some(Arc::new(m)),
                ..Default::default()
            },
            Err(e) => HumidityShift {
                unavailable: Some(format!("no humidity correction: the table's bus file: {e}")),
                ..Default::default()
            },
        }
    }

    /// The shift at `now_s` for the cabin at `rh_measured_pct` (None:
    /// no fresh reading) against the table's `rh_table_pct`, at `inputs`
    /// in `window` with the panels `rh_on`; and a reason when it was held
    /// at the limit.
    #[allow(clippy::too_many_arguments)]
    pub fn at(
        &mut self,
        now_s: f64,
        cfg: &HumidityCorrectionConfig,
        rh_measured_pct: Option<f64>,
        rh_table_pct: Option<f64>,
        inputs: &TableInputs,
        window: usize,
        rh_on: bool,
    ) -> (Option<HumidityShiftUsed>, Option<String>) {
        let (Some(model), Some(rh_m), Some(rh_t)) = (&self.model, rh_measured_pct, rh_table_pct) else {
            self.last = None;
            return (None, None);
        };
        if !(rh_m.is_finite() && rh_t.is_finite()) {
            self.last = None;
            return (None, None);
        }
        let due = match self.last {
            Some(c) => c.window != window || c.rh_on != rh_on || !(now_s - c.at_s < cfg.period_s && now_s >= c.at_s),
            None => true,
        };
        if due {
            self.last = model
                .shifts_k(inputs, window, rh_on, rh_t, rh_m)
                .ok()
                .filter(|s| s.iter().all(|v| v.is_finite()))
                .map(|[heat_k, cool_k]| Computed {
                    at_s: now_s,
                    window,
                    rh_on,
                    used: HumidityShiftUsed {
                        heating_k: heat_k,
                        cooling_k: cool_k,
                        rh_measured_pct: rh_m,
                        rh_table_pct: rh_t,
                        limited: false,
                    },
                });
        }
        let Some(c) = self.last else { return (None, None) };
        let max = cfg.max_shift_k;
        let mut used = c.used;
        used.limited = used.heating_k.abs() > max || used.cooling_k.abs() > max;
        used.heating_k = used.heating_k.clamp(-max, max);
        used.cooling_k = used.cooling_k.clamp(-max, max);
        let reason = used.limited.then(|| {
            format!(
                "cabin humidity {:.0} % against the table's {:.0} %: the setpoints' shift held at {max} K \
                 (check the humidity sensor and the unit's dehumidification)",
                used.rh_measured_pct, used.rh_table_pct
            )
        });
        (Some(used), reason)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        Table::load(concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table")).unwrap()
    }

    #[test]
    fn it_follows_the_sensor_at_its_period_and_holds_at_the_limit() {
        let t = table();
        let cfg = HumidityCorrectionConfig::default();
        let mut h = HumidityShift::for_table(&t, &cfg);
        let q = TableInputs::new(-5.0, 0.0, 40.0, 0.1);
        let m = HumidityModel::of_table(&t).unwrap();
        // No reading: nothing.
        assert_eq!(h.at(0.0, &cfg, None, Some(40.0), &q, 0, false), (None, None));
        // 60 %: the model's shifts, as they are.
        let want = m.shifts_k(&q, 0, false, 40.0, 60.0).unwrap();
        let (u, r) = h.at(1.0, &cfg, Some(60.0), Some(40.0), &q, 0, false);
        let u = u.unwrap();
        assert_eq!([u.heating_k, u.cooling_k], want);
        assert!(!u.limited && r.is_none() && want[0] < 0.0);
        // Within the period the same shift, whatever the sensor says …
        let (u2, _) = h.at(5.0, &cfg, Some(20.0), Some(40.0), &q, 0, false);
        assert_eq!(u2.unwrap().heating_k, want[0]);
        // … after it, the new reading's.
        let (u3, _) = h.at(11.5, &cfg, Some(20.0), Some(40.0), &q, 0, false);
        assert!(u3.unwrap().heating_k > 0.0);
        // A tight limit holds it and says so.
        let tight = HumidityCorrectionConfig {
            max_shift_k: 0.1,
            ..cfg
        };
        let (u4, r4) = h.at(30.0, &tight, Some(95.0), Some(40.0), &q, 0, false);
        let u4 = u4.unwrap();
        assert!(u4.limited && u4.heating_k == -0.1, "{u4:?}");
        assert!(r4.unwrap().contains("held at 0.1 K"));
        // Off: nothing, whatever is measured.
        let off = HumidityCorrectionConfig { enabled: false, ..cfg };
        let mut h_off = HumidityShift::for_table(&t, &off);
        assert_eq!(h_off.at(0.0, &off, Some(80.0), Some(40.0), &q, 0, false), (None, None));
    }
}
