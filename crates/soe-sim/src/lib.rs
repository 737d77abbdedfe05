//! soe's closed-loop simulator, built to nuPlan's definitions: 0.1 s steps, a 22-sample
//! history buffer, the planner called at every iteration but the last, the two-stage
//! controller (LQR tracker + kinematic bicycle), log-replay and IDM agents, and a lockstep
//! batch runner that calls a planner once per step for many scenarios.
#![deny(missing_docs)]

pub mod agents;
pub mod controller;
pub mod history;
pub mod perfect_tracking;
pub mod planner;
pub mod runner;
pub mod trajectory;
pub mod vehicle;

pub use history::{HISTORY_BUFFER_SIZE, HistoryBuffer, HistorySample};
pub use planner::{
    FnPlanner, Planner, PlannerError, PlannerInitialization, PlannerInput, planner_fn,
};
pub use runner::{EgoController, Episode, SimConfig, simulate, simulate_batch};
