//! The Argoverse 2 motion-forecasting scenario in tests/data/argoverse2.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers outside #[test] fns
mod common;
use soe_scenario::AgentMode;

fn import() -> soe_scenario::Scenario {
    let d = common::real("av2-motion-forecasting");
    soe_import::import_av2_motion(
        &d.join("scenario_0a1e6f0a-1817-4a98-b02e-db8c9327d151.parquet"),
        &d.join("log_map_archive_0a1e6f0a-1817-4a98-b02e-db8c9327d151.json"),
    )
    .expect("import")
}

#[test]
fn imports_and_validates() {
    let s = import();
    assert!(soe_scenario::validate_scenario(&s).is_empty());
    assert_eq!(s.timestamps_us.len(), 110);
    assert_eq!(s.t0_index, 20);
    assert_eq!(s.agents.len(), 57);
    println!(
        "agents {} lanes {} connectors {} route {:?}",
        s.agents.len(),
        s.map.lanes.len(),
        s.map.lane_connectors.len(),
        s.route
    );
}

#[test]
fn log_replay_scores_full_multipliers() {
    let s = import();
    let sc = common::run(&s, "log", AgentMode::NonReactive);
    println!("{}", common::describe(&sc));
    assert_eq!(
        sc.no_ego_at_fault_collisions,
        1.0,
        "{:?}",
        sc.details.as_ref().map(|d| &d.collisions)
    );
    assert_eq!(sc.drivable_area_compliance, 1.0);
    assert_eq!(sc.driving_direction_compliance, 1.0);
    assert_eq!(sc.ego_is_making_progress, 1.0);
    assert!(sc.ego_progress_along_expert_route >= 0.99);
}

#[test]
fn rule_based_planners_run_both_modes() {
    let s = import();
    for p in ["idm", "pdm"] {
        for m in [AgentMode::NonReactive, AgentMode::Reactive] {
            let sc = common::run(&s, p, m);
            println!("{}", common::describe(&sc));
            assert!(!sc.flags.sim_failed, "{}", common::describe(&sc));
        }
    }
}
