//! Where a run's setpoints come from, for the policies that need nothing
//! of the daemon: a fixed cabin temperature, or a setpoint curve of the
//! ambient temperature (a baseline of `config/baselines.toml`, or the
//! curve `hvac-setpoint curve` derives). The daemon itself as a policy is
//! [`crate::closed_loop::daemon_policy::Daemon`], above the daemon.

use super::run::{Policy, Setpoints, Signals};
use crate::baseline::{RadiantUse, SetpointCurve};

/// When a curve or fixed policy runs the panels (on a bus with them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Panels {
    Never,
    Always,
    /// While the cabin is below the dead band's middle (the unit heats),
    /// as `RadiantUse::WhenHeating` of the baselines.
    WhenHeating,
}

impl From<RadiantUse> for Panels {
    fn from(r: RadiantUse) -> Self {
        match r {
            RadiantUse::Off => Panels::Never,
            RadiantUse::WhenHeating => Panels::WhenHeating,
        }
    }
}

impl Panels {
    fn on(self, t_cab_c: f64, heat_c: f64, cool_c: f64) -> bool {
        match self {
            Panels::Never => false,
            Panels::Always => true,
            Panels::WhenHeating => t_cab_c < 0.5 * (heat_c + cool_c),
        }
    }
}

/// A fixed cabin temperature (heating and cooling setpoint alike).
pub struct Fixed {
    pub t_cab_c: f64,
    pub panels: Panels,
}

impl Policy for Fixed {
    fn setpoints(&mut self, s: &Signals) -> Setpoints {
        Setpoints {
            heat_c: self.t_cab_c,
            cool_c: self.t_cab_c,
            panels: self.panels.on(s.t_cab_c, self.t_cab_c, self.t_cab_c),
        }
    }
}

/// A heating/cooling curve of the ambient temperature, as the bus's
/// controller runs it today.
pub struct Curve {
    pub curve: SetpointCurve,
    pub panels: Panels,
}

impl Policy for Curve {
    fn setpoints(&mut self, s: &Signals) -> Setpoints {
        let (heat_c, cool_c) = self.curve.setpoints_c(s.t_amb_c);
        Setpoints {
            heat_c,
            cool_c,
            panels: self.panels.on(s.t_cab_c, heat_c, cool_c),
        }
    }
}
