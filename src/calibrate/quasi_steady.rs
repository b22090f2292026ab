//! The model of a time-series record: quasi-stationary windows. In a
//! window (an hour) where the cabin temperature held steady, the heat the
//! cabin air, the interior mass and the shells stored is small against
//! what flowed through them, so the steady state (eqs. 1–16) at the
//! window's mean conditions with the cabin at its *measured* mean
//! temperature gives the heat the unit delivered, and its COP (eq. 15) the
//! electric power; that power times the hours is the model's energy,
//! fitted to the logged energy by the same least squares as the aggregate
//! record ([`super::fit`]).
//!
//! Why this and not output error on the dynamic model: the measured cabin
//! temperature enters as an input, so the controller the buses ran need
//! not be known (the logs are closed loop under whatever it was) and no
//! state is carried from one window to the next (an error in one hour
//! does not drift into the next); each model evaluation is one steady
//! state per window (no search: the shells follow from T_cab) and one run
//! of the reservoirs' minute steps per record, so a week of 1 Hz logs fits
//! in one or two seconds once read. The price: a window
//! whose cabin was not steady is left out ([`MAX_T_CAB_STD_K`],
//! [`MAX_T_CAB_DRIFT_K`]), and the interior heat capacity, which only a
//! transient shows, is not fitted (it stays the bus file's).
//!
//! Two corrections keep the window's means honest where the cabin swings
//! within it (the doors' dips at stops):
//! - the door loss goes with ζ·|ΔT|^1.5 (eq. 6), so a window's door
//!   fraction is the reader's ΔT-weighted one
//!   ([`super::logs::Window::door_frac`]);
//! - the unit works hardest while the cabin dips, at a lower lift and a
//!   higher COP (eq. 15): the electric power is the heat over the COP's
//!   power-weighted mean over the window's ΔT (second order about the
//!   mean, from the reader's weighted moments), not over the COP at the
//!   mean ΔT.
//!
//! The heat the cabin air stores as the cabin drifts (its capacity from
//! the bus file's `[dynamic]`, times the drift's rate) is added to the
//! unit's; what the interior mass and the shells store or give back is
//! their exchange with the cabin air from the dynamic bus's reservoirs,
//! driven by the measured cabin temperature minute by minute
//! ([`super::reservoirs`]), in place of the steady state's (which is nil
//! for the interior mass). A window that drifts more than
//! [`MAX_T_CAB_DRIFT_K`] is still left out. Without `[dynamic]` in the
//! bus file the shells are the steady state's and the interior mass's
//! storage is its capacity times the cabin's drift.
//!
//! the sun is the log's GHI split as the aggregate record's is (the grid
//! file's `[ghi]`), the shading the bus file's for the window's month.
//!
//! The cabin temperature the model predicts for a window (for the
//! held-out RMSE) is the one at which the steady state draws the measured
//! power: the calibrated model's answer to "what cabin did that energy
//! hold".

use chrono::{DateTime, Datelike};

use crate::calibrate::fit::EnergyModel;
use crate::calibrate::logs::Window;
use crate::calibrate::params::scaled_bus;
use std::sync::{Arc, Mutex};

use crate::calibrate::reservoirs::{MinuteHeat, Series};
use crate::dynamic::reservoirs::Capacities;
use crate::physics::config::BusConfig;
use crate::physics::ghi::GhiDecomposition;
use crate::physics::model::{BusModel, Scenario};
use crate::solver::ScenarioSolver;

/// ASSUMPTION: a window is quasi-stationary when the cabin temperature's
/// standard deviation is at most 3 K (the doors' dips at stops, 2–4 K in
/// winter on a route with a stop every 2 min, and the controller's ripple
/// recur all hour; a warm-up or a setpoint step shows as drift) …
pub const MAX_T_CAB_STD_K: f64 = 3.0;
/// … and its mean moves by at most 1 K between the window's halves (a
/// setpoint curve sliding with the ambient temperature); what the cabin
/// air, the interior mass and the shells store meanwhile is modelled.
pub const MAX_T_CAB_DRIFT_K: f64 = 1.0;

/// ASSUMPTION: a window in which the unit stood idle for more than a
/// quarter of its power frames is not held by the unit: the cabin floated
/// (warmed by sun and passengers between the setpoints), and the steady
/// state at its mean temperature is not what the unit delivered.
pub const MAX_IDLE_FRAC: f64 = 0.25;

/// Whether a window is one the model applies to, and if not, why.
pub fn unsteady_reason(w: &Window) -> Option<&'static str> {
    if !w.complete {
        Some("a gap in the cabin temperature")
    } else if w.mixed_modes {
        Some("the unit both heated and cooled")
    } else if w.idle_frac > MAX_IDLE_FRAC {
        Some("the unit stood idle (the cabin floated)")
    } else if w.t_cab_std_k > MAX_T_CAB_STD_K {
        Some("the cabin temperature varied")
    } else if w.t_cab_drift_k.abs() > MAX_T_CAB_DRIFT_K {
        Some("the cabin temperature drifted")
    } else {
        None
    }
}

/// The record's minutes and each window's (first index, count) in them,
/// with the capacities.
type Reservoirs = (Series, Vec<(usize, usize)>, Capacities);
/// A reservoir run and the (shell, solar) scales it was made with.
type Run = ([f64; 2], Arc<Vec<MinuteHeat>>);

/// The windows' scenarios on the prior bus.
pub struct QuasiSteady {
    prior: BusConfig,
    base: BusModel,
    /// (scenario, measured T_cab, hours, panels on) per window.
    items: Vec<(Scenario, f64, f64, bool)>,
    /// (power-weighted mean ΔT, its square's mean, stored heat W) per window.
    swings: Vec<(f64, f64, f64)>,
    lines: Vec<String>,
    /// The record's minutes and each window's (first index, count) in
    /// them, with the capacities; `None` without `[dynamic]`.
    reservoirs: Option<Reservoirs>,
    /// The last reservoir run, by the scales it depends on (shell and
    /// solar: the doors and the COP do not reach the reservoirs), so that
    /// the fit's steps in those two cost no run.
    last_run: Mutex<Option<Run>>,
}

impl QuasiSteady {
    /// The model of the steady `windows` (in time order), the reservoirs
    /// driven by `series` (the whole record's minutes, unsteady windows
    /// too) where the bus file has `[dynamic]`.
    pub fn new(
        prior: &BusConfig,
        ghi: &GhiDecomposition,
        windows: &[Window],
        series: Option<Series>,
    ) -> Result<Self, String> {
        let base = BusModel::new(prior.clone()).map_err(|e| format!("the bus cannot be built: {e}"))?;
        let mut items = Vec::with_capacity(windows.len());
        let mut lines = Vec::with_capacity(windows.len());
        let mut swings = Vec::with_capacity(windows.len());
        let reservoirs = match (prior.dynamic.as_ref(), series) {
            (Some(d), Some(series)) => {
                let spans = windows
                    .iter()
                    .map(|w| {
                        let first = w.minutes.first().and_then(|m| series.index_of(m.start_s));
                        first.map(|k| (k, w.minutes.len())).ok_or_else(|| {
                            format!("{} line {}: the window's minutes are not in the record", w.file, w.line)
                        })
                    })
                    .collect::<Result<Vec<_>, String>>()?;
                Some((series, spans, Capacities::new(d)))
            }
            _ => None,
        };
        // With the reservoirs simulated, only the cabin air's storage is
        // the drift's; without, the interior mass's too.
        let c_store_j_per_k = prior.dynamic.as_ref().map_or(0.0, |d| {
            d.c_cab_j_per_k + if reservoirs.is_some() { 0.0 } else { d.c_int_j_per_k }
        });
        for w in windows {
            let irr = ghi.decompose(w.ghi_w_m2.unwrap_or(0.0), None);
            let month = DateTime::from_timestamp(w.start_s as i64, 0).map(|t| t.month());
            let sc = Scenario {
                t_amb_c: w.t_amb_c,
                dni_w_m2: irr.dni_w_m2,
                dhi_w_m2: irr.dhi_w_m2,
                sun_altitude_deg: irr.sun_altitude_deg,
                passengers: w.passengers.unwrap_or(0.0),
                door_open_frac: w.door_frac.unwrap_or(0.0).clamp(0.0, 1.0),
                zeta_sh: base.zeta_sh(month),
            };
            let at = format!("{} line {}", w.file, w.line);
            sc.validate(base.capacity())
                .map_err(|e| format!("{at}: {e} (the bus carries {} passengers)", base.capacity()))?;
            let panels = w.p_panels_w > 0.0 && base.has_radiant_heaters();
            items.push((sc, w.t_cab_c, w.hours, panels));
            swings.push((w.p_dt_mean_k, w.p_dt2_mean_k2, c_store_j_per_k * w.dt_cab_dt_k_per_s));
            lines.push(at);
        }
        Ok(QuasiSteady {
            prior: prior.clone(),
            base,
            items,
            swings,
            lines,
            reservoirs,
            last_run: Mutex::new(None),
        })
    }

    /// Per window `which`: the heat (W) the reservoirs' departure from the
    /// steady state adds to the unit's, given each window's steady state's
    /// loss to the inner shell (W); zeros without the reservoirs or with
    /// the panels on.
    fn reservoir_w(
        &self,
        scales: &[f64; 4],
        model: &BusModel,
        which: &[usize],
        q_h_si_ss_w: &[f64],
    ) -> Result<Vec<f64>, String> {
        let Some((series, spans, cap)) = &self.reservoirs else {
            return Ok(vec![0.0; which.len()]);
        };
        let key = [scales[0], scales[2]];
        let cached = self
            .last_run
            .lock()
            .ok()
            .and_then(|g| g.as_ref().filter(|(k, _)| *k == key).map(|(_, h)| Arc::clone(h)));
        let heats = match cached {
            Some(h) => h,
            None => {
                let h = Arc::new(series.heats(model, cap)?);
                if let Ok(mut g) = self.last_run.lock() {
                    *g = Some((key, Arc::clone(&h)));
                }
                h
            }
        };
        Ok(which
            .iter()
            .zip(q_h_si_ss_w)
            .map(|(&i, q_ss)| {
                let (k0, n) = spans[i];
                if self.items[i].3 || n == 0 {
                    return 0.0;
                }
                let h = &heats[k0..(k0 + n).min(heats.len())];
                let len = h.len().max(1) as f64;
                let q_h_si = h.iter().map(|m| m.q_h_si_w).sum::<f64>() / len;
                let q_int = h.iter().map(|m| m.q_int_w).sum::<f64>() / len;
                q_h_si - q_ss - q_int
            })
            .collect())
    }

    fn model(&self, scales: &[f64; 4]) -> Result<BusModel, String> {
        self.base
            .with_config(scaled_bus(&self.prior, scales))
            .map_err(|e| format!("the scaled bus cannot be built: {e}"))
    }

    /// The model's electric power (W) of the windows `which`.
    pub fn powers_w(&self, scales: &[f64; 4], which: &[usize]) -> Result<Vec<f64>, String> {
        let model = self.model(scales)?;
        let states = which
            .iter()
            .map(|&i| {
                let (sc, t_cab_c, _, panels) = self.items.get(i).ok_or("window index out of range")?;
                let at = &self.lines[i];
                let solver = ScenarioSolver::new(&model, sc).map_err(|e| format!("{at}: {e}"))?;
                solver
                    .at_t_cab(*t_cab_c, *panels)
                    .map_err(|e| format!("{at}: the steady state at the measured cabin temperature: {e}"))
            })
            .collect::<Result<Vec<_>, String>>()?;
        let q_ss: Vec<f64> = states.iter().map(|s| s.flows.q_h_si_w).collect();
        let extra = self.reservoir_w(scales, &model, which, &q_ss)?;
        Ok(which
            .iter()
            .zip(&states)
            .zip(&extra)
            .map(|((&i, s), x)| self.corrected_w(&model, i, s, *x))
            .collect())
    }

    /// The electric power (W) of a window's steady state `s` with the
    /// stored heat, the reservoirs' `extra_w` and the COP's swing (see the
    /// module's doc).
    fn corrected_w(&self, model: &BusModel, i: usize, s: &crate::solver::State, extra_w: f64) -> f64 {
        let (sc, t_cab_c, _, _) = &self.items[i];
        let (mu1, mu2, store_w) = self.swings[i];
        let q = s.q_hvac_w + store_w + extra_w;
        if s.q_hvac_w.abs() < 1.0 || q * s.q_hvac_w <= 0.0 {
            return s.p_rh_w;
        }
        let m = t_cab_c - sc.t_amb_c;
        let cop = |x: f64| {
            if q > 0.0 {
                model.cop.heating_cop(x)
            } else {
                model.cop.cooling_cop(x)
            }
        };
        const H: f64 = 0.5;
        let (c0, cp, cm) = (cop(m), cop(m + H), cop(m - H));
        let d1 = (cp - cm) / (2.0 * H);
        let d2 = (cp - 2.0 * c0 + cm) / (H * H);
        let cop_eff = c0 + d1 * (mu1 - m) + 0.5 * d2 * (mu2 - 2.0 * m * mu1 + m * m);
        let ratio = if cop_eff > 0.0 { c0 / cop_eff } else { 1.0 };
        s.p_hvac_w * (q / s.q_hvac_w) * ratio + s.p_rh_w
    }

    /// The cabin temperature (°C) at which the steady state of window `i`
    /// draws `p_w` (secant steps from the measured one; the passive cabin
    /// where the power is nil). It simulates the whole record's reservoirs
    /// once per call.
    pub fn t_cab_for_power_c(&self, scales: &[f64; 4], i: usize, p_w: f64) -> Result<f64, String> {
        let model = self.model(scales)?;
        let (sc, t_meas_c, _, panels) = self.items.get(i).ok_or("window index out of range")?;
        let at = &self.lines[i];
        let solver = ScenarioSolver::new(&model, sc).map_err(|e| format!("{at}: {e}"))?;
        // The reservoirs' departure from the steady state held at its value
        // at the measured cabin temperature.
        let s_meas = solver.at_t_cab(*t_meas_c, *panels).map_err(|e| format!("{at}: {e}"))?;
        let extra_w = self.reservoir_w(scales, &model, &[i], &[s_meas.flows.q_h_si_w])?[0];
        let p_at = |t: f64| -> Result<f64, String> {
            solver
                .at_t_cab(t, *panels)
                .map(|s| self.corrected_w(&model, i, &s, extra_w))
                .map_err(|e| format!("{at}: {e}"))
        };
        if p_w <= 1.0 {
            return solver
                .passive(*panels)
                .map(|s| s.t_cab_c)
                .map_err(|e| format!("{at}: {e}"));
        }
        let (mut t0, mut t1) = (*t_meas_c, *t_meas_c + 0.5);
        let (mut f0, mut f1) = (p_at(t0)? - p_w, p_at(t1)? - p_w);
        for _ in 0..30 {
            if (f1 - f0).abs() < 1e-9 {
                break;
            }
            let t2 = (t1 - f1 * (t1 - t0) / (f1 - f0)).clamp(t_meas_c - 15.0, t_meas_c + 15.0);
            (t0, f0) = (t1, f1);
            t1 = t2;
            f1 = p_at(t1)? - p_w;
            if (t1 - t0).abs() < 1e-6 {
                break;
            }
        }
        Ok(t1)
    }
}

impl EnergyModel for QuasiSteady {
    fn energies_kwh(&self, scales: &[f64; 4], which: &[usize]) -> Result<Vec<f64>, String> {
        let p = self.powers_w(scales, which)?;
        Ok(p.iter()
            .zip(which)
            .map(|(p_w, &i)| p_w * self.items[i].2 / 1000.0)
            .collect())
    }
}
