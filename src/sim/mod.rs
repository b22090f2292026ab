//! Synthetic vehicle data for demonstrations and tests, never on the
//! daemon's path: [`service_day`] generates the deterministic service day
//! on the CAN bus that `data/service-day.log` holds (frames of the default
//! database, with the setpoints the model expects for them), from the
//! plan of stops, doors and passengers in `stops` and the per-second
//! weather and cabin temperature of `environment`, for the blocks of
//! [`block`].

pub mod block;
mod environment;
pub mod service_day;
mod stops;
