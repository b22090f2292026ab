//! The planner's side of depot preconditioning in the daemon: what
//! `[depot]` names, loaded with the rest of the configuration (the depot
//! file, the bus file of the dynamic model, its HVAC units), and one plan
//! made the way `hvac-setpoint precondition` makes it — the service
//! setpoints from the daemon's table and window for the depot file's
//! service conditions, the irradiance split as the table's grid splits
//! it, `crate::dynamic::precondition::plan`. Plain computation, about
//! 0.1–0.6 s of CPU: the daemon runs [`DepotAssets::plan`] on a blocking
//! thread.

use crate::daemon::config::DepotDaemonConfig;
use crate::daemon::depot::{DepotPlan, PlanRequest};
use crate::dynamic::precondition::{DepotConfig, Request, plan};
use crate::dynamic::run::DynamicBus;
use crate::hvac::HvacSystem;
use crate::physics::config::BusConfig;
use crate::physics::model::BusModel;
use crate::solver::PmvWindow;
use crate::table::{Table, TableInputs};

/// What a plan needs besides its inputs.
pub struct DepotAssets {
    pub depot: DepotConfig,
    pub model: BusModel,
    pub hvac: HvacSystem,
}

impl DepotAssets {
    /// Load `depot.depot_file` and `depot.bus_file` (with the HVAC units
    /// its `[hvac]` names, looked up as `hvac-setpoint simulate` does); an
    /// error names the key and the file.
    pub fn load(cfg: &DepotDaemonConfig) -> Result<DepotAssets, String> {
        let depot = DepotConfig::load(&cfg.depot_file).map_err(|e| format!("depot.depot_file: {e}"))?;
        let bus_err = |e: &dyn std::fmt::Display| format!("depot.bus_file {}: {e}", cfg.bus_file.display());
        let bus = BusConfig::load(&cfg.bus_file).map_err(|e| bus_err(&e))?;
        let hvac = HvacSystem::todays(bus.hvac.heating, |name| {
            let f = crate::defaults::find(name, None, "--hvac");
            crate::hvac::HvacUnit::load(&f.path, &bus).map_err(|e| e.to_string())
        })
        .map_err(|e| bus_err(&e))?;
        let model = BusModel::new(bus)
            .map_err(|e| bus_err(&e))?
            .with_heating(hvac.cop.heating);
        let assets = DepotAssets { depot, model, hvac };
        DynamicBus::new(&assets.model, &assets.hvac, PmvWindow::DEFAULT)
            .map_err(|e| bus_err(&format!("{e} (the planner needs the bus file's [dynamic] section)")))?;
        Ok(assets)
    }

    /// A plan for `req` at ambient `t_amb_c` and irradiance `ghi_w_m2`,
    /// made at `unix_s`, the departure comfort window the served one.
    pub fn plan(
        &self,
        table: &Table,
        window: usize,
        req: PlanRequest,
        t_amb_c: f64,
        ghi_w_m2: f64,
        unix_s: f64,
    ) -> Result<DepotPlan, String> {
        let win = table
            .header
            .windows
            .get(window)
            .ok_or_else(|| format!("the table has no window #{window}"))?;
        let pmv = PmvWindow {
            min: win.pmv_min,
            max: win.pmv_max,
        };
        let bus = DynamicBus::new(&self.model, &self.hvac, pmv).map_err(|e| e.to_string())?;
        let s = &self.depot.service;
        let sp = table.query(
            &TableInputs::new(t_amb_c, ghi_w_m2, s.passengers, s.door_open_frac),
            window,
        );
        let irr = table.header.ghi.decompose(ghi_w_m2, None);
        let request = Request {
            t_amb_c,
            dni_w_m2: irr.dni_w_m2,
            dhi_w_m2: irr.dhi_w_m2,
            sun_altitude_deg: irr.sun_altitude_deg,
            ghi_w_m2,
            zeta_sh: self.model.zeta_sh(None),
            departure_in_min: req.departure_in_min,
            grid_kw: self.depot.grid.limit_kw,
            service_heat_c: sp.heating_setpoint_c,
            service_cool_c: sp.cooling_setpoint_c,
        };
        let p = plan(&bus, &self.depot, &request).map_err(|e| e.to_string())?;
        let b = &p.best;
        let setpoint_c = b
            .setpoint_c
            .ok_or_else(|| "the planner gave no setpoint to hold".to_owned())?;
        Ok(DepotPlan {
            departure_unix_s: req.departure_unix_s,
            planned_unix_s: unix_s,
            start_before_departure_min: b.start_before_departure_min,
            setpoint_c,
            heating: p.heating,
            grid_kwh: b.grid_kwh,
            battery_kwh_saved: b.battery_kwh_saved,
            pmv_at_departure: b.pmv_at_departure,
            in_window: b.in_window,
            t_amb_c,
            ghi_w_m2,
            service_heat_c: sp.heating_setpoint_c,
            service_cool_c: sp.cooling_setpoint_c,
        })
    }
}
