//! A documented, deterministic synthetic service day on the CAN bus: the
//! J1939 / Bus-FMS frames a city bus would send during a winter morning
//! block and a summer afternoon block, encoded through the DBC, as a
//! `candump -L` log (`data/service-day.log`, see `data/README.md`).
//!
//! Each block: the bus drives, stops every ~1–2 min (drive 40–80 s between
//! stops), opens its doors for 15–40 s while passengers alight and board,
//! and drives on. Ambient temperature drifts slowly (a linear trend plus
//! an AR(1) wander of about 0.15 K), the solar sensor follows a slow trend
//! broken by street-canyon shading (segments of 8–60 s at full sun,
//! partial or deep shade, 2 s ramps between them). The cabin temperature
//! (SPN 170) and the HVAC's electric power are the dynamic bus's
//! (`cabin.rs`): the five-reservoir model under those seconds' weather,
//! doors and passengers, its unit's controller holding the setpoints of
//! the daemon's own pipeline on the table. Passenger counts track a target load per block (ZTBus: load
//! terciles about 9 and 19 passengers, capacity about 160), with a fuller
//! peak in the summer block: at each stop a binomial share alights and a
//! binomial number boards, pulling the load towards the target.
//!
//! Frames (J1939 priority 6, source addresses of `config/bus.dbc`):
//! - AMB every 1 s (+0–2 ms jitter): cab interior and ambient temperature,
//!   barometric pressure; air inlet and road surface temperature "not
//!   available" (an electric bus has no engine air inlet sensor).
//! - AMB2 every 1 s, 500 ms after AMB: solar intensity and sensor maximum.
//! - HVAC_POWER (the project's own PGN 65361 of `config/bus.dbc`) every
//!   1 s, 250 ms after the second (no jitter): the unit's and the panels'
//!   electric power over that second and the unit's mode.
//! - DC1 and DC2 every 100 ms (+0–1 ms) and at once on every door change:
//!   doors 1–3 exist (lock "unlocked", open/enable per door), doors 4–10
//!   are sent "not available"; DC1's position of doors is 0 while a door
//!   is open, 1 while the last door closes (2.5 s), 2 when all are closed.
//! - Passenger counter (PGN 64960, by its Type of Passenger Count): at the
//!   start of a block the absolute count on board (type 0); at each stop,
//!   0.5–1.5 s after the doors closed, the passengers who exited (type 2)
//!   and, 20 ms later, those who boarded (type 1); at every 5th stop, 20 ms
//!   after that, the absolute count again. The counter misses one boarding
//!   passenger at every 7th stop (a counter's typical miss), so the
//!   integrated count drifts and the absolute counts re-anchor it.
//!
//! Deterministic: one seeded ChaCha8 stream, only `+ − × ÷` arithmetic
//! in the stops and the weather (no transcendental functions whose last
//! bits could differ between platforms), timestamps as integer
//! microseconds; the dynamic bus's cabin is deterministic on a platform
//! (see `cabin.rs` for across platforms). The log's clock is
//! synthetic: the summer block follows the winter block after a 2-minute
//! gap without frames (a depot stop), so that `canplayer` and replays at
//! log speed need not wait for months; nothing derives from the date.

use std::io::{self, Write};
use std::path::PathBuf;

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

use crate::can::candump::{LogFrame, Timestamp, write_record};
// The signals the generator writes: the dynamic bus's traffic's own.
use crate::can::decode::{Decoder, MessageIndex, SignalId};
use crate::can::encode::EncodeError;
use crate::can::frame::RawFrame;
use crate::dynamic::candump::TrafficSignals as Signals;

pub use super::block::BlockSpec;
use super::cabin::{BlockSecond, CabinSecond, DynamicCabin};
use super::environment::{ambient_series, solar_series};
use super::stops::{MS, Micros, S, Stop, door_state, plan_stops};

/// The seed of the committed log.
pub const DEFAULT_SEED: u64 = 20_240_116;

/// The whole day.
#[derive(Clone, Debug, PartialEq)]
pub struct ServiceDayConfig {
    pub seed: u64,
    /// CAN interface written in the log.
    pub interface: String,
    /// The day's start (the first block's `start_offset_s` counts from here).
    pub start: Timestamp,
    pub blocks: Vec<BlockSpec>,
    /// Bus capacity (passengers).
    pub capacity: u32,
    /// The setpoint table the daemon in the dynamic bus's loop runs on.
    pub table: PathBuf,
}

impl Default for ServiceDayConfig {
    /// The committed `data/service-day.log`: a 20-minute winter morning
    /// block (09:00 CET on 2024-01-16, −7.5 → −4 °C, low sun) and, after a
    /// 2-minute gap, a 20-minute summer afternoon block (28.5 → 33 °C,
    /// strong sun, a crowded stretch); the daemon on the crate's
    /// `lookup/default.table`.
    fn default() -> ServiceDayConfig {
        ServiceDayConfig {
            seed: DEFAULT_SEED,
            interface: "vcan0".into(),
            // 2024-01-16T08:00:00Z.
            start: Timestamp::new(1_705_392_000, 0),
            capacity: 160,
            table: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("lookup/default.table"),
            blocks: vec![
                BlockSpec {
                    name: "winter morning".into(),
                    start_offset_s: 0,
                    duration_s: 1200,
                    ambient_c: [-7.5, -4.0],
                    barometric_pressure_kpa: 96.5,
                    solar_intensity_pct: [6.0, 18.0],
                    solar_sensor_max_mw_per_cm2: 100.0,
                    // The tail of the morning peak, emptying.
                    passengers: [38.0, 14.0],
                    peak: None,
                    doors: 3,
                },
                BlockSpec {
                    name: "summer afternoon".into(),
                    start_offset_s: 1320,
                    duration_s: 1200,
                    ambient_c: [28.5, 33.0],
                    barometric_pressure_kpa: 96.0,
                    solar_intensity_pct: [62.0, 78.0],
                    solar_sensor_max_mw_per_cm2: 100.0,
                    passengers: [12.0, 24.0],
                    // School's out: a full stretch of about 5 minutes.
                    peak: Some((540, 840, 95.0)),
                    doors: 3,
                },
            ],
        }
    }
}

/// What a generated frame is meant to carry, for round-trip checks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Expected {
    /// The physical value requested (before quantisation).
    Value(f64),
    NotAvailable,
}

/// One frame of the day.
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratedFrame {
    pub timestamp: Timestamp,
    pub frame: RawFrame,
    /// Every signal the generator set, with what it meant.
    pub values: Vec<(SignalId, Expected)>,
}

#[derive(Debug, Error)]
pub enum ServiceDayError {
    #[error("the CAN database {dbc} lacks {what}, which the service-day generator writes")]
    MissingSignal { dbc: String, what: String },
    #[error("block {block}: {reason}")]
    BadBlock { block: String, reason: String },
    #[error("the service day's dynamic cabin: {0}")]
    Cabin(String),
    #[error(transparent)]
    Encode(#[from] EncodeError),
}

/// PGN 64960 SPN 3043, Type of Passenger Count: what its count counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassengerCountType {
    OnBoard = 0,
    Boarding = 1,
    Exiting = 2,
}

/// Frames in generation order, before sorting: (time, sequence, frame).
struct Out {
    frames: Vec<(Micros, u64, GeneratedFrame)>,
    seq: u64,
}

impl Out {
    fn push(&mut self, t: Micros, frame: GeneratedFrame) {
        self.frames.push((t, self.seq, frame));
        self.seq += 1;
    }
}

/// Build one frame of `message` with `values`.
fn build(
    decoder: &Decoder,
    message: MessageIndex,
    values: &[(SignalId, Expected)],
    timestamp: Timestamp,
) -> Result<GeneratedFrame, ServiceDayError> {
    let mut enc = decoder.encoder(message);
    for &(id, expected) in values {
        match expected {
            Expected::Value(v) => {
                enc.set(id, v)?;
            }
            Expected::NotAvailable => enc.set_not_available(id)?,
        }
    }
    Ok(GeneratedFrame {
        timestamp,
        frame: enc.frame(),
        values: values.to_vec(),
    })
}

/// Generate the whole day, in time order.
pub fn generate(decoder: &Decoder, config: &ServiceDayConfig) -> Result<Vec<GeneratedFrame>, ServiceDayError> {
    let sig = Signals::find(decoder).map_err(|what| ServiceDayError::MissingSignal {
        dbc: decoder.source().to_owned(),
        what,
    })?;
    let cabin = DynamicCabin::load(&config.table).map_err(ServiceDayError::Cabin)?;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut out = Out {
        frames: Vec::new(),
        seq: 0,
    };
    for block in &config.blocks {
        if block.doors == 0 || block.doors > 10 || block.duration_s == 0 {
            return Err(ServiceDayError::BadBlock {
                block: block.name.clone(),
                reason: "needs 1..=10 doors and a duration above 0 s".into(),
            });
        }
        generate_block(decoder, &sig, &cabin, config, block, &mut rng, &mut out)?;
    }
    // Block-relative times, so sort by the absolute timestamp.
    out.frames.sort_by_key(|(_, seq, f)| (f.timestamp, *seq));
    Ok(out.frames.into_iter().map(|(_, _, f)| f).collect())
}

/// One block: its stops planned, its per-second ambient temperature and
/// solar intensity drawn, its cabin run, then its AMB / AMB2 / HVAC_POWER,
/// door and passenger-counter frames (the random draws in that order, as
/// the committed log has them; the cabin draws none).
fn generate_block(
    decoder: &Decoder,
    sig: &Signals,
    dynamic: &DynamicCabin,
    config: &ServiceDayConfig,
    block: &BlockSpec,
    rng: &mut ChaCha8Rng,
    out: &mut Out,
) -> Result<(), ServiceDayError> {
    let frames = BlockFrames {
        decoder,
        sig,
        base: config.start.as_micros() + u64::from(block.start_offset_s) * S,
    };
    let seconds = block.duration_s as usize;
    let (initial_load, stops) = plan_stops(block, config.capacity, rng);
    let ambient = ambient_series(block, seconds, rng);
    let solar = solar_series(block, seconds, rng);
    let per_second = block_seconds(block, initial_load, &stops, &ambient, &solar);
    let cabin = dynamic.run(&per_second).map_err(|reason| ServiceDayError::BadBlock {
        block: block.name.clone(),
        reason,
    })?;
    frames.amb_frames(block, &ambient, &solar, &cabin, rng, out)?;
    frames.door_frames(block, &stops, rng, out)?;
    frames.passenger_counts(initial_load, &stops, out)
}

/// What the block's bus sees each second: the ambient temperature, the
/// roof sensor's irradiance (SPN 2610 % of the sensor maximum, 1 mW/cm² =
/// 10 W/m²), the passengers on board (changing when a stop's count is
/// reported) and the open doors' fraction at the second's start.
fn block_seconds(
    block: &BlockSpec,
    initial_load: u32,
    stops: &[Stop],
    ambient: &[f64],
    solar: &[f64],
) -> Vec<BlockSecond> {
    let doors = usize::from(block.doors);
    let mut load = initial_load;
    let mut next = stops.iter().peekable();
    ambient
        .iter()
        .zip(solar)
        .enumerate()
        .map(|(k, (&t_amb_c, &pct))| {
            let t = k as Micros * S;
            while let Some(stop) = next.peek() {
                if stop.count_at > t {
                    break;
                }
                load = stop.load_after;
                next.next();
            }
            let state = door_state(stops, doors, t);
            BlockSecond {
                t_amb_c,
                ghi_w_m2: pct / 100.0 * block.solar_sensor_max_mw_per_cm2 * 10.0,
                passengers: f64::from(load),
                door_open_frac: state.open.iter().filter(|&&o| o).count() as f64 / doors as f64,
            }
        })
        .collect()
}

/// Every door event of the stops (enable, open, closing, closed), sorted,
/// each time once.
fn door_events(stops: &[Stop]) -> Vec<Micros> {
    let mut events: Vec<Micros> = Vec::new();
    for stop in stops {
        events.extend([stop.enabled_from, stop.enabled_to, stop.first_open]);
        events.extend([stop.last_closing.0, stop.last_closing.1]);
        for c in stop.doors.iter().flatten() {
            events.extend([c.open_at, c.closed_at]);
        }
    }
    events.sort_unstable();
    events.dedup();
    events
}

/// Encodes one block's frames into [`Out`], at times relative to the
/// block's start.
struct BlockFrames<'a> {
    decoder: &'a Decoder,
    sig: &'a Signals,
    /// The block's start, in microseconds of the log's clock.
    base: u64,
}

impl BlockFrames<'_> {
    /// One frame of `message` with `values` at block time `t`.
    fn push(
        &self,
        out: &mut Out,
        t: Micros,
        message: MessageIndex,
        values: &[(SignalId, Expected)],
    ) -> Result<(), ServiceDayError> {
        out.push(
            t,
            build(self.decoder, message, values, Timestamp::from_micros(self.base + t))?,
        );
        Ok(())
    }

    /// AMB and AMB2, every second (with 0–2 ms of jitter), AMB2 500 ms
    /// after AMB; HVAC_POWER 250 ms after the second (no jitter, so the
    /// random draws are those of a log without it).
    fn amb_frames(
        &self,
        block: &BlockSpec,
        ambient: &[f64],
        solar: &[f64],
        cabin: &[CabinSecond],
        rng: &mut ChaCha8Rng,
        out: &mut Out,
    ) -> Result<(), ServiceDayError> {
        let sig = self.sig;
        for k in 0..block.duration_s as usize {
            let t = k as Micros * S + rng.next_u32() as Micros % (2 * MS);
            let values = [
                (sig.pressure, Expected::Value(block.barometric_pressure_kpa)),
                (sig.cabin, Expected::Value(cabin[k].t_cab_c)),
                (sig.ambient, Expected::Value(ambient[k])),
                (sig.air_inlet, Expected::NotAvailable),
                (sig.road, Expected::NotAvailable),
            ];
            self.push(out, t, sig.amb, &values)?;
            let c = &cabin[k];
            let values = [
                (sig.p_hvac, Expected::Value(c.p_hvac_w.clamp(0.0, 64_255.0))),
                (sig.p_rh, Expected::Value(c.p_rh_w.clamp(0.0, 64_255.0))),
                (sig.mode, Expected::Value(f64::from(c.mode))),
            ];
            self.push(out, k as Micros * S + 250 * MS, sig.power, &values)?;
            let t = k as Micros * S + 500 * MS + rng.next_u32() as Micros % (2 * MS);
            let values = [
                (sig.intensity, Expected::Value(solar[k])),
                (sig.sensor_max, Expected::Value(block.solar_sensor_max_mw_per_cm2)),
            ];
            self.push(out, t, sig.amb2, &values)?;
        }
        Ok(())
    }

    /// DC1 and DC2: every 100 ms (with 0–1 ms of jitter), and at once at
    /// every door event between.
    fn door_frames(
        &self,
        block: &BlockSpec,
        stops: &[Stop],
        rng: &mut ChaCha8Rng,
        out: &mut Out,
    ) -> Result<(), ServiceDayError> {
        let doors = usize::from(block.doors);
        let end = block.duration_s as Micros * S;
        let events = door_events(stops);
        let mut next_event = events.iter().copied().peekable();
        let mut t = 10 * MS;
        while t < end {
            while let Some(&e) = next_event.peek() {
                if e > t || e >= end {
                    break;
                }
                if e < t {
                    self.door_frames_at(stops, doors, e, false, rng, out)?;
                }
                next_event.next();
            }
            self.door_frames_at(stops, doors, t, true, rng, out)?;
            t += 100 * MS;
        }
        Ok(())
    }

    /// The DC1 and DC2 frames of time `t`: with jitter (the periodic
    /// frames), or without and DC2 0.2 ms later (a door event's frames).
    fn door_frames_at(
        &self,
        stops: &[Stop],
        doors: usize,
        t: Micros,
        jitter: bool,
        rng: &mut ChaCha8Rng,
        out: &mut Out,
    ) -> Result<(), ServiceDayError> {
        let sig = self.sig;
        let j1 = if jitter { rng.next_u32() as Micros % MS } else { 0 };
        let j2 = if jitter { rng.next_u32() as Micros % MS } else { 200 };
        let state = door_state(stops, doors, t + j1);
        let values = [
            (sig.position, Expected::Value(f64::from(state.position))),
            (sig.ramp, Expected::Value(0.0)),
            (sig.status2, Expected::Value(if state.any_enabled { 1.0 } else { 0.0 })),
        ];
        self.push(out, t + j1, sig.dc1, &values)?;
        let state = door_state(stops, doors, t + j2);
        let mut values = Vec::with_capacity(30);
        for (d, &(lock, open, enable)) in sig.doors.iter().enumerate() {
            if d < doors {
                values.push((lock, Expected::Value(0.0)));
                let o = if state.open[d] { 1.0 } else { 0.0 };
                values.push((open, Expected::Value(o)));
                let e = if state.enabled { 1.0 } else { 0.0 };
                values.push((enable, Expected::Value(e)));
            } else {
                values.push((lock, Expected::NotAvailable));
                values.push((open, Expected::NotAvailable));
                values.push((enable, Expected::NotAvailable));
            }
        }
        self.push(out, t + j2, sig.dc2, &values)
    }

    /// Passenger counter: the count on board at the start; after every stop
    /// the exitings and boardings (one boarding missed at every 7th stop),
    /// and the count on board again at every 5th.
    fn passenger_counts(&self, initial_load: u32, stops: &[Stop], out: &mut Out) -> Result<(), ServiceDayError> {
        let count = |t: Micros, kind: PassengerCountType, n: u32, out: &mut Out| -> Result<(), ServiceDayError> {
            let values = [
                (self.sig.count_type, Expected::Value(f64::from(kind as u8))),
                (self.sig.patrons, Expected::Value(f64::from(n))),
            ];
            self.push(out, t, self.sig.pc, &values)
        };
        count(500 * MS, PassengerCountType::OnBoard, initial_load, out)?;
        for (i, stop) in stops.iter().enumerate() {
            let missed = u32::from(i % 7 == 6 && stop.boarded > 0);
            count(stop.count_at, PassengerCountType::Exiting, stop.alighted, out)?;
            count(
                stop.count_at + 20 * MS,
                PassengerCountType::Boarding,
                stop.boarded - missed,
                out,
            )?;
            if i % 5 == 4 {
                count(
                    stop.count_at + 40 * MS,
                    PassengerCountType::OnBoard,
                    stop.load_after,
                    out,
                )?;
            }
        }
        Ok(())
    }
}

/// Write frames as a `candump -L` log on `interface`.
pub fn write_log<W: Write>(w: &mut W, interface: &str, frames: &[GeneratedFrame]) -> io::Result<()> {
    let mut w = io::BufWriter::new(w);
    for f in frames {
        write_record(&mut w, f.timestamp, interface, &LogFrame::Can(f.frame))?;
    }
    w.flush()
}

/// The default day (the committed `data/service-day.log`) as log text.
pub fn default_log(decoder: &Decoder) -> Result<String, ServiceDayError> {
    let config = ServiceDayConfig::default();
    let frames = generate(decoder, &config)?;
    let mut out = Vec::with_capacity(frames.len() * 54);
    write_log(&mut out, &config.interface, &frames).map_err(|e| ServiceDayError::BadBlock {
        block: "all".into(),
        reason: e.to_string(),
    })?;
    Ok(String::from_utf8(out).unwrap_or_default())
}
