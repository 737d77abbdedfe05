//! The other agents: log replay (CLS-NR) and reactive IDM vehicles (CLS-R).

pub mod idm;
pub mod log_replay;

use crate::vehicle::VehicleParameters;
use soe_scenario::{AgentMode, EgoState, MapIndex, ObservedAgent, Scenario};

pub use idm::{IdmAgents, IdmParameters};
pub use log_replay::log_observation;

/// The agent simulation of one scenario in either mode.
#[derive(Debug, Clone)]
pub enum AgentSim {
    /// Every tracked object replayed from the log.
    LogReplay {
        /// Current iteration.
        iteration: usize,
    },
    /// IDM vehicles on map rails plus replayed open-loop objects.
    Idm(Box<IdmAgents>),
}

impl AgentSim {
    /// Builds the agents at iteration 0 (the log ego at t0 is used for the overlap rule).
    pub fn new(
        mode: AgentMode,
        scenario: &Scenario,
        map: &MapIndex,
        vehicle: &VehicleParameters,
    ) -> Self {
        match mode {
            AgentMode::NonReactive => Self::LogReplay { iteration: 0 },
            AgentMode::Reactive => Self::Idm(Box::new(IdmAgents::build(
                scenario,
                map,
                vehicle,
                IdmParameters::nuplan(),
            ))),
        }
    }

    /// The observation at the current iteration.
    pub fn observe(&self, scenario: &Scenario) -> Vec<ObservedAgent> {
        match self {
            Self::LogReplay { iteration } => {
                log_observation(scenario, scenario.log_index(*iteration))
            }
            Self::Idm(idm) => idm.observe(scenario),
        }
    }

    /// Advances from iteration `i` to `i + 1`; `ego` is the ego at `i` (nuPlan's buffer tail).
    pub fn step(&mut self, scenario: &Scenario, map: &MapIndex, i: usize, ego: &EgoState) {
        match self {
            Self::LogReplay { iteration } => *iteration = i + 1,
            Self::Idm(idm) => idm.step(scenario, map, i, ego),
        }
    }
}
