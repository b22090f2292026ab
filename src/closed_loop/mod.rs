//! The daemon in the loop of the dynamic bus: what sits above both the
//! simulator ([`crate::dynamic`]) and the online daemon ([`crate::daemon`]),
//! so that neither imports the other's upper half. The daemon's depot
//! planner uses the dynamic bus; the runs here use the daemon's pipeline.
//!
//! - [`daemon_policy`]: the daemon's own pipeline as a run's policy.
//! - [`year`]: a weather year of service days per policy against the
//!   steady state's prediction for the same hours.

pub mod daemon_policy;
pub mod year;
