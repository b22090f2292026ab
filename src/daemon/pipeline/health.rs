//! The health of each conditioned signal (the four inputs and the four
//! feedback signals: the cabin's temperature, humidity and CO2, the
//! outdoor humidity) beyond staleness: which CAN source addresses
//! send it and which one is used, samples rejected for being outside the
//! plausibility band, and a value stuck at the same raw bits for longer
//! than its `stuck_after_s` while the bus is in service. The pipeline
//! asks [`SourceChoice::admit`] before it takes a CAN reading, and
//! reports [`SignalHealth`] in the status queryable.
//!
//! The source of a signal: the configured `preferred_source_address`
//! only, when there is one (a value from any other address is ignored
//! and counted); else the first address that sends a valid value (not
//! J1939 "not available" or "error", which arrive as
//! [`Reading::Missing`]), kept while it keeps sending valid values; when
//! it has sent none for the signal's `stale_after_s`, the next address
//! with a valid value takes over. Mixing two senders' values would make
//! the step check reject them in turn and the filter average two sensors.

use serde::Serialize;

use crate::daemon::event::{InputId, Reading};

/// The conditioned signals, in the order the status lists them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    Ambient,
    Irradiance,
    Passengers,
    Doors,
    CabinTemperature,
    CabinHumidity,
    CabinCo2,
    AmbientHumidity,
}

impl Signal {
    pub const ALL: [Signal; 8] = [
        Signal::Ambient,
        Signal::Irradiance,
        Signal::Passengers,
        Signal::Doors,
        Signal::CabinTemperature,
        Signal::CabinHumidity,
        Signal::CabinCo2,
        Signal::AmbientHumidity,
    ];

    /// Its table in `daemon.toml`, as status reasons and the status name it.
    pub fn config_name(self) -> &'static str {
        match self {
            Signal::Ambient => "inputs.ambient",
            Signal::Irradiance => "inputs.irradiance",
            Signal::Passengers => "inputs.passengers",
            Signal::Doors => "inputs.doors",
            Signal::CabinTemperature => "feedback.cabin_temperature",
            Signal::CabinHumidity => "feedback.cabin_humidity",
            Signal::CabinCo2 => "feedback.cabin_co2",
            Signal::AmbientHumidity => "feedback.ambient_humidity",
        }
    }

    /// The signal a reading is for (None: the depot's plugged-in signal,
    /// which the depot state machine reads).
    pub fn of(input: InputId) -> Option<Signal> {
        Some(match input {
            InputId::Ambient => Signal::Ambient,
            InputId::Irradiance | InputId::IrradianceMax => Signal::Irradiance,
            InputId::Passengers(_) => Signal::Passengers,
            InputId::Doors => Signal::Doors,
            InputId::CabTemperature => Signal::CabinTemperature,
            InputId::CabHumidity => Signal::CabinHumidity,
            InputId::CabCo2 => Signal::CabinCo2,
            InputId::AmbHumidity => Signal::AmbientHumidity,
            InputId::PluggedIn => return None,
        })
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

/// One source address seen sending a signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SourceSeen {
    /// The J1939 source address.
    pub address: u8,
    /// Readings of the signal from it.
    pub readings: u64,
    /// Of those, valid values (not "not available" or "error").
    pub valid: u64,
    /// Valid values not used: another source is the signal's.
    pub ignored: u64,
}

/// Which sources send a signal and which one is used.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceChoice {
    pub preferred: Option<u8>,
    /// Seconds without a valid value from the source used before another
    /// may take over (the signal's `stale_after_s`).
    pub handover_after_s: f64,
    /// The sources seen, by address.
    pub seen: Vec<SourceSeen>,
    /// The source used, and when it last sent a valid value.
    used: Option<(u8, f64)>,
}

impl SourceChoice {
    pub fn new(preferred: Option<u8>, handover_after_s: f64) -> Self {
        SourceChoice {
            preferred,
            handover_after_s,
            seen: Vec::new(),
            used: None,
        }
    }

    /// The source used now (the preferred one, when configured).
    pub fn used(&self) -> Option<u8> {
        self.preferred.or(self.used.map(|(a, _)| a))
    }

    /// A reading from `address` at `t_s`: recorded, and whether the
    /// pipeline takes it (a "not available" is always passed on, to be
    /// counted; it never makes a source the signal's).
    pub fn admit(&mut self, address: u8, t_s: f64, reading: Reading) -> bool {
        let valid = matches!(reading, Reading::Value(v) if v.is_finite());
        let i = match self.seen.binary_search_by_key(&address, |s| s.address) {
            Ok(i) => i,
            Err(i) => {
                self.seen.insert(
                    i,
                    SourceSeen {
                        address,
                        readings: 0,
                        valid: 0,
                        ignored: 0,
                    },
                );
                i
            }
        };
        let Some(s) = self.seen.get_mut(i) else { return false };
        s.readings += 1;
        if !valid {
            return true;
        }
        s.valid += 1;
        let take = match (self.preferred, self.used) {
            (Some(p), _) => p == address,
            (None, None) => true,
            (None, Some((u, _))) if u == address => true,
            // The source used fell silent (or sends only "not available"):
            // hand over.
            (None, Some((_, last))) => {
                let silent_s = t_s - last;
                silent_s.is_nan() || silent_s > self.handover_after_s
            }
        };
        if take {
            self.used = Some((address, t_s));
        } else {
            s.ignored += 1;
        }
        take
    }
}

/// What the status reports of one signal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SignalHealth {
    /// Its table in `daemon.toml` (`inputs.ambient`, `feedback.cabin_temperature`, …).
    pub signal: &'static str,
    /// The plausibility band in force (null where unbounded).
    pub plausible: [Option<f64>; 2],
    /// Samples rejected since start for being outside the band.
    pub rejected_implausible: u64,
    /// The last such sample's value.
    pub last_implausible: Option<f64>,
    /// The accepted raw value has been unchanged for longer than
    /// `stuck_after_s` (0: off) while the bus was in service.
    pub stuck: bool,
    pub stuck_after_s: f64,
    /// Times it became stuck since start.
    pub stuck_episodes: u64,
    /// The CAN source addresses seen sending it, by address.
    pub sources_seen: Vec<SourceSeen>,
    /// The one used (the preferred one, when configured).
    pub source_used: Option<u8>,
    pub preferred_source_address: Option<u8>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_valid_source_is_used_and_not_available_never_wins() {
        let mut c = SourceChoice::new(None, 10.0);
        // 0x21 sends "not available" first: passed on, but not the source.
        assert!(c.admit(0x21, 0.0, Reading::Missing));
        assert_eq!(c.used(), None);
        assert!(c.admit(0x17, 0.5, Reading::Value(4.0)));
        assert_eq!(c.used(), Some(0x17));
        // A valid value from 0x21 now is ignored: 0x17 is the signal's.
        assert!(!c.admit(0x21, 1.0, Reading::Value(9.0)));
        assert!(c.admit(0x17, 1.5, Reading::Value(4.1)));
        let seen: Vec<_> = c
            .seen
            .iter()
            .map(|s| (s.address, s.readings, s.valid, s.ignored))
            .collect();
        assert_eq!(seen, [(0x17, 2, 2, 0), (0x21, 2, 1, 1)]);
        // 0x17 silent for longer than the handover time: 0x21 takes over.
        assert!(!c.admit(0x21, 11.5, Reading::Value(9.0)));
        assert!(c.admit(0x21, 11.6, Reading::Value(9.0)));
        assert_eq!(c.used(), Some(0x21));
    }

    #[test]
    fn a_preferred_source_is_the_only_one() {
        let mut c = SourceChoice::new(Some(0x21), 10.0);
        assert!(!c.admit(0x17, 0.0, Reading::Value(4.0)));
        assert!(
            !c.admit(0x17, 100.0, Reading::Value(4.0)),
            "no handover from a preferred source"
        );
        assert!(c.admit(0x21, 100.0, Reading::Value(5.0)));
        assert_eq!(c.used(), Some(0x21));
        assert_eq!(c.seen.iter().map(|s| s.ignored).sum::<u64>(), 2);
    }

    #[test]
    fn every_reading_maps_to_one_signal_and_names_are_distinct() {
        let names: std::collections::BTreeSet<_> = Signal::ALL.iter().map(|s| s.config_name()).collect();
        assert_eq!(names.len(), Signal::ALL.len());
        for (i, s) in Signal::ALL.into_iter().enumerate() {
            assert_eq!(s.index(), i);
        }
        assert_eq!(Signal::of(InputId::IrradianceMax), Some(Signal::Irradiance));
        assert_eq!(Signal::of(InputId::PluggedIn), None);
    }
}
