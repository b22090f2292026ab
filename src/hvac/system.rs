//! An HVAC system as a bus carries it: a main heater (a heat pump or a PTC
//! heater) with its capacity, an optional PTC backup heater, and a cooling
//! unit with its capacity; and the electric power it draws for a state's
//! HVAC heat.
//!
//! Heating heat Q_hvac > 0 is delivered by the main heater up to its
//! capacity at the hour's ambient temperature, at its COP at the state's
//! lift T_cab − T∞; the backup heater covers the rest at COP 1 up to its
//! own capacity. Cooling heat −Q_hvac is delivered by the cooling unit up
//! to its capacity. What exceeds the capacities is a shortfall: the
//! caller then solves the state the bus reaches at full capacity (the
//! cabin colder or warmer than the comfort window wants) and reports the
//! hour as unmet. With every capacity unlimited the power is exactly that
//! of [`CopModel::electric_power_w`], the paper's eq. (15).

use super::capacity::Capacity;
use super::unit::{HeatingCop, HvacUnit};
use crate::physics::config::{BusConfig, Heating};
use crate::physics::cop::CopModel;

/// Relative slack on a capacity (a state solved at full capacity lands on
/// it only to the root solver's tolerance).
const CAPACITY_SLACK: f64 = 1e-9;
/// Absolute slack on a capacity (W).
const CAPACITY_SLACK_W: f64 = 1e-6;

/// The hardware of one concept.
#[derive(Debug, Clone, PartialEq)]
pub struct HvacSystem {
    /// Heating and cooling COP curves.
    pub cop: CopModel,
    pub heat: Capacity,
    /// A PTC backup heater (COP 1), if any.
    pub backup: Option<Capacity>,
    pub cool: Capacity,
}

/// What the system draws for a state it can hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Priced {
    /// Electric power of the HVAC (main heater or AC, and backup) (W).
    pub p_hvac_w: f64,
    /// Heat from the main heater (W, > 0) or removed by the AC (W, < 0).
    pub q_main_w: f64,
    /// Heat from the backup heater (W).
    pub q_backup_w: f64,
}

/// The outcome of pricing a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Delivery {
    /// Within capacity.
    Held(Priced),
    /// Beyond capacity; `q_max_w` is the most the system can deliver
    /// (signed like Q_hvac).
    Short { q_max_w: f64 },
}

fn within(q_w: f64, max_w: f64) -> bool {
    q_w <= max_w * (1.0 + CAPACITY_SLACK) + CAPACITY_SLACK_W
}

impl HvacSystem {
    /// Today's bus: the bus file's heating concept and curves, with the
    /// bus file's optional limits (`hvac.q_heat_max_w`, `q_cool_max_w`).
    pub fn from_bus(bus: &BusConfig, heating: Heating) -> Self {
        let limit = |q: Option<f64>| Capacity {
            q_rated_w: q,
            ..Capacity::UNLIMITED
        };
        HvacSystem {
            cop: CopModel {
                heating,
                heat_pump: bus.hvac.heat_pump.clone(),
                air_conditioner: bus.hvac.air_conditioner.clone(),
            },
            heat: limit(bus.hvac.q_heat_max_w),
            backup: None,
            cool: limit(bus.hvac.q_cool_max_w),
        }
    }

    /// A system from unit files: `heater`'s heating mode, `cooler`'s
    /// cooling mode, `backup`'s heating mode as a PTC backup (its COP must
    /// be resistive). The error says which unit lacks what.
    pub fn from_units(heater: &HvacUnit, backup: Option<&HvacUnit>, cooler: &HvacUnit) -> Result<Self, String> {
        let (heat_cop, heat) = heater
            .heating
            .clone()
            .ok_or_else(|| format!("{}: has no [heating]", heater.path.display()))?;
        let (cool_cop, cool) = cooler
            .cooling
            .clone()
            .ok_or_else(|| format!("{}: has no [cooling]", cooler.path.display()))?;
        let backup = match backup {
            None => None,
            Some(b) => match &b.heating {
                Some((HeatingCop::Resistive, c)) => Some(c.clone()),
                _ => {
                    return Err(format!(
                        "{}: a backup heater must be a resistive [heating] (form = \"resistive\")",
                        b.path.display()
                    ));
                }
            },
        };
        let (heating, heat_pump) = match heat_cop {
            HeatingCop::Resistive => (Heating::Ptc, cool_cop_placeholder(&cool_cop)),
            HeatingCop::HeatPump(c) => (Heating::Hp, c),
        };
        Ok(HvacSystem {
            cop: CopModel {
                heating,
                heat_pump,
                air_conditioner: cool_cop,
            },
            heat,
            backup,
            cool,
        })
    }

    /// The most heating heat (W) at `t_amb_c`: main heater and backup.
    pub fn max_heat_w(&self, t_amb_c: f64) -> f64 {
        self.heat.max_w(t_amb_c) + self.backup.as_ref().map_or(0.0, |b| b.max_w(t_amb_c))
    }

    /// The most cooling heat (W, positive) at `t_amb_c`.
    pub fn max_cool_w(&self, t_amb_c: f64) -> f64 {
        self.cool.max_w(t_amb_c)
    }

    /// The power for HVAC heat `q_hvac_w` (positive heats) at lift
    /// `dt_k` = T_cab − T∞ and ambient `t_amb_c`, or the shortfall.
    ///
    /// The bundled bus's heat pump limited to 10 kW with a 5 kW PTC backup:
    /// 12 kW of heat is 10 kW at the heat pump's COP and 2 kW at COP 1;
    /// 16 kW cannot be delivered.
    ///
    /// ```
    /// use hvac_setpoint::hvac::{Capacity, Delivery, HvacSystem};
    /// use hvac_setpoint::physics::config::{BusConfig, Heating};
    ///
    /// let rated = |w: f64| Capacity { q_rated_w: Some(w), ..Capacity::UNLIMITED };
    /// let system = HvacSystem {
    ///     heat: rated(10_000.0),
    ///     backup: Some(rated(5_000.0)),
    ///     ..HvacSystem::from_bus(&BusConfig::bundled(), Heating::Hp)
    /// };
    /// let cop = system.cop.heating_cop(25.0);
    /// let Delivery::Held(p) = system.price(12_000.0, 25.0, -5.0) else { panic!() };
    /// assert_eq!((p.q_main_w, p.q_backup_w), (10_000.0, 2_000.0));
    /// assert!((p.p_hvac_w - (10_000.0 / cop + 2_000.0)).abs() < 1e-9);
    /// assert_eq!(system.price(16_000.0, 25.0, -5.0), Delivery::Short { q_max_w: 15_000.0 });
    /// ```
    pub fn price(&self, q_hvac_w: f64, dt_k: f64, t_amb_c: f64) -> Delivery {
        if q_hvac_w >= 0.0 {
            let main_max = self.heat.max_w(t_amb_c);
            let main = q_hvac_w.min(main_max);
            let rest = q_hvac_w - main;
            let backup_max = self.backup.as_ref().map_or(0.0, |b| b.max_w(t_amb_c));
            if rest > 0.0 && !within(rest, backup_max) {
                return Delivery::Short {
                    q_max_w: main_max + backup_max,
                };
            }
            let p_main = if main > 0.0 {
                main / self.cop.heating_cop(dt_k)
            } else {
                main
            };
            Delivery::Held(Priced {
                p_hvac_w: if rest > 0.0 { p_main + rest } else { p_main },
                q_main_w: main,
                q_backup_w: rest.max(0.0),
            })
        } else {
            let need = -q_hvac_w;
            let max = self.cool.max_w(t_amb_c);
            if !within(need, max) {
                return Delivery::Short { q_max_w: -max };
            }
            Delivery::Held(Priced {
                p_hvac_w: need / self.cop.cooling_cop(dt_k),
                q_main_w: q_hvac_w,
                q_backup_w: 0.0,
            })
        }
    }
}

impl HvacSystem {
    /// The power for HVAC heat `q_hvac_w` delivered by a system running at
    /// its capacity (a state solved at full capacity): like
    /// [`Self::price`] with the heat capped at the most the system can
    /// deliver, never a shortfall.
    pub fn price_at_capacity(&self, q_hvac_w: f64, dt_k: f64, t_amb_c: f64) -> Priced {
        if q_hvac_w >= 0.0 {
            let main = q_hvac_w.min(self.heat.max_w(t_amb_c));
            let backup_max = self.backup.as_ref().map_or(0.0, |b| b.max_w(t_amb_c));
            let rest = (q_hvac_w - main).clamp(0.0, backup_max);
            let p_main = if main > 0.0 {
                main / self.cop.heating_cop(dt_k)
            } else {
                0.0
            };
            Priced {
                p_hvac_w: p_main + rest,
                q_main_w: main,
                q_backup_w: rest,
            }
        } else {
            let need = (-q_hvac_w).min(self.max_cool_w(t_amb_c));
            Priced {
                p_hvac_w: need / self.cop.cooling_cop(dt_k),
                q_main_w: -need,
                q_backup_w: 0.0,
            }
        }
    }
}

/// A PTC heater has no heat-pump curve; the COP model still needs one
/// (it is never used with [`Heating::Ptc`]): the cooling curve's numbers.
fn cool_cop_placeholder(c: &crate::physics::config::AirConditionerCurve) -> crate::physics::config::HeatPumpCurve {
    crate::physics::config::HeatPumpCurve {
        eta: c.eta,
        t_cond_ref_k: c.t_evap_ref_k,
        approach_k: c.approach_k,
        cop_min: c.cop_min,
        cop_max: c.cop_max,
    }
}

impl HvacSystem {
    /// The unit the dynamic bus and the depot planner run: today's heat
    /// pump and AC (`hvac/today.toml`), or with `Heating::Ptc` the PTC
    /// heater (`hvac/ptc.toml`) with today's AC; no backup. `load` reads a
    /// unit file by its name below `config/` (from the working folder or
    /// built in, as the caller decides).
    pub fn todays(heating: Heating, load: impl Fn(&str) -> Result<HvacUnit, String>) -> Result<HvacSystem, String> {
        let today = load("hvac/today.toml")?;
        let heater = if heating == Heating::Ptc {
            load("hvac/ptc.toml")?
        } else {
            today.clone()
        };
        HvacSystem::from_units(&heater, None, &today)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limited(heat_w: f64, backup_w: Option<f64>, cool_w: f64) -> HvacSystem {
        let mut s = HvacSystem::from_bus(&BusConfig::bundled(), Heating::Hp);
        s.heat = Capacity {
            q_rated_w: Some(heat_w),
            ..Capacity::UNLIMITED
        };
        s.backup = backup_w.map(|q| Capacity {
            q_rated_w: Some(q),
            ..Capacity::UNLIMITED
        });
        s.cool = Capacity {
            q_rated_w: Some(cool_w),
            ..Capacity::UNLIMITED
        };
        s
    }

    #[test]
    fn unlimited_is_exactly_eq15() {
        let bus = BusConfig::bundled();
        for heating in [Heating::Hp, Heating::Ptc] {
            let s = HvacSystem::from_bus(&bus, heating);
            for (q, dt) in [
                (5000.0, 20.0),
                (0.0, 3.0),
                (-4000.0, -8.0),
                (1e-4, 0.5),
                (31234.5, 41.0),
            ] {
                let Delivery::Held(p) = s.price(q, dt, 0.0) else {
                    panic!("unlimited")
                };
                assert_eq!(
                    p.p_hvac_w.to_bits(),
                    s.cop.electric_power_w(q, dt).to_bits(),
                    "{q} {dt}"
                );
            }
        }
    }

    #[test]
    fn backup_covers_the_rest_at_cop_1_and_shortfalls_are_named() {
        let s = limited(10_000.0, Some(5_000.0), 8_000.0);
        let cop = s.cop.heating_cop(20.0);
        let Delivery::Held(p) = s.price(12_000.0, 20.0, 0.0) else {
            panic!("held")
        };
        assert!((p.p_hvac_w - (10_000.0 / cop + 2_000.0)).abs() < 1e-9);
        assert_eq!((p.q_main_w, p.q_backup_w), (10_000.0, 2_000.0));
        // Never cheaper than the unlimited unit.
        assert!(p.p_hvac_w >= s.cop.electric_power_w(12_000.0, 20.0));
        assert_eq!(s.price(16_000.0, 20.0, 0.0), Delivery::Short { q_max_w: 15_000.0 });
        assert_eq!(s.price(-9_000.0, -5.0, 30.0), Delivery::Short { q_max_w: -8_000.0 });
        assert!(matches!(s.price(-8_000.0, -5.0, 30.0), Delivery::Held(_)));
        let no_backup = limited(10_000.0, None, 8_000.0);
        assert_eq!(
            no_backup.price(10_001.0, 20.0, 0.0),
            Delivery::Short { q_max_w: 10_000.0 }
        );
    }
}
