//! The two CommonRoad (NGSIM) scenarios in shared/data/real.
mod common;
use soe_scenario::AgentMode;

const FILES: [&str; 2] = ["USA_US101-4_1_T-1.xml", "USA_Peach-4_8_T-1.xml"];

fn import(f: &str) -> soe_scenario::Scenario {
    soe_import::import_commonroad(&common::real("commonroad").join(f)).expect("import")
}

#[test]
fn imports_and_validates() {
    for f in FILES {
        let s = import(f);
        assert!(soe_scenario::validate_scenario(&s).is_empty());
        println!(
            "{f}: {} steps, t0 {}, agents {} lanes {} connectors {} lights {} route {:?}",
            s.timestamps_us.len(),
            s.t0_index,
            s.agents.len(),
            s.map.lanes.len(),
            s.map.lane_connectors.len(),
            s.traffic_lights.len(),
            s.route
        );
    }
}

#[test]
fn log_replay_scores_full_multipliers() {
    for f in FILES {
        let s = import(f);
        let sc = common::run(&s, "log", AgentMode::NonReactive);
        println!("{}", common::describe(&sc));
        assert_eq!(
            sc.no_ego_at_fault_collisions,
            1.0,
            "{f}: {:?}",
            sc.details.as_ref().map(|d| &d.collisions)
        );
        assert_eq!(sc.drivable_area_compliance, 1.0, "{f}");
        assert_eq!(sc.driving_direction_compliance, 1.0, "{f}");
        assert_eq!(sc.ego_is_making_progress, 1.0, "{f}");
        assert!(sc.ego_progress_along_expert_route >= 0.99, "{f}");
    }
}

#[test]
fn rule_based_planners_run_both_modes() {
    for f in FILES {
        let s = import(f);
        for p in ["idm", "pdm"] {
            for m in [AgentMode::NonReactive, AgentMode::Reactive] {
                let sc = common::run(&s, p, m);
                println!("{}", common::describe(&sc));
                assert!(!sc.flags.sim_failed, "{}", common::describe(&sc));
            }
        }
    }
}
