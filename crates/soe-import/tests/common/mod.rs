//! Shared helpers: the real test-data folders (fail loudly when missing) and the closed-loop checks.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)] // helpers outside #[test] fns

use soe_metrics::{MetricConfig, ScenarioScore, score_batch};
use soe_scenario::{AgentMode, MapIndex, Scenario};
use soe_sim::{Episode, SimConfig, simulate_batch};
use std::path::PathBuf;

/// The real recorded files the tests read, committed beside them: `tests/data/commonroad/`
/// (BSD-3-Clause, with its NOTICE and licence) and `tests/data/argoverse2/<sub>` (CC BY-NC-SA
/// 4.0, see its README; not in the published crate). Panics with a clear message when missing.
pub fn real(sub: &str) -> PathBuf {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let p = if sub == "commonroad" { data.join(sub) } else { data.join("argoverse2").join(sub) };
    assert!(
        p.exists(),
        "the real-data test files are missing: expected {} (committed under \
         crates/soe-import/tests/data; the Argoverse 2 ones are not in the published crate)",
        p.display()
    );
    p
}

/// Simulates one scenario with a planner in a mode and scores it with nuPlan's settings.
pub fn run(s: &Scenario, planner: &str, mode: AgentMode) -> ScenarioScore {
    run_with(s, planner, &SimConfig::nuplan(mode))
}

/// [`run`] under another simulation configuration (e.g. another ego controller).
pub fn run_with(s: &Scenario, planner: &str, cfg: &SimConfig) -> ScenarioScore {
    let map = MapIndex::new(&s.map);
    let mut p = soe_planners::by_name(planner).expect("planner");
    let logs = simulate_batch(&[Episode { scenario: s, map: &map }], p.as_mut(), cfg);
    let items = vec![(&logs[0], s, &map)];
    score_batch(&items, &MetricConfig::nuplan()).remove(0)
}

/// One line per score: every metric and the reasons behind the weighted terms.
pub fn describe(s: &ScenarioScore) -> String {
    let d = s.details.clone().unwrap_or_default();
    format!(
        "{} {} {}: score {:.3} | coll {} driv {} dir {} mprog {} | prog {:.3} ({:.1}/{:.1} m) ttc {} (min {:?}) speed {:.3} comf {} {:?} lon_acc {:?} | samples {} failed {:?}",
        s.scenario_id,
        s.planner,
        s.mode.short(),
        s.score,
        s.no_ego_at_fault_collisions,
        s.drivable_area_compliance,
        s.driving_direction_compliance,
        s.ego_is_making_progress,
        s.ego_progress_along_expert_route,
        d.ego_progress,
        d.expert_progress,
        s.time_to_collision_within_bound,
        d.min_ttc,
        s.speed_limit_compliance,
        s.ego_is_comfortable,
        d.comfort_failed,
        d.lon_acceleration_range,
        s.samples,
        s.flags.sim_failure_reason,
    )
}
