//! The sizing sweep (the paper's outlook: "using the proposed model for
//! component sizing … component limitations such as the maximum heating
//! capacity"): for every heat pump of `[sizing]` and every rated heating
//! capacity of the sweep, with and without the PTC backup, the annual
//! energy and the hours the bus cannot hold the comfort window, without
//! radiant panels; and the exact smallest rated capacity with no unmet
//! heating hour, from the year's hourly heat demand at the window's lower
//! limit: max over the heating hours of (Q_need − Q_backup(T∞)) / f(T∞),
//! where f is the unit's capacity fraction, and none at all if the bus
//! needs more heat than the backup gives at an ambient temperature where
//! the heat pump is cut out.

use serde::Serialize;

use super::evaluate::Stats;
use crate::hvac::{Capacity, HvacSystem, HvacUnit};

/// One point of the sweep.
#[derive(Debug, Clone)]
pub struct SizingCell {
    pub unit: String,
    pub q_rated_w: f64,
    pub with_backup: bool,
    pub system: HvacSystem,
    pub stats: Stats,
}

/// The smallest rated capacity that holds every hour.
#[derive(Debug, Clone, Serialize)]
pub struct Required {
    pub unit: String,
    pub with_backup: bool,
    /// `None`: no capacity suffices (the unit is cut out when heat is
    /// needed beyond the backup).
    pub q_rated_w: Option<f64>,
    /// The hour that sets it: ambient temperature and heat demand.
    pub at_t_amb_c: Option<f64>,
    pub at_q_need_w: Option<f64>,
    /// Heating hours where the unit is cut out and the backup (if any)
    /// falls short.
    pub cut_out_short_h: u64,
    #[serde(skip)]
    heat: Capacity,
    #[serde(skip)]
    backup: Option<Capacity>,
}

impl Required {
    pub fn new(unit: &str, heat: &Capacity, backup: Option<&Capacity>) -> Self {
        Required {
            unit: unit.to_string(),
            with_backup: backup.is_some(),
            q_rated_w: Some(0.0),
            at_t_amb_c: None,
            at_q_need_w: None,
            cut_out_short_h: 0,
            heat: heat.clone(),
            backup: backup.cloned(),
        }
    }

    /// Account for an hour that needs `q_need_w` of heating heat at
    /// `t_amb_c` to hold the window.
    pub fn add(&mut self, q_need_w: f64, t_amb_c: f64) {
        if q_need_w <= 0.0 {
            return;
        }
        let backup_w = self.backup.as_ref().map_or(0.0, |b| b.max_w(t_amb_c));
        let from_hp = q_need_w - backup_w;
        if from_hp <= 0.0 {
            return;
        }
        let f = if self.heat.runs_at(t_amb_c) {
            self.heat.fraction(t_amb_c)
        } else {
            0.0
        };
        if f <= 0.0 {
            self.cut_out_short_h += 1;
            self.q_rated_w = None;
            return;
        }
        let q = from_hp / f;
        if let Some(best) = self.q_rated_w
            && q > best
        {
            self.q_rated_w = Some(q);
            self.at_t_amb_c = Some(t_amb_c);
            self.at_q_need_w = Some(q_need_w);
        }
    }
}

/// The sweep's systems: every unit × capacity × backup choice.
pub fn cells(units: &[HvacUnit], backup: &HvacUnit, q_rated_w: &[f64]) -> Result<Vec<SizingCell>, String> {
    let mut out = Vec::new();
    for u in units {
        for &q in q_rated_w {
            for with_backup in [false, true] {
                let mut heater = u.clone();
                if let Some((_, cap)) = heater.heating.as_mut() {
                    *cap = cap.with_rated_w(q);
                }
                let system = HvacSystem::from_units(&heater, with_backup.then_some(backup), u)?;
                out.push(SizingCell {
                    unit: u.name().to_string(),
                    q_rated_w: q,
                    with_backup,
                    system,
                    stats: Stats::default(),
                });
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn required_capacity_is_the_worst_hour_over_the_fraction() {
        let heat = Capacity {
            q_rated_w: Some(1.0),
            fraction_by_t_amb_c: vec![[-20.0, 0.5], [0.0, 1.0]],
            t_amb_min_c: Some(-20.0),
            t_amb_max_c: None,
        };
        let backup = Capacity {
            q_rated_w: Some(5_000.0),
            ..Capacity::UNLIMITED
        };
        let mut r = Required::new("hp", &heat, None);
        r.add(10_000.0, 0.0);
        r.add(12_000.0, -10.0); // fraction 0.75: 16 kW rated
        r.add(-3_000.0, 30.0);
        assert_eq!(r.q_rated_w, Some(16_000.0));
        assert_eq!(r.at_t_amb_c, Some(-10.0));
        r.add(100.0, -25.0); // cut out: nothing suffices
        assert_eq!((r.q_rated_w, r.cut_out_short_h), (None, 1));
        let mut b = Required::new("hp", &heat, Some(&backup));
        b.add(12_000.0, -10.0); // (12 − 5) / 0.75 = 9.33 kW
        b.add(4_000.0, -25.0); // the backup covers it
        assert!((b.q_rated_w.unwrap() - 7_000.0 / 0.75).abs() < 1e-9);
        assert_eq!(b.cut_out_short_h, 0);
    }
}
