//! Non-reactive observation: the log's tracked objects at one time stamp, all of them (no
//! radius filter), as nuPlan's `TracksObservation`.

use soe_scenario::{ObservedAgent, Scenario};

/// Every object observed in the log at `log_index`, in track order.
pub fn log_observation(scenario: &Scenario, log_index: usize) -> Vec<ObservedAgent> {
    scenario
        .agents
        .iter()
        .filter_map(|t| {
            let s = t.states.get(log_index).copied().flatten()?;
            Some(ObservedAgent {
                track_id: t.id,
                agent_type: t.agent_type,
                pose: s.pose(),
                length: t.length,
                width: t.width,
                vx: s.vx,
                vy: s.vy,
            })
        })
        .collect()
}
