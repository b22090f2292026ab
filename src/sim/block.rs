//! One block of a service day: a bus's run from pull-out to pull-in, as
//! the day's generator ([`super::service_day`]) and the plan of its stops
//! (`stops`) both read it: when it starts and how long it runs, the
//! weather trend over it and the passenger load.

/// One block of the service day.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockSpec {
    pub name: String,
    /// Offset of the block's start from the day's start, s.
    pub start_offset_s: u32,
    pub duration_s: u32,
    /// Ambient temperature trend at the block's start and end, °C.
    pub ambient_c: [f64; 2],
    pub barometric_pressure_kpa: f64,
    /// Solar intensity (SPN 2610) trend in full sun at start and end, %.
    pub solar_intensity_pct: [f64; 2],
    /// Solar sensor maximum (SPN 2611), mW/cm².
    pub solar_sensor_max_mw_per_cm2: f64,
    /// Target passenger load at the block's start and end.
    pub passengers: [f64; 2],
    /// A fuller period: (from s, to s, target load).
    pub peak: Option<(u32, u32, f64)>,
    /// Doors of the bus, 1..=10.
    pub doors: u8,
}
