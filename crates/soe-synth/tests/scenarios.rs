//! The tiny profile's val split (one scenario per family), checked independently: valid,
//! each family's situation at t0, no overlap at t0, a clean expert log, and a smoke run
//! through the simulator with log replay and IDM in both agent modes. A test marked
//! `#[ignore]` runs the expert checks on the default profile's val split.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use soe_planners::{IdmPlanner, LogReplayPlanner};
use soe_scenario::{AgentMode, MapIndex, Scenario, ScenarioType};
use soe_sim::{Episode, Planner, SimConfig, simulate_batch};
use soe_synth::{Split, SynthConfig, generate_split};
use std::sync::OnceLock;

fn tiny_val() -> &'static [Scenario] {
    static S: OnceLock<Vec<Scenario>> = OnceLock::new();
    S.get_or_init(|| {
        let cfg = SynthConfig::profile("tiny").unwrap();
        generate_split(&cfg, Split::Val).unwrap()
    })
}

fn check_all(scenarios: &[Scenario]) {
    let mut problems = Vec::new();
    for s in scenarios {
        for (what, r) in [
            ("t0", common::check_t0(s)),
            ("overlap", common::check_no_overlap_t0(s)),
            ("expert", common::check_expert(s)),
        ] {
            if let Err(e) = r {
                problems.push(format!("{} {what}: {e}", s.id));
            }
        }
    }
    assert!(problems.is_empty(), "{} problems:\n{}", problems.len(), problems.join("\n"));
}

#[test]
fn one_valid_scenario_per_family_with_nuplan_timing() {
    let s = tiny_val();
    assert_eq!(s.len(), 14);
    for (sc, ty) in s.iter().zip(ScenarioType::CHALLENGE) {
        assert_eq!(sc.scenario_type, ty);
        let errors = soe_scenario::validate_scenario(sc);
        assert!(errors.is_empty(), "{}: {:?}", sc.id, errors.first());
        assert_eq!(sc.t0_index, 21, "{}", sc.id);
        assert_eq!(sc.timestamps_us.len(), 171, "{}", sc.id);
        assert!(soe_scenario::validate_map(&sc.map).is_empty());
        let graph = soe_synth::maps::check::check_lane_graph(&sc.map);
        assert!(graph.is_empty(), "{}: {graph:?}", sc.id);
        assert!(!sc.route.roadblocks.is_empty() && sc.mission_goal.is_some());
    }
}

#[test]
fn situations_hold_and_the_expert_is_clean() {
    check_all(tiny_val());
}

#[test]
fn checks_can_fail() {
    // The independent checks are not vacuous: a log moved into an agent, off the road, or
    // retagged fails them.
    let s = tiny_val();
    let mut bad = s[0].clone();
    let other = s.iter().find(|x| x.scenario_type == ScenarioType::NearMultipleVehicles).unwrap();
    bad.scenario_type = ScenarioType::NearMultipleVehicles;
    assert!(common::check_t0(&bad).is_err());
    let mut crash = other.clone();
    let k = crash.t0_index;
    let a = crash.agents.iter().find(|a| a.states[k].is_some()).unwrap();
    let st = a.states[k].unwrap();
    crash.ego[k].pose = soe_scenario::Pose::new(st.x, st.y, st.heading);
    assert!(common::check_expert(&crash).is_err());
    assert!(common::check_no_overlap_t0(&crash).is_err());
    let mut off = other.clone();
    off.ego[5].pose.y += 40.0;
    assert!(common::check_expert(&off).is_err());
}

fn smoke(planner: &mut dyn Planner, mode: AgentMode) {
    let s = tiny_val();
    let maps: Vec<MapIndex> = s.iter().map(|x| MapIndex::new(&x.map)).collect();
    let eps: Vec<Episode<'_>> =
        s.iter().zip(&maps).map(|(scenario, map)| Episode { scenario, map }).collect();
    let logs = simulate_batch(&eps, planner, &SimConfig::nuplan(mode));
    for (sc, log) in s.iter().zip(&logs) {
        assert!(log.failure.is_none(), "{} {}: {:?}", sc.id, planner.name(), log.failure);
        assert_eq!(log.steps.len(), sc.num_iterations() - 1);
    }
}

#[test]
fn simulator_runs_log_replay_and_idm_in_both_modes() {
    for mode in [AgentMode::NonReactive, AgentMode::Reactive] {
        smoke(&mut LogReplayPlanner, mode);
        smoke(&mut IdmPlanner::default(), mode);
    }
}

#[test]
fn log_replay_stays_close_to_the_expert() {
    // Every scenario passed the generator's replay gate; re-checked here independently.
    let s = tiny_val();
    let maps: Vec<MapIndex> = s.iter().map(|x| MapIndex::new(&x.map)).collect();
    let eps: Vec<Episode<'_>> =
        s.iter().zip(&maps).map(|(scenario, map)| Episode { scenario, map }).collect();
    let logs =
        simulate_batch(&eps, &mut LogReplayPlanner, &SimConfig::nuplan(AgentMode::NonReactive));
    for (sc, log) in s.iter().zip(&logs) {
        let worst = log
            .steps
            .iter()
            .map(|st| st.ego.pose.point().distance(sc.ego[sc.log_index(st.iteration)].pose.point()))
            .fold(0.0, f64::max);
        assert!(
            worst < soe_synth::record::MAX_REPLAY_DEVIATION,
            "{}: {worst} m from the log",
            sc.id
        );
    }
}

#[test]
#[ignore = "generates the default profile's val and test splits (224 scenarios); run manually"]
fn default_val_and_test_splits_are_clean() {
    let cfg = SynthConfig::profile("default").unwrap();
    for split in [Split::Val, Split::Test] {
        let s = generate_split(&cfg, split).unwrap();
        assert_eq!(s.len(), 14 * cfg.splits.of(split).per_family);
        check_all(&s);
    }
}

#[test]
#[ignore = "paper val: 1400 scenarios, about a minute on two cores"]
fn paper_val_split_is_clean() {
    let cfg = SynthConfig::profile("paper").unwrap();
    check_all(&generate_split(&cfg, Split::Val).unwrap());
}
