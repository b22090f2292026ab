//! Synthetic vehicle data for demonstrations and tests, never on the
//! daemon's path: [`service_day`] generates the deterministic service day
//! on the CAN bus that `data/service-day.log` holds (frames of the default
//! database, with the setpoints the model expects for them), from the
//! plan of stops, doors and passengers in `stops`, the per-second
//! weather of `environment` and the dynamic bus's cabin of `cabin` (the
//! daemon in the loop), for the blocks of [`block`].

pub mod block;
mod cabin;
mod environment;
pub mod service_day;
mod stops;
