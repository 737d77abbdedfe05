//! The two CommonRoad (NGSIM) scenarios in tests/data/commonroad.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers outside #[test] fns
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

/// The Peachtree log replay fails nuPlan's comfort term (longitudinal acceleration bound
/// 2.40 m/s^2): the raw file itself records +3.41 m/s^2 for the chosen ego (obstacle 569).
#[test]
fn peach_comfort_shortfall_is_in_the_raw_log() {
    let text = std::fs::read_to_string(common::real("commonroad").join(FILES[1])).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let ego = doc
        .descendants()
        .find(|n| n.has_tag_name("dynamicObstacle") && n.attribute("id") == Some("569"))
        .unwrap();
    let max_acc = ego
        .descendants()
        .filter(|n| n.has_tag_name("acceleration"))
        .filter_map(|n| {
            n.children().find(|c| c.has_tag_name("exact"))?.text()?.trim().parse::<f64>().ok()
        })
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(max_acc > 2.40, "recorded max acceleration {max_acc}");
    let s = import(FILES[1]);
    assert!(!s.agents.iter().any(|a| a.id == 569), "the ego left the agent list");
    let sc = common::run(&s, "log", AgentMode::NonReactive);
    assert_eq!(sc.ego_is_comfortable, 0.0);
}
