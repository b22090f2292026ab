//! The bus in motion: the steady state's four reservoirs and heat flows
//! (eqs. 1–16) with heat capacities, an interior mass as a fifth
//! reservoir, the rooftop unit's controller in the loop, and what the
//! paper's steady state cannot answer: time to comfort after a cold
//! start, doors at every stop, a layover, and preheating at the depot.
//!
//! - [`reservoirs`]: `C_i dT_i/dt = Σ flows_i`, the flows being the
//!   steady state's own (`physics::heat`), and the Jacobian.
//! - [`integrate`]: one L-stable Rosenbrock step (ROS2).
//! - [`air`]: the cabin air's water and CO2 as states beside the
//!   reservoirs, stepped exactly with the steady state's balances.
//! - [`controller`]: the unit's PI with its dead band and clamps, the
//!   panels' thermostat, the outdoor-air damper's CO2 loop.
//! - [`run`]: a closed-loop run under [`run::Conditions`] and a
//!   [`run::Policy`], its time series and summary.
//! - [`service`]: the study's hourly scenarios as service days.
//! - [`precondition`]: when to start preheating at the depot and what
//!   setpoint to hold, on grid power.
//! - [`policy`]: a fixed setpoint or a setpoint curve as a run's policy
//!   (the daemon as one is [`crate::closed_loop`], above the daemon).
//! - [`candump`]: a run's CAN traffic as a `candump -L` log.
//! - [`plot`]: a run's figure (temperatures, setpoints, PMV, power,
//!   ambient and doors) as SVG.
//!
//! The capacities and the controller's settings are the bus file's
//! `[dynamic]` section ([`crate::physics::dynamics`]).

pub mod air;
pub mod candump;
pub mod controller;
pub mod integrate;
pub mod plot;
pub mod policy;
pub mod precondition;
pub mod reservoirs;
pub mod run;
pub mod service;

#[cfg(test)]
mod tests;
