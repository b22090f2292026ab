//! The cabin air as moist air with CO2: the steady-state water and CO2
//! balances of the cabin, with outdoor air entering through the unit
//! (fresh air), through the shell (leakage) and through the doors (the
//! exchange of eq. 6), the passengers' vapour from the evaporative terms
//! of Fanger's heat balance (EN ISO 7730:2005 clause 4, eq. 1), and the
//! evaporator coil's dehumidification by the bypass-factor /
//! apparatus-dew-point model (ASHRAE Fundamentals; EnergyPlus's DX coil,
//! Engineering Reference "Single-speed electric DX air cooling coil").
//!
//! What the paper's model leaves out, and what this adds on top of the
//! same heat balance (eq. 16):
//! - the fresh and leakage air's sensible load, ρ∞·c_p·V·(T_cab − T∞), a
//!   term of the cabin row like the door loss ([`ventilation_w_per_k`]);
//! - the passengers' latent heat: Fanger's diffusion through the skin,
//!   E_d = 3.05e-3·(5733 − 6.99·(M − W) − p_a), regulatory sweating at
//!   comfort, E_sw = 0.42·((M − W) − 58.15), and latent respiration,
//!   E_re = 1.7e-5·M·(5867 − p_a) (W/m², p_a in Pa), times the DuBois area
//!   that the bus file's q_met and met imply; this part of q_met leaves as
//!   vapour, the rest stays sensible;
//! - the coil's latent load, the condensed water times h_fg, which the
//!   unit's COP applies to with the sensible (the total coil load).
//!
//! The water balance of the cabin (kg/s, dry-air mass flows ṁ),
//! m_pass(p_a) + (ṁ_fresh + ṁ_leak + ṁ_door)·(w∞ − w_cab) − m_coil = 0,
//! has one root in w_cab (the left side falls as w_cab rises) and is solved
//! to machine precision; the CO2 balance,
//! G·N + (V_fresh + V_leak + V_door)·(C∞ − C_cab) = 0, is linear.
//! Cabin air above saturation cannot be a steady state: where no air
//! exchange takes the water away, the excess condenses on the windows and
//! is reported as such ([`AirState::m_window_kg_s`]), so the balance still
//! closes.
//!
//! Latent heats use one h_fg ([`H_FG_J_PER_KG`]) for evaporation and
//! condensation alike, so the energy balance with latent terms closes
//! exactly when the water balance does.

use serde::Serialize;

use crate::physics::psychro;

/// Latent heat of water (J/kg) at 20 °C (ASHRAE 2017 Fundamentals ch. 1
/// Table 3: h_g − h_f = 2,453.5 kJ/kg), for every latent term here.
pub const H_FG_J_PER_KG: f64 = 2_453_500.0;

/// One met (W/m²), EN ISO 7730:2005 clause 3.
pub const MET_W_PER_M2: f64 = 58.15;

/// The passengers' latent heat per person (W) at cabin vapour pressure
/// `p_a_pa`, metabolic rate `met`, and DuBois area `a_du_m2`: Fanger's
/// E_d + E_sw + E_re of EN ISO 7730:2005 eq. (1), with no mechanical work.
/// E_sw is the comfort sweat rate and only counts above 1 met; E_d and
/// E_re fall with the cabin's humidity and are floored at 0.
///
/// ```
/// use hvac_setpoint::physics::cabin_air::latent_heat_per_passenger_w;
///
/// // 1.2 met, 1.79 m², p_a = 1,000 Pa: (12.95 + 4.88 + 5.77) W/m² · 1.79 m² = 42.3 W,
/// // ASHRAE's 45 W latent for seated, very light work (Fundamentals ch. 18 Table 1).
/// let q = latent_heat_per_passenger_w(1000.0, 1.2, 1.79);
/// assert!((q - 42.3).abs() < 0.1, "{q}");
/// ```
pub fn latent_heat_per_passenger_w(p_a_pa: f64, met: f64, a_du_m2: f64) -> f64 {
    let m = met * MET_W_PER_M2;
    let e_d = (3.05e-3 * (5733.0 - 6.99 * m - p_a_pa)).max(0.0);
    let e_sw = (0.42 * (m - MET_W_PER_M2)).max(0.0);
    let e_re = (1.7e-5 * m * (5867.0 - p_a_pa)).max(0.0);
    (e_d + e_sw + e_re) * a_du_m2
}

/// d(latent per passenger)/d p_a (W/Pa), where the terms are not floored.
fn latent_slope_w_per_pa(p_a_pa: f64, met: f64, a_du_m2: f64) -> f64 {
    let m = met * MET_W_PER_M2;
    let mut s = 0.0;
    if 5733.0 - 6.99 * m - p_a_pa > 0.0 {
        s -= 3.05e-3;
    }
    if 5867.0 - p_a_pa > 0.0 {
        s -= 1.7e-5 * m;
    }
    s * a_du_m2
}

/// The fresh air and leakage's sensible conductance (W/K):
/// ρ∞·c_p·(V_fresh + V_leak)/3600, the same air properties as eq. (6).
pub fn ventilation_w_per_k(rho_kg_per_m3: f64, c_p_j_per_kgk: f64, v_m3_h: f64) -> f64 {
    rho_kg_per_m3 * c_p_j_per_kgk * v_m3_h / 3600.0
}

/// What the balances need (flows in m³/h of outdoor air at ρ∞).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirInputs {
    pub t_amb_c: f64,
    /// Ambient relative humidity (0…1).
    pub rh_amb: f64,
    pub p_pa: f64,
    pub t_cab_c: f64,
    pub passengers: f64,
    pub met: f64,
    pub a_du_m2: f64,
    /// Outdoor air through the unit, mixed with the return air before the
    /// coil.
    pub v_fresh_m3_h: f64,
    /// Outdoor air through the shell with the doors closed.
    pub v_leak_m3_h: f64,
    /// The door exchange of eq. (6) as an air flow.
    pub v_door_m3_h: f64,
    /// Air through the coil (return plus fresh).
    pub v_coil_m3_h: f64,
    /// The unit's sensible heat into the air it treats, Q_hvac (W): < 0
    /// cools (and may condense), ≥ 0 heats or idles (no condensation).
    /// With [`AirInputs::latent_into_hvac`], the value that counts all of
    /// the passengers' heat as sensible (the dry balance's).
    pub q_hvac_w: f64,
    /// The passengers' latent heat leaves the cabin air's heat balance, so
    /// the unit's heat is `q_hvac_w` plus it (the root solver, which finds
    /// Q_hvac from the dry balance at a cabin temperature): the coil and
    /// the water balance are then solved together. Without it, `q_hvac_w`
    /// is the unit's heat as it is.
    pub latent_into_hvac: bool,
    /// Coil bypass factor (0…1).
    pub bypass_factor: f64,
    /// Air density ρ∞ (kg/m³) and specific heat (J/kg·K) of eq. (6).
    pub rho_kg_per_m3: f64,
    pub c_p_j_per_kgk: f64,
    /// CO2 per passenger (L/h) and outdoors (ppm).
    pub co2_l_h_per_passenger: f64,
    pub co2_outdoor_ppm: f64,
}

/// The coil's air states and loads, when it cools.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CoilState {
    pub t_in_c: f64,
    pub w_in: f64,
    pub t_out_c: f64,
    pub w_out: f64,
    /// Apparatus dew point (°C): where the coil line meets saturation.
    pub t_adp_c: f64,
    /// Whether water condenses (w at the ADP below the inlet's).
    pub wet: bool,
    /// Sensible heat ratio: sensible / (sensible + latent).
    pub shr: f64,
}

/// The solved cabin air.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AirState {
    /// Humidity ratio of the cabin air (kg/kg).
    pub w_cab: f64,
    pub rh_cab_pct: f64,
    pub p_a_pa: f64,
    pub t_dew_c: Option<f64>,
    /// Ambient humidity ratio (kg/kg).
    pub w_amb: f64,
    /// CO2 in the cabin (ppm); `None` when no outdoor air enters at all.
    pub co2_ppm: Option<f64>,
    /// Vapour from the passengers (kg/s) and its heat (W).
    pub m_pass_kg_s: f64,
    pub q_latent_pass_w: f64,
    /// Water condensed on the coil (kg/s) and the latent load it adds to
    /// the unit (W).
    pub m_coil_kg_s: f64,
    pub q_latent_coil_w: f64,
    /// Water condensing on the windows (kg/s): > 0 only where the cabin
    /// would otherwise be supersaturated.
    pub m_window_kg_s: f64,
    /// Water carried out by the air exchange (kg/s; < 0 brings water in).
    pub m_exchange_kg_s: f64,
    /// The water balance's residual (kg/s): generation − exchange − coil −
    /// windows.
    pub water_residual_kg_s: f64,
    /// The CO2 balance's residual (m³/h).
    pub co2_residual_m3_h: f64,
    pub coil: Option<CoilState>,
    /// The unit's sensible heat at this state (W): `q_hvac_w` of the
    /// inputs, plus the passengers' latent heat with `latent_into_hvac`.
    pub q_hvac_w: f64,
}

/// The coil at cabin humidity `w_cab`: inlet mixed from return and fresh
/// air, outlet from the unit's sensible heat, the ADP on the coil line
/// (T_out = BF·T_in + (1 − BF)·T_adp), and the outlet humidity by the same
/// bypass factor where the ADP is below the inlet's dew point.
fn coil(inp: &AirInputs, q_hvac_w: f64, w_cab: f64, w_amb: f64) -> (f64, Option<CoilState>) {
    if q_hvac_w >= 0.0 || inp.v_coil_m3_h <= 0.0 {
        return (0.0, None);
    }
    let fresh = (inp.v_fresh_m3_h / inp.v_coil_m3_h).clamp(0.0, 1.0);
    let t_in = fresh * inp.t_amb_c + (1.0 - fresh) * inp.t_cab_c;
    let w_in = fresh * w_amb + (1.0 - fresh) * w_cab;
    let m_coil = inp.rho_kg_per_m3 * inp.v_coil_m3_h / 3600.0;
    let t_out = t_in + q_hvac_w / (m_coil * inp.c_p_j_per_kgk);
    let bf = inp.bypass_factor;
    let t_adp = (t_out - bf * t_in) / (1.0 - bf);
    let w_adp = psychro::saturation_humidity_ratio(t_adp.max(psychro::T_MIN_C), inp.p_pa);
    let (wet, w_out) = if w_adp < w_in {
        (true, bf * w_in + (1.0 - bf) * w_adp)
    } else {
        (false, w_in)
    };
    let m_cond = m_coil * (w_in - w_out);
    let q_lat = m_cond * H_FG_J_PER_KG;
    let q_sens = -q_hvac_w;
    let state = CoilState {
        t_in_c: t_in,
        w_in,
        t_out_c: t_out,
        w_out,
        t_adp_c: t_adp,
        wet,
        shr: q_sens / (q_sens + q_lat),
    };
    (m_cond, Some(state))
}

/// Solve the cabin's water and CO2 balances.
///
/// A summer hour: 30 °C and 60 % outside, 50 passengers, 15 m³/h fresh
/// air each, the unit removing 12 kW sensible: the coil condenses, the
/// cabin stays below the outdoor humidity, and both balances close.
///
/// ```
/// use hvac_setpoint::physics::cabin_air::{AirInputs, solve};
///
/// let inp = AirInputs {
///     t_amb_c: 30.0, rh_amb: 0.6, p_pa: 101_325.0, t_cab_c: 24.0,
///     passengers: 50.0, met: 1.2, a_du_m2: 1.79,
///     v_fresh_m3_h: 750.0, v_leak_m3_h: 50.0, v_door_m3_h: 300.0,
///     v_coil_m3_h: 6000.0, q_hvac_w: -12_000.0, bypass_factor: 0.1,
///     latent_into_hvac: false, rho_kg_per_m3: 1.25, c_p_j_per_kgk: 1005.0,
///     co2_l_h_per_passenger: 17.0, co2_outdoor_ppm: 420.0,
/// };
/// let a = solve(&inp);
/// assert!(a.coil.unwrap().wet && a.w_cab < a.w_amb);
/// assert!(a.water_residual_kg_s.abs() < 1e-9 * a.m_pass_kg_s);
/// // 50 · 17 L/h over 1,100 m³/h of outdoor air: +773 ppm.
/// assert!((a.co2_ppm.unwrap() - (420.0 + 1e6 * 0.85 / 1100.0)).abs() < 1e-6);
/// ```
pub fn solve(inp: &AirInputs) -> AirState {
    let w_amb = ambient_humidity_ratio(inp);
    let mut a = solve_with(inp, w_amb);
    a.rh_cab_pct = 100.0 * psychro::relative_humidity(inp.t_cab_c, a.w_cab, inp.p_pa);
    a.t_dew_c = psychro::dew_point_c(a.p_a_pa);
    a
}

/// The ambient humidity ratio (kg/kg) of the inputs: constant over a
/// scenario, so a caller solving many states of one may keep it.
pub fn ambient_humidity_ratio(inp: &AirInputs) -> f64 {
    psychro::humidity_ratio(inp.t_amb_c, inp.rh_amb.clamp(0.0, 1.0), inp.p_pa)
}

/// [`solve`] with the ambient humidity ratio `w_amb` given, and without
/// what only a report needs: `rh_cab_pct` and `t_dew_c` are NaN and
/// `None` (the solvers' inner loop, which needs the vapour pressure and
/// the latent heats only).
pub fn solve_with(inp: &AirInputs, w_amb: f64) -> AirState {
    solve_from(inp, w_amb, f64::NAN)
}

/// The humidity ratio of a sealed, empty cabin: no vapour in or out, so
/// the balance holds at any humidity the coil leaves alone and does not
/// fix it. Taken as the limit of a vanishing exchange (whatever the
/// search's guess, so the same state is the same answer): the outdoor
/// air's humidity `w_out`, or, where the coil would condense at it, the
/// highest humidity at which it does not (f = −coil is 0 below it and
/// negative above). Out of line: the solvers' loop never comes here.
#[cold]
#[inline(never)]
fn sealed_empty_humidity(f: &dyn Fn(f64) -> f64, coil_off: bool, w_out: f64) -> f64 {
    if coil_off || f(w_out) >= 0.0 {
        return w_out;
    }
    let (mut lo, mut hi) = (0.0, w_out);
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if f(mid) >= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// [`solve_with`] with the cabin's humidity ratio searched from
/// `w_guess` (kg/kg; NaN: from the outdoor air's), e.g. the root of a
/// nearby state of the same scenario: the same root, in fewer steps.
pub fn solve_from(inp: &AirInputs, w_amb: f64, w_guess: f64) -> AirState {
    let p = inp.p_pa;
    let v_out = outdoor_air_m3_h(inp);
    let m_ex = inp.rho_kg_per_m3 * v_out / 3600.0;
    let n = inp.passengers.max(0.0);
    let vapour = |w: f64| passenger_vapour_kg_s(inp, w);
    // The unit's heat at cabin humidity w: the passengers' latent heat
    // (vapour · h_fg) is what the cabin air's heat balance no longer gets.
    let q_at = |w: f64| {
        if inp.latent_into_hvac {
            inp.q_hvac_w + vapour(w) * H_FG_J_PER_KG
        } else {
            inp.q_hvac_w
        }
    };
    // f(w) = generation + exchange − coil: decreasing in w (more vapour
    // in the air gives less latent heat, so a colder coil as well).
    // The coil condenses nothing while the unit heats or idles (the
    // latent heat only adds to q_hvac_w): no coil term, and no slope of it.
    let coil_off = inp.q_hvac_w >= 0.0 || inp.v_coil_m3_h <= 0.0;
    let f = |w: f64| {
        let g = vapour(w) + m_ex * (w_amb - w);
        if coil_off {
            g
        } else {
            g - coil(inp, q_at(w), w, w_amb).0
        }
    };
    let w_sat = psychro::saturation_humidity_ratio(inp.t_cab_c.clamp(psychro::T_MIN_C, psychro::T_MAX_C), p);
    // With the coil dry the balance has a closed form (the solvers' heating
    // states, most of a year's hours): no root search.
    if coil_off
        && (m_ex > 0.0 || n > 0.0)
        && let Some(w) = dry_coil_humidity(inp, w_amb, m_ex, n)
    {
        let solved = if w < w_sat { (w, 0.0) } else { (w_sat, f(w_sat)) };
        return finish(inp, w_amb, v_out, m_ex, solved);
    }
    // A guess below saturation where f < 0 already says the root is below
    // it (f decreases): no need to look at saturated air.
    let f_guess = (w_guess > 0.0 && w_guess < w_sat).then(|| f(w_guess));
    let f_sat = if f_guess.is_some_and(|v| v < 0.0) {
        -1.0
    } else {
        f(w_sat)
    };
    let (w_cab, m_window) = if m_ex == 0.0 && n == 0.0 {
        (sealed_empty_humidity(&f, coil_off, w_amb.min(w_sat)), 0.0)
    } else if f_sat >= 0.0 {
        // Even saturated air cannot carry the water away: the rest
        // condenses on the windows.
        (w_sat, f_sat)
    } else {
        let start = Start { w_guess, w_amb, m_ex };
        (root_decreasing(&f, &q_at, coil_off, 0.0, w_sat, inp, start, n), 0.0)
    };
    finish(inp, w_amb, v_out, m_ex, (w_cab, m_window))
}

/// The cabin's humidity ratio where the coil is dry, in closed form: with
/// the passengers' latent heat linear in the vapour pressure (ISO 7730's
/// diffusion and respiration terms, neither floored) and
/// p_a = p·w/(ε + w), the balance G0 − G1·p_a(w) + ṁ_ex·(w∞ − w) = 0 times
/// (ε + w) is the quadratic ṁ_ex·w² + (ṁ_ex·ε + G1·p − K)·w − K·ε = 0,
/// K = G0 + ṁ_ex·w∞, whose positive root is taken in the form that does
/// not cancel. `None` where a term is floored at the root (the root search
/// then takes over).
fn dry_coil_humidity(inp: &AirInputs, w_amb: f64, m_ex: f64, n: f64) -> Option<f64> {
    let m = inp.met * MET_W_PER_M2;
    let e_sw = (0.42 * (m - MET_W_PER_M2)).max(0.0);
    let per_w = n * inp.a_du_m2 / H_FG_J_PER_KG;
    let g0 = per_w * (3.05e-3 * (5733.0 - 6.99 * m) + e_sw + 1.7e-5 * m * 5867.0);
    let g1 = per_w * (3.05e-3 + 1.7e-5 * m);
    let (p, eps) = (inp.p_pa, psychro::MOLAR_RATIO);
    let k = g0 + m_ex * w_amb;
    let b = m_ex * eps + g1 * p - k;
    let w = if m_ex > 0.0 {
        let d = (b * b + 4.0 * m_ex * k * eps).sqrt();
        if b > 0.0 {
            2.0 * k * eps / (b + d)
        } else {
            (d - b) / (2.0 * m_ex)
        }
    } else {
        k * eps / b
    };
    let p_a = psychro::vapour_pressure_from_humidity_ratio(w, p);
    let unfloored = 5733.0 - 6.99 * m - p_a > 0.0 && 5867.0 - p_a > 0.0;
    (w.is_finite() && w > 0.0 && unfloored).then_some(w)
}

/// The air state at the solved cabin humidity ratio `w_cab` (and the water
/// condensing on the windows, kg/s).
fn finish(inp: &AirInputs, w_amb: f64, v_out: f64, m_ex: f64, (w_cab, m_window): (f64, f64)) -> AirState {
    let p = inp.p_pa;
    let q_hvac_w = if inp.latent_into_hvac {
        inp.q_hvac_w + passenger_vapour_kg_s(inp, w_cab) * H_FG_J_PER_KG
    } else {
        inp.q_hvac_w
    };
    let (m_coil, coil_state) = coil(inp, q_hvac_w, w_cab, w_amb);
    let m_pass = passenger_vapour_kg_s(inp, w_cab);
    let m_exchange = m_ex * (w_cab - w_amb);
    let p_a = psychro::vapour_pressure_from_humidity_ratio(w_cab, p);
    let g_m3_h = co2_generation_m3_h(inp);
    let co2 = (v_out > 0.0).then(|| inp.co2_outdoor_ppm + 1e6 * g_m3_h / v_out);
    let co2_residual = match co2 {
        Some(c) => g_m3_h + v_out * (inp.co2_outdoor_ppm - c) * 1e-6,
        None => 0.0,
    };
    AirState {
        w_cab,
        rh_cab_pct: f64::NAN,
        p_a_pa: p_a,
        t_dew_c: None,
        w_amb,
        co2_ppm: co2,
        m_pass_kg_s: m_pass,
        q_latent_pass_w: m_pass * H_FG_J_PER_KG,
        m_coil_kg_s: m_coil,
        q_latent_coil_w: m_coil * H_FG_J_PER_KG,
        m_window_kg_s: m_window,
        m_exchange_kg_s: m_exchange,
        water_residual_kg_s: m_pass - m_exchange - m_coil - m_window,
        co2_residual_m3_h: co2_residual,
        coil: coil_state,
        q_hvac_w,
    }
}

/// All outdoor air that enters the cabin (m³/h at ρ∞): fresh air,
/// leakage and the door exchange, the flow both balances exchange.
pub fn outdoor_air_m3_h(inp: &AirInputs) -> f64 {
    inp.v_fresh_m3_h + inp.v_leak_m3_h + inp.v_door_m3_h
}

/// The passengers' CO2 (m³/h): G·N.
pub fn co2_generation_m3_h(inp: &AirInputs) -> f64 {
    inp.passengers.max(0.0) * inp.co2_l_h_per_passenger / 1000.0
}

/// The passengers' vapour (kg/s) at cabin humidity ratio `w`: their
/// latent heat at its vapour pressure over h_fg.
fn passenger_vapour_kg_s(inp: &AirInputs, w: f64) -> f64 {
    let p_a = psychro::vapour_pressure_from_humidity_ratio(w, inp.p_pa);
    inp.passengers.max(0.0) * latent_heat_per_passenger_w(p_a, inp.met, inp.a_du_m2) / H_FG_J_PER_KG
}

/// The water balance's terms at a cabin humidity ratio that need not be
/// the steady one (the dynamic bus's state): what [`solve`] drives to
/// zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaterRates {
    /// Vapour from the passengers (kg/s).
    pub m_pass_kg_s: f64,
    /// Water carried out by the air exchange (kg/s; < 0 brings water in).
    pub m_exchange_kg_s: f64,
    /// Water condensed on the coil (kg/s).
    pub m_coil_kg_s: f64,
    /// Net water into the cabin air, m_pass − m_exchange − m_coil (kg/s).
    pub net_kg_s: f64,
    /// d(net)/dw (kg/s per kg/kg, ≤ 0): the passengers' analytic slope,
    /// the exchange's, the coil's by a difference (as the steady state's
    /// root search takes it).
    pub slope_kg_s: f64,
}

/// The water balance's terms at cabin humidity ratio `w_cab` (kg/kg), the
/// unit's heat `inp.q_hvac_w` as it is (`latent_into_hvac` is ignored):
/// the same generation, exchange and coil as [`solve`]'s balance, whose
/// root is where `net_kg_s` is 0.
pub fn water_rates(inp: &AirInputs, w_amb: f64, w_cab: f64) -> WaterRates {
    let m_ex = inp.rho_kg_per_m3 * outdoor_air_m3_h(inp) / 3600.0;
    let m_pass = passenger_vapour_kg_s(inp, w_cab);
    let coil_off = inp.q_hvac_w >= 0.0 || inp.v_coil_m3_h <= 0.0;
    let m_coil = if coil_off {
        0.0
    } else {
        coil(inp, inp.q_hvac_w, w_cab, w_amb).0
    };
    let p_a = psychro::vapour_pressure_from_humidity_ratio(w_cab, inp.p_pa);
    let dpa_dw = inp.p_pa * psychro::MOLAR_RATIO / (psychro::MOLAR_RATIO + w_cab).powi(2);
    let d_gen = inp.passengers.max(0.0) * latent_slope_w_per_pa(p_a, inp.met, inp.a_du_m2) * dpa_dw / H_FG_J_PER_KG;
    let d_coil = if coil_off {
        0.0
    } else {
        let h = 1e-9_f64.max(w_cab * 1e-7);
        (coil(inp, inp.q_hvac_w, w_cab + h, w_amb).0 - m_coil) / h
    };
    let m_exchange = m_ex * (w_cab - w_amb);
    WaterRates {
        m_pass_kg_s: m_pass,
        m_exchange_kg_s: m_exchange,
        m_coil_kg_s: m_coil,
        net_kg_s: m_pass - m_exchange - m_coil,
        slope_kg_s: (d_gen - m_ex - d_coil).min(0.0),
    }
}

/// Where [`root_decreasing`] starts: a guess, else the balance linearised
/// at the outdoor humidity w∞ with the exchange's ṁ_ex.
struct Start {
    w_guess: f64,
    w_amb: f64,
    m_ex: f64,
}

/// The root of a decreasing `f` on [lo, hi] with f(lo) > 0 > f(hi):
/// Newton steps on the smooth parts (the coil's wet/dry switch is a kink),
/// kept inside a shrinking bracket, to the last bit.
#[allow(clippy::too_many_arguments)]
fn root_decreasing(
    f: &dyn Fn(f64) -> f64,
    q_at: &dyn Fn(f64) -> f64,
    coil_off: bool,
    mut lo: f64,
    mut hi: f64,
    inp: &AirInputs,
    start: Start,
    n: f64,
) -> f64 {
    let Start { w_guess, w_amb, m_ex } = start;
    // From the guess, or from the balance linearised at the outdoor
    // humidity: f(w) ≈ f(w∞) − ṁ_ex·(w − w∞).
    let mut w = if w_guess > lo && w_guess < hi {
        w_guess
    } else if m_ex > 0.0 {
        (w_amb + f(w_amb) / m_ex).clamp(lo, hi)
    } else {
        0.5 * (lo + hi)
    };
    for _ in 0..200 {
        let fw = f(w);
        if fw == 0.0 {
            return w;
        }
        if fw > 0.0 {
            lo = w;
        } else {
            hi = w;
        }
        // Slope: generation (via p_a), exchange, and the coil by a
        // difference (it has no closed form across the wet/dry switch).
        let p = inp.p_pa;
        let p_a = psychro::vapour_pressure_from_humidity_ratio(w, p);
        let dpa_dw = p * psychro::MOLAR_RATIO / (psychro::MOLAR_RATIO + w).powi(2);
        let d_gen = n * latent_slope_w_per_pa(p_a, inp.met, inp.a_du_m2) * dpa_dw / H_FG_J_PER_KG;
        let d_coil = if coil_off {
            0.0
        } else {
            let h = 1e-9_f64.max(w * 1e-7);
            (coil(inp, q_at(w + h), w + h, w_amb).0 - coil(inp, q_at(w), w, w_amb).0) / h
        };
        let slope = d_gen - m_ex - d_coil;
        let mut next = if slope < 0.0 { w - fw / slope } else { f64::NAN };
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - w).abs() <= 4.0 * f64::EPSILON * w.abs().max(1e-12) || hi - lo <= f64::EPSILON * hi {
            return next;
        }
        w = next;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn base() -> AirInputs {
        AirInputs {
            t_amb_c: -10.0,
            rh_amb: 0.8,
            p_pa: psychro::P_STD_PA,
            t_cab_c: 20.0,
            passengers: 80.0,
            met: 1.2,
            a_du_m2: 1.79,
            v_fresh_m3_h: 80.0 * 15.0,
            v_leak_m3_h: 0.0,
            v_door_m3_h: 0.0,
            v_coil_m3_h: 6000.0,
            q_hvac_w: 10_000.0,
            latent_into_hvac: false,
            bypass_factor: 0.1,
            rho_kg_per_m3: 1.25,
            c_p_j_per_kgk: 1005.0,
            co2_l_h_per_passenger: 17.0,
            co2_outdoor_ppm: 420.0,
        }
    }

    #[test]
    fn winter_cabin_humidity_falls_with_fresh_air() {
        // −10 °C / 80 %, 80 passengers: 10 → 20 m³/h each takes the cabin
        // from about 43 % to 26 % RH at 20 °C.
        let rh = |per: f64| {
            solve(&AirInputs {
                v_fresh_m3_h: 80.0 * per,
                ..base()
            })
            .rh_cab_pct
        };
        let (ten, twenty) = (rh(10.0), rh(20.0));
        assert!(ten > twenty, "{ten} {twenty}");
        assert!((35.0..50.0).contains(&ten), "{ten}");
        assert!((20.0..32.0).contains(&twenty), "{twenty}");
    }

    #[test]
    fn no_air_exchange_condenses_on_the_windows() {
        let a = solve(&AirInputs {
            v_fresh_m3_h: 0.0,
            ..base()
        });
        assert!(a.m_window_kg_s > 0.0);
        assert!((a.rh_cab_pct - 100.0).abs() < 1e-9);
        assert_eq!(a.co2_ppm, None);
        assert!(a.water_residual_kg_s.abs() < 1e-15);
    }

    #[test]
    fn a_sealed_empty_cabin_has_one_humidity_whatever_the_guess() {
        // No passengers, no outdoor air: the balance alone leaves the
        // humidity open; the answer is the limit of a vanishing exchange.
        let sealed = |q_hvac_w: f64, t_amb_c: f64, rh_amb: f64| AirInputs {
            passengers: 0.0,
            v_fresh_m3_h: 0.0,
            t_amb_c,
            rh_amb,
            t_cab_c: 24.0,
            q_hvac_w,
            ..base()
        };
        for inp in [
            sealed(5_000.0, -10.0, 0.8),
            sealed(-6_000.0, 30.0, 0.7),
            sealed(-500.0, 25.0, 0.3),
        ] {
            let w_amb = ambient_humidity_ratio(&inp);
            let answers: Vec<f64> = [f64::NAN, 1e-4, 5e-3, 1.5e-2]
                .iter()
                .map(|&g| solve_from(&inp, w_amb, g).w_cab)
                .collect();
            assert!(answers.iter().all(|&w| w == answers[0]), "{answers:?}");
            let w = answers[0];
            assert!(w <= w_amb + 1e-15, "{w} vs {w_amb}");
            let a = solve_from(&inp, w_amb, f64::NAN);
            assert!(a.water_residual_kg_s.abs() < 1e-12, "{}", a.water_residual_kg_s);
            if inp.q_hvac_w >= 0.0 {
                assert_eq!(w, w_amb);
            }
        }
    }

    #[test]
    fn a_dry_coil_condenses_nothing() {
        // Cooling a dry desert cabin only a little: the ADP stays above the
        // inlet's dew point.
        let a = solve(&AirInputs {
            t_amb_c: 40.0,
            rh_amb: 0.1,
            t_cab_c: 26.0,
            passengers: 10.0,
            q_hvac_w: -3000.0,
            ..base()
        });
        let c = a.coil.unwrap();
        assert!(!c.wet && a.m_coil_kg_s == 0.0 && c.shr == 1.0, "{c:?}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// With the coil dry, the closed form is the root search's root.
        #[test]
        fn the_dry_coil_closed_form_is_the_root(
            t_amb in -30.0..30.0f64, rh_amb in 0.0..1.0f64, t_cab in 10.0..32.0f64,
            n in 0.0..160.0f64, fresh in 0.0..3000.0f64, door in 0.0..2000.0f64,
            q in 0.0..30_000.0f64,
        ) {
            let inp = AirInputs {
                t_amb_c: t_amb, rh_amb, t_cab_c: t_cab, passengers: n,
                v_fresh_m3_h: fresh, v_door_m3_h: door, q_hvac_w: q, ..base()
            };
            let w_amb = ambient_humidity_ratio(&inp);
            let m_ex = inp.rho_kg_per_m3 * outdoor_air_m3_h(&inp) / 3600.0;
            prop_assume!(m_ex > 0.0 || n > 0.0);
            let f = |w: f64| passenger_vapour_kg_s(&inp, w) + m_ex * (w_amb - w);
            let w_sat = psychro::saturation_humidity_ratio(t_cab, inp.p_pa);
            prop_assume!(f(w_sat) < 0.0);
            let start = Start { w_guess: f64::NAN, w_amb, m_ex };
            let searched = root_decreasing(&f, &|_| q, true, 0.0, w_sat, &inp, start, n);
            let closed = dry_coil_humidity(&inp, w_amb, m_ex, n).expect("no term floored");
            prop_assert!((closed - searched).abs() <= 1e-12 * searched.max(1e-9),
                "closed form {closed}, root search {searched}");
        }

        #[test]
        fn balances_close(
            t_amb in -30.0..45.0f64, rh_amb in 0.0..1.0f64, t_cab in 10.0..32.0f64,
            n in 0.0..160.0f64, fresh in 0.0..3000.0f64, leak in 0.0..200.0f64,
            door in 0.0..2000.0f64, q in -40_000.0..30_000.0f64, bf in 0.02..0.3f64,
            latent in proptest::bool::ANY,
        ) {
            let a = solve(&AirInputs {
                t_amb_c: t_amb, rh_amb, t_cab_c: t_cab, passengers: n,
                v_fresh_m3_h: fresh, v_leak_m3_h: leak, v_door_m3_h: door,
                q_hvac_w: q, bypass_factor: bf, latent_into_hvac: latent, ..base()
            });
            // The unit's heat is the one the coil saw.
            let expected_q = if latent { q + a.q_latent_pass_w } else { q };
            prop_assert!((a.q_hvac_w - expected_q).abs() <= 1e-9 * q.abs().max(1.0));
            let scale = a.m_pass_kg_s.abs() + a.m_exchange_kg_s.abs() + a.m_coil_kg_s + a.m_window_kg_s;
            prop_assert!(a.water_residual_kg_s.abs() <= 1e-9 * scale.max(1e-12),
                "water residual {} of {scale}: {a:?}", a.water_residual_kg_s);
            prop_assert!(a.co2_residual_m3_h.abs() <= 1e-9 * (n * 0.017).max(1e-12));
            prop_assert!(a.w_cab >= 0.0 && a.rh_cab_pct <= 100.0 + 1e-9);
            prop_assert!(a.m_coil_kg_s >= 0.0 && a.m_window_kg_s >= 0.0);
            if let Some(c) = a.coil {
                prop_assert!(c.shr > 0.0 && c.shr <= 1.0);
            }
        }
    }
}
