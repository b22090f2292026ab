//! The pipeline's input vocabulary: which model input a reading is for,
//! what the reading says, and the timestamped event that carries it from
//! a source (the CAN reader, the stdin reader, a Zenoh subscriber, a log
//! in replay) to the pipeline. Sources depend on this module and the
//! pipeline does too; neither depends on the other.

/// The four model inputs, in the one order every list of them uses (the
/// config's `[inputs.*]` tables, the pipeline's conditioned inputs, the
/// published `inputs` object).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InputName {
    Ambient,
    Irradiance,
    Passengers,
    Doors,
}

impl InputName {
    pub const ALL: [InputName; 4] = [
        InputName::Ambient,
        InputName::Irradiance,
        InputName::Passengers,
        InputName::Doors,
    ];

    /// The name of its `[inputs.*]` table in `daemon.toml`.
    pub fn as_str(self) -> &'static str {
        match self {
            InputName::Ambient => "ambient",
            InputName::Irradiance => "irradiance",
            InputName::Passengers => "passengers",
            InputName::Doors => "doors",
        }
    }
}

impl std::fmt::Display for InputName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What a passenger count counts (PGN 64960 SPN 3043 on CAN; the Zenoh
/// inputs say it by their key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PassengerCount {
    /// Passengers on board: an absolute count (type 0).
    OnBoard,
    /// Passengers who boarded since the previous report (type 1).
    Boarded,
    /// Passengers who exited since the previous report (type 2).
    Exited,
    /// A door's in counter over Zenoh (`passenger_count.door_counts`
    /// says whether it is a running total or a count since its last report).
    DoorIn(u8),
    /// A door's out counter, likewise.
    DoorOut(u8),
}

/// What a reading is for. `IrradianceMax` is the solar sensor's maximum
/// (AMB2 SPN 2611), combined with the intensity into the irradiance.
/// `CabTemperature` and `CabHumidity` are the cabin feedback (SPN 170,
/// SPN 354): reported with each setpoint, never given to the table;
/// `CabCo2` (the cabin's CO2) and `AmbHumidity` (the outdoor air's
/// relative humidity) are the air sensors of `[feedback]`, which a table
/// with the cabin air uses (the fresh-air command, the humidity axis).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InputId {
    Ambient,
    /// Irradiance in W/m² (Zenoh) or solar intensity in % (CAN AMB2).
    Irradiance,
    IrradianceMax,
    Passengers(PassengerCount),
    /// A door state report: the raw value, compared with `open_values`.
    Doors,
    CabTemperature,
    CabHumidity,
    CabCo2,
    AmbHumidity,
    /// The depot's plugged-in signal on CAN (`[depot.plugged_in]`, its raw
    /// value, compared with `values`): for `daemon::depot`, never the table.
    PluggedIn,
}

impl InputId {
    /// The model input it feeds (none for the cabin feedback).
    pub fn input(self) -> Option<InputName> {
        match self {
            InputId::Ambient => Some(InputName::Ambient),
            InputId::Irradiance | InputId::IrradianceMax => Some(InputName::Irradiance),
            InputId::Passengers(_) => Some(InputName::Passengers),
            InputId::Doors => Some(InputName::Doors),
            InputId::CabTemperature
            | InputId::CabHumidity
            | InputId::CabCo2
            | InputId::AmbHumidity
            | InputId::PluggedIn => None,
        }
    }

    /// The reading of a model input's main signal (for the passengers, an
    /// absolute count: a CAN count's type is decided per frame).
    pub fn of(input: InputName) -> InputId {
        match input {
            InputName::Ambient => InputId::Ambient,
            InputName::Irradiance => InputId::Irradiance,
            InputName::Passengers => InputId::Passengers(PassengerCount::OnBoard),
            InputName::Doors => InputId::Doors,
        }
    }
}

/// A reading of an input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    Value(f64),
    /// The sender says it has no value (J1939 "not available"/"error").
    Missing,
}

/// The most readings one arrival carries for the pipeline (a CAN AMB
/// frame: the ambient and the cabin temperature; AMB2: the intensity and
/// maximum; a Zenoh door-count sample: in and out; and headroom).
pub const MAX_READINGS_PER_FRAME: usize = 4;

/// One arrival (a CAN frame, a Zenoh sample): its readings, stamped with
/// the time it arrived (seconds on the daemon's monotonic clock, or on a
/// log's own clock in replay). The pipeline applies all of them before it
/// decides whether a message is due, so a frame is never seen half
/// applied (its cabin temperature without its ambient), live as in replay.
///
/// A fixed array, not a `Vec`: one arrival per frame at 8,000 frames/s
/// goes through a bounded channel, and a heap allocation per frame is
/// work the hot path does not need (a crate such as `arrayvec` for eight
/// lines was not worth a dependency).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    pub t_s: f64,
    /// The J1939 source address of the frame it came from (the low byte of
    /// a 29-bit identifier); None for a Zenoh sample or an 11-bit frame.
    pub source_address: Option<u8>,
    readings: [(InputId, Reading); MAX_READINGS_PER_FRAME],
    len: u8,
}

impl Event {
    /// An arrival at `t_s` with no readings yet.
    pub fn at(t_s: f64) -> Event {
        Event {
            t_s,
            source_address: None,
            readings: [(InputId::Ambient, Reading::Missing); MAX_READINGS_PER_FRAME],
            len: 0,
        }
    }

    /// An arrival of one reading.
    pub fn one(t_s: f64, input: InputId, reading: Reading) -> Event {
        let mut ev = Event::at(t_s);
        ev.push(input, reading);
        ev
    }

    /// Add a reading; false (and nothing added) when it is full.
    pub fn push(&mut self, input: InputId, reading: Reading) -> bool {
        let Some(slot) = self.readings.get_mut(usize::from(self.len)) else {
            return false;
        };
        *slot = (input, reading);
        self.len += 1;
        true
    }

    /// Its readings, in the order they were decoded.
    pub fn readings(&self) -> &[(InputId, Reading)] {
        &self.readings[..usize::from(self.len)]
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}
