//! Non-reactive observation: the log's tracked objects at one time stamp, all of them (no
//! radius filter), as nuPlan's `TracksObservation`.

use soe_scenario::{ObservedAgent, Scenario};

/// Every object observed in the log at `log_index`, in track order.
pub fn log_observation(scenario: &Scenario, log_index: usize) -> Vec<ObservedAgent> {
    scenario.observed_at(log_index)
}
