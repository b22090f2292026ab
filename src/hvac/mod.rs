//! HVAC hardware beyond the paper's unlimited unit (its outlook: component
//! sizing with "component limitations such as the maximum heating
//! capacity"): unit files with COP curves per refrigerant and capacities
//! that depend on the ambient temperature ([`unit`], [`capacity`]), and a
//! concept's system of main heater, PTC backup and cooling unit, which
//! prices a state's HVAC heat or reports the shortfall ([`system`]).

pub mod capacity;
pub mod system;
pub mod unit;

pub use capacity::Capacity;
pub use system::{Delivery, HvacSystem, Priced};
pub use unit::{CopSpec, HeatingCop, HvacUnit, UnitFile};
