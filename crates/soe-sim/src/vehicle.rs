//! The ego vehicle (defined in soe-scenario so that the metrics share it without depending on
//! the simulator).

pub use soe_scenario::vehicle::*;
