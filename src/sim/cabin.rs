//! The cabin of a service-day block, from the dynamic bus: the per-second
//! cabin air temperature (SPN 170) and the HVAC's electric power that the
//! frames of `service_day.rs` carry, from a closed-loop run of
//! [`crate::dynamic::run::simulate`] under the block's own per-second
//! ambient temperature, irradiance, doors and passengers.
//!
//! The policy is the daemon's own ([`crate::closed_loop::daemon_policy::Daemon`]: its
//! pipeline on the setpoint table with the built-in `config/daemon.toml`),
//! not a baseline curve: the log is then what a bus running this product
//! would send, so that a replay of it sees its own setpoints come back
//! through the cabin sensor, and the daemon's cabin feedback and the
//! calibration read a physically consistent day. The price is
//! that the log depends on the table: rebuilding `lookup/default.table`
//! with other data changes the log's cabin temperatures, and the
//! freshness test says to regenerate it. The bus, the HVAC unit and the
//! daemon's settings are the built-in copies of `config/` (the files of the
//! working folder change nothing), the table is the file
//! [`crate::sim::service_day::ServiceDayConfig::table`] names.
//!
//! Each block starts mid-service: the bus pulled out [`PRE_ROLL_S`] before
//! the block from soaked at the block's first ambient temperature, and ran
//! under the block's first conditions with the doors open for the block's
//! mean door fraction (stops every 2 min, as `dynamic::service`), the
//! daemon in the loop throughout; the block's first second continues that
//! run. The irradiance the roof sensor reads is split into direct and
//! diffuse as `simulate --ghi` splits it (the built-in `config/grid.toml`'s
//! decomposition), the shading factor is the bus file's.
//!
//! Determinism: the stops, weather and timestamps use only `+ − × ÷` (see
//! `stops.rs`); the dynamic bus and the pipeline also evaluate `exp`,
//! `powf` and trigonometric functions of the platform's math library. The
//! committed log is generated on x86-64 Linux; another platform's last
//! bits could, once in a long while, move a cabin temperature across a
//! 0.03125 K step of SPN 170 (the freshness test would say so).

use std::path::Path;

use crate::closed_loop::daemon_policy::Daemon;
use crate::dynamic::run::{Conditions, DynamicBus, Moment, RunOptions, Start, simulate};
use crate::dynamic::service::STOP_PERIOD_S;
use crate::hvac::{HvacSystem, HvacUnit};
use crate::physics::config::BusConfig;
use crate::physics::ghi::GhiDecomposition;
use crate::physics::model::{BusModel, Scenario};
use crate::solver::PmvWindow;
use crate::table::Table;

/// ASSUMPTION: the bus pulled out this long (s) before each block.
pub const PRE_ROLL_S: usize = 7200;

/// One second of the block's cabin, at its start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct CabinSecond {
    /// The cabin air temperature at the second's start (°C).
    pub(super) t_cab_c: f64,
    /// The unit's electric power over the second (W).
    pub(super) p_hvac_w: f64,
    /// The panels' electric power over the second (W).
    pub(super) p_rh_w: f64,
    /// 0 idle, 1 heating, 2 cooling (HVAC_POWER.UnitMode).
    pub(super) mode: u8,
}

/// What a block's bus sees each second.
#[derive(Debug, Clone, Copy)]
pub(super) struct BlockSecond {
    pub(super) t_amb_c: f64,
    pub(super) ghi_w_m2: f64,
    pub(super) passengers: f64,
    /// Open doors over all doors, 0…1.
    pub(super) door_open_frac: f64,
}

/// The dynamic bus and the daemon's policy, loaded once for a day.
pub(super) struct DynamicCabin {
    model: BusModel,
    hvac: HvacSystem,
    ghi: GhiDecomposition,
    daemon: crate::daemon::config::DaemonConfig,
    table: Table,
}

fn embedded(name: &str) -> std::path::PathBuf {
    crate::defaults::embedded_path(name)
}

impl DynamicCabin {
    /// The built-in bus, unit and daemon config, and the table at `table`.
    pub(super) fn load(table: &Path) -> Result<DynamicCabin, String> {
        let bus_path = embedded("bus.toml");
        let cfg = BusConfig::load(&bus_path).map_err(|e| e.to_string())?;
        let hvac = HvacSystem::todays(cfg.hvac.heating, |name| {
            HvacUnit::load(embedded(name), &cfg).map_err(|e| e.to_string())
        })?;
        let model = BusModel::new(cfg)
            .map_err(|e| e.to_string())?
            .with_heating(hvac.cop.heating);
        let grid = crate::table::grid::GridConfig::load(embedded("grid.toml")).map_err(|e| e.to_string())?;
        let daemon_path = embedded("daemon.toml");
        let text = crate::defaults::text(&daemon_path).ok_or("the built-in daemon.toml is missing")?;
        let daemon =
            crate::daemon::config::DaemonConfig::from_toml_str(text, &daemon_path).map_err(|e| e.to_string())?;
        let table = Table::load(table).map_err(|e| {
            format!(
                "{e}; the service day's cabin runs the daemon on {}: build it with `hvac-setpoint table build`",
                table.display()
            )
        })?;
        Ok(DynamicCabin {
            model,
            hvac,
            ghi: grid.grid.ghi,
            daemon,
            table,
        })
    }

    /// The block's cabin, one value per second of `seconds`.
    pub(super) fn run(&self, seconds: &[BlockSecond]) -> Result<Vec<CabinSecond>, String> {
        let Some(first) = seconds.first() else {
            return Ok(Vec::new());
        };
        let bus = DynamicBus::new(&self.model, &self.hvac, PmvWindow::DEFAULT).map_err(|e| e.to_string())?;
        let mut policy = Daemon::new(self.daemon.clone(), self.table.clone())?;
        let mean_doors = seconds.iter().map(|s| s.door_open_frac).sum::<f64>() / seconds.len() as f64;
        let mut conditions = BlockConditions {
            model: &self.model,
            ghi: &self.ghi,
            seconds,
            pre_roll: BlockSecond {
                door_open_frac: mean_doors,
                ..*first
            },
        };
        let n = seconds.len();
        let run = simulate(
            &bus,
            &mut conditions,
            &mut policy,
            Start::Soaked,
            RunOptions {
                duration_s: (PRE_ROLL_S + n) as f64,
                record_every: Some(1),
                ..RunOptions::default()
            },
        )
        .map_err(|e| e.to_string())?;
        // Sample i ends at t = (i + 1) s: the state at second k of the
        // block is sample PRE_ROLL_S + k − 1, the step from it sample
        // PRE_ROLL_S + k.
        let s = &run.samples;
        if s.len() != PRE_ROLL_S + n {
            return Err(format!(
                "the dynamic run gave {} samples for {} s (the bus file's controller step must be 1 s)",
                s.len(),
                PRE_ROLL_S + n
            ));
        }
        Ok((0..n)
            .map(|k| {
                let (state, step) = (&s[PRE_ROLL_S + k - 1], &s[PRE_ROLL_S + k]);
                CabinSecond {
                    t_cab_c: state.t_cab_c,
                    p_hvac_w: step.p_hvac_w,
                    p_rh_w: step.p_rh_w,
                    mode: crate::dynamic::candump::unit_mode_code(step.mode, step.q_hvac_w),
                }
            })
            .collect())
    }
}

/// The block's seconds as the dynamic bus's conditions, after the
/// pre-roll.
struct BlockConditions<'a> {
    model: &'a BusModel,
    ghi: &'a GhiDecomposition,
    seconds: &'a [BlockSecond],
    pre_roll: BlockSecond,
}

impl Conditions for BlockConditions<'_> {
    fn at(&mut self, t_s: f64) -> Result<Moment, String> {
        let k = t_s.round() as i64 - PRE_ROLL_S as i64;
        let s = if k < 0 {
            // Stops every STOP_PERIOD_S for the mean door fraction.
            let open = (t_s % STOP_PERIOD_S) < self.pre_roll.door_open_frac * STOP_PERIOD_S;
            BlockSecond {
                door_open_frac: if open { 1.0 } else { 0.0 },
                ..self.pre_roll
            }
        } else {
            let i = (k as usize).min(self.seconds.len() - 1);
            self.seconds[i]
        };
        let irr = self.ghi.decompose(s.ghi_w_m2, None);
        Ok(Moment {
            outdoor: Default::default(),
            scenario: Scenario {
                t_amb_c: s.t_amb_c,
                dni_w_m2: irr.dni_w_m2,
                dhi_w_m2: irr.dhi_w_m2,
                sun_altitude_deg: irr.sun_altitude_deg,
                passengers: s.passengers,
                door_open_frac: s.door_open_frac,
                zeta_sh: self.model.zeta_sh(None),
            },
            ghi_w_m2: s.ghi_w_m2,
        })
    }
}
