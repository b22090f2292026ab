//! The physics layer: the steady-state model of the bus (paper Sec. 2),
//! everything the solvers, the table and the study build on.
//!
//! - [`config`]: `config/bus.toml`, every parameter and open assumption,
//!   validated.
//! - [`model`]: the bus ready to solve ([`model::BusModel`]) and the
//!   operating scenario ([`model::Scenario`]).
//! - [`heat`]: the heat flows between the four reservoirs (eqs. 1–14) and
//!   the balance of eq. (16).
//! - [`solar`]: sun position and solar gains (eqs. 7–12); [`ghi`]: a
//!   roof sensor's global irradiance split into direct and diffuse.
//! - [`psychro`]: moist-air psychrometrics (ASHRAE Fundamentals ch. 1);
//!   [`cabin_air`]: the cabin's water and CO2 balances, fresh air and the
//!   evaporator coil's dehumidification.
//! - [`cop`]: the HVAC unit's COP against the temperature lift (eq. 15).
//! - [`dynamics`]: the bus file's optional `[dynamic]` section, heat
//!   capacities and the unit's controller for [`crate::dynamic`].
//! - [`geometry`]: ceiling panels, passenger placement and view fractions
//!   (Sec. 4.2).
//!
//! Comfort (EN ISO 7730) is [`crate::comfort`], the minimum-power solvers
//! [`crate::solver`]; neither is needed to change a heat flow here.

pub mod cabin_air;
pub mod cabin_air_config;
pub mod config;
pub mod config_error;
pub mod cop;
pub mod dynamics;
pub mod geometry;
pub mod ghi;
pub mod heat;
pub mod local_comfort;
pub mod model;
pub mod psychro;
pub mod solar;
