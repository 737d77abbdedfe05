//! The training target as a planner: every step, the recovery target of the current
//! (simulated) ego state against the nearest logged pose, sent to the LQR as the plan. No
//! learning is involved, so this isolates target -> trajectory -> tracker: a target that a
//! perfectly fitted model would output must bring the ego back onto the log, or no amount of
//! training will. It found why the learned experts left the road (docs/models.md, Why the
//! experts fail): PlanTF's re-centred target keeps headings parallel to the lane, and the
//! tracker steers by headings, so a lateral offset is never corrected.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use soe_eval::{EvalConfig, ScenarioSet, evaluate};
use soe_features::EgoFrame;
use soe_features::sample::recovery_target;
use soe_planners::LogReplayPlanner;
use soe_scenario::{AgentMode, Pose, Scenario, Trajectory, TrajectoryPoint, builder};
use soe_sim::{Planner, PlannerError, PlannerInput};

const HORIZON: usize = 80;

/// Plans the recovery target over `recovery_steps` from wherever the ego is.
struct TargetPlanner {
    recovery_steps: usize,
}

impl Planner for TargetPlanner {
    fn name(&self) -> String {
        format!("target-rec{}", self.recovery_steps)
    }
    fn plan(&mut self, inputs: &[PlannerInput<'_>]) -> Vec<Result<Trajectory, PlannerError>> {
        inputs.iter().map(|inp| Ok(self.plan_one(inp))).collect()
    }
}

impl TargetPlanner {
    fn plan_one(&self, inp: &PlannerInput<'_>) -> Trajectory {
        let s = inp.scenario;
        let ego = *inp.history.current_ego().unwrap();
        let dist = |k: usize| s.ego[k].pose.point().distance(ego.pose.point());
        let k = (0..s.ego.len() - 1).min_by(|&a, &b| dist(a).total_cmp(&dist(b))).unwrap();
        let steps = HORIZON.min(s.ego.len() - 1 - k);
        let t = recovery_target(s, k, &ego, steps, self.recovery_steps).unwrap();
        let frame = EgoFrame::new(ego.pose);
        let local = |j: usize| {
            Pose::new(f64::from(t[3 * j]), f64::from(t[3 * j + 1]), f64::from(t[3 * j + 2]))
        };
        let mut points = vec![TrajectoryPoint { timestamp_us: inp.timestamp_us, pose: ego.pose }];
        for j in 0..HORIZON {
            // Past the end of the log: straight on along the last step.
            let p = if j < steps {
                local(j)
            } else {
                let (a, b) = (local(steps.saturating_sub(2)), local(steps - 1));
                let n = (j + 1 - steps) as f64;
                Pose::new(b.x + n * (b.x - a.x), b.y + n * (b.y - a.y), b.heading)
            };
            points.push(TrajectoryPoint {
                timestamp_us: inp.timestamp_us + (j as i64 + 1) * 100_000,
                pose: frame.to_global(p),
            });
        }
        Trajectory { points }
    }
}

/// CL-NR and the largest lateral offset from the log after the first `settle` iterations.
fn drive(s: &Scenario, planner: &mut dyn Planner, settle: usize) -> (f64, f64) {
    let set = ScenarioSet::from_scenarios(vec![s.clone()]);
    let cfg = EvalConfig { keep_logs: true, ..EvalConfig::nuplan(AgentMode::NonReactive) };
    let eval = evaluate(planner, &set, &cfg).unwrap();
    let log = &eval.logs[0];
    assert!(log.failure.is_none(), "{}: {:?}", planner.name(), log.failure);
    let worst = log
        .steps
        .iter()
        .skip(settle)
        .map(|st| {
            let e = s.ego[s.log_index(st.iteration)];
            EgoFrame::new(e.pose).point(st.ego.pose.point()).y.abs()
        })
        .fold(0.0, f64::max);
    (eval.scores[0].score, worst)
}

#[test]
fn the_recovery_target_as_a_plan_brings_the_ego_back_onto_the_log() {
    // A bend met in closed loop, and a curve the ego starts on with zero steering (nuPlan's
    // initial state), which throws it 0.5 m off the log in the first second.
    let cases = [
        ("bend", builder::bend_scenario(30.0, 80.0, 12.0, 30.0)),
        ("curve", builder::curved_road_scenario(80.0, 12.0, 30.0)),
    ];
    for (name, s) in &cases {
        let (replay, replay_worst) = drive(s, &mut LogReplayPlanner, 30);
        let (recentred, recentred_worst) = drive(s, &mut TargetPlanner { recovery_steps: 0 }, 30);
        let (hermite, hermite_worst) = drive(s, &mut TargetPlanner { recovery_steps: 15 }, 30);
        eprintln!(
            "{name}: CL-NR / largest lateral offset after 3 s: log replay {replay:.3} / \
             {replay_worst:.2} m, re-centred target {recentred:.3} / {recentred_worst:.2} m, \
             Hermite recovery over 1.5 s {hermite:.3} / {hermite_worst:.2} m"
        );
        assert!(hermite >= replay - 0.05, "{name}: CL-NR {hermite:.3} against {replay:.3}");
        assert!(hermite_worst < 0.45, "{name}: {hermite_worst:.2} m off the log after 3 s");
    }
}
