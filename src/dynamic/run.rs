//! A closed-loop run of the dynamic bus: conditions in time (weather,
//! passengers, doors), a policy that turns the bus's signals into
//! setpoints, the unit's controller and the panels' thermostat, the five
//! reservoirs stepped by ROS2, the cabin air's water and CO2 beside them
//! ([`super::air`]) with the outdoor-air damper's CO2 loop where the bus
//! file asks for demand control, and what a run reports: its time series
//! and a summary (energy, comfort, time to comfort, the energy balance,
//! the cabin's humidity and CO2).
//!
//! With the bus file's `[cabin_air] humidity = "balance"` the passengers'
//! latent heat leaves the cabin air's heat balance, the coil's latent
//! load is priced with its sensible by the unit's COP, and the PMV is
//! taken at the cabin's own humidity, as in the steady state; with
//! `"fixed"` the humidity is the bus file's `comfort.phi_cab_pct` and the
//! run is the dry one, bit for bit.

use serde::Serialize;
use thiserror::Error;

use super::air::{self, AirCapacity};
use super::controller::{FreshAirController, PanelController, UnitController, UnitMode};
use super::integrate::Ros2;
use super::reservoirs::{CAB, Capacities, Drive, INT, RH, SI, SO, Temps5};
use crate::comfort::pmv::ppd_from_pmv;
use crate::hvac::{Delivery, HvacSystem};
use crate::physics::cabin_air as cabin_air_balance;
use crate::physics::cabin_air_config::{AirOverride, Humidity};
use crate::physics::dynamics::Dynamics;
use crate::physics::heat::{BalanceTerms, HeatFlows};
use crate::physics::model::{BusModel, KELVIN_OFFSET, Scenario};
use crate::physics::psychro;
use crate::solver::humid::AirBalance;
use crate::solver::{Branch, PmvWindow};

#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    #[error(
        "the bus file has no [dynamic] section (heat capacities and the unit's controller); copy it from the bundled config/bus.toml (`hvac-setpoint defaults`) and adapt it"
    )]
    NoDynamics,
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
    /// The outdoor air's humidity and pressure where the weather gives
    /// them (its flow is ignored: the bus file's or the damper's);
    /// `Default`: the bus file's `[cabin_air]` values.
    pub outdoor: AirOverride,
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
    /// The passengers' sensible heat into the cabin air (W): all of their
    /// heat with the humidity fixed, less their latent heat with the water
    /// balance.
    pub q_pass_w: f64,
    /// The cabin's relative humidity (%): the water balance's, or the bus
    /// file's fixed value.
    pub rh_cab_pct: f64,
    /// The cabin's CO2 (ppm); empty without the bus file's `[cabin_air]`.
    pub co2_ppm: Option<f64>,
    /// The unit's outdoor air and the leakage (m³/h), as `solve` reports it.
    pub fresh_air_m3_h: f64,
    /// The coil's latent load (W), priced with the sensible.
    pub q_latent_w: f64,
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
    pub rh_cab_pct: f64,
    pub co2_ppm: Option<f64>,
    pub fresh_air_m3_h: f64,
    pub q_latent_w: f64,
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
    /// The coil's latent heat over the run (kWh of heat, not electric):
    /// the part of the unit's cooling that condensed water.
    pub latent_kwh: f64,
    /// Outdoor air through the unit and the leakage (m³).
    pub fresh_air_m3: f64,
    /// The highest cabin CO2 (ppm) and the time above `co2_limit_ppm`
    /// (h); `None` and 0 without `[cabin_air]`.
    pub co2_max_ppm: Option<f64>,
    pub co2_above_limit_h: f64,
    /// The cabin's relative humidity range (%).
    pub rh_cab_min_pct: Option<f64>,
    pub rh_cab_max_pct: Option<f64>,
    /// Water condensed on the windows (kg): the cabin saturated.
    pub window_condensate_kg: f64,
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
    /// The cabin air's capacities for water and CO2.
    pub air_capacity: AirCapacity,
    pub window: PmvWindow,
}

impl<'a> DynamicBus<'a> {
    pub fn new(model: &'a BusModel, hvac: &'a HvacSystem, window: PmvWindow) -> Result<Self, SimError> {
        let dynamics = model.config.dynamic.as_ref().ok_or(SimError::NoDynamics)?;
        Ok(DynamicBus {
            model,
            hvac,
            dynamics,
            capacities: Capacities::new(dynamics),
            air_capacity: AirCapacity::new(model, dynamics),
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
    /// The PMV and T_mr at `x`, at the cabin's vapour pressure `p_a_pa`
    /// (Pa; NaN: the bus file's fixed humidity).
    fn comfort(&mut self, model: &'a BusModel, sc: &Scenario, rh_on: bool, x: &Temps5, p_a_pa: f64) -> (f64, f64) {
        let key = (sc.passengers, sc.t_amb_c, rh_on);
        if self.branch.is_none() || self.key != key {
            self.branch = Some(Branch::new(model, sc, rh_on));
            self.key = key;
        }
        let b = self.branch.as_ref().expect("just built");
        b.comfort_with_panels_at_vapour_pressure(
            x[CAB] - KELVIN_OFFSET,
            x[SI] - KELVIN_OFFSET,
            x[RH] - KELVIN_OFFSET,
            p_a_pa,
        )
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
    // The cabin air's water and CO2 (see `air`): from the outdoor air's.
    let cabin_air = model.config.cabin_air.as_ref();
    let balance = cabin_air.is_some_and(|a| a.humidity == Humidity::Balance);
    let demand = crate::solver::fresh_air::is_demand(model);
    let mut damper = cabin_air.map(|a| FreshAirController::new(ctl, a.co2_limit_ppm));
    let mut air_terms: Option<(AirKey, AirBalance)> = None;
    let mut air_state = cabin_air.map(|a| {
        let outdoor = first.outdoor;
        let p_pa = outdoor.p_amb_pa.unwrap_or(a.p_amb_pa);
        let rh = outdoor.rh_amb_pct.unwrap_or(a.rh_amb_pct) / 100.0;
        let w = psychro::humidity_ratio(first.scenario.t_amb_c, rh.clamp(0.0, 1.0), p_pa);
        (w, a.co2_outdoor_ppm)
    });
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
        // The balance constants change with the conditions only.
        if terms.as_ref().is_none_or(|(k, _)| *k != (sc, panels_on)) {
            terms = Some(((sc, panels_on), BalanceTerms::new(model, &sc, panels_on)));
            ros2.invalidate();
        }
        let mut step_terms = terms.as_ref().expect("just set").1;
        // The damper's flow for the CO2 measured now; the kept step matrix
        // stays (ROS2 is a W-method, and the outdoor air's conductance is
        // a small part of the cabin air's).
        if let (true, Some(a), Some(d), Some((_, co2))) = (demand, cabin_air, damper.as_mut(), air_state) {
            let v = d.update(co2, h, a.fresh_air_m3_h(sc.passengers), a.fresh_air_max_m3_h);
            step_terms = step_terms.with_fresh_air(model, v);
        }
        // The cabin air's balances at the step's start.
        let mut moist = Moist::default();
        if let Some((w, co2)) = air_state {
            let key = AirKey::of(&sc, &m.outdoor, step_terms.v_fresh_m3_h);
            if air_terms.as_ref().is_none_or(|(k, _)| *k != key) {
                let outdoor = m.outdoor.with_fresh_air(step_terms.v_fresh_m3_h);
                air_terms = AirBalance::of_section(model, &sc, &step_terms, &outdoor).map(|b| (key, b));
            }
            let ab = &air_terms.as_ref().expect("a [cabin_air] section").1;
            let inp = ab.inputs(&step_terms, x[CAB], q_hvac_w, false);
            moist.fresh_air_m3_h = inp.v_fresh_m3_h + inp.v_leak_m3_h;
            moist.co2_next = air::co2_step(co2, &inp, bus.air_capacity.v_air_m3, h);
            moist.p_pa = inp.p_pa;
            if balance {
                let r = cabin_air_balance::water_rates(&inp, ab.w_amb(), w);
                let (pass_w, coil_w) = air::latent_w(&r);
                moist.q_latent_pass_w = pass_w;
                moist.q_latent_coil_w = coil_w;
                moist.w_next = air::water_step(w, &r, bus.air_capacity.m_air_kg, h);
            }
        }
        // The passengers' latent heat is not the cabin air's; the COP
        // applies to the coil's whole load (as the steady state).
        step_terms.q_pass_w -= moist.q_latent_pass_w;
        let p_hvac_w = electric_w(
            bus.hvac,
            q_hvac_w - moist.q_latent_coil_w,
            c(x[CAB]) - sc.t_amb_c,
            sc.t_amb_c,
        );
        let drive = Drive {
            terms: step_terms,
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
        // The water and CO2 at the step's end; air above saturation at the
        // new cabin temperature condenses on the windows.
        let mut rh_cab_pct = model.config.comfort.phi_cab_pct;
        let mut p_a_pa = f64::NAN;
        if let Some((w, co2)) = air_state.as_mut() {
            *co2 = moist.co2_next;
            if balance {
                let (w_new, condensed) = air::saturate(moist.w_next, c(x[CAB]), moist.p_pa);
                *w = w_new;
                s.window_condensate_kg += condensed * bus.air_capacity.m_air_kg;
                rh_cab_pct = 100.0 * psychro::relative_humidity(c(x[CAB]), w_new, moist.p_pa);
                p_a_pa = psychro::vapour_pressure_from_humidity_ratio(w_new, moist.p_pa);
            }
            s.count_air(
                *co2,
                rh_cab_pct,
                cabin_air.map_or(f64::INFINITY, |a| a.co2_limit_ppm),
                h,
            );
        }
        s.latent_kwh += moist.q_latent_coil_w * h / 3.6e6;
        s.fresh_air_m3 += moist.fresh_air_m3_h * h / 3600.0;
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
            comfort.comfort(model, &sc, panels_on, &x, p_a_pa)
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
            rh_cab_pct,
            co2_ppm: air_state.map(|(_, co2)| co2),
            fresh_air_m3_h: moist.fresh_air_m3_h,
            q_latent_w: moist.q_latent_coil_w,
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

/// What keys the cabin air's balance constants: the scenario, the
/// outdoor air's humidity and pressure, the unit's outdoor air (bits).
#[derive(Debug, Clone, Copy, PartialEq)]
struct AirKey {
    scenario: Scenario,
    rh_amb_pct: Option<f64>,
    p_amb_pa: Option<f64>,
    v_fresh_m3_h: f64,
}

impl AirKey {
    fn of(sc: &Scenario, outdoor: &AirOverride, v_fresh_m3_h: f64) -> Self {
        AirKey {
            scenario: *sc,
            rh_amb_pct: outdoor.rh_amb_pct,
            p_amb_pa: outdoor.p_amb_pa,
            v_fresh_m3_h,
        }
    }
}

/// The cabin air over one step: the latent heats (W), the outdoor air
/// (m³/h), and the water and CO2 the step ends at.
#[derive(Debug, Clone, Copy, Default)]
struct Moist {
    q_latent_pass_w: f64,
    q_latent_coil_w: f64,
    fresh_air_m3_h: f64,
    w_next: f64,
    co2_next: f64,
    p_pa: f64,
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
                rh_cab_pct: f64::NAN,
                co2_ppm: None,
                fresh_air_m3_h: 0.0,
                q_latent_w: 0.0,
            },
            latent_kwh: 0.0,
            fresh_air_m3: 0.0,
            co2_max_ppm: None,
            co2_above_limit_h: 0.0,
            rh_cab_min_pct: None,
            rh_cab_max_pct: None,
            window_condensate_kg: 0.0,
        }
    }

    /// The cabin air at the end of a step of `h_s`: its CO2 against
    /// `limit_ppm`, its humidity's range.
    fn count_air(&mut self, co2_ppm: f64, rh_cab_pct: f64, limit_ppm: f64, h_s: f64) {
        self.co2_max_ppm = Some(self.co2_max_ppm.map_or(co2_ppm, |m| m.max(co2_ppm)));
        if co2_ppm > limit_ppm {
            self.co2_above_limit_h += h_s / 3600.0;
        }
        self.rh_cab_min_pct = Some(self.rh_cab_min_pct.map_or(rh_cab_pct, |m| m.min(rh_cab_pct)));
        self.rh_cab_max_pct = Some(self.rh_cab_max_pct.map_or(rh_cab_pct, |m| m.max(rh_cab_pct)));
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
            rh_cab_pct: last.rh_cab_pct,
            co2_ppm: last.co2_ppm,
            fresh_air_m3_h: last.fresh_air_m3_h,
            q_latent_w: last.q_latent_w,
        }
    }
}
