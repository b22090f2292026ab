//! A dynamic run's CAN traffic as a `candump -L` log (`simulate
//! --candump run.log`): the frames a bus in service sends, in the frame
//! set, rates and DBC encoding of the bundled service day
//! (`src/sim/service_day.rs`, `data/README.md`), carrying what the
//! simulated bus did, so that `replay`, the daemon's cabin feedback and
//! the calibration read a physically consistent log: the cabin
//! temperature (SPN 170) is the dynamic bus's T_cab responding to the
//! run's setpoints, and HVAC_POWER (the project's own message of
//! `config/bus.dbc`) the electric power the unit and the panels drew.
//!
//! The log's clock is periodic (no jitter, integer microseconds, so the
//! same run writes the same bytes): in every second `n` of a segment, AMB
//! at `n`, HVAC_POWER at `n` + 250 ms, AMB2 at `n` + 500 ms, DC1 at `n` +
//! 10 ms + k·100 ms and DC2 0.2 ms after each DC1, and the passenger
//! counter's count on board (type 0) at `n` + 700 ms when one is due.
//! A frame at time `t` carries the run's state at `t`: the reservoirs
//! between two samples linearly interpolated (exact at a whole second with
//! the 1 s step), the conditions and the unit's output of the step that
//! contains `t` (the controller holds its output over a step, so the power
//! at `t` is that step's). The first step of a run has no sample at its
//! start and is not written; the log starts at the first sample.
//!
//! What the frames carry:
//! - AMB: cab interior temperature (the cabin air T_cab), ambient
//!   temperature, the barometric pressure of [`TrafficOptions`]; air inlet
//!   and road surface "not available".
//! - AMB2: the roof sensor's irradiance as SPN 2610 percent of a 100 mW/cm²
//!   (1,000 W/m²) sensor maximum, clamped at 100 %.
//! - DC1, DC2: `round(ζ_door · doors)` doors open (door 1 first), all doors
//!   enabled while any is open; ζ_door is 1 at a stop of a service day, so
//!   all doors open there, and a mean fraction of constant conditions
//!   (0.1, say) writes closed doors: the daemon reading such a log sees
//!   closed doors where the run used the mean.
//! - Passenger counter (PGN 64960): the count on board (type 0, rounded)
//!   at the start, after the doors close (the next 700 ms mark at least
//!   1 s later), when the rounded count changes, and at least every
//!   [`PASSENGER_REPEAT_S`] (ASSUMED: a counter that repeats its count,
//!   so that the daemon's passenger input never goes stale).
//! - HVAC_POWER every 1 s: the unit's electric power P_hvac, the panels'
//!   P_rh (W, 1 W/bit), the unit's mode (0 idle, 1 heating, 2 cooling).

use std::io::{self, Write};

use thiserror::Error;

use super::controller::UnitMode;
use super::run::Sample;
use crate::can::candump::{LogFrame, Timestamp, write_record};
use crate::can::decode::{Decoder, MessageIndex, SignalId};
use crate::can::encode::EncodeError;

/// ASSUMPTION: the longest time (s) between two counts on board.
pub const PASSENGER_REPEAT_S: u64 = 300;

const S_US: u64 = 1_000_000;
const MS_US: u64 = 1_000;

/// How the simulated bus's frames are written.
#[derive(Debug, Clone, PartialEq)]
pub struct TrafficOptions {
    /// The CAN interface named in every line.
    pub interface: String,
    /// Doors of the bus, 1..=10 (DC2 has ten; the others are "not
    /// available").
    pub doors: u8,
    /// SPN 108 (kPa): the model has no pressure; ASSUMED sea level.
    pub barometric_pressure_kpa: f64,
    /// SPN 2611 (mW/cm²): the irradiance that reads 100 %.
    pub solar_sensor_max_mw_per_cm2: f64,
}

impl Default for TrafficOptions {
    /// `vcan0`, three doors (the bundled service day's bus), 101.0 kPa,
    /// a 100 mW/cm² sensor.
    fn default() -> Self {
        TrafficOptions {
            interface: "vcan0".into(),
            doors: 3,
            barometric_pressure_kpa: 101.0,
            solar_sensor_max_mw_per_cm2: 100.0,
        }
    }
}

/// One stretch of a run on the log's clock: the samples of one service
/// day (or of a constant-conditions run) and the log time of `t_s = 0`.
#[derive(Debug, Clone, Copy)]
pub struct Segment<'a> {
    pub start: Timestamp,
    pub samples: &'a [Sample],
}

/// What was written.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Written {
    pub lines: u64,
    pub bytes: u64,
    /// HVAC_POWER frames among them.
    pub power_frames: u64,
}

#[derive(Debug, Error)]
pub enum TrafficError {
    #[error("the CAN database {dbc} lacks {what}, which `simulate --candump` writes; use the bundled config/bus.dbc")]
    MissingSignal { dbc: String, what: String },
    #[error("--candump: {0}")]
    Options(String),
    #[error("--candump: samples at t = {t_s} s are not increasing; the run's samples must be 1 per step")]
    Samples { t_s: f64 },
    #[error(transparent)]
    Encode(#[from] EncodeError),
    #[error(transparent)]
    Io(#[from] io::Error),
}

/// The signals a bus's HVAC traffic carries (here and in the bundled
/// service day, `crate::sim::service_day`), looked up once.
pub(crate) struct TrafficSignals {
    pub(crate) amb: MessageIndex,
    pub(crate) pressure: SignalId,
    pub(crate) cabin: SignalId,
    pub(crate) ambient: SignalId,
    pub(crate) air_inlet: SignalId,
    pub(crate) road: SignalId,
    pub(crate) amb2: MessageIndex,
    pub(crate) intensity: SignalId,
    pub(crate) sensor_max: SignalId,
    pub(crate) dc1: MessageIndex,
    pub(crate) position: SignalId,
    pub(crate) ramp: SignalId,
    pub(crate) status2: SignalId,
    pub(crate) dc2: MessageIndex,
    /// Per door 1..=10: (lock, open, enable).
    pub(crate) doors: Vec<(SignalId, SignalId, SignalId)>,
    pub(crate) pc: MessageIndex,
    pub(crate) count_type: SignalId,
    pub(crate) patrons: SignalId,
    pub(crate) power: MessageIndex,
    pub(crate) p_hvac: SignalId,
    pub(crate) p_rh: SignalId,
    pub(crate) mode: SignalId,
}

impl TrafficSignals {
    /// `Err` names what the DBC lacks (`message X`, `signal X.Y`).
    pub(crate) fn find(decoder: &Decoder) -> Result<TrafficSignals, String> {
        let missing = |what: String| what;
        let msg = |name: &str| decoder.message(name).ok_or_else(|| missing(format!("message {name}")));
        let sig = |m: &str, s: &str| decoder.signal(m, s).ok_or_else(|| missing(format!("signal {m}.{s}")));
        let mut doors = Vec::with_capacity(10);
        for d in 1..=10 {
            doors.push((
                sig("DC2", &format!("LockStatusDoor{d}"))?,
                sig("DC2", &format!("OpenStatusDoor{d}"))?,
                sig("DC2", &format!("EnableStatusDoor{d}"))?,
            ));
        }
        Ok(TrafficSignals {
            amb: msg("AMB")?,
            pressure: sig("AMB", "BarometricPressure")?,
            cabin: sig("AMB", "CabInteriorTemp")?,
            ambient: sig("AMB", "AmbientAirTemp")?,
            air_inlet: sig("AMB", "AirInletTemp")?,
            road: sig("AMB", "RoadSurfaceTemp")?,
            amb2: msg("AMB2")?,
            intensity: sig("AMB2", "SolarIntensity")?,
            sensor_max: sig("AMB2", "SolarSensorMax")?,
            dc1: msg("DC1")?,
            position: sig("DC1", "PositionOfDoors")?,
            ramp: sig("DC1", "RampWheelchairLiftPosition")?,
            status2: sig("DC1", "Status2OfDoors")?,
            dc2: msg("DC2")?,
            doors,
            pc: msg("PC")?,
            count_type: sig("PC", "PassengerCountType")?,
            patrons: sig("PC", "PatronCount")?,
            power: msg("HVAC_POWER")?,
            p_hvac: sig("HVAC_POWER", "HvacElectricPower")?,
            p_rh: sig("HVAC_POWER", "PanelElectricPower")?,
            mode: sig("HVAC_POWER", "UnitMode")?,
        })
    }
}

/// A signal's value in a frame: a number, or "not available".
#[derive(Debug, Clone, Copy)]
enum V {
    Num(f64),
    Na,
}

/// The HVAC_POWER mode code of a step: 0 idle, 1 heating, 2 cooling.
pub fn unit_mode_code(mode: UnitMode, q_hvac_w: f64) -> u8 {
    if q_hvac_w == 0.0 {
        0
    } else {
        match mode {
            UnitMode::Heating => 1,
            UnitMode::Cooling => 2,
        }
    }
}

/// Doors open for a door-open fraction ζ on a bus of `doors` doors.
pub fn doors_open(door_open_frac: f64, doors: u8) -> u8 {
    let n = (door_open_frac.clamp(0.0, 1.0) * f64::from(doors)).round();
    if n.is_finite() { n as u8 } else { 0 }
}

/// The writer's state over a log.
struct Out<'w, W: Write> {
    w: &'w mut W,
    interface: &'w str,
    written: Written,
    /// The last time written (µs), to keep the log in time order.
    last_us: u64,
}

impl<W: Write> Out<'_, W> {
    fn frame(
        &mut self,
        decoder: &Decoder,
        t_us: u64,
        message: MessageIndex,
        values: &[(SignalId, V)],
    ) -> Result<(), TrafficError> {
        let mut enc = decoder.encoder(message);
        for &(id, v) in values {
            match v {
                V::Num(x) => {
                    enc.set(id, x)?;
                }
                V::Na => enc.set_not_available(id)?,
            }
        }
        let t_us = t_us.max(self.last_us);
        self.last_us = t_us;
        let mut line = Vec::with_capacity(64);
        write_record(
            &mut line,
            Timestamp::from_micros(t_us),
            self.interface,
            &LogFrame::Can(enc.frame()),
        )?;
        self.w.write_all(&line)?;
        self.written.lines += 1;
        self.written.bytes += line.len() as u64;
        Ok(())
    }
}

/// A frame due within a step, in time order within a second.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Amb,
    Doors,
    Power,
    Amb2,
    Count,
}

/// Write the run's traffic, segment after segment, as `candump -L` lines.
pub fn write_traffic<W: Write>(
    w: &mut W,
    decoder: &Decoder,
    opts: &TrafficOptions,
    segments: &[Segment],
) -> Result<Written, TrafficError> {
    if !(1..=10).contains(&opts.doors) {
        return Err(TrafficError::Options(format!("{} doors: give 1…10", opts.doors)));
    }
    if !(opts.barometric_pressure_kpa.is_finite() && (0.0..=125.0).contains(&opts.barometric_pressure_kpa)) {
        return Err(TrafficError::Options(format!(
            "barometric pressure {} kPa: give 0…125",
            opts.barometric_pressure_kpa
        )));
    }
    if !(opts.solar_sensor_max_mw_per_cm2.is_finite() && opts.solar_sensor_max_mw_per_cm2 > 0.0) {
        return Err(TrafficError::Options(format!(
            "solar sensor maximum {} mW/cm²: give a number > 0",
            opts.solar_sensor_max_mw_per_cm2
        )));
    }
    let ids = TrafficSignals::find(decoder).map_err(|what| TrafficError::MissingSignal {
        dbc: decoder.source().to_owned(),
        what,
    })?;
    let mut out = Out {
        w,
        interface: &opts.interface,
        written: Written::default(),
        last_us: 0,
    };
    for seg in segments {
        write_segment(&mut out, decoder, &ids, opts, seg)?;
    }
    out.w.flush()?;
    Ok(out.written)
}

fn us_of(t_s: f64) -> u64 {
    let us = (t_s * 1e6).round();
    if us.is_finite() && us > 0.0 { us as u64 } else { 0 }
}

fn write_segment<W: Write>(
    out: &mut Out<W>,
    decoder: &Decoder,
    ids: &TrafficSignals,
    opts: &TrafficOptions,
    seg: &Segment,
) -> Result<(), TrafficError> {
    let base = seg.start.as_micros();
    let doors = opts.doors;
    let mut last_count_us: Option<u64> = None;
    let mut last_count: Option<f64> = None;
    let mut count_after_us: Option<u64> = None;
    let mut were_open = false;
    for pair in seg.samples.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let (from_us, to_us) = (us_of(a.t_s), us_of(b.t_s));
        if to_us <= from_us {
            return Err(TrafficError::Samples { t_s: b.t_s });
        }
        // The frames due in [from, to), each at its place in its second.
        let mut due: Vec<(u64, Kind)> = Vec::new();
        let mut sec = from_us / S_US * S_US;
        while sec < to_us {
            for (off, kind) in [
                (0, Kind::Amb),
                (250 * MS_US, Kind::Power),
                (500 * MS_US, Kind::Amb2),
                (700 * MS_US, Kind::Count),
            ] {
                let t = sec + off;
                if (from_us..to_us).contains(&t) {
                    due.push((t, kind));
                }
            }
            for k in 0..10 {
                let t = sec + 10 * MS_US + k * 100 * MS_US;
                if (from_us..to_us).contains(&t) {
                    due.push((t, Kind::Doors));
                }
            }
            sec += S_US;
        }
        due.sort_unstable();
        let n_open = doors_open(b.door_open_frac, doors);
        let open = n_open > 0;
        if were_open && !open {
            count_after_us = Some(from_us + S_US);
        }
        were_open = open;
        let passengers = b.passengers.round().clamp(0.0, 250.0);
        for (t_us, kind) in due {
            let at = base + t_us;
            match kind {
                Kind::Amb => {
                    let f = (t_us - from_us) as f64 / (to_us - from_us) as f64;
                    let t_cab_c = a.t_cab_c + (b.t_cab_c - a.t_cab_c) * f;
                    let values = [
                        (ids.pressure, V::Num(opts.barometric_pressure_kpa)),
                        (ids.cabin, V::Num(t_cab_c)),
                        (ids.ambient, V::Num(b.t_amb_c)),
                        (ids.air_inlet, V::Na),
                        (ids.road, V::Na),
                    ];
                    out.frame(decoder, at, ids.amb, &values)?;
                }
                Kind::Amb2 => {
                    let max = opts.solar_sensor_max_mw_per_cm2;
                    let pct = (100.0 * b.ghi_w_m2 / (10.0 * max)).clamp(0.0, 100.0);
                    let values = [(ids.intensity, V::Num(pct)), (ids.sensor_max, V::Num(max.min(100.0)))];
                    out.frame(decoder, at, ids.amb2, &values)?;
                }
                Kind::Power => {
                    let values = [
                        (ids.p_hvac, V::Num(b.p_hvac_w.clamp(0.0, 64_255.0))),
                        (ids.p_rh, V::Num(b.p_rh_w.clamp(0.0, 64_255.0))),
                        (ids.mode, V::Num(f64::from(unit_mode_code(b.mode, b.q_hvac_w)))),
                    ];
                    out.frame(decoder, at, ids.power, &values)?;
                    out.written.power_frames += 1;
                }
                Kind::Doors => {
                    let values = [
                        (ids.position, V::Num(if open { 0.0 } else { 2.0 })),
                        (ids.ramp, V::Num(0.0)),
                        (ids.status2, V::Num(if open { 1.0 } else { 0.0 })),
                    ];
                    out.frame(decoder, at, ids.dc1, &values)?;
                    let mut values = Vec::with_capacity(30);
                    for (d, &(lock, o, e)) in ids.doors.iter().enumerate() {
                        if d < usize::from(doors) {
                            values.push((lock, V::Num(0.0)));
                            values.push((o, V::Num(if d < usize::from(n_open) { 1.0 } else { 0.0 })));
                            values.push((e, V::Num(if open { 1.0 } else { 0.0 })));
                        } else {
                            values.extend([(lock, V::Na), (o, V::Na), (e, V::Na)]);
                        }
                    }
                    out.frame(decoder, at + 200, ids.dc2, &values)?;
                }
                Kind::Count => {
                    let due = last_count_us.is_none_or(|l| t_us >= l + PASSENGER_REPEAT_S * S_US)
                        || last_count != Some(passengers)
                        || count_after_us.is_some_and(|c| t_us >= c && !open);
                    if due {
                        let values = [(ids.count_type, V::Num(0.0)), (ids.patrons, V::Num(passengers))];
                        out.frame(decoder, at, ids.pc, &values)?;
                        last_count_us = Some(t_us);
                        last_count = Some(passengers);
                        count_after_us = None;
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::{DEFAULT_DBC, DEFAULT_DBC_PATH};

    fn decoder() -> Decoder {
        Decoder::from_dbc_str(DEFAULT_DBC, DEFAULT_DBC_PATH).unwrap()
    }

    fn sample(t_s: f64, door_open_frac: f64, passengers: f64) -> Sample {
        Sample {
            t_s,
            t_amb_c: -5.0,
            ghi_w_m2: 1500.0,
            passengers,
            door_open_frac,
            heat_sp_c: 20.0,
            cool_sp_c: 26.0,
            mode: UnitMode::Heating,
            t_cab_c: 19.0 + t_s / 100.0,
            t_int_c: 18.0,
            t_rh_c: None,
            t_si_c: 10.0,
            t_so_c: 0.0,
            t_mr_c: 15.0,
            pmv: -0.5,
            ppd: 10.0,
            q_hvac_w: 9000.0,
            p_hvac_w: 4321.4,
            p_rh_w: 0.0,
            p_tot_w: 4321.4,
            q_door_w: 0.0,
            q_h_si_w: 0.0,
            q_k_w: 0.0,
            q_h_so_w: 0.0,
            q_r_so_w: 0.0,
            q_sol_w: 0.0,
            q_pass_w: 0.0,
            rh_cab_pct: 40.0,
            co2_ppm: None,
            fresh_air_m3_h: 0.0,
            q_latent_w: 0.0,
        }
    }

    fn write(samples: &[Sample]) -> (String, Written) {
        let mut out = Vec::new();
        let seg = [Segment {
            start: Timestamp::new(1_000, 0),
            samples,
        }];
        let w = write_traffic(&mut out, &decoder(), &TrafficOptions::default(), &seg).unwrap();
        (String::from_utf8(out).unwrap(), w)
    }

    #[test]
    fn doors_and_modes_map_to_their_codes() {
        assert_eq!(doors_open(0.0, 3), 0);
        assert_eq!(doors_open(0.1, 3), 0);
        assert_eq!(doors_open(0.34, 3), 1);
        assert_eq!(doors_open(1.0, 3), 3);
        assert_eq!(doors_open(7.0, 3), 3);
        assert_eq!(doors_open(f64::NAN, 3), 0);
        assert_eq!(unit_mode_code(UnitMode::Heating, 0.0), 0);
        assert_eq!(unit_mode_code(UnitMode::Heating, 5.0), 1);
        assert_eq!(unit_mode_code(UnitMode::Cooling, -5.0), 2);
    }

    #[test]
    fn a_second_has_its_frames_in_time_order() {
        let samples: Vec<Sample> = (1..=5)
            .map(|k| sample(k as f64, if k == 3 { 1.0 } else { 0.0 }, 40.0))
            .collect();
        let (text, w) = write(&samples);
        // 4 windows of 1 s: AMB, HVAC_POWER, AMB2, 10 × (DC1, DC2) each,
        // and the count on board at the start and a second after the doors
        // closed (at 3 s: the 4.7 s mark).
        assert_eq!(w.power_frames, 4);
        assert_eq!(w.lines, 4 * 23 + 2, "{text}");
        assert!(text.contains("(0000001004.700000) vcan0 18FDC021#0028"), "{text}");
        assert_eq!(w.bytes, text.len() as u64);
        let lines: Vec<&str> = text.lines().collect();
        assert!(
            lines[0].starts_with("(0000001001.000000) vcan0 18FEF517#"),
            "{}",
            lines[0]
        );
        assert!(text.contains("(0000001001.250000) vcan0 18FF5119#E110"), "{text}");
        // 1,500 W/m² reads 100 % of a 1,000 W/m² sensor: 250 = 0xFA.
        assert!(text.contains("(0000001001.500000) vcan0 18FDE019#FAFA"), "{text}");
        // The window [2 s, 3 s) is sample 3's step: all three doors open.
        assert!(text.contains("(0000001002.010000) vcan0 18FE4E21#40"), "{text}");
        assert!(text.contains("(0000001002.010200) vcan0 18FDA521#1445FD"), "{text}");
        assert!(text.contains("(0000001003.010000) vcan0 18FE4E21#02"), "{text}");
        let stamps: Vec<&str> = lines.iter().map(|l| &l[1..18]).collect();
        assert!(stamps.windows(2).all(|p| p[0] <= p[1]), "{text}");
    }

    #[test]
    fn nothing_to_write_and_bad_options_are_not_panics() {
        assert_eq!(write(&[]).1, Written::default());
        assert_eq!(write(&[sample(1.0, 0.0, 1.0)]).1.lines, 0);
        let mut out = Vec::new();
        let bad = TrafficOptions {
            doors: 0,
            ..TrafficOptions::default()
        };
        let e = write_traffic(&mut out, &decoder(), &bad, &[]).unwrap_err();
        assert!(e.to_string().contains("--candump"), "{e}");
        let samples = [sample(2.0, 0.0, 1.0), sample(1.0, 0.0, 1.0)];
        let seg = [Segment {
            start: Timestamp::new(0, 0),
            samples: &samples,
        }];
        let e = write_traffic(&mut out, &decoder(), &TrafficOptions::default(), &seg).unwrap_err();
        assert!(matches!(e, TrafficError::Samples { .. }), "{e}");
        let other = Decoder::from_dbc_str("VERSION \"\"\n", "other.dbc").unwrap();
        let e = write_traffic(&mut out, &other, &TrafficOptions::default(), &[]).unwrap_err();
        assert!(e.to_string().contains("other.dbc"), "{e}");
    }
}
