//! The planner contract: initialise once per scenario, then plan a whole lockstep batch of
//! scenarios at one iteration index (DESIGN.md section 4).

use crate::history::HistoryBuffer;
use soe_scenario::{
    LaneId, LightStatus, MapIndex, Pose, RoadblockId, Scenario, Trajectory, VehicleParameters,
};

/// A planner's failure at one scenario and step; it ends that scenario, never the batch.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct PlannerError(pub String);

impl PlannerError {
    /// An error from any message.
    pub fn new(msg: impl Into<String>) -> Self {
        Self(msg.into())
    }
}

/// What a planner learns once per scenario (nuPlan's `PlannerInitialization`).
#[derive(Debug, Clone, Copy)]
pub struct PlannerInitialization<'a> {
    /// Position of the scenario in the batch; inputs carry the same slot.
    pub slot: usize,
    /// The scenario. Planners other than log replay must read only its map, route and goal:
    /// the expert log and future agent states are privileged.
    pub scenario: &'a Scenario,
    /// The map index of the scenario's map.
    pub map: &'a MapIndex,
    /// The route's roadblock ids, in order.
    pub route_roadblocks: &'a [RoadblockId],
    /// Mission goal, if any.
    pub mission_goal: Option<Pose>,
    /// The ego vehicle the simulator drives (`SimConfig::vehicle`), so that a planner plans
    /// and builds its features for the same box the metrics score.
    pub vehicle: &'a VehicleParameters,
}

/// What a planner receives at each iteration (nuPlan's `PlannerInput`).
#[derive(Debug, Clone, Copy)]
pub struct PlannerInput<'a> {
    /// Position of the scenario in the batch.
    pub slot: usize,
    /// Iteration index from 0.
    pub iteration: usize,
    /// Current time stamp, microseconds.
    pub timestamp_us: i64,
    /// The last 22 ego states and observations, oldest first; the last is now.
    pub history: &'a HistoryBuffer,
    /// Traffic-light statuses now.
    pub traffic_lights: &'a [(LaneId, LightStatus)],
    /// The scenario (same caveat as in [`PlannerInitialization`]).
    pub scenario: &'a Scenario,
    /// Its map index.
    pub map: &'a MapIndex,
    /// The ego vehicle the simulator drives (as in [`PlannerInitialization`]).
    pub vehicle: &'a VehicleParameters,
}

/// A closed-loop planner. One call plans every scenario of the batch at one iteration, so a
/// learned planner runs one batched forward pass per step.
///
/// Planners keep per-scenario state indexed by `slot`, reset by [`Planner::initialize`].
pub trait Planner: Send {
    /// A short name for logs and files.
    fn name(&self) -> String;

    /// Called once before iteration 0 with every scenario of the batch. Returns one result
    /// per initialisation, in order; an error fails that scenario. The default accepts all:
    /// a planner without per-scenario state needs nothing here.
    fn initialize(&mut self, inits: &[PlannerInitialization<'_>]) -> Vec<Result<(), PlannerError>> {
        inits.iter().map(|_| Ok(())).collect()
    }

    /// Plans every input (same iteration, distinct slots). Returns one result per input, in
    /// order: a trajectory starting now, rear-axle poses in the map frame.
    fn plan(&mut self, inputs: &[PlannerInput<'_>]) -> Vec<Result<Trajectory, PlannerError>>;

    /// Which expert planned `iteration` (Sequence of Experts); `None` for single planners.
    fn expert_index(&self, _iteration: usize) -> Option<u8> {
        None
    }
}

/// A planner from a name and a function of one input: the shortest way to put someone
/// else's planning code into the simulator (see [`planner_fn`]).
pub struct FnPlanner<F> {
    name: String,
    plan: F,
}

impl<F> std::fmt::Debug for FnPlanner<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FnPlanner").field("name", &self.name).finish_non_exhaustive()
    }
}

/// Wraps `plan`, called once per scenario and step, as a [`Planner`] named `name`.
pub fn planner_fn<F>(name: impl Into<String>, plan: F) -> FnPlanner<F>
where
    F: FnMut(&PlannerInput<'_>) -> Result<Trajectory, PlannerError> + Send,
{
    FnPlanner { name: name.into(), plan }
}

impl<F> Planner for FnPlanner<F>
where
    F: FnMut(&PlannerInput<'_>) -> Result<Trajectory, PlannerError> + Send,
{
    fn name(&self) -> String {
        self.name.clone()
    }
    fn plan(&mut self, inputs: &[PlannerInput<'_>]) -> Vec<Result<Trajectory, PlannerError>> {
        inputs.iter().map(|i| (self.plan)(i)).collect()
    }
}
