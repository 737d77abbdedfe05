//! End-to-end tests of the workspace live in `tests/`; this library holds their shared helpers.
#![deny(missing_docs)]

pub mod fixtures;

use soe_scenario::{MapIndex, Scenario};

/// Scenarios with their map indices, for building `Episode`s.
pub fn indexed(scenarios: &[Scenario]) -> Vec<MapIndex> {
    scenarios.iter().map(|s| MapIndex::new(&s.map)).collect()
}
