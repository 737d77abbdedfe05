//! Helpers shared by the integration tests: SimLogs from hand-made ego states and agents,
//! and simulated log replays.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use soe_planners::LogReplayPlanner;
use soe_scenario::{
    AgentMode, AgentType, EgoState, ObservedAgent, Pose, SIMLOG_FORMAT_VERSION, Scenario,
    ScenarioType, SimLog, SimStep, VehicleParameters,
};
use soe_sim::{EgoController, SimConfig, simulate};

/// A SimLog holding these ego states and observations (no trajectories).
pub fn log_of(id: &str, ego: &[EgoState], agents: &[Vec<ObservedAgent>]) -> SimLog {
    SimLog {
        format_version: SIMLOG_FORMAT_VERSION,
        scenario_id: id.to_string(),
        scenario_type: ScenarioType::Other,
        planner: "test".into(),
        mode: AgentMode::NonReactive,
        vehicle: VehicleParameters::pacifica(),
        steps: ego
            .iter()
            .enumerate()
            .map(|(i, e)| SimStep {
                iteration: i,
                ego: *e,
                agents: agents.get(i).cloned().unwrap_or_default(),
                traffic_lights: vec![],
                trajectory: None,
                expert_index: None,
            })
            .collect(),
        failure: None,
    }
}

/// Ego states at 10 Hz from rear-axle poses, with speed from the pose differences.
pub fn ego_from_poses(poses: &[Pose], t0_us: i64) -> Vec<EgoState> {
    (0..poses.len())
        .map(|i| {
            let j = if i + 1 < poses.len() { i + 1 } else { i };
            let k = if j == i && i > 0 { i - 1 } else { i };
            let d = poses[j].point() - poses[k].point();
            let v = if j != k { d.length() / 0.1 } else { 0.0 };
            EgoState {
                timestamp_us: t0_us + i as i64 * 100_000,
                pose: poses[i],
                vx: v,
                ..EgoState::default()
            }
        })
        .collect()
}

/// A straight run along +x at constant speed `v` from `x0` at height `y`.
pub fn straight_ego(n: usize, x0: f64, y: f64, v: f64) -> Vec<EgoState> {
    (0..n)
        .map(|i| EgoState {
            timestamp_us: i as i64 * 100_000,
            pose: Pose::new(x0 + v * i as f64 * 0.1, y, 0.0),
            vx: v,
            ..EgoState::default()
        })
        .collect()
}

/// A vehicle box.
pub fn vehicle(id: u32, x: f64, y: f64, heading: f64, speed: f64) -> ObservedAgent {
    ObservedAgent {
        track_id: id,
        agent_type: AgentType::Vehicle,
        pose: Pose::new(x, y, heading),
        length: 4.8,
        width: 2.0,
        vx: speed * heading.cos(),
        vy: speed * heading.sin(),
    }
}

/// Log replay with perfect tracking (the expert executed exactly), non-reactive agents.
pub fn replay(s: &Scenario) -> SimLog {
    let cfg = SimConfig {
        controller: EgoController::PerfectTracking,
        ..SimConfig::nuplan(AgentMode::NonReactive)
    };
    simulate(s, &mut LogReplayPlanner, &cfg)
}

/// The expert's full log (all N iterations) as a SimLog.
pub fn expert_as_log(s: &Scenario) -> SimLog {
    let ego: Vec<EgoState> = s.ego[s.t0_index..].to_vec();
    log_of(&s.id, &ego, &[])
}
