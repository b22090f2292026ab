//! A closed-loop run of the dynamic bus: conditions in time (weather,
//! passengers, doors), a policy that turns the bus's signals into
//! setpoints, the unit's controller and the panels' thermostat, the five
//! reservoirs stepped by ROS2, and what a run reports: its time series
//! and a summary (energy, comfort, time to comfort, the energy balance).

use serde::Serialize;
use thiserror::Error;

use super::controller::{PanelController, UnitController, UnitMode};
use super::integrate::Ros2;
use super::reservoirs::{CAB, Capacities, Drive, INT, RH, SI, SO, Temps5};
use crate::comfort::pmv::ppd_from_pmv;
use crate::hvac::{Delivery, HvacSystem};
use crate::physics::dynamics::Dynamics;
use crate::physics::heat::{BalanceTerms, HeatFlows};
use crate::physics::model::{BusModel, KELVIN_OFFSET, Scenario};
use crate::solver::{Branch, PmvWindow};

#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    #[error(
        "the bus file has no [dynamic] section (heat capacities and the unit's controller); copy it from the bundled config/bus.toml (`hvac-setpoint defaults`) and adapt it"
    )]
    NoDynamics,
    #[error(
        "the dynamic bus does not yet carry the cabin's water balance: set [cabin_air] humidity = \"fixed\" in the bus file for simulate and study --dynamic (the fresh air's sensible load is simulated either way)"
    )]
    HumidityBalance,
    #[error(
        "the dynamic bus does not yet choose the fresh air on demand: set [cabin_air] fresh_air = \"fixed\" (or \"none\") in the bus file for simulate and study --dynamic"
    )]
    DemandFreshAir,
    #[error("at t = {t_s} s: {message}")]
    Conditions { t_s: f64, message: String },
    #[error("at t = {t_s} s the integration failed (a singular step matrix); check the capacities and conductances")]
    Singular { t_s: f64 },
    #[error("at t = {t_s} s a reservoir temperature is not finite: the run diverged")]
    Diverged { t_s: f64 },
    #[error("{0}")]
    Input(String),
}

/// The conditions at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moment {
    /// Weather, passengers, doors (ζ_door: 1 while open, or a mean).
    pub scenario: Scenario,
    /// What a roof sensor reads (W/m²), for the policies.
    pub ghi_w_m2: f64,
}

/// Conditions over a run.
pub trait Conditions {
    fn at(&mut self, t_s: f64) -> Result<Moment, String>;
}

/// Constant conditions.
pub struct Constant(pub Moment);

impl Conditions for Constant {
    fn at(&mut self, _t_s: f64) -> Result<Moment, String> {
        Ok(self.0)
    }
}

/// What the bus's sensors say at a sample: what a policy reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signals {
    pub t_s: f64,
    pub t_amb_c: f64,
    pub ghi_w_m2: f64,
    pub passengers: f64,
    pub door_open_frac: f64,
    /// The cabin air temperature sensor (SPN 170).
    pub t_cab_c: f64,
}

/// A policy's answer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Setpoints {
    pub heat_c: f64,
    pub cool_c: f64,
    /// Run the radiant panels (on a bus that has them).
    pub panels: bool,
}

/// Where the setpoints come from.
pub trait Policy {
    fn setpoints(&mut self, s: &Signals) -> Setpoints;
}

/// The cabin at the start of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start {
    /// Every reservoir at the ambient temperature of t = 0 (a night
    /// outside).
    Soaked,
    /// Every reservoir at this temperature (°C).
    Uniform(f64),
    /// A state carried over (from preconditioning, the day before).
    State(Temps5),
}

/// One recorded sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    pub t_s: f64,
    pub t_amb_c: f64,
    pub ghi_w_m2: f64,
    pub passengers: f64,
    pub door_open_frac: f64,
    pub heat_sp_c: f64,
    pub cool_sp_c: f64,
    pub mode: UnitMode,
    pub t_cab_c: f64,
    pub t_int_c: f64,
    /// Empty with the panels off.
    pub t_rh_c: Option<f64>,
    pub t_si_c: f64,
    pub t_so_c: f64,
    pub t_mr_c: f64,
    pub pmv: f64,
    pub ppd: f64,
    pub q_hvac_w: f64,
    pub p_hvac_w: f64,
    pub p_rh_w: f64,
    pub p_tot_w: f64,
    pub q_door_w: f64,
    pub q_h_si_w: f64,
    pub q_k_w: f64,
    pub q_h_so_w: f64,
    pub q_r_so_w: f64,
    pub q_sol_w: f64,
    pub q_pass_w: f64,
}

/// The state at the end of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Final {
    pub t_cab_c: f64,
    pub t_int_c: f64,
    pub t_rh_c: Option<f64>,
    pub t_si_c: f64,
    pub t_so_c: f64,
    pub q_hvac_w: f64,
    pub p_hvac_w: f64,
    pub p_rh_w: f64,
    pub p_tot_w: f64,
    pub pmv: f64,
}

/// What a run reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    pub hours: f64,
    /// Electric energy of the HVAC and the panels (kWh).
    pub energy_kwh: f64,
    pub hvac_kwh: f64,
    pub panels_kwh: f64,
    pub peak_power_w: f64,
    /// Time with the mean PMV outside the window (h).
    pub outside_window_h: f64,
    /// Time with the mean PMV more than 0.1 outside the window (h): the
    /// optimum sits on the window's edge, where the strict count takes
    /// every ripple; 0.1 is the PMV step of EN ISO 7730's tables.
    pub outside_window_by_0_1_h: f64,
    /// ∫ the PMV's distance outside the window dt (PMV·h).
    pub pmv_hours_outside: f64,
    /// From the start until the PMV first enters the window (min); `None`
    /// if it never does.
    pub time_to_window_min: Option<f64>,
    /// Time with the cabin air more than 0.2 K (EnergyPlus's default
    /// tolerance) below the heating or above the cooling setpoint (h).
    pub unmet_h: f64,
    /// Electric energy of the first hour (kWh): the pull-out's warm-up or
    /// cool-down.
    pub first_hour_kwh: f64,
    /// Time with the PMV outside the window in the first hour (h).
    pub first_hour_outside_window_h: f64,
    /// Heat that crossed the bus's boundary (J, in minus out).
    pub boundary_j: f64,
    /// Change of the heat stored in the reservoirs (J).
    pub stored_j: f64,
    /// Heat moved: ∫ of the boundary flows' magnitudes (J), the scale the
    /// balance is measured against.
    pub moved_j: f64,
    #[serde(rename = "final")]
    pub last: Final,
}

impl Summary {
    /// (stored − boundary) / moved: the energy balance's closure.
    pub fn balance_error(&self) -> f64 {
        (self.stored_j - self.boundary_j).abs() / self.moved_j.max(1.0)
    }
}

/// A run's result.
#[derive(Debug, Clone)]
pub struct Run {
    pub samples: Vec<Sample>,
    pub summary: Summary,
    /// The reservoirs at the end (K), to carry over.
    pub state: Temps5,
}

/// A bus ready to run.
pub struct DynamicBus<'a> {
    pub model: &'a BusModel,
    pub hvac: &'a HvacSystem,
    pub dynamics: &'a Dynamics,
    pub capacities: Capacities,
    pub window: PmvWindow,
}

impl<'a> DynamicBus<'a> {
    pub fn new(model: &'a BusModel, hvac: &'a HvacSystem, window: PmvWindow) -> Result<Self, SimError> {
        let dynamics = model.config.dynamic.as_ref().ok_or(SimError::NoDynamics)?;
        if model
            .config
            .cabin_air
            .as_ref()
            .is_some_and(|a| a.humidity == crate::physics::cabin_air_config::Humidity::Balance)
        {
            return Err(SimError::HumidityBalance);
        }
        if crate::solver::fresh_air::is_demand(model) {
            return Err(SimError::DemandFreshAir);
        }
        Ok(DynamicBus {
            model,
            hvac,
            dynamics,
            capacities: Capacities::new(dynamics),
            window,
        })
    }

    /// The integrator's and controllers' step (s).
    pub fn step_s(&self) -> f64 {
        self.dynamics.controller.sample_s
    }
}

/// Options of a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunOptions {
    pub duration_s: f64,
    /// Record a sample every this many steps (`None`: none).
    pub record_every: Option<usize>,
    /// Step (s); `None`: the controller's sample period.
    pub step_s: Option<f64>,
    /// The most electric power the unit may draw (W): a charger's limit
    /// at the depot. The controller's heating and cooling limits become
    /// the heat this power gives at the step's COP.
    pub max_electric_w: Option<f64>,
    /// How often the summary's comfort is evaluated (s); `None`:
    /// [`COMFORT_SAMPLE_S`]. Recorded samples always carry their own.
    pub comfort_sample_s: Option<f64>,
}

/// The summary's comfort sample (s). The PMV of every passenger under the
/// panels costs more than the step itself; the cabin air, which the PMV
/// follows, settles in about a minute (its time constant, 52 s on the
/// default bus), so 10 s resolves it: on a winter and a summer route with
/// a stop every 2 min the hours outside the window differ from a 1 s
/// count by 2.7 % and 0.3 %, the PMV·h outside by 1.5 % and 1.6 %
/// (`tests.rs`, `comfort_sampled_every_10_s_counts_as_every_second`).
pub const COMFORT_SAMPLE_S: f64 = 10.0;

/// The comfort evaluator of one (passengers, ambient, panels) context,
/// rebuilt when that changes.
struct ComfortCache<'a> {
    key: (f64, f64, bool),
    branch: Option<Branch<'a>>,
}

impl<'a> ComfortCache<'a> {
    fn comfort(&mut self, model: &'a BusModel, sc: &Scenario, rh_on: bool, x: &Temps5) -> (f64, f64) {
        let key = (sc.passengers, sc.t_amb_c, rh_on);
        if self.branch.is_none() || self.key != key {
            self.branch = Some(Branch::new(model, sc, rh_on));
            self.key = key;
        }
        let b = self.branch.as_ref().expect("just built");
        b.comfort_with_panels_at(x[CAB] - KELVIN_OFFSET, x[SI] - KELVIN_OFFSET, x[RH] - KELVIN_OFFSET)
    }
}

/// The unit's electric power for heat `q_hvac_w` (W) at a cabin
/// `dt_k` above the ambient: its COP, and at its capacity where it
/// cannot deliver more.
pub fn electric_w(hvac: &HvacSystem, q_hvac_w: f64, dt_k: f64, t_amb_c: f64) -> f64 {
    match hvac.price(q_hvac_w, dt_k, t_amb_c) {
        Delivery::Held(p) => p.p_hvac_w,
        Delivery::Short { .. } => hvac.price_at_capacity(q_hvac_w, dt_k, t_amb_c).p_hvac_w,
    }
}

fn c(x_k: f64) -> f64 {
    x_k - KELVIN_OFFSET
}

/// Run the bus from `start` for `opts.duration_s`.
pub fn simulate(
    bus: &DynamicBus,
    conditions: &mut dyn Conditions,
    policy: &mut dyn Policy,
    start: Start,
    opts: RunOptions,
) -> Result<Run, SimError> {
    let (h, steps, comfort_every) = checked_steps(bus, &opts)?;
    let mut comfort_done = 0usize;
    let mut ros2 = Ros2::new();
    let model = bus.model;
    let cap = &bus.capacities;
    let ctl = &bus.dynamics.controller;
    let first = conditions
        .at(0.0)
        .map_err(|message| SimError::Conditions { t_s: 0.0, message })?;
    let mut x = match start {
        Start::Soaked => Temps5::repeat(first.scenario.t_amb_c + KELVIN_OFFSET),
        Start::Uniform(t_c) => Temps5::repeat(t_c + KELVIN_OFFSET),
        Start::State(x) => x,
    };
    let signals = |t_s: f64, m: &Moment, x: &Temps5| Signals {
        t_s,
        t_amb_c: m.scenario.t_amb_c,
        ghi_w_m2: m.ghi_w_m2,
        passengers: m.scenario.passengers,
        door_open_frac: m.scenario.door_open_frac,
        t_cab_c: c(x[CAB]),
    };
    let sp0 = policy.setpoints(&signals(0.0, &first, &x));
    let mut unit = UnitController::new(ctl, c(x[CAB]), sp0.heat_c, sp0.cool_c);
    let mut panel = PanelController::new(ctl);
    let mut comfort = ComfortCache {
        key: (f64::NAN, f64::NAN, false),
        branch: None,
    };
    let has_panels = model.has_radiant_heaters();
    let mut panels_were_on = false;
    let mut samples = Vec::with_capacity(opts.record_every.map_or(0, |k| steps / k.max(1) + 1));
    let mut s = Summary::at_start(steps as f64 * h / 3600.0, &x);
    let (stored0_j, mut jumps_j) = (cap.stored_j(&x, false), 0.0);
    let mut terms: Option<((Scenario, bool), BalanceTerms)> = None;
    for k in 0..steps {
        let t_s = k as f64 * h;
        let m = if k == 0 {
            first
        } else {
            conditions
                .at(t_s)
                .map_err(|message| SimError::Conditions { t_s, message })?
        };
        let sc = m.scenario;
        let sp = if k == 0 {
            sp0
        } else {
            policy.setpoints(&signals(t_s, &m, &x))
        };
        let panels_on = sp.panels && has_panels;
        // The panels enter (or leave) the balance: their stored heat with
        // them, which no boundary flow brought.
        if panels_on != panels_were_on {
            if !panels_on {
                panel.reset();
            } else {
                x[RH] = x[CAB];
            }
            let now = cap.stored_j(&x, panels_on);
            jumps_j += now - cap.stored_j(&x, panels_were_on);
            panels_were_on = panels_on;
        }
        if !panels_on {
            x[RH] = x[CAB];
        }
        let (mut max_heat_w, mut max_cool_w) = (bus.hvac.max_heat_w(sc.t_amb_c), bus.hvac.max_cool_w(sc.t_amb_c));
        if let Some(p_w) = opts.max_electric_w {
            let dt_k = c(x[CAB]) - sc.t_amb_c;
            max_heat_w = max_heat_w.min(p_w * bus.hvac.cop.heating_cop(dt_k));
            max_cool_w = max_cool_w.min(p_w * bus.hvac.cop.cooling_cop(dt_k));
        }
        let q_hvac_w = unit.update(c(x[CAB]), sp.heat_c, sp.cool_c, h, max_heat_w, max_cool_w);
        let p_rh_w = if panels_on {
            panel.update(c(x[RH]), model.t_rh_target_c, h)
        } else {
            0.0
        };
        let p_hvac_w = electric_w(bus.hvac, q_hvac_w, c(x[CAB]) - sc.t_amb_c, sc.t_amb_c);
        // The balance constants change with the conditions only.
        if terms.as_ref().is_none_or(|(k, _)| *k != (sc, panels_on)) {
            terms = Some(((sc, panels_on), BalanceTerms::new(model, &sc, panels_on)));
            ros2.invalidate();
        }
        let drive = Drive {
            terms: terms.as_ref().expect("just set").1,
            q_hvac_w,
            p_rh_w,
        };
        let step = ros2.step(cap, &drive, &x, h).ok_or(SimError::Singular { t_s })?;
        s.boundary_j += step.boundary_j;
        s.moved_j += step.boundary_j.abs();
        x = step.x;
        if !x.iter().all(|v| v.is_finite()) {
            return Err(SimError::Diverged { t_s });
        }
        // What the step delivered and what the passengers feel at its end.
        let p_tot_w = p_hvac_w + p_rh_w;
        s.energy_kwh += p_tot_w * h / 3.6e6;
        s.hvac_kwh += p_hvac_w * h / 3.6e6;
        s.panels_kwh += p_rh_w * h / 3.6e6;
        s.peak_power_w = s.peak_power_w.max(p_tot_w);
        let first_hour = t_s < 3600.0;
        if first_hour {
            s.first_hour_kwh += p_tot_w * h / 3.6e6;
        }
        let record = opts.record_every.is_some_and(|every| (k + 1) % every.max(1) == 0);
        let comfort_due = (k + 1) % comfort_every == 0 || k + 1 == steps;
        let (pmv, t_mr_c) = if comfort_due || record {
            comfort.comfort(model, &sc, panels_on, &x)
        } else {
            (f64::NAN, f64::NAN)
        };
        if comfort_due {
            // This evaluation stands for the steps since the last one.
            let dt_h = (k + 1 - comfort_done) as f64 * h / 3600.0;
            comfort_done = k + 1;
            s.count_comfort(pmv, &bus.window, dt_h, first_hour, t_s + h);
        }
        let t_cab_c = c(x[CAB]);
        if t_cab_c < sp.heat_c - 0.2 || t_cab_c > sp.cool_c + 0.2 {
            s.unmet_h += h / 3600.0;
        }
        s.last = Final {
            t_cab_c,
            t_int_c: c(x[INT]),
            t_rh_c: panels_on.then(|| c(x[RH])),
            t_si_c: c(x[SI]),
            t_so_c: c(x[SO]),
            q_hvac_w,
            p_hvac_w,
            p_rh_w,
            p_tot_w,
            pmv,
        };
        if record {
            let f = cap.flows(&drive, &x);
            samples.push(Sample::new(t_s + h, &m, &sp, unit.mode, &s.last, t_mr_c, &f));
        }
    }
    s.stored_j = cap.stored_j(&x, panels_were_on) - stored0_j - jumps_j;
    Ok(Run {
        samples,
        summary: s,
        state: x,
    })
}

/// The step (the bus's own unless the options set one), the number of
/// steps and how many steps one comfort evaluation stands for; each
/// option out of its range is an input error naming it.
fn checked_steps(bus: &DynamicBus, opts: &RunOptions) -> Result<(f64, usize, usize), SimError> {
    let h = opts.step_s.unwrap_or_else(|| bus.step_s());
    if !(h.is_finite() && h > 0.0) {
        return Err(SimError::Input(format!("step {h} s must be a number > 0")));
    }
    if !(opts.duration_s.is_finite() && opts.duration_s >= 0.0) {
        return Err(SimError::Input(format!(
            "duration {} s must be a number ≥ 0",
            opts.duration_s
        )));
    }
    if let Some(p) = opts.max_electric_w
        && !(p.is_finite() && p >= 0.0)
    {
        return Err(SimError::Input(format!("the power limit {p} W must be a number ≥ 0")));
    }
    let steps = (opts.duration_s / h).round() as usize;
    let comfort_s = opts.comfort_sample_s.unwrap_or(COMFORT_SAMPLE_S);
    if !(comfort_s.is_finite() && comfort_s > 0.0) {
        return Err(SimError::Input(format!(
            "comfort sample {comfort_s} s must be a number > 0"
        )));
    }
    let comfort_every = ((comfort_s / h).round() as usize).max(1);
    Ok((h, steps, comfort_every))
}

impl Summary {
    /// Nothing counted yet, over `hours`, the last state the start's.
    fn at_start(hours: f64, x: &Temps5) -> Summary {
        Summary {
            hours,
            energy_kwh: 0.0,
            hvac_kwh: 0.0,
            panels_kwh: 0.0,
            peak_power_w: 0.0,
            outside_window_h: 0.0,
            outside_window_by_0_1_h: 0.0,
            pmv_hours_outside: 0.0,
            time_to_window_min: None,
            unmet_h: 0.0,
            first_hour_kwh: 0.0,
            first_hour_outside_window_h: 0.0,
            boundary_j: 0.0,
            stored_j: 0.0,
            moved_j: 0.0,
            last: Final {
                t_cab_c: c(x[CAB]),
                t_int_c: c(x[INT]),
                t_rh_c: None,
                t_si_c: c(x[SI]),
                t_so_c: c(x[SO]),
                q_hvac_w: 0.0,
                p_hvac_w: 0.0,
                p_rh_w: 0.0,
                p_tot_w: 0.0,
                pmv: f64::NAN,
            },
        }
    }

    /// One comfort evaluation `pmv` standing for `dt_h` hours that end at
    /// `t_end_s`: the hours outside the window, by how much, and the first
    /// time inside it.
    fn count_comfort(&mut self, pmv: f64, w: &PmvWindow, dt_h: f64, first_hour: bool, t_end_s: f64) {
        let outside = if pmv < w.min {
            w.min - pmv
        } else if pmv > w.max {
            pmv - w.max
        } else {
            0.0
        };
        if outside > 0.0 {
            self.outside_window_h += dt_h;
            if first_hour {
                self.first_hour_outside_window_h += dt_h;
            }
            self.pmv_hours_outside += outside * dt_h;
            if outside > 0.1 {
                self.outside_window_by_0_1_h += dt_h;
            }
        } else if self.time_to_window_min.is_none() {
            self.time_to_window_min = Some(t_end_s / 60.0);
        }
    }
}

impl Sample {
    /// The sample at `t_s`: the conditions, the setpoints and the unit's
    /// mode of the step that ends there, its end state `last`, and the
    /// heat flows at it.
    fn new(t_s: f64, m: &Moment, sp: &Setpoints, mode: UnitMode, last: &Final, t_mr_c: f64, f: &HeatFlows) -> Sample {
        Sample {
            t_s,
            t_amb_c: m.scenario.t_amb_c,
            ghi_w_m2: m.ghi_w_m2,
            passengers: m.scenario.passengers,
            door_open_frac: m.scenario.door_open_frac,
            heat_sp_c: sp.heat_c,
            cool_sp_c: sp.cool_c,
            mode,
            t_cab_c: last.t_cab_c,
            t_int_c: last.t_int_c,
            t_rh_c: last.t_rh_c,
            t_si_c: last.t_si_c,
            t_so_c: last.t_so_c,
            t_mr_c,
            pmv: last.pmv,
            ppd: ppd_from_pmv(last.pmv),
            q_hvac_w: last.q_hvac_w,
            p_hvac_w: last.p_hvac_w,
            p_rh_w: last.p_rh_w,
            p_tot_w: last.p_tot_w,
            q_door_w: f.q_door_w,
            q_h_si_w: f.q_h_si_w,
            q_k_w: f.q_k_w,
            q_h_so_w: f.q_h_so_w,
            q_r_so_w: f.q_r_so_w,
            q_sol_w: f.q_sol_so_w + f.q_sol_cab_w + f.q_sol_si_w,
            q_pass_w: f.q_pass_w,
        }
    }
}
