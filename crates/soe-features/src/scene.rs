//! What a feature builder sees: the history (ego and agents, oldest first), the map, the route
//! and the lights. Built from the simulator's history buffer at inference and from the expert
//! log in training, so both paths produce the same features.

use soe_scenario::{EgoState, LaneId, LightStatus, MapIndex, ObservedAgent, RoadblockId, Scenario};
use std::collections::HashSet;

/// A borrowed scene at one time.
#[derive(Debug, Clone)]
pub struct SceneView<'a> {
    /// Ego states, oldest first; the last is now.
    pub ego: Vec<EgoState>,
    /// Observed agents at each history step (same length as `ego`).
    pub agents: Vec<&'a [ObservedAgent]>,
    /// The map.
    pub map: &'a MapIndex,
    /// Route roadblocks.
    pub route: HashSet<RoadblockId>,
    /// Light statuses now.
    pub lights: &'a [(LaneId, LightStatus)],
}

impl<'a> SceneView<'a> {
    /// The current ego state.
    pub fn current(&self) -> Option<&EgoState> {
        self.ego.last()
    }
    /// The current observation.
    pub fn current_agents(&self) -> &'a [ObservedAgent] {
        self.agents.last().copied().unwrap_or(&[])
    }
}

/// Owned per-step observations of a scenario's log (what the simulator's log replay shows).
#[derive(Debug, Clone)]
pub struct LogObservations {
    /// Observed agents per log index.
    pub per_step: Vec<Vec<ObservedAgent>>,
    /// Lights per log index.
    pub lights: Vec<Vec<(LaneId, LightStatus)>>,
}

impl LogObservations {
    /// Every log step's observation of `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        let n = scenario.timestamps_us.len();
        let per_step = (0..n).map(|k| scenario.observed_at(k)).collect();
        let lights = (0..n).map(|k| scenario.lights_at(k)).collect();
        Self { per_step, lights }
    }

    /// The scene at log index `k` with up to `history` past samples.
    pub fn scene<'a>(
        &'a self,
        scenario: &Scenario,
        map: &'a MapIndex,
        k: usize,
        history: usize,
    ) -> SceneView<'a> {
        let start = k.saturating_sub(history);
        SceneView {
            ego: scenario.ego[start..=k.min(scenario.ego.len() - 1)].to_vec(),
            agents: (start..=k).map(|i| self.per_step[i].as_slice()).collect(),
            map,
            route: scenario.route.roadblocks.iter().copied().collect(),
            lights: &self.lights[k],
        }
    }
}
