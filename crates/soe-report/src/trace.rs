//! Closed-loop runs reduced to what an animation needs, so that the pipeline can keep every
//! test-split run of the report's policies in a few hundred kilobytes instead of full SimLogs.
//!
//! A [`Trace`] keeps the ego pose, every 5th point of the plan and the planning expert per
//! iteration; [`Trace::to_log`] rebuilds a [`SimLog`] the bird's-eye renderer can draw. A CL-NR
//! run takes its agents and lights from the scenario's log (exact: its agents replay the log);
//! a CL-R run's agents are not in the log (IDM drives the vehicles), so its trace keeps every
//! observed agent's box per iteration, and only the lights come from the log.

use crate::ReportError;
use serde::{Deserialize, Serialize};
use soe_scenario::geometry::Pose;
use soe_scenario::{
    AgentMode, AgentType, EgoState, ObservedAgent, SIMLOG_FORMAT_VERSION, Scenario, SimFailure,
    SimLog, SimStep, Trajectory, TrajectoryPoint, VehicleParameters,
};
use std::path::Path;

/// Version of the trace files; bumped when their layout changes (2: the agents of CL-R runs;
/// 3: the ego's vehicle). Versions 1 (CL-NR only) and 2 are still read, their ego the Pacifica,
/// the only ego they could have been simulated with.
pub const TRACE_VERSION: u32 = 3;

/// Keep every `PLAN_STRIDE`-th trajectory point: enough for a 200 px frame.
pub const PLAN_STRIDE: usize = 5;

/// A closed-loop run reduced to what an animation needs (ego pose, the plan, which expert planned).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trace {
    /// [`TRACE_VERSION`].
    pub version: u32,
    /// The scenario simulated.
    pub scenario_id: String,
    /// The policy name (as in results.json).
    pub policy: String,
    /// Agent mode of the run.
    pub mode: AgentMode,
    /// One entry per simulated iteration.
    pub steps: Vec<TraceStep>,
    /// The failure as "iteration N: reason", when the run stopped early.
    pub failure: Option<String>,
    /// CL-R only: every agent the ego observed, once (their boxes per step are in
    /// [`TraceStep::agents`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tracks: Vec<TraceTrack>,
    /// The ego simulated (the SimLog's vehicle), so that a redrawn run shows its own ego.
    #[serde(default)]
    pub vehicle: VehicleParameters,
}

/// An agent of a CL-R trace: what does not change from step to step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceTrack {
    /// The track id.
    pub id: u32,
    /// Its type.
    pub agent_type: AgentType,
    /// Box length, m.
    pub length: f32,
    /// Box width, m.
    pub width: f32,
}

/// One simulated iteration of a [`Trace`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceStep {
    /// Iteration index from 0.
    pub iteration: u32,
    /// x, y, heading of the rear axle.
    pub ego: [f32; 3],
    /// Every [`PLAN_STRIDE`]-th trajectory point, x, y.
    pub plan: Vec<[f32; 2]>,
    /// Which expert planned this step (SoE).
    pub expert: Option<u8>,
    /// CL-R only: the observed agents as (track id, [x, y, heading] of the box centre), to 1 cm
    /// and 1 mrad.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub agents: Vec<(u32, [f32; 3])>,
}

/// A bundle of traces of one policy on one split: the file the pipeline writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TraceSet {
    /// [`TRACE_VERSION`].
    pub version: u32,
    /// The policy name (as in results.json).
    pub policy: String,
    /// The split simulated.
    pub split: String,
    /// One trace per scenario.
    pub traces: Vec<Trace>,
}

fn failure_text(f: &SimFailure) -> String {
    format!("iteration {}: {}", f.iteration, f.reason)
}

/// Inverse of [`failure_text`]; text without the prefix is kept whole, at `fallback`.
fn parse_failure(text: &str, fallback: usize) -> SimFailure {
    let parsed = text
        .strip_prefix("iteration ")
        .and_then(|r| r.split_once(": "))
        .and_then(|(n, reason)| Some((n.parse::<usize>().ok()?, reason)));
    match parsed {
        Some((iteration, reason)) => SimFailure { iteration, reason: reason.to_string() },
        None => SimFailure { iteration: fallback, reason: text.to_string() },
    }
}

/// `v` rounded to `1 / scale`, as f32 (short JSON).
fn rounded(v: f64, scale: f64) -> f32 {
    ((v * scale).round() / scale) as f32
}

impl Trace {
    /// Reduces a simulation log; `policy` names the policy (the log's planner name may be a
    /// display name). A CL-R log keeps its agents.
    pub fn from_log(log: &SimLog, policy: &str) -> Trace {
        let reactive = log.mode == AgentMode::Reactive;
        let mut tracks: Vec<TraceTrack> = Vec::new();
        if reactive {
            let mut seen = std::collections::BTreeSet::new();
            for a in log.steps.iter().flat_map(|s| &s.agents) {
                if seen.insert(a.track_id) {
                    tracks.push(TraceTrack {
                        id: a.track_id,
                        agent_type: a.agent_type,
                        length: a.length as f32,
                        width: a.width as f32,
                    });
                }
            }
        }
        let steps = log
            .steps
            .iter()
            .map(|s| TraceStep {
                iteration: s.iteration as u32,
                ego: [s.ego.pose.x as f32, s.ego.pose.y as f32, s.ego.pose.heading as f32],
                plan: s
                    .trajectory
                    .iter()
                    .flat_map(|t| t.points.iter().step_by(PLAN_STRIDE))
                    .map(|p| [p.pose.x as f32, p.pose.y as f32])
                    .collect(),
                expert: s.expert_index,
                agents: if reactive {
                    s.agents
                        .iter()
                        .map(|a| {
                            let p = a.pose;
                            (
                                a.track_id,
                                [
                                    rounded(p.x, 100.0),
                                    rounded(p.y, 100.0),
                                    rounded(p.heading, 1000.0),
                                ],
                            )
                        })
                        .collect()
                } else {
                    Vec::new()
                },
            })
            .collect();
        Trace {
            version: TRACE_VERSION,
            scenario_id: log.scenario_id.clone(),
            policy: policy.to_string(),
            mode: log.mode,
            steps,
            failure: log.failure.as_ref().map(failure_text),
            tracks,
            vehicle: log.vehicle,
        }
    }

    /// The observed agents of a CL-R step, rebuilt from the trace (speeds zero).
    fn reactive_agents(&self, s: &TraceStep) -> Result<Vec<ObservedAgent>, String> {
        s.agents
            .iter()
            .map(|(id, p)| {
                let t = self.tracks.iter().find(|t| t.id == *id).ok_or_else(|| {
                    format!("iteration {}: agent {id} is not among the trace's tracks", s.iteration)
                })?;
                Ok(ObservedAgent {
                    track_id: *id,
                    agent_type: t.agent_type,
                    pose: Pose { x: p[0] as f64, y: p[1] as f64, heading: p[2] as f64 },
                    length: t.length as f64,
                    width: t.width as f64,
                    vx: 0.0,
                    vy: 0.0,
                })
            })
            .collect()
    }

    /// Rebuilds a SimLog a renderer can draw: non-reactive agents come from the scenario log
    /// (`scenario.observed_at(t0_index + iteration)`, as the simulator's log-replay agents),
    /// reactive ones from the trace; plans from the trace, lights from the log. Speeds and
    /// accelerations are zero and plan time stamps are placeholders (strictly increasing, 1 µs
    /// apart): a trace keeps only what is drawn. A reactive trace without agents (version 1)
    /// is refused: its IDM agents are in no file.
    pub fn to_log(&self, scenario: &Scenario) -> Result<SimLog, ReportError> {
        let bad = |why: String| {
            ReportError::Invalid(format!(
                "trace of {} on scenario {}: {why}",
                self.policy, self.scenario_id
            ))
        };
        if !(1..=TRACE_VERSION).contains(&self.version) {
            return Err(bad(format!("version {} (expected 1 to {TRACE_VERSION})", self.version)));
        }
        if scenario.id != self.scenario_id {
            return Err(bad(format!("given scenario {}", scenario.id)));
        }
        let reactive = self.mode == AgentMode::Reactive;
        if reactive && self.tracks.is_empty() && self.steps.iter().any(|s| !s.agents.is_empty()) {
            return Err(bad("its agents have no tracks".into()));
        }
        if reactive && self.version < 2 {
            return Err(bad("reactive agents are not in the log nor in a version-1 trace; \
                            only its CL-NR traces can be rebuilt"
                .into()));
        }
        let mut steps = Vec::with_capacity(self.steps.len());
        for s in &self.steps {
            let k = scenario.log_index(s.iteration as usize);
            let timestamp_us = *scenario.timestamps_us.get(k).ok_or_else(|| {
                bad(format!(
                    "iteration {} is beyond the {} iterations of the scenario",
                    s.iteration,
                    scenario.num_iterations()
                ))
            })?;
            let pose = Pose { x: s.ego[0] as f64, y: s.ego[1] as f64, heading: s.ego[2] as f64 };
            let points = s
                .plan
                .iter()
                .zip(0i64..)
                .map(|(p, j)| TrajectoryPoint {
                    timestamp_us: timestamp_us + j,
                    pose: Pose { x: p[0] as f64, y: p[1] as f64, heading: 0.0 },
                })
                .collect::<Vec<_>>();
            steps.push(SimStep {
                iteration: s.iteration as usize,
                ego: EgoState { timestamp_us, pose, ..EgoState::default() },
                agents: if reactive {
                    self.reactive_agents(s).map_err(bad)?
                } else {
                    scenario.observed_at(k)
                },
                traffic_lights: scenario.lights_at(k),
                trajectory: (!points.is_empty()).then_some(Trajectory { points }),
                expert_index: s.expert,
            });
        }
        Ok(SimLog {
            format_version: SIMLOG_FORMAT_VERSION,
            scenario_id: self.scenario_id.clone(),
            scenario_type: scenario.scenario_type,
            planner: self.policy.clone(),
            mode: self.mode,
            vehicle: self.vehicle,
            steps,
            failure: self.failure.as_deref().map(|f| parse_failure(f, self.steps.len())),
        })
    }
}

impl TraceSet {
    /// Reads a trace file; errors name the file and the reason.
    pub fn read(path: &Path) -> Result<TraceSet, ReportError> {
        let text = std::fs::read_to_string(path).map_err(|e| ReportError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let set: TraceSet = serde_json::from_str(&text).map_err(|e| ReportError::Parse {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        if !(1..=TRACE_VERSION).contains(&set.version) {
            return Err(ReportError::Parse {
                path: path.display().to_string(),
                reason: format!("trace version {} (expected 1 to {TRACE_VERSION})", set.version),
            });
        }
        Ok(set)
    }

    /// Writes the set as JSON to a temporary name and renames it, so readers never see half a file.
    pub fn write(&self, path: &Path) -> Result<(), ReportError> {
        let text = serde_json::to_string(self).map_err(|e| ReportError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        soe_scenario::write_atomic(path, text.as_bytes()).map_err(|e| ReportError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use soe_compose::{Schedule, SoePlanner};
    use soe_planners::{IdmPlanner, LogReplayPlanner};
    use soe_scenario::builder;
    use soe_sim::{SimConfig, simulate};

    fn soe_log(s: &Scenario) -> SimLog {
        let experts: Vec<Box<dyn soe_sim::Planner>> =
            vec![Box::new(IdmPlanner::default()), Box::new(LogReplayPlanner)];
        let mut p = SoePlanner::new("soe[idm,log]p2", experts, Schedule::period(2)).unwrap();
        simulate(s, &mut p, &SimConfig::nuplan(AgentMode::NonReactive))
    }

    #[test]
    fn from_log_to_log_keeps_what_is_drawn() {
        let s = builder::busy_road_scenario(4);
        let log = soe_log(&s);
        assert!(log.steps.len() > 10 && log.failure.is_none());
        let trace = Trace::from_log(&log, "soe-test");
        assert!(trace.steps.iter().any(|t| t.expert == Some(0)));
        assert!(trace.steps.iter().any(|t| t.expert == Some(1)));
        let back = trace.to_log(&s).unwrap();
        assert_eq!(back.steps.len(), log.steps.len());
        for (a, b) in log.steps.iter().zip(&back.steps) {
            assert_eq!(a.iteration, b.iteration);
            assert_eq!(a.ego.timestamp_us, b.ego.timestamp_us);
            assert!((a.ego.pose.x - b.ego.pose.x).abs() < 1e-2);
            assert!((a.ego.pose.y - b.ego.pose.y).abs() < 1e-2);
            assert!((a.ego.pose.heading - b.ego.pose.heading).abs() < 1e-5);
            // Log-replay agents: the rebuilt observation is the simulator's, exactly.
            assert_eq!(a.agents, b.agents);
            assert_eq!(a.traffic_lights, b.traffic_lights);
            assert_eq!(a.expert_index, b.expert_index);
            let pa = a.trajectory.as_ref().unwrap();
            let pb = b.trajectory.as_ref().unwrap();
            assert_eq!(pb.points.len(), pa.points.len().div_ceil(PLAN_STRIDE));
            let last = pb.points.len() - 1;
            let orig = pa.points[last * PLAN_STRIDE].pose;
            assert!((pb.points[last].pose.x - orig.x).abs() < 1e-2);
        }
        // The rebuilt plans are the trace's points exactly; reducing the rebuilt log again
        // keeps every ego pose and expert (the plan is thinned once more, by design).
        for (t, b) in trace.steps.iter().zip(&back.steps) {
            let pts = &b.trajectory.as_ref().unwrap().points;
            assert!(
                t.plan
                    .iter()
                    .zip(pts)
                    .all(|(p, q)| { q.pose.x == p[0] as f64 && q.pose.y == p[1] as f64 })
            );
        }
        let again = Trace::from_log(&back, "soe-test");
        assert!(again.steps.iter().zip(&trace.steps).all(|(a, t)| {
            a.ego == t.ego && a.expert == t.expert && a.iteration == t.iteration
        }));
        assert_eq!(again.failure, trace.failure);
        // JSON keeps a set exactly.
        let set = TraceSet {
            version: TRACE_VERSION,
            policy: "p".into(),
            split: "test".into(),
            traces: vec![trace],
        };
        let dir = std::env::temp_dir().join(format!("soe-trace-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("t.json");
        set.write(&f).unwrap();
        assert_eq!(TraceSet::read(&f).unwrap(), set);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_trace_keeps_the_logs_vehicle_and_old_traces_read_as_the_pacifica() {
        let s = builder::busy_road_scenario(4);
        let mut log = soe_log(&s);
        log.vehicle.width = 2.6;
        let trace = Trace::from_log(&log, "soe-test");
        let text = serde_json::to_string(&trace).unwrap();
        let back: Trace = serde_json::from_str(&text).unwrap();
        assert_eq!(back.to_log(&s).unwrap().vehicle, log.vehicle);
        // A version-2 trace has no vehicle: the Pacifica, as every run then simulated.
        let mut old: serde_json::Value = serde_json::from_str(&text).unwrap();
        old.as_object_mut().unwrap().remove("vehicle");
        old["version"] = 2.into();
        let old: Trace = serde_json::from_value(old).unwrap();
        assert_eq!(old.to_log(&s).unwrap().vehicle, VehicleParameters::pacifica());
    }

    #[test]
    fn reactive_traces_keep_the_idm_agents() {
        let s = builder::busy_road_scenario(4);
        let log = simulate(&s, &mut IdmPlanner::default(), &SimConfig::nuplan(AgentMode::Reactive));
        let trace = Trace::from_log(&log, "idm");
        assert!(!trace.tracks.is_empty());
        let back = trace.to_log(&s).unwrap();
        let mut moved = 0;
        for (k, (a, b)) in log.steps.iter().zip(&back.steps).enumerate() {
            assert_eq!(a.agents.len(), b.agents.len());
            for (x, y) in a.agents.iter().zip(&b.agents) {
                assert_eq!((x.track_id, x.agent_type), (y.track_id, y.agent_type));
                assert!(
                    (x.pose.x - y.pose.x).abs() <= 0.006 && (x.pose.y - y.pose.y).abs() <= 0.006
                );
                assert!((x.length - y.length).abs() < 1e-4 && (x.width - y.width).abs() < 1e-4);
            }
            // The IDM agents are not where the log has them: the log could not draw them.
            let logged = s.observed_at(s.log_index(k));
            moved += a.agents.iter().filter(|x| !logged.iter().any(|l| l.pose == x.pose)).count();
            assert_eq!(a.traffic_lights, b.traffic_lights);
        }
        assert!(moved > 0, "reactive agents should differ from the log somewhere");
        // A CL-NR trace keeps no agents (the log has them).
        let nr =
            simulate(&s, &mut IdmPlanner::default(), &SimConfig::nuplan(AgentMode::NonReactive));
        let t = Trace::from_log(&nr, "idm");
        assert!(t.tracks.is_empty() && t.steps.iter().all(|x| x.agents.is_empty()));
    }

    #[test]
    fn failures_round_trip_and_bad_traces_are_refused() {
        let s = builder::straight_road_scenario();
        let mut log =
            simulate(&s, &mut LogReplayPlanner, &SimConfig::nuplan(AgentMode::NonReactive));
        log.failure = Some(SimFailure { iteration: 7, reason: "planner error: x: y".into() });
        let t = Trace::from_log(&log, "log");
        assert_eq!(t.to_log(&s).unwrap().failure, log.failure);
        let mut r = t.clone();
        r.mode = AgentMode::Reactive;
        r.version = 1;
        assert!(r.to_log(&s).unwrap_err().to_string().contains("reactive"));
        r.version = TRACE_VERSION;
        r.steps[3].agents = vec![(4242, [0.0, 0.0, 0.0])];
        assert!(r.to_log(&s).unwrap_err().to_string().contains("no tracks"));
        let mut far = t.clone();
        far.steps[0].iteration = 100_000;
        assert!(far.to_log(&s).unwrap_err().to_string().contains("beyond"));
        let other = builder::stopped_vehicle_scenario();
        assert_ne!(other.id, s.id);
        assert!(t.to_log(&other).unwrap_err().to_string().contains("given scenario"));
    }
}
