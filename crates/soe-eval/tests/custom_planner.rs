//! The example scores every scenario of the split in both modes, each with a summary row per
//! scenario type, and its planner never fails a simulation.
#![allow(clippy::unwrap_used)]

#[path = "../examples/custom_planner.rs"]
mod example;

#[test]
fn the_custom_planner_example_scores_every_scenario_in_both_modes() {
    let tables = example::summaries().unwrap();
    assert_eq!(tables.iter().map(|t| t.0).collect::<Vec<_>>(), ["CL-NR", "CL-R"]);
    for (name, s) in &tables {
        assert!(s.overall.count >= 14, "{name}: {} scenarios", s.overall.count);
        assert_eq!(s.per_type.values().map(|g| g.count).sum::<usize>(), s.overall.count);
        assert_eq!(s.overall.sim_failed, 0, "{name}");
        assert!((0.0..=1.0).contains(&s.overall.score), "{name}: {}", s.overall.score);
    }
}
