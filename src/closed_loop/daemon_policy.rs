//! The daemon as a policy of the dynamic bus: its own [`Pipeline`] on the
//! table, fed the simulated bus's signals as the bus would send them and
//! polled as the daemon polls it, so that what a run measures is what the
//! daemon would do.

use std::sync::Arc;

use crate::daemon::config::DaemonConfig;
use crate::daemon::counters::Counters;
use crate::daemon::pipeline::{InputId, PassengerCount, Pipeline, Reading};
use crate::dynamic::run::{Policy, Setpoints, Signals};
use crate::table::Table;

/// The daemon's pipeline, fed every sample the readings the bus's
/// signals give (ambient, irradiance, the absolute passenger count, the
/// door state, the cabin temperature) and polled as the daemon polls it.
pub struct Daemon {
    pipeline: Pipeline,
    cfg: Arc<DaemonConfig>,
    last: Setpoints,
    /// Irradiance comes from CAN as a percentage of the sensor's maximum.
    irradiance_from_can: bool,
}

/// The sensor maximum fed with CAN irradiance (mW/cm², i.e. 1,000 W/m²).
const SENSOR_MAX_MW_PER_CM2: f64 = 100.0;

impl Daemon {
    pub fn new(cfg: DaemonConfig, table: Table) -> Result<Self, String> {
        let cfg = Arc::new(cfg);
        let pipeline = Pipeline::new(cfg.clone(), Arc::new(table), Arc::new(Counters::default()), 0.0)
            .map_err(|e| e.to_string())?;
        let irradiance_from_can = cfg.inputs.irradiance.source == crate::daemon::config::Source::Can;
        Ok(Daemon {
            pipeline,
            last: Setpoints {
                heat_c: cfg.fallback.unknown_ambient[0],
                cool_c: cfg.fallback.unknown_ambient[1],
                panels: false,
            },
            irradiance_from_can,
            cfg,
        })
    }
}

impl Policy for Daemon {
    fn setpoints(&mut self, s: &Signals) -> Setpoints {
        let t = s.t_s;
        let p = &mut self.pipeline;
        p.on_reading(t, InputId::Ambient, Reading::Value(s.t_amb_c));
        if self.irradiance_from_can {
            p.on_reading(t, InputId::IrradianceMax, Reading::Value(SENSOR_MAX_MW_PER_CM2));
            let pct = 100.0 * s.ghi_w_m2 / (10.0 * SENSOR_MAX_MW_PER_CM2);
            p.on_reading(t, InputId::Irradiance, Reading::Value(pct.min(100.0)));
        } else {
            p.on_reading(t, InputId::Irradiance, Reading::Value(s.ghi_w_m2));
        }
        p.on_reading(
            t,
            InputId::Passengers(PassengerCount::OnBoard),
            Reading::Value(s.passengers.round()),
        );
        let doors = &self.cfg.inputs.doors;
        if let Some(open) = doors.open_values.as_ref().and_then(|v| v.first()) {
            // A door state report: open (the configured value) or another
            // value for closed. Whole-sample fractions are rounded.
            let v = if s.door_open_frac >= 0.5 { *open } else { open + 1.0 };
            p.on_reading(t, InputId::Doors, Reading::Value(v));
        }
        p.on_reading(t, InputId::CabTemperature, Reading::Value(s.t_cab_c));
        if let Some(msg) = p.poll(t, t) {
            self.last = Setpoints {
                heat_c: msg.heating_setpoint_c,
                cool_c: msg.cooling_setpoint_c,
                panels: msg.rh_on.unwrap_or(false),
            };
        }
        self.last
    }
}
