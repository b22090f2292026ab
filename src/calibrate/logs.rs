//! The time-series record a CAN logger (or the dynamic bus's simulator,
//! `simulate --candump`) writes: `candump -L` logs decoded with the
//! daemon's DBC and reduced, as they stream past, to windows of fixed
//! length (an hour by default) with the means the quasi-stationary model
//! needs ([`super::quasi_steady`]): ambient and cabin temperature, HVAC
//! electric power, the door-open fraction, passengers and irradiance
//! where the log has them, and how steady the cabin was; and within each
//! window the means of every minute ([`Minute`]), which drive the
//! reservoirs the cabin exchanges heat with ([`super::reservoirs`]).
//!
//! Signals (by SPN where J1939 has one, by name where it has not):
//! cabin temperature SPN 170 and ambient SPN 171 (AMB), the roof sensor's
//! SPN 2610 (percent of SPN 2611's maximum, AMB2), each door's open status
//! (DC2 `OpenStatusDoorN`), the count on board (PC `PatronCount` of count
//! type 0) and the HVAC's electric power, a DBC signal `MESSAGE.SIGNAL`
//! (`HVAC_POWER.HvacElectricPower`, the project's own message, unless told
//! otherwise) plus `HVAC_POWER.PanelElectricPower` where the DBC has it.
//!
//! Bad input is an error naming the file and the line (a line that is not
//! candump, time running backwards) or the signal (a log that never
//! carries the cabin temperature, the ambient or the power). Nothing is
//! interpolated over: a window with a gap in the cabin temperature longer
//! than [`MAX_GAP_S`] is marked incomplete and left out.

use std::collections::BTreeMap;
use std::io::BufRead;

use crate::can::candump::{CandumpReader, LogFrame};
use crate::can::decode::{Decoder, SignalId};

/// ASSUMPTION: a cabin-temperature reading at least every 10 s; a longer
/// silence is a gap (the logger stopped, the bus was off) and its window
/// is incomplete.
pub const MAX_GAP_S: f64 = 10.0;
/// The HVAC power signal the simulator writes (`config/bus.dbc`).
pub const DEFAULT_POWER_SIGNAL: &str = "HVAC_POWER.HvacElectricPower";
const PANEL_SIGNAL: (&str, &str) = ("HVAC_POWER", "PanelElectricPower");
const MODE_SIGNAL: (&str, &str) = ("HVAC_POWER", "UnitMode");

/// Length (s) of the sub-windows whose means drive the reservoirs: short
/// against their time constants (5 min for the inner shell, 43 min for the
/// interior mass with the bundled bus), long enough to keep a week small.
pub const MINUTE_S: f64 = 60.0;

/// One sub-window's means (cabin and ambient °C, GHI W/m², 0 without the
/// roof sensor); only sub-windows with a cabin and an ambient reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Minute {
    pub start_s: f64,
    pub t_cab_c: f64,
    pub t_amb_c: f64,
    pub ghi_w_m2: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct MinuteAcc {
    n_cab: u64,
    sum_cab: f64,
    n_amb: u64,
    sum_amb: f64,
    n_ghi: u64,
    sum_ghi: f64,
}

/// One window's means.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// The log and line of its first reading.
    pub file: String,
    pub line: usize,
    /// Start (s since the Unix epoch) and length (h).
    pub start_s: f64,
    pub hours: f64,
    pub t_amb_c: f64,
    pub t_cab_c: f64,
    /// Standard deviation of the cabin temperature (K) and the change of
    /// its mean from the first to the second half (K).
    pub t_cab_std_k: f64,
    pub t_cab_drift_k: f64,
    /// Mean electric power of the unit and the panels (W), and the panels'.
    pub p_hvac_w: f64,
    pub p_panels_w: f64,
    /// The power-weighted mean of the cabin-minus-ambient difference (K)
    /// and of its square (K²): the COP's curvature over the window's
    /// swings (a door's dip lowers the lift while the unit works hardest).
    pub p_dt_mean_k: f64,
    pub p_dt2_mean_k2: f64,
    /// The cabin temperature's rate (K/s) from the drift between halves.
    pub dt_cab_dt_k_per_s: f64,
    /// The door-open fraction that gives the window's mean door loss at
    /// its mean temperatures (eq. 6 goes with ζ·|ΔT|^1.5, so the doors'
    /// mean is weighted by the temperature difference at each reading);
    /// `None` without door frames.
    pub door_frac: Option<f64>,
    pub passengers: Option<f64>,
    pub ghi_w_m2: Option<f64>,
    /// The unit both heated and cooled within the window.
    pub mixed_modes: bool,
    /// The fraction of the power frames with the unit idle (0 where the
    /// log has no unit mode).
    pub idle_frac: f64,
    /// No gap longer than [`MAX_GAP_S`], readings to both ends.
    pub complete: bool,
    /// The means of its minutes, in time order.
    pub minutes: Vec<Minute>,
}

/// The signals looked up in the DBC.
struct Ids {
    cabin: SignalId,
    ambient: SignalId,
    solar: Option<(SignalId, SignalId)>,
    doors: Vec<SignalId>,
    count_type: Option<SignalId>,
    patrons: Option<SignalId>,
    power: SignalId,
    panels: Option<SignalId>,
    mode: Option<SignalId>,
}

#[derive(Debug, Clone, Default)]
struct Acc {
    file: String,
    line: usize,
    n_cab: u64,
    sum_cab: f64,
    sum_cab2: f64,
    halves: [(u64, f64); 2],
    first_cab_s: f64,
    last_cab_s: f64,
    max_gap_s: f64,
    n_amb: u64,
    sum_amb: f64,
    n_ghi: u64,
    sum_ghi: f64,
    n_pow: u64,
    sum_pow: f64,
    sum_panels: f64,
    sum_p_dt: f64,
    sum_p_dt2: f64,
    sum_p_known: f64,
    n_door: u64,
    sum_door: f64,
    sum_door_dt: f64,
    sum_dt: f64,
    n_pass: u64,
    sum_pass: f64,
    heating: bool,
    cooling: bool,
    n_idle: u64,
    minutes: BTreeMap<i64, MinuteAcc>,
}

/// Reads logs one after the other into windows.
pub struct LogReader<'d> {
    decoder: &'d Decoder,
    ids: Ids,
    window_s: f64,
    windows: BTreeMap<i64, Acc>,
    /// Which files carried each required signal.
    seen: Vec<String>,
}

fn split_signal(decoder: &Decoder, name: &str) -> Result<SignalId, String> {
    let (m, s) = name
        .split_once('.')
        .ok_or_else(|| format!("power signal {name:?}: give MESSAGE.SIGNAL (e.g. {DEFAULT_POWER_SIGNAL})"))?;
    decoder.signal(m, s).ok_or_else(|| {
        format!(
            "the CAN database {} has no signal {name} (the HVAC electric power)",
            decoder.source()
        )
    })
}

impl<'d> LogReader<'d> {
    /// A reader of logs with `decoder`'s DBC, the power in `power_signal`
    /// (`MESSAGE.SIGNAL`), in windows of `window_s` seconds.
    pub fn new(decoder: &'d Decoder, power_signal: &str, window_s: f64) -> Result<Self, String> {
        if !(window_s.is_finite() && window_s >= 60.0) {
            return Err(format!("window of {window_s} s: give at least 60 s"));
        }
        let need = |spn: u32, what: &str| {
            decoder
                .signal_by_spn(spn)
                .ok_or_else(|| format!("the CAN database {} has no SPN {spn} ({what})", decoder.source()))
        };
        let power = split_signal(decoder, power_signal)?;
        let doors = (1..=10)
            .filter_map(|d| decoder.signal("DC2", &format!("OpenStatusDoor{d}")))
            .collect();
        let ids = Ids {
            cabin: need(170, "cab interior temperature")?,
            ambient: need(171, "ambient air temperature")?,
            solar: decoder.signal_by_spn(2610).zip(decoder.signal_by_spn(2611)),
            doors,
            count_type: decoder.signal("PC", "PassengerCountType"),
            patrons: decoder.signal("PC", "PatronCount"),
            power,
            panels: decoder.signal(PANEL_SIGNAL.0, PANEL_SIGNAL.1).filter(|&p| p != power),
            mode: decoder.signal(MODE_SIGNAL.0, MODE_SIGNAL.1),
        };
        Ok(LogReader {
            decoder,
            ids,
            window_s,
            windows: BTreeMap::new(),
            seen: Vec::new(),
        })
    }

    /// Read one log (`name` for errors). Lines must be in time order.
    pub fn read<R: BufRead>(&mut self, input: R, name: &str) -> Result<(), String> {
        let ids = &self.ids;
        let window_s = self.window_s;
        let mut last_t_s = f64::NEG_INFINITY;
        let (mut t_cab, mut t_amb): (Option<f64>, Option<f64>) = (None, None);
        let mut passengers: Option<f64> = None;
        let mut last_cab_s: Option<f64> = None;
        let (mut n_cab, mut n_amb, mut n_pow) = (0u64, 0u64, 0u64);
        let mut door_state: Vec<Option<f64>> = vec![None; ids.doors.len()];
        for rec in CandumpReader::new(input) {
            let rec = rec.map_err(|e| format!("{name} {e}"))?;
            let LogFrame::Can(frame) = rec.frame else {
                continue;
            };
            let t_s = rec.timestamp.as_secs_f64();
            if t_s < last_t_s {
                return Err(format!(
                    "{name} line {}: the time {t_s:.6} goes back (before {last_t_s:.6}); a log must be in time order",
                    rec.line
                ));
            }
            last_t_s = t_s;
            let key = (t_s / window_s).floor() as i64;
            let mut cab_now = None;
            let mut amb_now = None;
            let mut solar = (None, None);
            let mut pow = None;
            let mut panels = None;
            let mut mode = None;
            let mut count = (None, None);
            let mut doors_seen = false;
            self.decoder.decode(&frame, |id, r| {
                let v = r.value();
                if id == ids.cabin {
                    cab_now = v;
                } else if id == ids.ambient {
                    amb_now = v;
                } else if id == ids.power {
                    pow = v;
                } else if Some(id) == ids.panels {
                    panels = v;
                } else if Some(id) == ids.mode {
                    mode = v;
                } else if ids.solar.is_some_and(|(i, _)| i == id) {
                    solar.0 = v;
                } else if ids.solar.is_some_and(|(_, m)| m == id) {
                    solar.1 = v;
                } else if Some(id) == ids.count_type {
                    count.0 = v;
                } else if Some(id) == ids.patrons {
                    count.1 = v;
                } else if let Some(d) = ids.doors.iter().position(|&x| x == id) {
                    door_state[d] = v;
                    doors_seen = true;
                }
            });
            if let (Some(0.0), Some(p)) = count {
                passengers = Some(p);
            }
            let acc = self.windows.entry(key).or_insert_with(|| Acc {
                file: name.to_owned(),
                line: rec.line,
                first_cab_s: f64::NAN,
                ..Acc::default()
            });
            let minute = acc.minutes.entry((t_s / MINUTE_S).floor() as i64).or_default();
            if let Some(a) = amb_now {
                t_amb = Some(a);
                acc.n_amb += 1;
                acc.sum_amb += a;
                n_amb += 1;
                minute.n_amb += 1;
                minute.sum_amb += a;
            }
            if let Some(c) = cab_now {
                minute.n_cab += 1;
                minute.sum_cab += c;
            }
            if let Some(c) = cab_now {
                t_cab = Some(c);
                n_cab += 1;
                if acc.n_cab == 0 {
                    acc.first_cab_s = t_s;
                }
                let gap = last_cab_s.map_or(0.0, |l| t_s - l);
                if acc.n_cab > 0 {
                    acc.max_gap_s = acc.max_gap_s.max(gap);
                }
                last_cab_s = Some(t_s);
                acc.last_cab_s = t_s;
                acc.n_cab += 1;
                acc.sum_cab += c;
                acc.sum_cab2 += c * c;
                let half = usize::from(t_s - key as f64 * window_s >= 0.5 * window_s);
                acc.halves[half].0 += 1;
                acc.halves[half].1 += c;
                if let Some(p) = passengers {
                    acc.n_pass += 1;
                    acc.sum_pass += p;
                }
            }
            if let (Some(pct), Some(max)) = solar {
                // SPN 2610: percent of the sensor's maximum (mW/cm², 10 W/m² each).
                let ghi_w_m2 = pct / 100.0 * max * 10.0;
                acc.n_ghi += 1;
                acc.sum_ghi += ghi_w_m2;
                if let Some(m) = acc.minutes.get_mut(&((t_s / MINUTE_S).floor() as i64)) {
                    m.n_ghi += 1;
                    m.sum_ghi += ghi_w_m2;
                }
            }
            if let Some(p) = pow {
                acc.n_pow += 1;
                acc.sum_pow += p + panels.unwrap_or(0.0);
                acc.sum_panels += panels.unwrap_or(0.0);
                if let (Some(c), Some(a)) = (t_cab, t_amb) {
                    let (w, dt) = (p + panels.unwrap_or(0.0), c - a);
                    acc.sum_p_known += w;
                    acc.sum_p_dt += w * dt;
                    acc.sum_p_dt2 += w * dt * dt;
                }
                n_pow += 1;
            }
            match mode {
                Some(0.0) => acc.n_idle += 1,
                Some(1.0) => acc.heating = true,
                Some(2.0) => acc.cooling = true,
                _ => {}
            }
            if doors_seen {
                let known: Vec<f64> = door_state.iter().flatten().copied().collect();
                if !known.is_empty() {
                    let frac = known.iter().filter(|&&v| v >= 0.5).count() as f64 / known.len() as f64;
                    let dt = match (t_cab, t_amb) {
                        (Some(c), Some(a)) => (c - a).abs().powf(1.5),
                        _ => 0.0,
                    };
                    acc.n_door += 1;
                    acc.sum_door += frac;
                    acc.sum_door_dt += frac * dt;
                    acc.sum_dt += dt;
                }
            }
        }
        for (n, what) in [
            (
                n_cab,
                "the cabin temperature (SPN 170, AMB.CabInteriorTemp)".to_string(),
            ),
            (
                n_amb,
                "the ambient temperature (SPN 171, AMB.AmbientAirTemp)".to_string(),
            ),
            (
                n_pow,
                format!("the HVAC power ({})", self.decoder.qualified_name(self.ids.power)),
            ),
        ] {
            if n == 0 {
                return Err(format!("{name}: the log never carries {what}"));
            }
        }
        self.seen.push(name.to_owned());
        Ok(())
    }

    /// The windows read, in time order.
    pub fn finish(self) -> Vec<Window> {
        let window_s = self.window_s;
        self.windows
            .into_iter()
            .filter(|(_, a)| a.n_cab > 0 && a.n_amb > 0 && a.n_pow > 0)
            .map(|(key, a)| {
                let start_s = key as f64 * window_s;
                let n = a.n_cab as f64;
                let t_cab_c = a.sum_cab / n;
                let t_amb_c = a.sum_amb / a.n_amb as f64;
                let var = (a.sum_cab2 / n - t_cab_c * t_cab_c).max(0.0);
                let half = |k: usize| (a.halves[k].0 > 0).then(|| a.halves[k].1 / a.halves[k].0 as f64);
                let drift = match (half(0), half(1)) {
                    (Some(x), Some(y)) => y - x,
                    _ => f64::INFINITY,
                };
                let door_frac = (a.n_door > 0).then(|| {
                    let mean = a.sum_door / a.n_door as f64;
                    let dt_mean = (t_cab_c - t_amb_c).abs().powf(1.5);
                    // ASSUMPTION: below 1 K between cabin and ambient the
                    // weighting is ill-conditioned and the plain mean is used.
                    if (t_cab_c - t_amb_c).abs() < 1.0 || a.sum_dt <= 0.0 {
                        mean
                    } else {
                        (a.sum_door_dt / a.n_door as f64) / dt_mean
                    }
                });
                let complete = a.max_gap_s <= MAX_GAP_S
                    && a.first_cab_s - start_s <= MAX_GAP_S
                    && start_s + window_s - a.last_cab_s <= MAX_GAP_S;
                Window {
                    file: a.file,
                    line: a.line,
                    start_s,
                    hours: window_s / 3600.0,
                    t_amb_c,
                    t_cab_c,
                    t_cab_std_k: var.sqrt(),
                    t_cab_drift_k: drift,
                    p_hvac_w: a.sum_pow / a.n_pow as f64,
                    p_panels_w: a.sum_panels / a.n_pow as f64,
                    p_dt_mean_k: if a.sum_p_known > 0.0 {
                        a.sum_p_dt / a.sum_p_known
                    } else {
                        t_cab_c - t_amb_c
                    },
                    p_dt2_mean_k2: if a.sum_p_known > 0.0 {
                        a.sum_p_dt2 / a.sum_p_known
                    } else {
                        (t_cab_c - t_amb_c).powi(2)
                    },
                    dt_cab_dt_k_per_s: if drift.is_finite() {
                        drift / (0.5 * window_s)
                    } else {
                        0.0
                    },
                    door_frac,
                    passengers: (a.n_pass > 0).then(|| a.sum_pass / a.n_pass as f64),
                    ghi_w_m2: (a.n_ghi > 0).then(|| a.sum_ghi / a.n_ghi as f64),
                    mixed_modes: a.heating && a.cooling,
                    idle_frac: a.n_idle as f64 / a.n_pow as f64,
                    complete,
                    minutes: a
                        .minutes
                        .iter()
                        .filter(|(_, m)| m.n_cab > 0 && m.n_amb > 0)
                        .map(|(&k, m)| Minute {
                            start_s: k as f64 * MINUTE_S,
                            t_cab_c: m.sum_cab / m.n_cab as f64,
                            t_amb_c: m.sum_amb / m.n_amb as f64,
                            ghi_w_m2: if m.n_ghi > 0 { m.sum_ghi / m.n_ghi as f64 } else { 0.0 },
                        })
                        .collect(),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::{DEFAULT_DBC, DEFAULT_DBC_PATH};

    fn decoder() -> Decoder {
        Decoder::from_dbc_str(DEFAULT_DBC, DEFAULT_DBC_PATH).unwrap()
    }

    #[test]
    fn bad_logs_name_the_file_and_the_line_or_signal() {
        let d = decoder();
        let mut r = LogReader::new(&d, DEFAULT_POWER_SIGNAL, 3600.0).unwrap();
        let e = r.read("(1.000000) vcan0 nonsense\n".as_bytes(), "a.log").unwrap_err();
        assert!(e.starts_with("a.log line 1"), "{e}");
        // A power frame only: no cabin temperature.
        let e = r
            .read("(1.250000) vcan0 18FF5119#E110000000000000\n".as_bytes(), "b.log")
            .unwrap_err();
        assert!(e.contains("b.log") && e.contains("SPN 170"), "{e}");
        let e = r
            .read(
                "(2.000000) vcan0 18FF5119#E110000000000000\n(1.000000) vcan0 18FF5119#E110000000000000\n".as_bytes(),
                "c.log",
            )
            .unwrap_err();
        assert!(e.contains("c.log line 2") && e.contains("back"), "{e}");
        let e = LogReader::new(&d, "HVAC_POWER.Nope", 3600.0).err().unwrap();
        assert!(e.contains("HVAC_POWER.Nope"), "{e}");
        assert!(LogReader::new(&d, "nodot", 3600.0).is_err());
    }
}
