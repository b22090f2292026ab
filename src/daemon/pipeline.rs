//! The daemon's pipeline, independent of any bus or network: readings in,
//! conditioned inputs, a table query, status and fallback, rate limiting,
//! and the decision when to publish. `serve` drives it on the monotonic
//! clock, `replay` on a log's own clock, so both give the same setpoints.

use std::sync::Arc;

use super::condition::{DoorInput, SampleOutcome, ScalarInput};
use super::config::DaemonConfig;
use super::counters::Counters;
use super::message::{InputUsed, InputsUsed, SCHEMA, SetpointMessage, Status, TableId};
use crate::table::grid::AxisName;
use crate::table::{Table, TableInputs};

/// The model inputs a reading can be for. `IrradianceMax` is the solar
/// sensor's maximum (AMB2 SPN 2611), combined with the intensity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InputId {
    Ambient,
    /// Irradiance in W/m² (Zenoh) or solar intensity in % (CAN AMB2).
    Irradiance,
    IrradianceMax,
    Passengers,
    /// A door state report: the raw value, compared with `open_values`.
    Doors,
}

/// A reading of an input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    Value(f64),
    /// The sender says it has no value (J1939 "not available"/"error").
    Missing,
}

/// The pipeline state.
pub struct Pipeline {
    cfg: Arc<DaemonConfig>,
    table: Arc<Table>,
    window: usize,
    counters: Arc<Counters>,
    ambient: ScalarInput,
    irradiance: ScalarInput,
    passengers: ScalarInput,
    doors: DoorInput,
    /// Irradiance from CAN: the latest sensor maximum (W/m²).
    irradiance_max_w_m2: Option<f64>,
    irradiance_from_can: bool,
    started_s: f64,
    /// Inputs stale at the last evaluation (to count stale events).
    stale_before: [bool; 4],
    /// The last setpoint computed with every required input fresh.
    last_good: Option<SetpointMessage>,
    /// The last published (rate-limited) setpoints and when.
    published: Option<(f64, f64, f64)>,
    last_published: Option<SetpointMessage>,
    seq: u64,
}

impl Pipeline {
    /// A pipeline for `cfg` and `table`; fails if the configured window is
    /// not in the table.
    pub fn new(cfg: Arc<DaemonConfig>, table: Arc<Table>, counters: Arc<Counters>, now_s: f64) -> Result<Self, String> {
        let window = table.window_index(&cfg.window).map_err(|e| e.to_string())?;
        let i = &cfg.inputs;
        Ok(Pipeline {
            window,
            ambient: ScalarInput::new(i.ambient.scalar_spec()),
            irradiance: ScalarInput::new(i.irradiance.scalar_spec()),
            passengers: ScalarInput::new(i.passengers.scalar_spec()),
            doors: DoorInput::new(i.doors.window_s.unwrap_or(600.0), i.doors.stale_after_s),
            irradiance_max_w_m2: None,
            irradiance_from_can: i.irradiance.source == super::config::Source::Can,
            started_s: now_s,
            stale_before: [false; 4],
            last_good: None,
            published: None,
            last_published: None,
            seq: 0,
            cfg,
            table,
            counters,
        })
    }

    /// Swap in a new configuration and table (SIGHUP), keeping the
    /// conditioned inputs where their configuration allows.
    pub fn reload(&mut self, cfg: Arc<DaemonConfig>, table: Arc<Table>) -> Result<(), String> {
        let window = table.window_index(&cfg.window).map_err(|e| e.to_string())?;
        let i = &cfg.inputs;
        self.ambient.spec = i.ambient.scalar_spec();
        self.irradiance.spec = i.irradiance.scalar_spec();
        self.passengers.spec = i.passengers.scalar_spec();
        self.doors.window_s = i.doors.window_s.unwrap_or(600.0);
        self.doors.stale_after_s = i.doors.stale_after_s;
        self.irradiance_from_can = i.irradiance.source == super::config::Source::Can;
        self.window = window;
        self.cfg = cfg;
        self.table = table;
        Ok(())
    }

    pub fn config(&self) -> &Arc<DaemonConfig> {
        &self.cfg
    }

    pub fn table(&self) -> &Arc<Table> {
        &self.table
    }

    pub fn latest(&self) -> Option<&SetpointMessage> {
        self.last_published.as_ref()
    }

    fn count(&self, outcome: SampleOutcome) {
        let c = &self.counters;
        Counters::inc(match outcome {
            SampleOutcome::Accepted => &c.samples_accepted,
            SampleOutcome::Clamped => &c.samples_clamped,
            SampleOutcome::Rejected => &c.samples_rejected,
        });
    }

    /// Feed one reading taken at `t_s`.
    pub fn on_reading(&mut self, t_s: f64, input: InputId, reading: Reading) {
        let Reading::Value(v) = reading else {
            Counters::inc(&self.counters.signals_not_available);
            return;
        };
        let outcome = match input {
            InputId::Ambient => self.ambient.sample(t_s, v),
            InputId::Passengers => self.passengers.sample(t_s, v),
            InputId::IrradianceMax => {
                if v.is_finite() && v >= 0.0 {
                    // mW/cm² → W/m².
                    self.irradiance_max_w_m2 = Some(v * 10.0);
                    SampleOutcome::Accepted
                } else {
                    SampleOutcome::Rejected
                }
            }
            InputId::Irradiance => {
                if self.irradiance_from_can {
                    match self.irradiance_max_w_m2 {
                        // Intensity (%) of the sensor's maximum.
                        Some(max) if v.is_finite() && v >= 0.0 => self.irradiance.sample(t_s, v / 100.0 * max),
                        Some(_) => SampleOutcome::Rejected,
                        None => return,
                    }
                } else if v < 0.0 {
                    SampleOutcome::Rejected
                } else {
                    self.irradiance.sample(t_s, v)
                }
            }
            InputId::Doors => {
                if !v.is_finite() {
                    SampleOutcome::Rejected
                } else {
                    let open = self
                        .cfg
                        .inputs
                        .doors
                        .open_values
                        .as_ref()
                        .is_some_and(|o| o.contains(&v));
                    self.doors.sample(t_s, open)
                }
            }
        };
        self.count(outcome);
    }

    /// Evaluate at `now_s` and return a message if one is due: the period
    /// elapsed, a setpoint moved by more than `on_change_k`, or the mode or
    /// status changed. `unix_s` stamps it.
    pub fn poll(&mut self, now_s: f64, unix_s: f64) -> Option<SetpointMessage> {
        let msg = self.evaluate(now_s, unix_s);
        let period_s = self.cfg.output.period_ms as f64 / 1000.0;
        let due = match &self.last_published {
            None => true,
            Some(last) => {
                let since = self.published.map_or(f64::INFINITY, |p| now_s - p.0);
                // (1 ms of slack: timer ticks jitter around the period.)
                since + 1e-3 >= period_s
                    || (msg.heating_setpoint_c - last.heating_setpoint_c).abs() > self.cfg.output.on_change_k
                    || (msg.cooling_setpoint_c - last.cooling_setpoint_c).abs() > self.cfg.output.on_change_k
                    || msg.mode != last.mode
                    || msg.status != last.status
            }
        };
        if !due {
            return None;
        }
        self.seq += 1;
        let mut msg = msg;
        msg.seq = self.seq;
        self.published = Some((now_s, msg.heating_setpoint_c, msg.cooling_setpoint_c));
        self.last_published = Some(msg.clone());
        Counters::inc(&self.counters.publishes);
        Some(msg)
    }

    /// The final message before stopping.
    pub fn stopping(&mut self, now_s: f64, unix_s: f64) -> SetpointMessage {
        let mut msg = self.evaluate(now_s, unix_s);
        msg.status = Status::Stopped;
        msg.reasons.push("daemon stopping".into());
        self.seq += 1;
        msg.seq = self.seq;
        Counters::inc(&self.counters.publishes);
        msg
    }

    fn used(
        value: Option<f64>,
        age_s: f64,
        stale: bool,
        clamped: bool,
        default: Option<f64>,
    ) -> (InputUsed, Option<f64>) {
        let defaulted = stale && default.is_some();
        let v = if stale { default } else { value };
        (
            InputUsed {
                value: v,
                age_s: age_s.is_finite().then_some(age_s),
                stale,
                clamped,
                defaulted,
                outside_grid: false,
            },
            v,
        )
    }

    /// The setpoint the inputs call for now, before publishing decisions.
    fn evaluate(&mut self, now_s: f64, unix_s: f64) -> SetpointMessage {
        let ic = &self.cfg.inputs;
        let stale = [
            self.ambient.is_stale(now_s),
            self.irradiance.is_stale(now_s),
            self.passengers.is_stale(now_s),
            self.doors.is_stale(now_s),
        ];
        for (was, is) in self.stale_before.iter_mut().zip(stale) {
            if is && !*was {
                Counters::inc(&self.counters.stale_events);
            }
            *was = is;
        }
        let specs = [&ic.ambient, &ic.irradiance, &ic.passengers, &ic.doors];
        let (u_amb, amb) = Self::used(
            self.ambient.value(),
            self.ambient.age_s(now_s),
            stale[0],
            self.ambient.clamped,
            ic.ambient.default,
        );
        let (u_irr, irr) = Self::used(
            self.irradiance.value(),
            self.irradiance.age_s(now_s),
            stale[1],
            self.irradiance.clamped,
            ic.irradiance.default,
        );
        let (u_pas, pas) = Self::used(
            self.passengers.value(),
            self.passengers.age_s(now_s),
            stale[2],
            self.passengers.clamped,
            ic.passengers.default,
        );
        let (u_door, door) = Self::used(
            self.doors.open_fraction(now_s),
            self.doors.age_s(now_s),
            stale[3],
            false,
            ic.doors.default,
        );
        let mut inputs = InputsUsed {
            t_amb_c: u_amb,
            ghi_w_m2: u_irr,
            passengers: u_pas,
            door_open_frac: u_door,
        };
        let names = ["ambient", "irradiance", "passengers", "doors"];
        let mut reasons = Vec::new();
        let mut required_stale_since: Option<f64> = None;
        for i in 0..4 {
            if !stale[i] {
                continue;
            }
            let age = [
                self.ambient.age_s(now_s),
                self.irradiance.age_s(now_s),
                self.passengers.age_s(now_s),
                self.doors.age_s(now_s),
            ][i];
            if specs[i].required {
                // Stale since its last sample aged out, or since start.
                let since = if age.is_finite() {
                    now_s - age + specs[i].stale_after_s
                } else {
                    self.started_s
                };
                required_stale_since = Some(required_stale_since.map_or(since, |s: f64| s.min(since)));
                reasons.push(format!("{} stale (required)", names[i]));
            } else {
                reasons.push(format!(
                    "{} stale: default {} used",
                    names[i],
                    specs[i].default.unwrap_or(f64::NAN)
                ));
            }
        }
        let win = &self.table.header.windows[self.window];
        let table_id = TableId {
            identity: self.table.identity.clone(),
            window: win.name.clone(),
            pmv_min: win.pmv_min,
            pmv_max: win.pmv_max,
        };
        let mut msg = SetpointMessage {
            schema: SCHEMA,
            vehicle: self.cfg.vehicle.clone(),
            seq: 0,
            time_unix_s: unix_s,
            status: Status::Ok,
            reasons: Vec::new(),
            heating_setpoint_c: f64::NAN,
            cooling_setpoint_c: f64::NAN,
            t_cab_c: None,
            mode: None,
            rh_on: None,
            q_hvac_w: None,
            p_hvac_w: None,
            p_rh_w: None,
            p_tot_w: None,
            pmv: None,
            ppd: None,
            inputs,
            table: table_id,
        };
        let (target_heat, target_cool) = match required_stale_since {
            None => {
                let q = TableInputs {
                    t_amb_c: amb.unwrap_or(0.0),
                    ghi_w_m2: irr.unwrap_or(0.0),
                    passengers: pas.unwrap_or(0.0),
                    door_open_frac: door.unwrap_or(0.0),
                    sun_altitude_deg: None,
                    zeta_sh: None,
                };
                let sp = self.table.query(&q, self.window);
                for (d, axis) in self.table.axes().enumerate() {
                    if sp.outside[d] {
                        match axis {
                            AxisName::TAmbC => inputs.t_amb_c.outside_grid = true,
                            AxisName::GhiWM2 => inputs.ghi_w_m2.outside_grid = true,
                            AxisName::Passengers => inputs.passengers.outside_grid = true,
                            AxisName::DoorOpenFrac => inputs.door_open_frac.outside_grid = true,
                            _ => {}
                        }
                    }
                }
                msg.inputs = inputs;
                msg.t_cab_c = Some(sp.t_cab_c);
                msg.mode = Some(sp.mode);
                msg.rh_on = Some(sp.rh_on);
                msg.q_hvac_w = Some(sp.q_hvac_w);
                msg.p_hvac_w = Some(sp.p_hvac_w);
                msg.p_rh_w = Some(sp.p_rh_w);
                msg.p_tot_w = Some(sp.p_tot_w);
                msg.pmv = Some(sp.pmv);
                msg.ppd = Some(sp.ppd);
                if sp.exceeds_capacity {
                    reasons.push("needed heat exceeds the unit's capacity".into());
                }
                if !reasons.is_empty() {
                    msg.status = Status::Degraded;
                }
                (sp.heating_setpoint_c, sp.cooling_setpoint_c)
            }
            Some(since) => {
                let held = self
                    .last_good
                    .as_ref()
                    .filter(|_| now_s - since <= self.cfg.fallback.grace_s);
                match held {
                    Some(good) => {
                        msg.status = Status::Degraded;
                        reasons.push(format!(
                            "holding the last good setpoint (grace {} s)",
                            self.cfg.fallback.grace_s
                        ));
                        msg.t_cab_c = good.t_cab_c;
                        msg.mode = good.mode;
                        msg.rh_on = good.rh_on;
                        (good.heating_setpoint_c, good.cooling_setpoint_c)
                    }
                    None => {
                        msg.status = Status::Fallback;
                        reasons.push("conservative fallback curve".into());
                        let t_amb = (!stale[0]).then(|| self.ambient.value()).flatten();
                        self.cfg.fallback.setpoints(t_amb)
                    }
                }
            }
        };
        msg.reasons = reasons;
        // Rate limit relative to what was last published; but not from the
        // start-up fallback (published before any input arrived, while no
        // good setpoint exists yet): the first good one goes out at once.
        let (heat, cool) = match self.published {
            None => (target_heat, target_cool),
            Some(_) if self.last_good.is_none() => (target_heat, target_cool),
            Some((t0, h0, c0)) => {
                let step = self.cfg.output.rate_limit_k_per_min * (now_s - t0).max(0.0) / 60.0;
                (
                    h0 + (target_heat - h0).clamp(-step, step),
                    c0 + (target_cool - c0).clamp(-step, step),
                )
            }
        };
        msg.heating_setpoint_c = heat;
        msg.cooling_setpoint_c = cool;
        if msg.status == Status::Ok || (msg.status == Status::Degraded && required_stale_since.is_none()) {
            let mut good = msg.clone();
            good.heating_setpoint_c = target_heat;
            good.cooling_setpoint_c = target_cool;
            self.last_good = Some(good);
        }
        msg
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn pipeline(edit: impl Fn(String) -> String) -> Pipeline {
        let text = edit(include_str!("../../config/daemon.toml").to_string());
        let cfg = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml")).unwrap();
        let table = Table::load(concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table")).unwrap();
        Pipeline::new(Arc::new(cfg), Arc::new(table), Arc::new(Counters::default()), 0.0).unwrap()
    }

    fn feed(p: &mut Pipeline, t: f64, ambient: f64) {
        p.on_reading(t, InputId::Ambient, Reading::Value(ambient));
        p.on_reading(t, InputId::IrradianceMax, Reading::Value(100.0));
        p.on_reading(t, InputId::Irradiance, Reading::Value(0.0));
        p.on_reading(t, InputId::Passengers, Reading::Value(30.0));
        p.on_reading(t, InputId::Doors, Reading::Value(2.0));
    }

    #[test]
    fn setpoint_changes_are_rate_limited() {
        // 2 K/min, no filter: start in the cold, then jump to summer.
        let mut p = pipeline(|t| {
            t.replace("tau_s = 60.0", "tau_s = 0.0")
                .replace("max_step_per_s = 5.0", "max_step_per_s = 1000.0")
        });
        feed(&mut p, 0.0, -10.0);
        let first = p.poll(0.0, 0.0).unwrap();
        assert_eq!(first.status, Status::Ok);
        let h0 = first.heating_setpoint_c;
        let mut last = h0;
        let mut t_last = 0.0;
        for i in 1..=120 {
            let t = i as f64 * 0.5;
            feed(&mut p, t, 30.0);
            if let Some(m) = p.poll(t, t) {
                // Never faster than 2 K/min between consecutive messages.
                assert!((m.heating_setpoint_c - last).abs() <= 2.0 / 60.0 * 1.0 + 1e-9 || i == 1);
                last = m.heating_setpoint_c;
                t_last = t;
            }
        }
        // By its last message it has moved 2 K/min towards summer's (or
        // reached it).
        let mut free = pipeline(|t| {
            t.replace("tau_s = 60.0", "tau_s = 0.0")
                .replace("rate_limit_k_per_min = 2.0", "rate_limit_k_per_min = 1e9")
        });
        feed(&mut free, 0.0, 30.0);
        let target = free.poll(0.0, 0.0).unwrap().heating_setpoint_c;
        let step = 2.0 / 60.0 * t_last;
        let expected = h0 + (target - h0).clamp(-step, step);
        assert!(
            (target - h0).abs() > 0.1,
            "the jump must move the setpoint ({h0} → {target})"
        );
        assert!(
            (last - expected).abs() < 1e-6,
            "{h0} → {last}, expected {expected} (target {target})"
        );
    }

    #[test]
    fn the_first_good_setpoint_is_not_ramped_from_the_start_up_fallback() {
        let mut p = pipeline(|t| {
            t.replace("tau_s = 60.0", "tau_s = 0.0")
                .replace("max_step_per_s = 5.0", "max_step_per_s = 1000.0")
        });
        let fallback = p.poll(0.0, 0.0).unwrap();
        assert_eq!(fallback.status, Status::Fallback, "no input yet");
        feed(&mut p, 0.8, -10.0);
        let first = p.poll(0.8, 0.8).unwrap();
        assert_eq!(first.status, Status::Ok);
        let mut free = pipeline(|t| {
            t.replace("tau_s = 60.0", "tau_s = 0.0")
                .replace("rate_limit_k_per_min = 2.0", "rate_limit_k_per_min = 1e9")
        });
        feed(&mut free, 0.0, -10.0);
        let target = free.poll(0.0, 0.0).unwrap();
        assert!(
            (fallback.heating_setpoint_c - target.heating_setpoint_c).abs() > 0.1,
            "the step must be large enough to be rate-limited otherwise"
        );
        assert_eq!(first.heating_setpoint_c, target.heating_setpoint_c);
        assert_eq!(first.cooling_setpoint_c, target.cooling_setpoint_c);
        // From then on the limit holds (2 K/min): a jump to summer 1.2 s
        // later moves the setpoint by 0.04 K at most.
        feed(&mut p, 2.0, 30.0);
        let moved = p.poll(2.0, 2.0).unwrap();
        let step = (moved.heating_setpoint_c - first.heating_setpoint_c).abs();
        assert!(step > 0.0 && step <= 2.0 / 60.0 * 1.2 + 1e-9, "moved {step} K");
    }

    #[test]
    fn publishes_on_period_and_on_change_only() {
        let mut p = pipeline(|t| t.replace("tau_s = 60.0", "tau_s = 0.0"));
        feed(&mut p, 0.0, -10.0);
        assert!(p.poll(0.0, 0.0).is_some());
        // Same inputs 0.3 s later: nothing new, period 1 s not elapsed.
        feed(&mut p, 0.3, -10.0);
        assert!(p.poll(0.3, 0.3).is_none());
        feed(&mut p, 1.0, -10.0);
        assert!(p.poll(1.0, 1.0).is_some());
    }

    #[test]
    fn missing_signals_are_counted_not_used() {
        let mut p = pipeline(|t| t);
        p.on_reading(0.0, InputId::Ambient, Reading::Missing);
        assert_eq!(p.counters.snapshot().signals_not_available, 1);
        let m = p.poll(0.0, 0.0).unwrap();
        assert_eq!(m.status, Status::Fallback);
        assert_eq!((m.heating_setpoint_c, m.cooling_setpoint_c), (19.0, 26.0));
    }
}
