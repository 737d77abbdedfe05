//! Rule-based planners for soe: log replay (the expert), an IDM planner along the route
//! centreline, and a PDM-Closed-like planner. All implement `soe_sim::Planner` and plan the
//! scenarios of a batch in parallel.
#![deny(missing_docs)]

pub mod idm_planner;
pub mod lead;
pub mod log_replay;
pub mod pdm;
pub mod route_path;

pub use idm_planner::{IdmConfig, IdmPlanner};
pub use log_replay::LogReplayPlanner;
pub use pdm::{PdmClosedPlanner, PdmConfig};
pub use route_path::RoutePath;

use soe_sim::Planner;

/// The rule-based planners by command-line name.
pub fn by_name(name: &str) -> Option<Box<dyn Planner>> {
    match name {
        "log" => Some(Box::new(LogReplayPlanner)),
        "idm" => Some(Box::new(IdmPlanner::default())),
        "pdm" => Some(Box::new(PdmClosedPlanner::default())),
        _ => None,
    }
}
