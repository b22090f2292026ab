//! Predicted mean vote (PMV) and predicted percentage dissatisfied (PPD)
//! after EN ISO 7730:2005, Clause 4 (eqs. 1–5) and Annex D (the computer
//! program for the PMV).
//!
//! The clothing surface temperature t_cl is the root of Clause 4, eq. (2).
//! Annex D finds it by a damped fixed-point iteration stopped at
//! |Δ| < 0.00015 (in units of 100 K); here the same equation is solved to
//! full double precision with a bracketed Newton iteration, so the result is
//! the exact solution of the standard's equations, with no rounding inside
//! and no dependence on where an iteration happened to stop (which the
//! root-finding solvers need: PMV must be a smooth function of the cabin
//! temperature). Kelvin conversion uses +273 as Annex D does.
//!
//! Outside the standard's validity ranges (Clause 4: M 46–232 W/m², I_cl
//! 0–2 clo, t_a 10–30 °C, t_r 10–40 °C, v_ar 0–1 m/s, p_a 0–2 700 Pa) the
//! equations are still evaluated (the solvers must be able to cross those
//! bounds while searching); [`within_iso_ranges`] tells whether a point lies
//! inside them.

use thiserror::Error;

/// Inputs of the PMV model, in the units of ISO 7730 Clause 4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PmvInputs {
    /// Air temperature t_a (°C).
    pub ta_c: f64,
    /// Mean radiant temperature t_r (°C).
    pub tr_c: f64,
    /// Relative air velocity v_ar (m/s).
    pub vel_m_s: f64,
    /// Relative humidity (%), turned into the water vapour partial pressure
    /// p_a as in Annex D.
    pub rh_pct: f64,
    /// Metabolic rate (met; 1 met = 58.15 W/m²).
    pub met: f64,
    /// Clothing insulation (clo; 1 clo = 0.155 m²K/W).
    pub clo: f64,
    /// Effective mechanical power (met); 0 for passengers.
    pub wme_met: f64,
}

impl PmvInputs {
    /// A person doing no mechanical work (W = 0, as a passenger), the six
    /// inputs in the column order of a `pmv` batch row: t_a and t_r (°C),
    /// v_ar (m/s), RH (%), met, clo.
    ///
    /// EN ISO 7730:2005 Annex D, Table D.1, rows 6 and 12 (PMV −0.60, PPD
    /// 13 %; PMV 1.17, PPD 34 %), to the table's rounding:
    ///
    /// ```
    /// use hvac_setpoint::comfort::pmv::{PmvInputs, pmv_ppd};
    ///
    /// let row6 = pmv_ppd(&PmvInputs::without_work(19.0, 19.0, 0.1, 40.0, 1.2, 1.0))?;
    /// assert!((row6.pmv - -0.60).abs() < 0.01, "{}", row6.pmv);
    /// assert!((row6.ppd_pct - 13.0).abs() < 0.5, "{}", row6.ppd_pct);
    ///
    /// let row12 = pmv_ppd(&PmvInputs::without_work(27.0, 27.0, 0.1, 60.0, 1.6, 0.5))?;
    /// assert!((row12.pmv - 1.17).abs() < 0.01, "{}", row12.pmv);
    /// assert!((row12.ppd_pct - 34.0).abs() < 0.5, "{}", row12.ppd_pct);
    /// # Ok::<(), hvac_setpoint::comfort::pmv::PmvError>(())
    /// ```
    pub fn without_work(ta_c: f64, tr_c: f64, vel_m_s: f64, rh_pct: f64, met: f64, clo: f64) -> Self {
        PmvInputs {
            ta_c,
            tr_c,
            vel_m_s,
            rh_pct,
            met,
            clo,
            wme_met: 0.0,
        }
    }
}

/// PMV and PPD with the clothing surface temperature they rest on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PmvResult {
    pub pmv: f64,
    /// PPD (%), Clause 5, eq. (5).
    pub ppd_pct: f64,
    /// Clothing surface temperature t_cl (°C), Clause 4, eq. (2).
    pub t_cl_c: f64,
}

#[derive(Debug, Error, Clone, PartialEq)]
pub enum PmvError {
    #[error("PMV input {name} = {value} is not a finite number")]
    NotFinite { name: &'static str, value: f64 },
    #[error("PMV input {name} = {value} is negative")]
    Negative { name: &'static str, value: f64 },
    #[error("relative humidity {0} % is outside 0…100 %")]
    Humidity(f64),
}

/// Water vapour partial pressure (Pa) at air temperature `ta_c` and relative
/// humidity `rh_pct`, as in ISO 7730 Annex D: p_a = RH·10·exp(16.6536 −
/// 4030.183/(t_a + 235)).
///
/// At 20 °C the saturation pressure is 2 337 Pa, so half of it at 50 %:
///
/// ```
/// use hvac_setpoint::comfort::pmv::vapour_pressure_pa;
///
/// let pa = vapour_pressure_pa(20.0, 50.0);
/// assert!((pa - 1168.6).abs() < 0.1, "{pa}");
/// ```
pub fn vapour_pressure_pa(ta_c: f64, rh_pct: f64) -> f64 {
    rh_pct * 10.0 * (16.6536 - 4030.183 / (ta_c + 235.0)).exp()
}

/// PPD (%) from PMV, ISO 7730 Clause 5, eq. (5).
///
/// Even at a neutral vote 5 % are dissatisfied; the limits of category B
/// (PMV ±0.5) give the 10 % of Annex A, Table A.1:
///
/// ```
/// use hvac_setpoint::comfort::pmv::ppd_from_pmv;
///
/// assert_eq!(ppd_from_pmv(0.0), 5.0);
/// assert!((ppd_from_pmv(0.5) - 10.2).abs() < 0.05);
/// assert_eq!(ppd_from_pmv(-0.5), ppd_from_pmv(0.5));
/// ```
pub fn ppd_from_pmv(pmv: f64) -> f64 {
    let p2 = pmv * pmv;
    100.0 - 95.0 * (-0.03353 * p2 * p2 - 0.2179 * p2).exp()
}

/// PMV and PPD, ISO 7730:2005 Clause 4 eqs. (1)–(4) and Clause 5 eq. (5).
///
/// Validates its inputs (finite, non-negative where physical) and never
/// returns NaN for inputs that pass.
///
/// The first row of the standard's Annex D, Table D.1 (PMV −0.75, PPD 17 %):
///
/// ```
/// use hvac_setpoint::comfort::pmv::{PmvInputs, pmv_ppd};
///
/// let r = pmv_ppd(&PmvInputs {
///     ta_c: 22.0,
///     tr_c: 22.0,
///     vel_m_s: 0.1,
///     rh_pct: 60.0,
///     met: 1.2,
///     clo: 0.5,
///     wme_met: 0.0,
/// })?;
/// assert_eq!(format!("{:.2}", r.pmv), "-0.75");
/// assert_eq!(r.ppd_pct.round(), 17.0);
/// # Ok::<(), hvac_setpoint::comfort::pmv::PmvError>(())
/// ```
pub fn pmv_ppd(inp: &PmvInputs) -> Result<PmvResult, PmvError> {
    pmv_ppd_pa(inp).map(|(r, _)| r)
}

/// [`pmv_ppd`] and the water vapour partial pressure (Pa) it used, for
/// [`within_iso_ranges_pa`] without a second `exp` (the batch tool).
pub fn pmv_ppd_pa(inp: &PmvInputs) -> Result<(PmvResult, f64), PmvError> {
    for (name, value) in [
        ("ta_c", inp.ta_c),
        ("tr_c", inp.tr_c),
        ("vel_m_s", inp.vel_m_s),
        ("rh_pct", inp.rh_pct),
        ("met", inp.met),
        ("clo", inp.clo),
        ("wme_met", inp.wme_met),
    ] {
        if !value.is_finite() {
            return Err(PmvError::NotFinite { name, value });
        }
    }
    for (name, value) in [
        ("vel_m_s", inp.vel_m_s),
        ("met", inp.met),
        ("clo", inp.clo),
        ("wme_met", inp.wme_met),
    ] {
        if value < 0.0 {
            return Err(PmvError::Negative { name, value });
        }
    }
    if !(0.0..=100.0).contains(&inp.rh_pct) {
        return Err(PmvError::Humidity(inp.rh_pct));
    }
    let ctx = PmvContext::new(inp.ta_c, inp.vel_m_s, inp.rh_pct, inp.met, inp.clo, inp.wme_met);
    let (pmv, t_cl_c) = ctx.pmv_and_tcl(inp.tr_c);
    Ok((
        PmvResult {
            pmv,
            ppd_pct: ppd_from_pmv(pmv),
            t_cl_c,
        },
        ctx.vapour_pressure_pa(),
    ))
}

/// True when every input lies inside the ranges of ISO 7730 Clause 4 and the
/// PMV inside −2…+2 (where the standard recommends its use).
///
/// A seated passenger in winter clothing at 19 °C (Annex D, Table D.1,
/// row 6) is inside; the same passenger in a cabin at 5 °C is not, although
/// the PMV is still computed there:
///
/// ```
/// use hvac_setpoint::comfort::pmv::{PmvInputs, pmv_ppd, within_iso_ranges};
///
/// let row6 = PmvInputs::without_work(19.0, 19.0, 0.1, 40.0, 1.2, 1.0);
/// assert!(within_iso_ranges(&row6, pmv_ppd(&row6)?.pmv));
/// let cold = PmvInputs { ta_c: 5.0, tr_c: 5.0, ..row6 };
/// let pmv = pmv_ppd(&cold)?.pmv;
/// assert!(pmv < -2.0, "{pmv}");
/// assert!(!within_iso_ranges(&cold, pmv));
/// # Ok::<(), hvac_setpoint::comfort::pmv::PmvError>(())
/// ```
pub fn within_iso_ranges(inp: &PmvInputs, pmv: f64) -> bool {
    within_iso_ranges_pa(inp, vapour_pressure_pa(inp.ta_c, inp.rh_pct), pmv)
}

/// [`within_iso_ranges`] with the vapour pressure `pa` (Pa) of the inputs
/// already known (from [`pmv_ppd_pa`]).
pub fn within_iso_ranges_pa(inp: &PmvInputs, pa: f64, pmv: f64) -> bool {
    let m_w_m2 = inp.met * 58.15;
    (46.0..=232.0).contains(&m_w_m2)
        && (0.0..=2.0).contains(&inp.clo)
        && (10.0..=30.0).contains(&inp.ta_c)
        && (10.0..=40.0).contains(&inp.tr_c)
        && (0.0..=1.0).contains(&inp.vel_m_s)
        && (0.0..=2700.0).contains(&pa)
        && (-2.0..=2.0).contains(&pmv)
}

/// How many people [`PmvContext::clothing_surface_temperatures_from_c`]
/// solves at once.
pub const TCL_LANES: usize = 4;

/// The PMV terms that depend on the air temperature, velocity, humidity,
/// activity and clothing only, precomputed once so that many passengers
/// with different mean radiant temperatures are evaluated cheaply.
/// Inputs are taken as already validated (see [`pmv_ppd`]).
#[derive(Debug, Clone, Copy)]
pub struct PmvContext {
    ta_c: f64,
    rh_pct: f64,
    m_w_m2: f64,
    mw_w_m2: f64,
    pa_pa: f64,
    icl_m2k_w: f64,
    fcl: f64,
    hcf_w_m2k: f64,
    /// Below this |t_cl − t_a| (K) natural convection, 2.38·|t_cl − t_a|^0.25,
    /// is certainly weaker than forced convection h_cf, so h_c = h_cf and
    /// the power need not be evaluated (see [`Self::natural_hc`]).
    forced_below_k: f64,
    /// Terms of eq. (1) that do not involve t_r or t_cl.
    heat_loss_fixed_w_m2: f64,
    /// Sensitivity factor 0.303·exp(−0.036 M) + 0.028 of eq. (1).
    ts: f64,
}

impl PmvContext {
    /// The context of one cabin air state and one kind of passenger:
    /// air temperature (°C), relative air velocity (m/s), relative humidity
    /// (%), metabolic rate (met), clothing (clo), mechanical work (met).
    ///
    /// One context, many mean radiant temperatures: Annex D, Table D.1,
    /// rows 4 and 9 (t_r 25.5 °C in air at 23.5 °C: PMV −0.01; t_r 21 °C in
    /// air at 23 °C: PMV 0.05), each the same as [`pmv_ppd`]:
    ///
    /// ```
    /// use hvac_setpoint::comfort::pmv::{PmvContext, PmvInputs, pmv_ppd};
    ///
    /// let row4 = PmvContext::new(23.5, 0.1, 60.0, 1.2, 0.5, 0.0);
    /// assert!((row4.pmv(25.5) - -0.01).abs() < 0.01, "{}", row4.pmv(25.5));
    /// let row9 = PmvContext::new(23.0, 0.1, 40.0, 1.2, 1.0, 0.0);
    /// assert!((row9.pmv(21.0) - 0.05).abs() < 0.01, "{}", row9.pmv(21.0));
    ///
    /// let direct = pmv_ppd(&PmvInputs::without_work(23.0, 21.0, 0.1, 40.0, 1.2, 1.0))?;
    /// assert!((row9.pmv(21.0) - direct.pmv).abs() < 1e-12);
    /// # Ok::<(), hvac_setpoint::comfort::pmv::PmvError>(())
    /// ```
    pub fn new(ta_c: f64, vel_m_s: f64, rh_pct: f64, met: f64, clo: f64, wme_met: f64) -> Self {
        let m = met * 58.15;
        let w = wme_met * 58.15;
        let mw = m - w;
        let icl = 0.155 * clo;
        // Clause 4, eq. (4): clothing surface area factor.
        let fcl = if icl <= 0.078 {
            1.0 + 1.29 * icl
        } else {
            1.05 + 0.645 * icl
        };
        let hcf = 12.1 * vel_m_s.sqrt();
        PmvContext {
            ta_c: f64::NAN,
            rh_pct,
            m_w_m2: m,
            mw_w_m2: mw,
            pa_pa: f64::NAN,
            icl_m2k_w: icl,
            fcl,
            hcf_w_m2k: hcf,
            // (h_cf/2.38)⁴, less a relative margin far larger than the
            // rounding of powf and of the product.
            forced_below_k: (hcf / 2.38).powi(4) * (1.0 - 1e-6),
            heat_loss_fixed_w_m2: f64::NAN,
            ts: 0.303 * (-0.036 * m).exp() + 0.028,
        }
        .with_air_temperature(ta_c)
    }

    /// The same context at air temperature `ta_c`: bit for bit
    /// `PmvContext::new(ta_c, …)` with this context's other inputs, the
    /// terms that do not involve t_a (h_cf, f_cl, the sensitivity factor)
    /// reused rather than recomputed (the solvers evaluate the PMV at many
    /// cabin temperatures of one scenario).
    pub fn with_air_temperature(&self, ta_c: f64) -> Self {
        self.with_air_temperature_and_vapour_pressure(ta_c, vapour_pressure_pa(ta_c, self.rh_pct))
    }

    /// [`Self::with_air_temperature`] at a water vapour partial pressure
    /// `pa` (Pa) given directly (a cabin humidity from a water balance)
    /// instead of from the context's relative humidity.
    pub fn with_air_temperature_and_vapour_pressure(&self, ta_c: f64, pa: f64) -> Self {
        let (m, mw) = (self.m_w_m2, self.mw_w_m2);
        // Eq. (1): skin diffusion, sweating, latent and dry respiration.
        let hl1 = 3.05e-3 * (5733.0 - 6.99 * mw - pa);
        let hl2 = if mw > 58.15 { 0.42 * (mw - 58.15) } else { 0.0 };
        let hl3 = 1.7e-5 * m * (5867.0 - pa);
        let hl4 = 0.0014 * m * (34.0 - ta_c);
        PmvContext {
            ta_c,
            pa_pa: pa,
            heat_loss_fixed_w_m2: hl1 + hl2 + hl3 + hl4,
            ..*self
        }
    }

    /// Water vapour partial pressure (Pa) used.
    pub fn vapour_pressure_pa(&self) -> f64 {
        self.pa_pa
    }

    /// Convective heat transfer coefficient h_c (W/m²K), Clause 4, eq. (3),
    /// at clothing surface temperature `tcl_c`.
    fn hc(&self, tcl_c: f64) -> f64 {
        match self.natural_hc(tcl_c - self.ta_c) {
            Some(hcn) => hcn.max(self.hcf_w_m2k),
            None => self.hcf_w_m2k,
        }
    }

    /// Natural-convection coefficient 2.38·|d|^0.25 (W/m²K) for
    /// d = t_cl − t_a, or `None` where it is certainly below h_cf (then
    /// h_c = h_cf, Clause 4 eq. 3, whatever its exact value). Skipping the
    /// power there changes no result: the comparison it would feed has the
    /// same outcome. (`powf` was half the time of the year-round study.)
    /// |d|^0.25 is taken as √√|d|: two correctly rounded square roots, a
    /// few cycles each, where `powf` takes about a hundred instructions;
    /// the two differ in the last bit at most (issue 15).
    #[inline]
    fn natural_hc(&self, d: f64) -> Option<f64> {
        let a = d.abs();
        if a < self.forced_below_k {
            None
        } else {
            Some(2.38 * a.sqrt().sqrt())
        }
    }

    /// Clothing surface temperature (°C), the root of Clause 4, eq. (2):
    /// t_cl = 35.7 − 0.028(M−W) − I_cl·{3.96e−8 f_cl[(t_cl+273)⁴ − (t_r+273)⁴]
    ///        + f_cl h_c (t_cl − t_a)}.
    /// The residual is strictly increasing in t_cl, so the root is unique and
    /// lies between min and max of (t_a, t_r, 35.7 − 0.028(M−W)).
    pub fn clothing_surface_temperature_c(&self, tr_c: f64) -> f64 {
        self.clothing_surface_temperature_from_c(tr_c, self.annex_d_tcl_guess_c())
    }

    /// The first guess of t_cl in Annex D, where
    /// [`Self::clothing_surface_temperature_c`] starts.
    pub fn annex_d_tcl_guess_c(&self) -> f64 {
        self.ta_c + (35.5 - self.ta_c) / (3.5 * self.icl_m2k_w + 0.1)
    }

    /// [`Self::clothing_surface_temperature_c`] started from `guess_c` (for
    /// example the previous solution when the inputs changed a little);
    /// the result does not depend on the guess beyond 1e-12 relative.
    pub fn clothing_surface_temperature_from_c(&self, tr_c: f64, guess_c: f64) -> f64 {
        let c = 35.7 - 0.028 * self.mw_w_m2;
        let tra4 = (tr_c + 273.0).powi(4);
        let k = self.icl_m2k_w * self.fcl;
        let residual = |tcl: f64| self.tcl_residual(tcl, c, k, tra4);
        let mut lo = self.ta_c.min(tr_c).min(c);
        let mut hi = self.ta_c.max(tr_c).max(c);
        if hi - lo < 1e-12 || k == 0.0 {
            return if k == 0.0 { c } else { lo };
        }
        let mut x = if guess_c.is_finite() {
            guess_c.clamp(lo, hi)
        } else {
            0.5 * (lo + hi)
        };
        for _ in 0..100 {
            let (f, df) = residual(x);
            let step = f / df;
            if step.abs() <= 1e-12 * (1.0 + x.abs()) {
                return x - step;
            }
            if f > 0.0 {
                hi = x;
            } else {
                lo = x;
            }
            let next = x - step;
            // Newton inside the bracket, bisection when it would leave it.
            x = if next > lo && next < hi { next } else { 0.5 * (lo + hi) };
            if hi - lo <= 1e-12 {
                return x;
            }
        }
        x
    }

    /// The residual of Clause 4, eq. (2) at `tcl` and its derivative, with
    /// c = 35.7 − 0.028(M−W), k = I_cl·f_cl and `tra4` = (t_r + 273)⁴.
    #[inline(always)]
    fn tcl_residual(&self, tcl: f64, c: f64, k: f64, tra4: f64) -> (f64, f64) {
        let t_k = tcl + 273.0;
        let d = tcl - self.ta_c;
        let (hc, dhc) = match self.natural_hc(d) {
            // d(h_c·d)/dt_cl = 1.25·h_cn for natural convection.
            Some(hcn) if hcn > self.hcf_w_m2k => (hcn, 0.25 * hcn),
            _ => (self.hcf_w_m2k, 0.0),
        };
        let f = tcl - c + k * (3.96e-8 * (t_k.powi(4) - tra4) + hc * d);
        let df = 1.0 + k * (4.0 * 3.96e-8 * t_k.powi(3) + hc + dhc);
        (f, df)
    }

    /// [`Self::clothing_surface_temperature_from_c`] for up to
    /// [`TCL_LANES`] people at once: person `i` has mean radiant temperature
    /// `tr_c[i]` and starts from `tcl_c[i]`, which is replaced by the
    /// solution. Each person's iteration is the scalar one, operation for
    /// operation (so the results are bit for bit the same); they only run
    /// in lockstep, so that the independent Newton chains (each bound by
    /// the latency of its division) overlap in the CPU.
    pub fn clothing_surface_temperatures_from_c(&self, tr_c: &[f64], tcl_c: &mut [f64]) {
        const L: usize = TCL_LANES;
        let n = tr_c.len();
        assert!(n <= L && tcl_c.len() == n);
        let c = 35.7 - 0.028 * self.mw_w_m2;
        let k = self.icl_m2k_w * self.fcl;
        let mut x = [0.0; L];
        let mut lo = [0.0; L];
        let mut hi = [0.0; L];
        let mut tra4 = [0.0; L];
        let mut active = [false; L];
        let mut remaining = 0;
        for i in 0..n {
            let tr = tr_c[i];
            tra4[i] = (tr + 273.0).powi(4);
            lo[i] = self.ta_c.min(tr).min(c);
            hi[i] = self.ta_c.max(tr).max(c);
            if hi[i] - lo[i] < 1e-12 || k == 0.0 {
                tcl_c[i] = if k == 0.0 { c } else { lo[i] };
                continue;
            }
            let guess_c = tcl_c[i];
            x[i] = if guess_c.is_finite() {
                guess_c.clamp(lo[i], hi[i])
            } else {
                0.5 * (lo[i] + hi[i])
            };
            active[i] = true;
            remaining += 1;
        }
        let mut iterations = 0;
        while remaining > 0 && iterations < 100 {
            for i in 0..n {
                if !active[i] {
                    continue;
                }
                let (f, df) = self.tcl_residual(x[i], c, k, tra4[i]);
                let step = f / df;
                if step.abs() <= 1e-12 * (1.0 + x[i].abs()) {
                    tcl_c[i] = x[i] - step;
                    active[i] = false;
                    remaining -= 1;
                    continue;
                }
                if f > 0.0 {
                    hi[i] = x[i];
                } else {
                    lo[i] = x[i];
                }
                let next = x[i] - step;
                x[i] = if next > lo[i] && next < hi[i] {
                    next
                } else {
                    0.5 * (lo[i] + hi[i])
                };
                if hi[i] - lo[i] <= 1e-12 {
                    tcl_c[i] = x[i];
                    active[i] = false;
                    remaining -= 1;
                }
            }
            iterations += 1;
        }
        for i in 0..n {
            if active[i] {
                tcl_c[i] = x[i];
            }
        }
    }

    /// PMV (Clause 4, eq. 1) at mean radiant temperature `tr_c` for a
    /// clothing surface temperature `tcl_c` already solved (by
    /// [`Self::clothing_surface_temperatures_from_c`]).
    pub fn pmv_at_tcl(&self, tr_c: f64, tcl_c: f64) -> f64 {
        self.pmv_from_tcl(tr_c, tcl_c).0
    }

    /// PMV (Clause 4, eq. 1) for a person with mean radiant temperature
    /// `tr_c`, with the clothing surface temperature it rests on.
    pub fn pmv_and_tcl(&self, tr_c: f64) -> (f64, f64) {
        self.pmv_from_tcl(tr_c, self.clothing_surface_temperature_c(tr_c))
    }

    /// PMV with the clothing temperature solved from `tcl_guess_c`, which is
    /// updated to the solution (warm start for repeated evaluations).
    pub fn pmv_warm(&self, tr_c: f64, tcl_guess_c: &mut f64) -> f64 {
        let tcl = self.clothing_surface_temperature_from_c(tr_c, *tcl_guess_c);
        *tcl_guess_c = tcl;
        self.pmv_from_tcl(tr_c, tcl).0
    }

    fn pmv_from_tcl(&self, tr_c: f64, tcl: f64) -> (f64, f64) {
        let hc = self.hc(tcl);
        let hl5 = 3.96e-8 * self.fcl * ((tcl + 273.0).powi(4) - (tr_c + 273.0).powi(4));
        let hl6 = self.fcl * hc * (tcl - self.ta_c);
        let pmv = self.ts * (self.mw_w_m2 - self.heat_loss_fixed_w_m2 - hl5 - hl6);
        (pmv, tcl)
    }

    /// PMV only.
    pub fn pmv(&self, tr_c: f64) -> f64 {
        self.pmv_and_tcl(tr_c).0
    }

    /// Metabolic rate (W/m²).
    pub fn metabolic_rate_w_m2(&self) -> f64 {
        self.m_w_m2
    }
}

#[cfg(test)]
mod tests;
