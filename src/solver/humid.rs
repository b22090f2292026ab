//! The cabin's moist air inside the solvers, where the bus file's
//! `[cabin_air]` says `humidity = "balance"`: at each state the solvers
//! evaluate, the water balance of [`crate::physics::cabin_air`] gives the
//! cabin's vapour pressure, at which the PMV is taken; the passengers'
//! latent heat leaves the cabin air's heat balance (eq. 16's cabin row gets
//! only their sensible heat), and the coil's latent load is priced with
//! the sensible one by the unit's COP.
//!
//! The fresh air's and leakage's sensible loss is part of the heat balance
//! itself ([`crate::physics::heat::BalanceTerms::exchange_loss_w`]), with
//! or without the water balance.

use serde::Serialize;

use crate::physics::cabin_air::{self, AirInputs, AirState, MET_W_PER_M2};
use crate::physics::cabin_air_config::{AirOverride, Humidity};
use crate::physics::heat::BalanceTerms;
use crate::physics::model::{BusModel, Scenario};
use crate::solver::State;

/// What the water balance of one scenario needs but the state: every
/// input of [`AirInputs`] except the cabin temperature, the unit's heat
/// and the door flow (which follows the cabin temperature, eq. 6).
#[derive(Debug, Clone)]
pub(crate) struct AirBalance {
    base: AirInputs,
    /// The ambient humidity ratio (kg/kg), the scenario's.
    w_amb: f64,
    /// The cabin's humidity ratio of the last state asked for (kg/kg;
    /// NaN before the first): where the next water balance starts, the
    /// solvers' states of one scenario being close to each other.
    last_w_cab: std::cell::Cell<f64>,
}

impl AirBalance {
    /// `None` where the bus file has no `[cabin_air]` or fixes the
    /// humidity.
    /// The unit's outdoor air is `terms.v_fresh_m3_h`; the outdoor air's
    /// humidity and pressure `air`'s where it gives them.
    pub fn new(model: &BusModel, sc: &Scenario, terms: &BalanceTerms, air: &AirOverride) -> Option<Self> {
        let a = model.config.cabin_air.as_ref()?;
        if a.humidity != Humidity::Balance {
            return None;
        }
        Self::of_section(model, sc, terms, air)
    }

    /// The balance of the `[cabin_air]` section whatever its humidity
    /// mode (the report's CO2 and flows hold in both; the dynamic bus's
    /// water and CO2 states take their terms from it).
    pub(crate) fn of_section(model: &BusModel, sc: &Scenario, terms: &BalanceTerms, air: &AirOverride) -> Option<Self> {
        let a = model.config.cabin_air.as_ref()?;
        let c = &model.config;
        let base = AirInputs {
            t_amb_c: sc.t_amb_c,
            rh_amb: air.rh_amb_pct.unwrap_or(a.rh_amb_pct) / 100.0,
            p_pa: air.p_amb_pa.unwrap_or(a.p_amb_pa),
            t_cab_c: f64::NAN,
            passengers: sc.passengers,
            met: c.passengers.met,
            // The DuBois area that q_met and met imply (eq. 1).
            a_du_m2: c.passengers.q_met_w / (c.passengers.met * MET_W_PER_M2),
            v_fresh_m3_h: terms.v_fresh_m3_h,
            v_leak_m3_h: a.leakage_m3_h,
            v_door_m3_h: f64::NAN,
            v_coil_m3_h: a.coil_air_m3_h,
            q_hvac_w: f64::NAN,
            latent_into_hvac: false,
            bypass_factor: a.bypass_factor,
            rho_kg_per_m3: c.air.rho_inf_kg_per_m3,
            c_p_j_per_kgk: c.air.c_p_air_j_per_kgk,
            co2_l_h_per_passenger: a.co2_l_h_per_passenger,
            co2_outdoor_ppm: a.co2_outdoor_ppm,
        };
        Some(AirBalance {
            w_amb: cabin_air::ambient_humidity_ratio(&base),
            base,
            last_w_cab: std::cell::Cell::new(f64::NAN),
        })
    }

    /// The cabin air at `t_cab_k` with the unit's heat `q_hvac_w`: as it
    /// is (`latent_into_hvac` false), or counting the passengers' heat as
    /// all sensible, as the dry balance of a cabin temperature gives it
    /// (true: the coil and the water are then solved together, and the
    /// state's [`AirState::q_hvac_w`] is the unit's heat).
    /// Without the report's relative humidity and dew point (see
    /// [`cabin_air::solve_with`]).
    pub fn at(&self, terms: &BalanceTerms, t_cab_k: f64, q_hvac_w: f64, latent_into_hvac: bool) -> AirState {
        let a = cabin_air::solve_from(
            &self.inputs(terms, t_cab_k, q_hvac_w, latent_into_hvac),
            self.w_amb,
            self.last_w_cab.get(),
        );
        self.last_w_cab.set(a.w_cab);
        a
    }

    /// The ambient humidity ratio (kg/kg) of the scenario.
    pub(crate) fn w_amb(&self) -> f64 {
        self.w_amb
    }

    /// The balances' inputs at `t_cab_k` with the unit's heat `q_hvac_w`
    /// (the door flow of eq. 6 at that cabin temperature).
    pub(crate) fn inputs(
        &self,
        terms: &BalanceTerms,
        t_cab_k: f64,
        q_hvac_w: f64,
        latent_into_hvac: bool,
    ) -> AirInputs {
        AirInputs {
            t_cab_c: t_cab_k - crate::physics::model::KELVIN_OFFSET,
            v_door_m3_h: door_air_m3_h(terms, t_cab_k, &self.base),
            q_hvac_w,
            latent_into_hvac,
            ..self.base
        }
    }
}

/// The door exchange of eq. (6) as a flow of outdoor air (m³/h):
/// Q_door / (ρ∞·c_p·(T_cab − T∞)) = coeff·ζ_door·√(|T_cab − T∞|/T∞)/(ρ∞·c_p).
fn door_air_m3_h(terms: &BalanceTerms, t_cab_k: f64, base: &AirInputs) -> f64 {
    let root = ((t_cab_k - terms.t_inf_k).abs() / terms.t_inf_k).sqrt();
    3600.0 * terms.door_w_per_k * root / (base.rho_kg_per_m3 * base.c_p_j_per_kgk)
}

/// The cabin air at a solved state, for the reports (`solve`'s `--json`
/// keys of the same names).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CabinAirReport {
    pub humidity: Humidity,
    /// The cabin's relative humidity (%): from the water balance, or the
    /// fixed value the PMV is taken at.
    pub rh_cab_pct: f64,
    /// CO2 in the cabin (ppm); `None` where no outdoor air enters at all.
    pub co2_ppm: Option<f64>,
    pub co2_limit_ppm: f64,
    /// All outdoor air that enters with the doors closed (m³/h): fresh air
    /// through the unit and leakage.
    pub fresh_air_m3_h: f64,
    /// The door exchange of eq. (6) as a flow of outdoor air (m³/h).
    pub door_air_m3_h: f64,
    /// The coil's latent load (W), which the unit's COP prices with the
    /// sensible; 0 with the humidity fixed.
    pub q_latent_w: f64,
    /// The passengers' latent heat (W), outside the cabin air's heat
    /// balance; 0 with the humidity fixed (all their heat sensible).
    pub q_latent_pass_w: f64,
    /// Water condensing on the windows (kg/h): the cabin saturated.
    pub window_condensate_kg_h: f64,
    /// The water balance's residual (kg/s) and the largest of its terms,
    /// the CO2 balance's residual (m³/h): how well they close.
    pub water_residual_kg_s: f64,
    pub water_scale_kg_s: f64,
    pub co2_residual_m3_h: f64,
}

/// The cabin air at `state` (its unit's outdoor air, the bus file's
/// outdoor humidity); `None` without the bus file's `[cabin_air]`.
pub fn report(model: &BusModel, sc: &Scenario, state: &State) -> Option<CabinAirReport> {
    report_with_air(model, sc, state, &AirOverride::default())
}

/// [`report`] with the outdoor air's humidity and pressure `outdoor`'s
/// where it gives them (the state's flow whatever `outdoor` says).
pub fn report_with_air(
    model: &BusModel,
    sc: &Scenario,
    state: &State,
    outdoor: &AirOverride,
) -> Option<CabinAirReport> {
    let cfg = model.config.cabin_air.as_ref()?;
    let outdoor = outdoor.with_fresh_air(state.v_fresh_m3_h);
    let terms = BalanceTerms::with_air(model, sc, state.rh_on, &outdoor);
    let air = AirBalance::of_section(model, sc, &terms, &outdoor)?;
    let t_cab_k = state.t_cab_c + crate::physics::model::KELVIN_OFFSET;
    let a = cabin_air::solve(&air.inputs(&terms, t_cab_k, state.q_hvac_w, false));
    let balance = cfg.humidity == Humidity::Balance;
    Some(CabinAirReport {
        humidity: cfg.humidity,
        rh_cab_pct: if balance {
            a.rh_cab_pct
        } else {
            outdoor.rh_cab_pct.unwrap_or(model.config.comfort.phi_cab_pct)
        },
        co2_ppm: a.co2_ppm,
        co2_limit_ppm: cfg.co2_limit_ppm,
        fresh_air_m3_h: air.base.v_fresh_m3_h + air.base.v_leak_m3_h,
        door_air_m3_h: door_air_m3_h(&terms, t_cab_k, &air.base),
        q_latent_w: if balance { a.q_latent_coil_w } else { 0.0 },
        q_latent_pass_w: if balance { a.q_latent_pass_w } else { 0.0 },
        window_condensate_kg_h: if balance { 3600.0 * a.m_window_kg_s } else { 0.0 },
        water_residual_kg_s: a.water_residual_kg_s,
        water_scale_kg_s: a
            .m_pass_kg_s
            .max(a.m_exchange_kg_s.abs())
            .max(a.m_coil_kg_s)
            .max(a.m_window_kg_s),
        co2_residual_m3_h: a.co2_residual_m3_h,
    })
}
