//! The minimum electric power that keeps the passengers' mean PMV inside a
//! window (paper Sec. 3), by two independent methods:
//!
//! - [`Method::Root`] (Sec. 3.2): the passive state first (Q_hvac = 0); if
//!   its PMV leaves the window, the state at PMV = the violated limit. Each
//!   step is a one-dimensional root search in T_cab over a nested reduction
//!   of eq. (16) (see `root.rs`).
//! - [`Method::Optimize`] (Sec. 3.1): minimise P_tot over Q_hp, Q_ac ≥ 0
//!   subject to eq. (16), (20)–(23) with COBYLA, the balance solved as one
//!   coupled Newton system (nalgebra) for every candidate (see
//!   `optimize.rs`).
//!
//! Both run with the radiant heaters on (T_rh = T_rh,tgt, eq. 23) and off,
//! and keep the cheaper (Sec. 3.1). Both report the whole state, built by
//! the same [`finish_state`] from the same heat-flow functions.
//!
//! Size (about 600 lines): the solver's public vocabulary (window, mode,
//! state, errors, options) and the one [`ScenarioSolver`] both methods
//! share, with the argument for its pruning beside the code it licenses;
//! the methods themselves are `root.rs` and `optimize.rs`.

pub mod fresh_air;
pub(crate) mod humid;
pub use humid::{CabinAirReport, report as cabin_air, report_with_air as cabin_air_with};
pub mod numeric;
mod optimize;
mod root;

use serde::Serialize;
use thiserror::Error;

use crate::comfort::clothing::clothing_insulation_clo;
use crate::comfort::mrt::{fourth_power_k4, mean_radiant_temperature_from_fourth_powers_c};
use crate::comfort::pmv::{PmvContext, TCL_LANES, ppd_from_pmv};
use crate::physics::cabin_air_config::AirOverride;
use crate::physics::geometry::comfort_weights;
use crate::physics::heat::{BalanceTerms, HeatFlows, Temps, balance_residuals_w};
use crate::physics::model::{BusModel, KELVIN_OFFSET, Scenario, ScenarioError};

/// Which algorithm finds the minimum power.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Root finding on the PMV limits (paper Sec. 3.2); fast.
    Root,
    /// Constrained minimisation of P_tot with COBYLA (paper Sec. 3.1).
    Optimize,
}

/// Whether the radiant heaters may be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum RadiantChoice {
    /// Solve with and without them, keep the cheaper (the paper's rule).
    Auto,
    /// Never use them.
    Off,
    /// Always use them (T_rh = T_rh,tgt).
    On,
}

/// The admissible PMV window [Ψ_min, Ψ_max] of eq. (20).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PmvWindow {
    pub min: f64,
    pub max: f64,
}

impl PmvWindow {
    /// The default comfort window everywhere a window is not given: EN ISO
    /// 7730:2005 Annex A, Table A.1, category B (−0.5 < PMV < +0.5; PPD <
    /// 10 %). `solve` uses it, `table query` picks the table's window with
    /// these limits, and the shipped `config/daemon.toml` serves it
    /// (window "B" of `config/grid.toml`).
    pub const DEFAULT: PmvWindow = PmvWindow { min: -0.5, max: 0.5 };

    /// The window from `min` to `max`: both finite, in order, and on the
    /// PMV scale's −3…+3.
    ///
    /// ```
    /// use hvac_setpoint::solver::{PmvWindow, SolveError};
    ///
    /// assert_eq!(PmvWindow::new(-0.5, 0.5), Ok(PmvWindow::DEFAULT));
    /// assert_eq!(PmvWindow::new(0.5, -0.5), Err(SolveError::Window { min: 0.5, max: -0.5 }));
    /// assert!(PmvWindow::new(-1.0, f64::NAN).is_err());
    /// assert!(PmvWindow::new(-4.0, 0.0).is_err());
    /// ```
    pub fn new(min: f64, max: f64) -> Result<Self, SolveError> {
        if !min.is_finite() || !max.is_finite() || min > max || min < -3.0 || max > 3.0 {
            return Err(SolveError::Window { min, max });
        }
        Ok(PmvWindow { min, max })
    }
}

/// What the HVAC unit does in a state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    Heating,
    Cooling,
    Passive,
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Mode::Heating => "heating",
            Mode::Cooling => "cooling",
            Mode::Passive => "passive",
        })
    }
}

/// |Q_hvac| below this (W) counts as passive.
pub const PASSIVE_TOLERANCE_W: f64 = 1e-3;

/// A solved steady state with everything the paper's Figs. 5/6 show.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct State {
    pub mode: Mode,
    pub rh_on: bool,
    pub t_cab_c: f64,
    /// Panel temperature; `None` with the panels off.
    pub t_rh_c: Option<f64>,
    pub t_si_c: f64,
    pub t_so_c: f64,
    /// Passengers' mean radiant temperature, weighted like the PMV.
    pub t_mr_c: f64,
    pub q_hvac_w: f64,
    pub q_hp_w: f64,
    pub q_ac_w: f64,
    pub p_hvac_w: f64,
    pub p_rh_w: f64,
    pub p_tot_w: f64,
    /// COP of the active mode (heating or cooling); `None` when passive.
    pub cop: Option<f64>,
    /// Passengers' mean PMV and the PPD of that mean.
    pub pmv: f64,
    pub ppd: f64,
    pub clo: f64,
    pub flows: HeatFlows,
    /// The unit's outdoor air (m³/h), the bus file's `[cabin_air]` flow or
    /// the one demand control chose; not written where it is 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub v_fresh_m3_h: f64,
    /// The coil's latent load (W, water condensed out of the air), which
    /// the COP prices with the sensible `q_hvac_w`: the unit's whole coil
    /// load is `q_hvac_w - q_coil_latent_w`. 0 (and not written) without
    /// the water balance.
    #[serde(skip_serializing_if = "is_zero")]
    pub q_coil_latent_w: f64,
    /// The four rows of eq. (16) at this state (W).
    pub residuals_w: [f64; 4],
    /// Function evaluations the solver spent.
    pub iterations: u32,
}

/// The result of [`solve`]: the cheaper state and both branches.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Solution {
    pub method: Method,
    pub best: State,
    pub rh_off: Option<State>,
    pub rh_on: Option<State>,
}

#[derive(Debug, Error, Clone, PartialEq)]
pub enum SolveError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("PMV window [{min}, {max}] is not valid: need finite −3 ≤ min ≤ max ≤ 3")]
    Window { min: f64, max: f64 },
    #[error("no cabin temperature in −60…100 °C reaches {what}; the comfort window cannot be met")]
    Unreachable { what: String },
    #[error("{what} did not converge ({detail})")]
    NotConverged { what: &'static str, detail: String },
    #[error("{what} needs {needed_w:.0} W but the unit is limited to {limit_w:.0} W (config hvac.*_max_w)")]
    Capacity {
        what: &'static str,
        needed_w: f64,
        limit_w: f64,
    },
    #[error("the radiant panels at their target temperature would have to absorb {p_rh_w:.0} W; they can only heat")]
    RadiantCannotCool { p_rh_w: f64 },
    #[error("radiant heaters were requested but the bus has none (radiant_heaters.installed = false)")]
    NoRadiantHeaters,
}

/// Solver options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    pub method: Method,
    pub radiant: RadiantChoice,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            method: Method::Root,
            radiant: RadiantChoice::Auto,
        }
    }
}

/// Pick the cheaper of two branch results (ties keep the panels off).
fn cheaper(
    off: Option<Result<State, SolveError>>,
    on: Option<Result<State, SolveError>>,
    method: Method,
) -> Result<Solution, SolveError> {
    let best = match (&off, &on) {
        (Some(Ok(a)), Some(Ok(b))) => Ok(if b.p_tot_w < a.p_tot_w { *b } else { *a }),
        (Some(Ok(a)), _) => Ok(*a),
        (_, Some(Ok(b))) => Ok(*b),
        (Some(Err(e)), _) | (None, Some(Err(e))) => Err(e.clone()),
        (None, None) => Err(SolveError::NoRadiantHeaters),
    }?;
    Ok(Solution {
        method,
        best,
        rh_off: off.and_then(Result::ok),
        rh_on: on.and_then(Result::ok),
    })
}

/// The minimum-power state for `sc` within `window`, both radiant branches
/// reported.
///
/// A winter morning on the bundled bus: −5 °C, no sun, 40 passengers. The
/// cabin is heated just enough to bring the passengers' mean PMV to the
/// window's lower edge, and the two methods of Sec. 3 agree:
///
/// ```
/// use hvac_setpoint::physics::model::{BusModel, Scenario};
/// use hvac_setpoint::solver::{Method, Mode, PmvWindow, SolveOptions, solve};
///
/// let bus = BusModel::bundled();
/// let winter = Scenario {
///     t_amb_c: -5.0,
///     dni_w_m2: 0.0,
///     dhi_w_m2: 0.0,
///     sun_altitude_deg: -10.0,
///     passengers: 40.0,
///     door_open_frac: 0.1,
///     zeta_sh: 0.5,
/// };
/// let root = solve(&bus, &winter, PmvWindow::DEFAULT, SolveOptions::default())?.best;
/// assert_eq!(root.mode, Mode::Heating);
/// assert!((root.pmv - PmvWindow::DEFAULT.min).abs() < 1e-6);
///
/// let opts = SolveOptions { method: Method::Optimize, ..SolveOptions::default() };
/// let cobyla = solve(&bus, &winter, PmvWindow::DEFAULT, opts)?.best;
/// assert!((cobyla.p_tot_w - root.p_tot_w).abs() < 0.01 * root.p_tot_w);
/// # Ok::<(), hvac_setpoint::solver::SolveError>(())
/// ```
pub fn solve(model: &BusModel, sc: &Scenario, window: PmvWindow, opts: SolveOptions) -> Result<Solution, SolveError> {
    solve_with_air(model, sc, window, opts, AirOverride::default())
}

/// [`solve`] with the cabin air's inputs `air` where they are not the bus
/// file's: a weather hour's humidity, or the unit's outdoor air fixed at
/// `air.v_fresh_m3_h` (m³/h: one point of demand control's search). With
/// demand control and no flow given, the flow is chosen
/// ([`fresh_air::solve_demand`]).
pub fn solve_with_air(
    model: &BusModel,
    sc: &Scenario,
    window: PmvWindow,
    opts: SolveOptions,
    air: AirOverride,
) -> Result<Solution, SolveError> {
    if air.v_fresh_m3_h.is_none() && fresh_air::is_demand(model) {
        return fresh_air::solve_demand(model, sc, window, opts, air);
    }
    match opts.method {
        Method::Root => ScenarioSolver::with_air(model, sc, air)?.min_power(window, opts.radiant, false),
        Method::Optimize => {
            sc.validate(model.capacity())?;
            let (try_off, try_on) = branches(model, opts.radiant)?;
            let run = |rh_on| optimize::solve_branch(&Branch::with_air(model, sc, rh_on, &air), window);
            cheaper(try_off.then(|| run(false)), try_on.then(|| run(true)), Method::Optimize)
        }
    }
}

fn branches(model: &BusModel, radiant: RadiantChoice) -> Result<(bool, bool), SolveError> {
    match radiant {
        RadiantChoice::Auto => Ok((true, model.has_radiant_heaters())),
        RadiantChoice::Off => Ok((true, false)),
        RadiantChoice::On if model.has_radiant_heaters() => Ok((false, true)),
        RadiantChoice::On => Err(SolveError::NoRadiantHeaters),
    }
}

/// The state at a fixed mean PMV `target` with the panels on or off, by
/// root finding: the cabin temperature a controller must hold for that
/// comfort (the heating or cooling setpoint), whatever the power.
///
/// The heating and cooling setpoints of category B on a mild day: the
/// cabin is warmer at PMV +0.5 than at −0.5, and holding the cabin air at
/// the heating setpoint gives back the same state:
///
/// ```
/// use hvac_setpoint::physics::model::{BusModel, Scenario};
/// use hvac_setpoint::solver::{state_at_pmv, state_at_t_cab};
///
/// let bus = BusModel::bundled();
/// let sc = Scenario {
///     t_amb_c: 12.0,
///     dni_w_m2: 0.0,
///     dhi_w_m2: 80.0,
///     sun_altitude_deg: 20.0,
///     passengers: 25.0,
///     door_open_frac: 0.1,
///     zeta_sh: 0.4,
/// };
/// let heat = state_at_pmv(&bus, &sc, -0.5, false)?;
/// let cool = state_at_pmv(&bus, &sc, 0.5, false)?;
/// assert!((heat.pmv - -0.5).abs() < 1e-6 && (cool.pmv - 0.5).abs() < 1e-6);
/// assert!(heat.t_cab_c < cool.t_cab_c);
/// assert!(heat.q_hvac_w < cool.q_hvac_w);
///
/// let held = state_at_t_cab(&bus, &sc, heat.t_cab_c, false)?;
/// assert!((held.pmv - heat.pmv).abs() < 1e-6);
/// assert!((held.q_hvac_w - heat.q_hvac_w).abs() < 1e-3 * heat.q_hvac_w.abs().max(1.0));
/// # Ok::<(), hvac_setpoint::solver::SolveError>(())
/// ```
pub fn state_at_pmv(model: &BusModel, sc: &Scenario, target: f64, rh_on: bool) -> Result<State, SolveError> {
    ScenarioSolver::new(model, sc)?.at_pmv(target, rh_on)
}

/// The state at a fixed cabin air temperature `t_cab_c` with the panels on
/// or off, whatever the heat and the comfort: the balance of eq. (16) at a
/// given T_cab, as a thermostat holding the cabin at a setpoint reaches it.
pub fn state_at_t_cab(model: &BusModel, sc: &Scenario, t_cab_c: f64, rh_on: bool) -> Result<State, SolveError> {
    ScenarioSolver::new(model, sc)?.at_t_cab(t_cab_c, rh_on)
}

/// Local discomfort (EN ISO 7730 clause 6) at a solved state of `sc`:
/// the warm-ceiling asymmetry of the worst passenger among those the PMV
/// counts, its PD, the draught rate, and whether both are inside Table
/// A.1's limits of `[local_comfort].category`; `None` for a bus file
/// without that section. A report of the state, computed on demand (the
/// solvers' hot path does not need it).
pub fn local_discomfort(
    model: &BusModel,
    sc: &Scenario,
    state: &State,
) -> Option<crate::comfort::local::LocalDiscomfort> {
    let cfg = model.config.local_comfort.as_ref()?;
    let t_rh_c = state
        .t_rh_c
        .filter(|_| state.rh_on && !model.rh_up_view_factors.is_empty());
    let views = comfort_weights(sc.passengers, model.capacity())
        .map(|(i, _)| model.rh_up_view_factors.get(i).copied().unwrap_or(0.0));
    Some(crate::comfort::local::LocalDiscomfort::evaluate(
        cfg.turbulence_pct,
        cfg.limits(),
        views,
        t_rh_c,
        state.t_si_c,
        state.t_cab_c,
        model.config.comfort.v_cab_m_per_s,
    ))
}

/// The passive state (Q_hvac = 0) with the panels on or off.
///
/// With the HVAC idle, 40 passengers' heat keeps the cabin warmer than a
/// cold night outside, and the heat they give off leaves through the doors
/// and the shell:
///
/// ```
/// use hvac_setpoint::physics::model::{BusModel, Scenario};
/// use hvac_setpoint::solver::{Mode, passive_state};
///
/// let bus = BusModel::bundled();
/// let night = Scenario {
///     t_amb_c: 0.0,
///     dni_w_m2: 0.0,
///     dhi_w_m2: 0.0,
///     sun_altitude_deg: -20.0,
///     passengers: 40.0,
///     door_open_frac: 0.1,
///     zeta_sh: 0.5,
/// };
/// let s = passive_state(&bus, &night, false)?;
/// assert_eq!(s.mode, Mode::Passive);
/// assert_eq!((s.q_hvac_w, s.p_tot_w), (0.0, 0.0));
/// assert!(s.t_cab_c > night.t_amb_c && s.t_si_c < s.t_cab_c);
/// let f = &s.flows;
/// assert!((f.q_pass_w - (f.q_door_w + f.q_h_si_w)).abs() < 1e-3);
/// # Ok::<(), hvac_setpoint::solver::SolveError>(())
/// ```
pub fn passive_state(model: &BusModel, sc: &Scenario, rh_on: bool) -> Result<State, SolveError> {
    ScenarioSolver::new(model, sc)?.passive(rh_on)
}

/// One scenario solved many ways by root finding: the passive states are
/// computed once and reused for every PMV target and window (the setpoint
/// table and the year-round study ask one scenario for many windows).
pub struct ScenarioSolver<'a> {
    model: &'a BusModel,
    sc: Scenario,
    /// The branches are prepared when first asked for (a solve with the
    /// panels off never needs theirs).
    off: std::cell::OnceCell<Branch<'a>>,
    on: std::cell::OnceCell<Branch<'a>>,
    passive_off: std::cell::OnceCell<Result<State, SolveError>>,
    passive_on: std::cell::OnceCell<Result<State, SolveError>>,
    /// The cabin air's inputs where they are not the bus file's.
    air: AirOverride,
}

impl<'a> ScenarioSolver<'a> {
    /// Validate the scenario and prepare both branches.
    pub fn new(model: &'a BusModel, sc: &Scenario) -> Result<Self, SolveError> {
        Self::with_air(model, sc, AirOverride::default())
    }

    /// [`Self::new`] with the cabin air's inputs `air` where they are not
    /// the bus file's (a weather hour's humidity; one flow of demand
    /// control's search). No flow is chosen here: without one, the bus
    /// file's least flow for the passengers.
    pub fn with_air(model: &'a BusModel, sc: &Scenario, air: AirOverride) -> Result<Self, SolveError> {
        sc.validate(model.capacity())?;
        Ok(ScenarioSolver {
            model,
            sc: *sc,
            off: Default::default(),
            on: Default::default(),
            passive_off: Default::default(),
            passive_on: Default::default(),
            air,
        })
    }

    fn branch(&self, rh_on: bool) -> Result<&Branch<'a>, SolveError> {
        if rh_on {
            if !self.model.has_radiant_heaters() {
                return Err(SolveError::NoRadiantHeaters);
            }
            Ok(self
                .on
                .get_or_init(|| Branch::with_air(self.model, &self.sc, true, &self.air)))
        } else {
            Ok(self
                .off
                .get_or_init(|| Branch::with_air(self.model, &self.sc, false, &self.air)))
        }
    }

    /// The passive state (Q_hvac = 0), computed once per branch.
    pub fn passive(&self, rh_on: bool) -> Result<State, SolveError> {
        let b = self.branch(rh_on)?;
        let cell = if rh_on { &self.passive_on } else { &self.passive_off };
        cell.get_or_init(|| root::passive(b)).clone()
    }

    /// The state at mean PMV = `target` (eq. 25), whatever Q_hvac it takes.
    pub fn at_pmv(&self, target: f64, rh_on: bool) -> Result<State, SolveError> {
        let p = self.passive(rh_on)?;
        root::state_at_pmv(self.branch(rh_on)?, &p, target)
    }

    /// The state with HVAC heat `q_hvac_w` (positive heats): where a unit
    /// delivering only that much leaves the cabin. `toward` is a state of
    /// the same branch that needed more (in magnitude), e.g. the one at the
    /// window's limit; it only guides the search.
    pub fn at_q_hvac(&self, q_hvac_w: f64, toward: &State, rh_on: bool) -> Result<State, SolveError> {
        let p = self.passive(rh_on)?;
        root::state_at_q_hvac(self.branch(rh_on)?, &p, toward, q_hvac_w)
    }

    /// The state at a fixed cabin air temperature (°C), whatever Q_hvac it
    /// takes (no search: the shell and the heat inputs follow from T_cab).
    pub fn at_t_cab(&self, t_cab_c: f64, rh_on: bool) -> Result<State, SolveError> {
        root::state_at_t_cab(self.branch(rh_on)?, t_cab_c)
    }

    /// Minimum power within `window` (Sec. 3.2). With `prune`, the panels'
    /// branch is skipped where it cannot be the cheaper one, so the result
    /// is the same (the example below checks it on a cold and a hot day):
    /// - the branch without them is passive: it costs 0 W there and the
    ///   panels always draw power;
    /// - the branch without them cools: with the panels on, the passive
    ///   PMV is higher still, so that branch cools too, to the same PMV
    ///   limit; the panels raise T_mr, so its cabin is colder, and they add
    ///   heat, so Q_hvac,on(T_cab,on) ≤ Q_hvac,on(T_cab,off) ≤
    ///   Q_hvac,off(T_cab,off) < 0 (Q_hvac rises with T_cab): more heat to
    ///   remove, at a cooling COP no higher (eq. 15's COP falls with the
    ///   lift T∞ − T_cab), plus P_rh > 0.
    ///
    /// One solver answers several windows of one scenario, each the same as
    /// [`solve`] with that window:
    ///
    /// ```
    /// use hvac_setpoint::physics::model::{BusModel, Scenario};
    /// use hvac_setpoint::solver::{PmvWindow, RadiantChoice, ScenarioSolver, SolveOptions, solve};
    ///
    /// let bus = BusModel::bundled();
    /// for t_amb_c in [-8.0, 33.0] {
    ///     let sc = Scenario {
    ///         t_amb_c,
    ///         dni_w_m2: if t_amb_c > 0.0 { 650.0 } else { 0.0 },
    ///         dhi_w_m2: 100.0,
    ///         sun_altitude_deg: 45.0,
    ///         passengers: 35.0,
    ///         door_open_frac: 0.1,
    ///         zeta_sh: 0.3,
    ///     };
    ///     let solver = ScenarioSolver::new(&bus, &sc)?;
    ///     for window in [PmvWindow::DEFAULT, PmvWindow::new(-1.0, 1.0)?] {
    ///         let pruned = solver.min_power(window, RadiantChoice::Auto, true)?.best;
    ///         let full = solver.min_power(window, RadiantChoice::Auto, false)?.best;
    ///         let direct = solve(&bus, &sc, window, SolveOptions::default())?.best;
    ///         let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs().max(1.0);
    ///         assert!(close(pruned.p_tot_w, full.p_tot_w) && close(full.p_tot_w, direct.p_tot_w));
    ///     }
    ///     // The wider window never costs more.
    ///     let b = solver.min_power(PmvWindow::DEFAULT, RadiantChoice::Auto, true)?.best;
    ///     let wide = solver.min_power(PmvWindow::new(-1.0, 1.0)?, RadiantChoice::Auto, true)?.best;
    ///     assert!(wide.p_tot_w < b.p_tot_w, "{t_amb_c} °C: {} vs {} W", wide.p_tot_w, b.p_tot_w);
    /// }
    /// # Ok::<(), hvac_setpoint::solver::SolveError>(())
    /// ```
    pub fn min_power(&self, window: PmvWindow, radiant: RadiantChoice, prune: bool) -> Result<Solution, SolveError> {
        let (try_off, try_on) = branches(self.model, radiant)?;
        let off = try_off.then(|| self.min_power_off(window));
        self.min_power_with_off(window, off, try_on, prune)
    }

    /// The panels-off branch of [`Self::min_power`] alone.
    pub fn min_power_off(&self, window: PmvWindow) -> Result<State, SolveError> {
        let p = self.passive(false)?;
        root::solve_branch(self.branch(false)?, &p, window)
    }

    /// [`Self::min_power`] with [`RadiantChoice::Auto`] and the panels-off
    /// branch already solved, by this solver's [`Self::min_power_off`] or
    /// by that of the same scenario on a bus that differs only in its
    /// panels (a radiant sweep): with the panels off, their size and
    /// temperature enter no term (A_rh = 0 zeroes eqs. 11 and 14, and a
    /// view fraction of 0 removes T_rh from eq. 18), so that branch is the
    /// same, bit for bit, on every bus of the sweep with the same heating
    /// (its powers follow the COP) and is solved once.
    pub fn min_power_given_off(
        &self,
        window: PmvWindow,
        off: Result<State, SolveError>,
        prune: bool,
    ) -> Result<Solution, SolveError> {
        let try_on = self.model.has_radiant_heaters();
        self.min_power_with_off(window, Some(off), try_on, prune)
    }

    fn min_power_with_off(
        &self,
        window: PmvWindow,
        off: Option<Result<State, SolveError>>,
        try_on: bool,
        prune: bool,
    ) -> Result<Solution, SolveError> {
        let skip_on = prune && matches!(&off, Some(Ok(s)) if s.p_tot_w == 0.0 || s.mode == Mode::Cooling);
        let on = (try_on && !skip_on).then(|| -> Result<State, SolveError> {
            let p = self.passive(true)?;
            root::solve_branch(self.branch(true)?, &p, window)
        });
        cheaper(off, on, Method::Root)
    }
}

/// One scenario with the panels on or off: the balance constants and the
/// passengers whose comfort counts.
pub(crate) struct Branch<'a> {
    pub model: &'a BusModel,
    pub terms: BalanceTerms,
    pub rh_on: bool,
    pub clo: f64,
    /// (view fraction to the panels, weight) of each passenger counted.
    pub passengers: Vec<(f64, f64)>,
    pub weight_sum: f64,
    /// The passengers' PMV context but for the air temperature.
    pmv_base: PmvContext,
    /// The panels' (T_rh + 273.15)⁴ (K⁴) of eq. (18).
    t_rh_k4: f64,
    /// Last clothing surface temperature of each passenger (°C), the warm
    /// start of the next PMV evaluation.
    tcl_c: std::cell::RefCell<Vec<f64>>,
    /// The last [`Self::comfort`]: (t_cab °C, t_si °C) → (PMV, T_mr °C).
    /// A search's root is asked for again by the state built on it.
    last_comfort: std::cell::Cell<[f64; 4]>,
    /// The last [`Self::comfort_at_vapour_pressure`]: (t_cab °C, t_si °C,
    /// p_a Pa) → (PMV, T_mr °C), for the same reason.
    last_humid_comfort: std::cell::Cell<[f64; 5]>,
    /// The cabin's water balance, where the bus file asks for it.
    /// (Boxed: the dry model's branch stays as small as it was.)
    pub air: Option<Box<humid::AirBalance>>,
}

impl<'a> Branch<'a> {
    pub fn new(model: &'a BusModel, sc: &Scenario, rh_on: bool) -> Self {
        Self::with_air(model, sc, rh_on, &AirOverride::default())
    }

    /// [`Self::new`] with the cabin air's inputs `air` where they are not
    /// the bus file's.
    pub fn with_air(model: &'a BusModel, sc: &Scenario, rh_on: bool, air: &AirOverride) -> Self {
        let terms = BalanceTerms::with_air(model, sc, rh_on, air);
        let passengers: Vec<(f64, f64)> = if rh_on {
            comfort_weights(sc.passengers, model.capacity())
                .map(|(i, w)| (model.spots[i].rh_view_fraction, w))
                .collect()
        } else {
            // Without panels everyone sees only the shell: one evaluation.
            vec![(0.0, 1.0)]
        };
        let weight_sum = passengers.iter().map(|p| p.1).sum();
        let tcl_c = std::cell::RefCell::new(vec![f64::NAN; passengers.len()]);
        let clo = clothing_insulation_clo(sc.t_amb_c, model.config.comfort.clo_floor)
            * model.config.comfort.clo_scale.unwrap_or(1.0);
        let c = &model.config;
        // The air temperature is set at each evaluation.
        let pmv_base = PmvContext::new(
            f64::NAN,
            c.comfort.v_cab_m_per_s,
            air.rh_cab_pct.unwrap_or(c.comfort.phi_cab_pct),
            c.passengers.met,
            clo,
            0.0,
        );
        Branch {
            model,
            terms,
            rh_on,
            clo,
            passengers,
            weight_sum,
            pmv_base,
            t_rh_k4: fourth_power_k4(terms.t_rh_k - KELVIN_OFFSET),
            tcl_c,
            last_comfort: std::cell::Cell::new([f64::NAN; 4]),
            last_humid_comfort: std::cell::Cell::new([f64::NAN; 5]),
            air: humid::AirBalance::new(model, sc, &terms, air).map(Box::new),
        }
    }

    /// Passengers' mean PMV and mean radiant temperature (°C) at a cabin air
    /// and inner-shell temperature (eqs. 17–18).
    ///
    /// The same arithmetic as evaluating, passenger by passenger,
    /// `PmvContext::new(t_cab_c, …).pmv_warm(mean_radiant_temperature_c(…))`,
    /// with what does not change across passengers or cabin temperatures
    /// computed once (the PMV terms free of t_a, the panels' T⁴, the shell's
    /// T⁴ per call), and the clothing temperatures solved
    /// [`TCL_LANES`] passengers at a time.
    pub fn comfort(&self, t_cab_c: f64, t_si_c: f64) -> (f64, f64) {
        let [c, s, pmv, tmr] = self.last_comfort.get();
        if c == t_cab_c && s == t_si_c {
            return (pmv, tmr);
        }
        let (pmv, tmr) = self.comfort_at(t_cab_c, t_si_c);
        self.last_comfort.set([t_cab_c, t_si_c, pmv, tmr]);
        (pmv, tmr)
    }

    /// [`Self::comfort`] with the panels at `t_rh_c` instead of their
    /// target (the dynamic bus, whose panels warm up and cool down); the
    /// panels' temperature does not matter with them off.
    pub fn comfort_with_panels_at(&self, t_cab_c: f64, t_si_c: f64, t_rh_c: f64) -> (f64, f64) {
        self.comfort_at_panels(t_cab_c, t_si_c, fourth_power_k4(t_rh_c))
    }

    /// [`Self::comfort_with_panels_at`] at the cabin's water vapour
    /// pressure `p_a_pa` (Pa; NaN: the bus file's fixed relative
    /// humidity): the dynamic bus with its water balance.
    pub fn comfort_with_panels_at_vapour_pressure(
        &self,
        t_cab_c: f64,
        t_si_c: f64,
        t_rh_c: f64,
        p_a_pa: f64,
    ) -> (f64, f64) {
        if p_a_pa.is_nan() {
            return self.comfort_with_panels_at(t_cab_c, t_si_c, t_rh_c);
        }
        let ctx = self.pmv_base.with_air_temperature_and_vapour_pressure(t_cab_c, p_a_pa);
        self.comfort_in(&ctx, t_si_c, fourth_power_k4(t_rh_c))
    }

    /// [`Self::comfort`] at the cabin's water vapour pressure `p_a_pa`
    /// (Pa) from the water balance; NaN (no balance) takes the bus file's
    /// fixed relative humidity.
    #[inline(never)]
    pub fn comfort_at_vapour_pressure(&self, t_cab_c: f64, t_si_c: f64, p_a_pa: f64) -> (f64, f64) {
        if p_a_pa.is_nan() {
            return self.comfort(t_cab_c, t_si_c);
        }
        let [c, s, p, pmv, tmr] = self.last_humid_comfort.get();
        if c == t_cab_c && s == t_si_c && p == p_a_pa {
            return (pmv, tmr);
        }
        let ctx = self.pmv_base.with_air_temperature_and_vapour_pressure(t_cab_c, p_a_pa);
        let (pmv, tmr) = self.comfort_in(&ctx, t_si_c, self.t_rh_k4);
        self.last_humid_comfort.set([t_cab_c, t_si_c, p_a_pa, pmv, tmr]);
        (pmv, tmr)
    }

    fn comfort_at(&self, t_cab_c: f64, t_si_c: f64) -> (f64, f64) {
        self.comfort_at_panels(t_cab_c, t_si_c, self.t_rh_k4)
    }

    fn comfort_at_panels(&self, t_cab_c: f64, t_si_c: f64, t_rh_k4: f64) -> (f64, f64) {
        let ctx = self.pmv_base.with_air_temperature(t_cab_c);
        self.comfort_in(&ctx, t_si_c, t_rh_k4)
    }

    fn comfort_in(&self, ctx: &PmvContext, t_si_c: f64, t_rh_k4: f64) -> (f64, f64) {
        let t_si_k4 = fourth_power_k4(t_si_c);
        let (mut pmv, mut tmr) = (0.0, 0.0);
        let mut tcl = self.tcl_c.borrow_mut();
        if self.passengers.len() == 1 {
            let (view, w) = self.passengers[0];
            let tcl = &mut tcl[0];
            let t_mr_c = mean_radiant_temperature_from_fourth_powers_c(t_si_k4, t_rh_k4, view);
            if !tcl.is_finite() {
                *tcl = ctx.clothing_surface_temperature_c(t_mr_c);
            }
            pmv += w * ctx.pmv_warm(t_mr_c, tcl);
            tmr += w * t_mr_c;
            return (pmv / self.weight_sum, tmr / self.weight_sum);
        }
        for (people, tcl) in self.passengers.chunks(TCL_LANES).zip(tcl.chunks_mut(TCL_LANES)) {
            let mut t_mr = [0.0; TCL_LANES];
            let t_mr = &mut t_mr[..people.len()];
            for (&(view, _), t_mr) in people.iter().zip(t_mr.iter_mut()) {
                *t_mr = mean_radiant_temperature_from_fourth_powers_c(t_si_k4, t_rh_k4, view);
            }
            // First evaluation: a cold start from the Annex D guess
            // (`clothing_surface_temperature_c`), all lanes at once.
            if tcl.iter().all(|t| !t.is_finite()) {
                tcl.fill(ctx.annex_d_tcl_guess_c());
                ctx.clothing_surface_temperatures_from_c(t_mr, tcl);
            } else {
                for (&t_mr, tcl) in t_mr.iter().zip(tcl.iter_mut()) {
                    if !tcl.is_finite() {
                        *tcl = ctx.clothing_surface_temperature_c(t_mr);
                    }
                }
            }
            ctx.clothing_surface_temperatures_from_c(t_mr, tcl);
            for ((&(_, w), &t_mr_c), &tcl) in people.iter().zip(t_mr.iter()).zip(tcl.iter()) {
                pmv += w * ctx.pmv_at_tcl(t_mr_c, tcl);
                tmr += w * t_mr_c;
            }
        }
        (pmv / self.weight_sum, tmr / self.weight_sum)
    }

    fn heat_limit(&self) -> (f64, f64, f64) {
        let h = &self.model.config.hvac;
        (
            h.q_heat_max_w.unwrap_or(f64::INFINITY),
            h.q_cool_max_w.unwrap_or(f64::INFINITY),
            h.p_rh_max_w.unwrap_or(f64::INFINITY),
        )
    }
}

/// Build the reported state from solved temperatures and heat inputs, and
/// check it against the unit's limits.
pub(crate) fn finish_state(
    b: &Branch,
    temps: Temps,
    q_hvac_w: f64,
    p_rh_w: f64,
    iterations: u32,
) -> Result<State, SolveError> {
    let mut flows = b.terms.flows(&temps);
    // With the water balance: the passengers' latent heat is not the
    // cabin air's, and the coil's latent load is the unit's too.
    let air = b.air.as_ref().map(|a| a.at(&b.terms, temps.t_cab_k, q_hvac_w, false));
    if let Some(a) = &air {
        flows.q_pass_w -= a.q_latent_pass_w;
    }
    let q_coil_latent_w = air.as_ref().map_or(0.0, |a| a.q_latent_coil_w);
    let residuals_w = balance_residuals_w(&flows, q_hvac_w, p_rh_w);
    let t_cab_c = temps.t_cab_k - KELVIN_OFFSET;
    let t_si_c = temps.t_si_k - KELVIN_OFFSET;
    let dt_k = temps.t_cab_k - b.terms.t_inf_k;
    let (pmv, t_mr_c) = match &air {
        Some(a) => b.comfort_at_vapour_pressure(t_cab_c, t_si_c, a.p_a_pa),
        None => b.comfort(t_cab_c, t_si_c),
    };
    let mode = if q_hvac_w > PASSIVE_TOLERANCE_W {
        Mode::Heating
    } else if q_hvac_w < -PASSIVE_TOLERANCE_W {
        Mode::Cooling
    } else {
        Mode::Passive
    };
    let cop = match mode {
        Mode::Heating => Some(b.model.cop.heating_cop(dt_k)),
        Mode::Cooling => Some(b.model.cop.cooling_cop(dt_k)),
        Mode::Passive => None,
    };
    // The COP applies to the coil's whole load, sensible and latent.
    let p_hvac_w = b.model.cop.electric_power_w(q_hvac_w - q_coil_latent_w, dt_k);
    let (q_heat_max, q_cool_max, p_rh_max) = b.heat_limit();
    if q_hvac_w > q_heat_max {
        return Err(SolveError::Capacity {
            what: "heating",
            needed_w: q_hvac_w,
            limit_w: q_heat_max,
        });
    }
    if -q_hvac_w > q_cool_max {
        return Err(SolveError::Capacity {
            what: "cooling",
            needed_w: -q_hvac_w,
            limit_w: q_cool_max,
        });
    }
    if b.rh_on {
        if p_rh_w < 0.0 {
            return Err(SolveError::RadiantCannotCool { p_rh_w });
        }
        if p_rh_w > p_rh_max {
            return Err(SolveError::Capacity {
                what: "the radiant heaters",
                needed_w: p_rh_w,
                limit_w: p_rh_max,
            });
        }
    }
    let t_rh_c = b.rh_on.then_some(temps.t_rh_k - KELVIN_OFFSET);
    Ok(State {
        mode,
        rh_on: b.rh_on,
        t_cab_c,
        t_rh_c,
        t_si_c,
        t_so_c: temps.t_so_k - KELVIN_OFFSET,
        t_mr_c,
        q_hvac_w,
        q_hp_w: q_hvac_w.max(0.0),
        q_ac_w: (-q_hvac_w).max(0.0),
        p_hvac_w,
        p_rh_w,
        p_tot_w: p_hvac_w + p_rh_w,
        cop,
        pmv,
        ppd: ppd_from_pmv(pmv),
        clo: b.clo,
        flows,
        v_fresh_m3_h: b.terms.v_fresh_m3_h,
        q_coil_latent_w,
        residuals_w,
        iterations,
    })
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}
