//! Thermal comfort after EN ISO 7730:2005 (Fanger's PMV/PPD) and the inputs
//! the bus model feeds it: clothing insulation from the ambient temperature
//! (Havenith et al. 2012), view factors from a passenger to the ceiling
//! panels, and the mean radiant temperature of eq. (18) of the paper; and
//! local discomfort (clause 6: draught, radiant asymmetry, vertical air
//! temperature difference) in [`local`].
//!
//! Every function names the clause or the source it implements. The PMV
//! solver here is the crate's own (it is called millions of times by the
//! solvers and must not round or return NaN); the `thermalcomfort` crate is
//! kept as an independent oracle in the tests.

pub mod batch;
pub mod clothing;
pub mod local;
pub mod mrt;
pub mod pmv;
pub mod view_factor;
