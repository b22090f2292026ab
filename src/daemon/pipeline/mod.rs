//! The daemon's pipeline, independent of any bus or network: readings in,
//! conditioned inputs, a table query, status and fallback, rate limiting,
//! and the decision when to publish. `serve` drives it on the monotonic
//! clock, `replay` on a log's own clock, so both give the same setpoints.
//!
//! The publish contract: a message at least every `output.period_ms`
//! after the previous one (the caller asks [`Pipeline::next_due_s`] when
//! to poll next), and at once when a setpoint moves by more than
//! `output.on_change_k` or the mode or status changes.
//!
//! What the inputs are worth at an evaluation (fresh, stale, defaulted,
//! rejected, and the reasons they give) is [`inputs`]. The
//! pipeline's own parts: [`passenger_count`] (absolute counts, boardings
//! and exitings → occupancy), [`cab_feedback`] (the cabin's measured
//! temperature and humidity, and whether the cabin reaches its target),
//! [`cab_command`] (the controller's single target, the CM1 command) and
//! [`baseline`] (what the configured status-quo curve would draw, live);
//! [`fresh_air`] (the fresh-air command corrected by the cabin's CO2);
//! [`humidity`] (the setpoints moved for the cabin's measured humidity);
//! [`health`] (each signal's sources, plausibility band and stuck-at
//! state, in the status).

pub mod baseline;
pub mod cab_command;
pub mod cab_feedback;
pub mod fresh_air;
pub mod health;
pub mod humidity;
mod inputs;
pub mod passenger_count;

use std::sync::Arc;

use crate::daemon::condition::{DoorInput, SampleOutcome, ScalarInput};
use crate::daemon::config::{DaemonConfig, SignalHealthSpec, Source};
use crate::daemon::counters::Counters;
pub use crate::daemon::event::{Event, InputId, InputName, PassengerCount, Reading};
use crate::daemon::status::EnergyTally;
use crate::table::grid::AxisName;
use crate::table::{Table, TableError, TableInputs};
use crate::wire::SCHEMA;
use crate::wire::precondition::PreconditionUsed;
use crate::wire::setpoint::{InputUsed, InputsUsed, SetpointMessage, Status, TableId};
use baseline::LiveBaseline;
use cab_feedback::{CabFeedback, table_rh_pct};
use fresh_air::Co2Correction;
use health::{Signal, SignalHealth, SourceChoice};
use humidity::HumidityShift;
use passenger_count::{PassengerCounter, count_spec};

/// What was last published, and when.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Published {
    t_s: f64,
    heating_setpoint_c: f64,
    cooling_setpoint_c: f64,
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
    /// Absolute counts, boardings and exitings → the occupancy.
    counter: PassengerCounter,
    /// The cabin's measured temperature and humidity.
    feedback: CabFeedback,
    /// The relative humidity the table was built at (%).
    rh_table_pct: Option<f64>,
    /// The fresh-air command's correction by the cabin's CO2.
    co2_correction: Co2Correction,
    /// The setpoints' correction for the cabin's measured humidity.
    humidity_shift: HumidityShift,
    /// Irradiance from CAN: the latest sensor maximum (W/m²).
    irradiance_max_w_m2: Option<f64>,
    started_s: f64,
    /// Inputs stale at the last evaluation (to count stale events), in
    /// [`InputName::ALL`] order.
    stale_before: [bool; 4],
    /// The last setpoint computed with every required input fresh.
    last_good: Option<SetpointMessage>,
    published: Option<Published>,
    last_published: Option<SetpointMessage>,
    seq: u64,
    baseline: Option<Arc<LiveBaseline>>,
    energy: EnergyTally,
    /// The depot plan's setpoint, while it is held.
    precondition: Option<PreconditionUsed>,
    /// The J1939 node's reason for a degraded status (`set_node_reason`).
    node_reason: Option<String>,
    /// Per signal, in [`Signal::ALL`] order: its CAN sources, whether it
    /// was stuck at the last evaluation, and how often it became so.
    sources: [SourceChoice; 8],
    stuck_before: [bool; 8],
    stuck_episodes: [u64; 8],
    /// False while the bus is out of service (plugged in at the depot):
    /// no stuck-at flags then.
    in_service: bool,
}

/// A signal's plausibility keys, its `stale_after_s`, and whether it is
/// used at all.
fn signal_config(cfg: &DaemonConfig, s: Signal) -> (SignalHealthSpec, f64, bool) {
    let f = &cfg.feedback;
    match s {
        Signal::CabinTemperature => (
            f.cabin_temperature.health(),
            f.cabin_temperature.stale_after_s,
            f.cabin_temperature.enabled,
        ),
        Signal::CabinHumidity => (
            f.cabin_humidity.health(),
            f.cabin_humidity.stale_after_s,
            f.cabin_humidity.enabled,
        ),
        Signal::CabinCo2 => (f.cabin_co2.health(), f.cabin_co2.stale_after_s, f.cabin_co2.enabled),
        Signal::AmbientHumidity => (
            f.ambient_humidity.health(),
            f.ambient_humidity.stale_after_s,
            f.ambient_humidity.enabled,
        ),
        _ => {
            let i = cfg.inputs.get(match s {
                Signal::Ambient => InputName::Ambient,
                Signal::Irradiance => InputName::Irradiance,
                Signal::Passengers => InputName::Passengers,
                _ => InputName::Doors,
            });
            (i.health(), i.stale_after_s, true)
        }
    }
}

fn source_choices(cfg: &DaemonConfig) -> [SourceChoice; 8] {
    Signal::ALL.map(|s| {
        let (h, stale_after_s, _) = signal_config(cfg, s);
        SourceChoice::new(h.preferred_source_address, stale_after_s)
    })
}

impl Pipeline {
    /// A pipeline for `cfg` and `table`; fails if the configured window is
    /// not in the table.
    pub fn new(
        cfg: Arc<DaemonConfig>,
        table: Arc<Table>,
        counters: Arc<Counters>,
        now_s: f64,
    ) -> Result<Self, TableError> {
        let window = table.window_index(&cfg.window)?;
        let i = &cfg.inputs;
        Ok(Pipeline {
            window,
            ambient: ScalarInput::new(i.ambient.scalar_spec()),
            irradiance: ScalarInput::new(i.irradiance.scalar_spec()),
            passengers: ScalarInput::new(i.passengers.scalar_spec()),
            doors: DoorInput::new(i.doors.window_s.unwrap_or(600.0), i.doors.stale_after_s),
            counter: PassengerCounter::new(count_spec(&cfg)),
            feedback: CabFeedback::new(&cfg.feedback),
            rh_table_pct: table_rh_pct(&table),
            co2_correction: Co2Correction::default(),
            humidity_shift: HumidityShift::for_table(&table, &cfg.feedback.humidity_correction),
            irradiance_max_w_m2: None,
            started_s: now_s,
            stale_before: [false; 4],
            last_good: None,
            published: None,
            last_published: None,
            seq: 0,
            baseline: None,
            energy: EnergyTally::default(),
            precondition: None,
            node_reason: None,
            sources: source_choices(&cfg),
            stuck_before: [false; 8],
            stuck_episodes: [0; 8],
            in_service: true,
            cfg,
            table,
            counters,
        })
    }

    /// Swap in a new configuration and table (SIGHUP), keeping the
    /// conditioned inputs where their configuration allows.
    pub fn reload(&mut self, cfg: Arc<DaemonConfig>, table: Arc<Table>) -> Result<(), TableError> {
        let window = table.window_index(&cfg.window)?;
        let i = &cfg.inputs;
        self.ambient.spec = i.ambient.scalar_spec();
        self.irradiance.spec = i.irradiance.scalar_spec();
        self.passengers.spec = i.passengers.scalar_spec();
        self.doors.window_s = i.doors.window_s.unwrap_or(600.0);
        self.doors.stale_after_s = i.doors.stale_after_s;
        self.counter.spec = count_spec(&cfg);
        self.feedback.reconfigure(&cfg.feedback);
        self.rh_table_pct = table_rh_pct(&table);
        // The humidity correction's model is built with the reload, on its
        // blocking thread (`set_humidity_shift`): a bus model takes tens of
        // ms, more on a slow CPU, and the publish deadline must not wait.
        self.humidity_shift = HumidityShift::default();
        for (c, new) in self.sources.iter_mut().zip(source_choices(&cfg)) {
            // The sources seen are kept; the choice starts again if the
            // preferred address changed.
            if c.preferred != new.preferred {
                let seen = std::mem::take(&mut c.seen);
                *c = new;
                c.seen = seen;
            } else {
                c.handover_after_s = new.handover_after_s;
            }
        }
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

    /// The humidity correction of the table just loaded (after
    /// [`Self::reload`], which leaves it off).
    pub fn set_humidity_shift(&mut self, shift: HumidityShift) {
        self.humidity_shift = shift;
    }

    /// The baseline each message is compared with (None: none).
    pub fn set_baseline(&mut self, baseline: Option<Arc<LiveBaseline>>) {
        self.baseline = baseline;
    }

    /// Energy since start, optimal and baseline.
    pub fn energy(&self) -> EnergyTally {
        self.energy
    }

    /// When the next message is due at the latest (the period after the
    /// last one; now, before the first).
    pub fn next_due_s(&self) -> f64 {
        self.published.map_or(f64::NEG_INFINITY, |p| p.t_s + self.period_s())
    }

    fn period_s(&self) -> f64 {
        self.cfg.output.period_ms as f64 / 1000.0
    }

    fn count(&self, outcome: SampleOutcome) {
        let c = &self.counters;
        Counters::inc(match outcome {
            SampleOutcome::Accepted => &c.samples_accepted,
            SampleOutcome::Clamped => &c.samples_clamped,
            SampleOutcome::Rejected => &c.samples_rejected,
        });
    }

    /// Feed all readings of one arrival (a frame, a sample). A CAN
    /// reading from a source that is not its signal's (see [`health`]) is
    /// counted (`readings_other_source`) and not used.
    pub fn on_arrival(&mut self, ev: &Event) {
        for &(input, reading) in ev.readings() {
            if let (Some(address), Some(signal)) = (ev.source_address, Signal::of(input))
                && let Some(choice) = self.sources.get_mut(signal.index())
                && !choice.admit(address, ev.t_s, reading)
            {
                Counters::inc(&self.counters.readings_other_source);
                continue;
            }
            self.on_reading(ev.t_s, input, reading);
        }
    }

    /// Whether the bus is in service (not plugged in at the depot): out of
    /// service, an unchanged value is normal and no signal is flagged as
    /// stuck; the stuck-at time starts again on the return to service.
    pub fn set_in_service(&mut self, in_service: bool) {
        self.in_service = in_service;
    }

    /// The conditioned scalar of a signal (None: the doors, no scalar).
    fn scalar(&self, s: Signal) -> Option<&ScalarInput> {
        match s {
            Signal::Ambient => Some(&self.ambient),
            Signal::Irradiance => Some(&self.irradiance),
            Signal::Passengers => Some(&self.passengers),
            Signal::Doors => None,
            Signal::CabinTemperature => Some(&self.feedback.temperature),
            Signal::CabinHumidity => Some(&self.feedback.humidity),
            Signal::CabinCo2 => Some(&self.feedback.co2),
            Signal::AmbientHumidity => Some(&self.feedback.rh_amb),
        }
    }

    fn scalars_mut(&mut self) -> [&mut ScalarInput; 7] {
        [
            &mut self.ambient,
            &mut self.irradiance,
            &mut self.passengers,
            &mut self.feedback.temperature,
            &mut self.feedback.humidity,
            &mut self.feedback.co2,
            &mut self.feedback.rh_amb,
        ]
    }

    /// Samples rejected for being outside their band, over all signals.
    fn out_of_band_total(&self) -> u64 {
        Signal::ALL
            .iter()
            .filter_map(|&s| self.scalar(s))
            .map(|x| x.out_of_band)
            .sum()
    }

    /// Each signal's plausibility reasons at `now_s` (a sample outside its
    /// band within its `stale_after_s`, a value stuck), the inputs' and the
    /// feedback's apart; counts the signals that became stuck.
    fn health_reasons(&mut self, now_s: f64) -> (Vec<String>, Vec<String>) {
        if !self.in_service {
            for s in self.scalars_mut() {
                s.out_of_service(now_s);
            }
        }
        let (mut inputs, mut feedback) = (Vec::new(), Vec::new());
        for sig in Signal::ALL {
            let (h, stale_after_s, enabled) = signal_config(&self.cfg, sig);
            let Some(x) = self.scalar(sig).filter(|_| enabled) else {
                continue;
            };
            let name = sig.config_name();
            let mut reasons = Vec::new();
            if let Some(raw) = x.out_of_band_within(now_s, stale_after_s) {
                let band = |v: f64| {
                    if v.is_finite() {
                        format!("{v}")
                    } else {
                        "unbounded".into()
                    }
                };
                // (1e308 as 1e308, not as 309 digits.)
                let raw = if raw.abs() < 1e9 {
                    format!("{raw}")
                } else {
                    format!("{raw:e}")
                };
                reasons.push(format!(
                    "{name}: implausible sample {raw} outside the plausible band [{}, {}] rejected ({} since start; \
                     the last plausible value is used; see {name}.plausible)",
                    band(x.spec.plausible_min),
                    band(x.spec.plausible_max),
                    x.out_of_band
                ));
            }
            let stuck = x.stuck_for_s(now_s);
            if let (Some(for_s), Some(raw)) = (stuck, x.last_raw()) {
                reasons.push(format!(
                    "{name}: the value {raw} unchanged for {for_s:.0} s in service (stuck_after_s {}): the sensor \
                     may be stuck; still used",
                    h.stuck_after_s
                ));
            }
            let i = sig.index();
            if stuck.is_some() && !self.stuck_before[i] {
                self.stuck_episodes[i] += 1;
                Counters::inc(&self.counters.signals_stuck);
            }
            self.stuck_before[i] = stuck.is_some();
            match sig {
                Signal::CabinTemperature | Signal::CabinHumidity | Signal::CabinCo2 | Signal::AmbientHumidity => {
                    feedback.extend(reasons)
                }
                _ => inputs.extend(reasons),
            }
        }
        (inputs, feedback)
    }

    /// Each signal's sources, band and stuck-at state, for the status.
    pub fn signal_health(&self) -> Vec<SignalHealth> {
        Signal::ALL
            .into_iter()
            .map(|sig| {
                let (h, _, _) = signal_config(&self.cfg, sig);
                let x = self.scalar(sig);
                let finite = |v: f64| v.is_finite().then_some(v);
                let choice = &self.sources[sig.index()];
                SignalHealth {
                    signal: sig.config_name(),
                    plausible: x.map_or([None, None], |x| {
                        [finite(x.spec.plausible_min), finite(x.spec.plausible_max)]
                    }),
                    rejected_implausible: x.map_or(0, |x| x.out_of_band),
                    last_implausible: x.and_then(|x| match x.last_rejection {
                        Some(crate::daemon::condition::Rejection::OutOfBand(v)) => Some(v),
                        _ => None,
                    }),
                    stuck: self.stuck_before[sig.index()],
                    stuck_after_s: h.stuck_after_s,
                    stuck_episodes: self.stuck_episodes[sig.index()],
                    sources_seen: choice.seen.clone(),
                    source_used: choice.used(),
                    preferred_source_address: h.preferred_source_address,
                }
            })
            .collect()
    }

    /// Feed one reading taken at `t_s`.
    pub fn on_reading(&mut self, t_s: f64, input: InputId, reading: Reading) {
        let Reading::Value(v) = reading else {
            Counters::inc(&self.counters.signals_not_available);
            return;
        };
        let out_of_band_before = self.out_of_band_total();
        let outcome = match input {
            // The daemon's depot state machine reads it, not the pipeline.
            InputId::PluggedIn => return,
            InputId::Ambient => self.ambient.sample(t_s, v),
            InputId::Passengers(kind) => self.passenger_count(t_s, kind, v),
            InputId::CabTemperature => self.feedback.sample_temperature(t_s, v),
            InputId::CabHumidity => self.feedback.sample_humidity(t_s, v),
            InputId::CabCo2 => self.feedback.sample_co2(t_s, v),
            InputId::AmbHumidity => self.feedback.sample_rh_amb(t_s, v),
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
                if self.cfg.inputs.irradiance.source == Source::Can {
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
        let out_of_band = self.out_of_band_total().saturating_sub(out_of_band_before);
        if out_of_band > 0 {
            Counters::add(&self.counters.samples_implausible, out_of_band);
        }
    }

    /// One passenger count (see `passenger_count::feed`).
    fn passenger_count(&mut self, t_s: f64, kind: PassengerCount, v: f64) -> SampleOutcome {
        passenger_count::feed(&mut self.counter, &mut self.passengers, &self.counters, t_s, kind, v)
    }

    /// Evaluate at `now_s` and return a message if one is due: the period
    /// elapsed (see [`Pipeline::next_due_s`]), a setpoint moved by more
    /// than `on_change_k`, or the mode or status changed. `unix_s` stamps
    /// it.
    pub fn poll(&mut self, now_s: f64, unix_s: f64) -> Option<SetpointMessage> {
        let msg = self.evaluate(now_s, unix_s);
        let due = match &self.last_published {
            None => true,
            Some(last) => {
                let on_change = self.cfg.output.on_change_k;
                // (1 ms of slack: a timer set for the deadline may read the
                // clock a hair before it.)
                now_s + 1e-3 >= self.next_due_s()
                    || (msg.heating_setpoint_c - last.heating_setpoint_c).abs() > on_change
                    || (msg.cooling_setpoint_c - last.cooling_setpoint_c).abs() > on_change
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
        self.price_baseline(&mut msg);
        if let (Some(p), Some(last)) = (self.published, &self.last_published) {
            self.energy.add(now_s - p.t_s, last.p_tot_w, last.p_baseline_w);
        }
        self.published = Some(Published {
            t_s: now_s,
            heating_setpoint_c: msg.heating_setpoint_c,
            cooling_setpoint_c: msg.cooling_setpoint_c,
        });
        self.last_published = Some(msg.clone());
        Counters::inc(&self.counters.publishes);
        Some(msg)
    }

    /// The baseline's power in the message's conditions (not in fallback,
    /// where the inputs the table needs are not all there).
    fn price_baseline(&self, msg: &mut SetpointMessage) {
        let Some(b) = &self.baseline else { return };
        msg.baseline = Some(b.name.clone());
        if msg.status == Status::Fallback || msg.p_tot_w.is_none() {
            return;
        }
        let i = &msg.inputs;
        if let (Some(t), Some(g), Some(n), Some(d)) = (
            i.t_amb_c.value,
            i.ghi_w_m2.value,
            i.passengers.value,
            i.door_open_frac.value,
        ) {
            msg.p_baseline_w = b.power_w(t, g, n, d);
        }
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

    /// The setpoint the inputs call for now, before publishing decisions.
    fn evaluate(&mut self, now_s: f64, unix_s: f64) -> SetpointMessage {
        let Assessed {
            states,
            mut reasons,
            required_stale_since,
            suspect,
        } = self.assess_inputs(now_s);
        let (input_health, feedback_health) = self.health_reasons(now_s);
        reasons.extend(input_health);
        let mut msg = self.blank_message(unix_s, states.map(|s| s.used));
        let (target_heat, target_cool) = match required_stale_since {
            None => {
                let [amb, irr, pas, door] = states.map(|s| s.value.unwrap_or(0.0));
                let (heat, cool) = self.table_setpoint(now_s, &mut msg, &mut reasons, [amb, irr, pas, door]);
                if !reasons.is_empty() || suspect {
                    msg.status = Status::Degraded;
                }
                (heat, cool)
            }
            Some(since) => self.held_or_fallback(&mut msg, &mut reasons, now_s - since, &states),
        };
        msg.reasons = reasons;
        let (heat, cool) = self.rate_limited(now_s, target_heat, target_cool);
        msg.heating_setpoint_c = heat;
        msg.cooling_setpoint_c = cool;
        if required_stale_since.is_none() {
            let mut good = msg.clone();
            good.heating_setpoint_c = target_heat;
            good.cooling_setpoint_c = target_cool;
            self.last_good = Some(good);
        }
        self.apply_precondition(&mut msg);
        self.cabin(now_s, &mut msg);
        if !feedback_health.is_empty() {
            msg.reasons.extend(feedback_health);
            if msg.status == Status::Ok {
                msg.status = Status::Degraded;
            }
        }
        if let Some(r) = &self.node_reason {
            msg.reasons.push(r.clone());
            if msg.status == Status::Ok {
                msg.status = Status::Degraded;
            }
        }
        msg
    }

    /// A reason of the daemon's J1939 node (no source address: nothing
    /// sent on CAN) that makes the status degraded while it holds.
    pub fn set_node_reason(&mut self, reason: Option<String>) {
        self.node_reason = reason;
    }

    /// The depot plan's setpoint while it is held (`daemon::depot`; None:
    /// the table's, as always).
    pub fn set_precondition(&mut self, p: Option<PreconditionUsed>) {
        self.precondition = p.filter(|p| p.setpoint_c.is_finite());
    }

    /// Depot preconditioning: the plan's setpoint replaces the heating
    /// setpoint (preheat) or the cooling setpoint (precool), the mode with
    /// it, so that the controller's target is the plan's; the other
    /// setpoint moves aside only as far as keeps heating ≤ cooling. After
    /// the rate limit, so the held setpoint is the plan's from the start;
    /// at the end the rate limit brings the table's back from it. Never
    /// the table's record (`last_good`): the table's optimum is unchanged.
    fn apply_precondition(&self, msg: &mut SetpointMessage) {
        let Some(p) = self.precondition else { return };
        if p.heating {
            msg.heating_setpoint_c = p.setpoint_c;
            msg.cooling_setpoint_c = msg.cooling_setpoint_c.max(p.setpoint_c);
            msg.mode = Some(crate::solver::Mode::Heating);
        } else {
            msg.cooling_setpoint_c = p.setpoint_c;
            msg.heating_setpoint_c = msg.heating_setpoint_c.min(p.setpoint_c);
            msg.mode = Some(crate::solver::Mode::Cooling);
        }
        msg.precondition = Some(p);
    }

    /// The controller's target and the cabin feedback against it, into
    /// `msg`; a cabin off its target for too long degrades an ok status.
    fn cabin(&mut self, now_s: f64, msg: &mut SetpointMessage) {
        msg.t_cab_target_c =
            cab_command::target_c(msg.heating_setpoint_c, msg.cooling_setpoint_c, msg.mode, msg.t_cab_c);
        let a = self.feedback.assess(now_s, msg.t_cab_target_c);
        msg.t_cab_measured_c = a.t_cab_measured_c;
        msg.rh_measured_pct = a.rh_measured_pct;
        msg.co2_measured_ppm = a.co2_measured_ppm;
        msg.rh_amb_measured_pct = a.rh_amb_measured_pct;
        msg.t_cab_error_k = a.t_cab_error_k;
        msg.t_cab_off_target_s = a.t_cab_off_target_s;
        if let Some(reason) = a.reason {
            msg.reasons.push(reason);
            if msg.status == Status::Ok {
                msg.status = Status::Degraded;
            }
        }
    }

    /// A message with no setpoint yet.
    fn blank_message(&self, unix_s: f64, inputs: [InputUsed; 4]) -> SetpointMessage {
        let win = &self.table.header.windows[self.window];
        SetpointMessage {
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
            p_baseline_w: None,
            baseline: None,
            t_cab_target_c: f64::NAN,
            t_cab_measured_c: None,
            rh_measured_pct: None,
            co2_measured_ppm: None,
            rh_amb_measured_pct: None,
            rh_table_pct: self.rh_table_pct,
            humidity_shift: None,
            t_cab_error_k: None,
            t_cab_off_target_s: None,
            passenger_count: self.counter.used(),
            inputs: InputsUsed::from_list(inputs),
            table: TableId {
                identity: self.table.identity.clone(),
                window: win.name.clone(),
                pmv_min: win.pmv_min,
                pmv_max: win.pmv_max,
            },
            precondition: None,
            cabin_air: None,
        }
    }

    /// The table's setpoint at the inputs (ambient, irradiance,
    /// passengers, door fraction, and the outdoor humidity where it is
    /// measured), filled into `msg` with the cabin air's command corrected
    /// by the cabin's measured CO2; returns the target (heating, cooling)
    /// setpoints.
    fn table_setpoint(
        &mut self,
        now_s: f64,
        msg: &mut SetpointMessage,
        reasons: &mut Vec<String>,
        x: [f64; 4],
    ) -> (f64, f64) {
        let mut q = TableInputs::new(x[0], x[1], x[2], x[3]);
        q.rh_amb_pct = self.feedback.rh_amb_pct(now_s);
        let sp = self.table.query(&q, self.window);
        for (d, axis) in self.table.axes().enumerate() {
            let name = match axis {
                AxisName::TAmbC => InputName::Ambient,
                AxisName::GhiWM2 => InputName::Irradiance,
                AxisName::Passengers => InputName::Passengers,
                AxisName::DoorOpenFrac => InputName::Doors,
                _ => continue,
            };
            if sp.outside[d] {
                input_used_mut(&mut msg.inputs, name).outside_grid = true;
            }
        }
        msg.t_cab_c = Some(sp.t_cab_c);
        msg.mode = Some(sp.mode);
        msg.rh_on = Some(sp.rh_on);
        msg.q_hvac_w = Some(sp.q_hvac_w);
        msg.p_hvac_w = Some(sp.p_hvac_w);
        msg.p_rh_w = Some(sp.p_rh_w);
        msg.p_tot_w = Some(sp.p_tot_w);
        msg.pmv = Some(sp.pmv);
        msg.ppd = Some(sp.ppd);
        msg.cabin_air = match (self.table.query_air(&q, self.window, &sp), self.table.air_config()) {
            (Some(a), Some(cfg)) => {
                let co2 = self.feedback.co2_ppm(now_s);
                let k = self.cfg.feedback.co2_integral_m3_h_per_ppm_s;
                Some(self.co2_correction.apply(now_s, co2, k, &a, cfg))
            }
            (a, _) => a,
        };
        if let Some(a) = &msg.cabin_air {
            // The table's comfort was worked out at the cabin's own
            // humidity, which the cabin sensor is held against.
            msg.rh_table_pct = Some(a.rh_cab_pct);
        }
        if sp.exceeds_capacity {
            reasons.push("needed heat exceeds the unit's capacity".into());
        }
        let (mut heat_c, mut cool_c) = (sp.heating_setpoint_c, sp.cooling_setpoint_c);
        let (shift, reason) = self.humidity_shift.at(
            now_s,
            &self.cfg.feedback.humidity_correction,
            self.feedback.rh_cab_pct(now_s),
            msg.rh_table_pct,
            &q,
            self.window,
            sp.rh_on,
        );
        if let Some(u) = shift {
            heat_c += u.heating_k;
            cool_c = (cool_c + u.cooling_k).max(heat_c);
            msg.t_cab_c = Some(match sp.mode {
                crate::solver::Mode::Heating => heat_c,
                crate::solver::Mode::Cooling => cool_c,
                _ => sp.t_cab_c.clamp(heat_c, cool_c),
            });
            msg.humidity_shift = Some(u);
        }
        reasons.extend(reason);
        if let Some(why) = self
            .humidity_shift
            .unavailable
            .as_ref()
            .filter(|_| msg.rh_measured_pct.is_some())
        {
            reasons.push(why.clone());
        }
        (heat_c, cool_c)
    }

    /// A required input has been stale for `stale_for_s`: hold the last
    /// good setpoint for the grace period, then the fallback curve.
    fn held_or_fallback(
        &self,
        msg: &mut SetpointMessage,
        reasons: &mut Vec<String>,
        stale_for_s: f64,
        states: &[InputState; 4],
    ) -> (f64, f64) {
        let grace_s = self.cfg.fallback.grace_s;
        match self.last_good.as_ref().filter(|_| stale_for_s <= grace_s) {
            Some(good) => {
                msg.status = Status::Degraded;
                reasons.push(format!("holding the last good setpoint (grace {grace_s} s)"));
                msg.t_cab_c = good.t_cab_c;
                msg.mode = good.mode;
                msg.rh_on = good.rh_on;
                (good.heating_setpoint_c, good.cooling_setpoint_c)
            }
            None => {
                msg.status = Status::Fallback;
                reasons.push("conservative fallback curve".into());
                let ambient = &states[0];
                let t_amb = (!ambient.used.stale).then_some(self.ambient.value()).flatten();
                self.cfg.fallback.setpoints(t_amb)
            }
        }
    }

    /// Limit the change against what was last published; but not from the
    /// start-up fallback (published before any input arrived, while no good
    /// setpoint exists yet): the first good one goes out at once.
    fn rate_limited(&self, now_s: f64, heat_c: f64, cool_c: f64) -> (f64, f64) {
        match self.published {
            Some(p) if self.last_good.is_some() => {
                let step = self.cfg.output.rate_limit_k_per_min * (now_s - p.t_s).max(0.0) / 60.0;
                (
                    p.heating_setpoint_c + (heat_c - p.heating_setpoint_c).clamp(-step, step),
                    p.cooling_setpoint_c + (cool_c - p.cooling_setpoint_c).clamp(-step, step),
                )
            }
            _ => (heat_c, cool_c),
        }
    }
}

use inputs::{Assessed, InputState};

/// The message's record of one input.
fn input_used_mut(inputs: &mut InputsUsed, name: InputName) -> &mut InputUsed {
    match name {
        InputName::Ambient => &mut inputs.t_amb_c,
        InputName::Irradiance => &mut inputs.ghi_w_m2,
        InputName::Passengers => &mut inputs.passengers,
        InputName::Doors => &mut inputs.door_open_frac,
    }
}

#[cfg(test)]
mod tests;
