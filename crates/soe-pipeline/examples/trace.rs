//! Per-step trace of a learned checkpoint driving scenarios closed loop (non-reactive), to see
//! where a failure starts: every 0.5 s the ego's speed and acceleration against the log's
//! speed, the nearest agent ahead in the ego's corridor (gap from the rear axle to its rear,
//! its speed), and how far the plan reaches in 1, 2 and 5 s with its heading change over 1 s
//! against the log's, and the ego's lateral offset from the log's path (docs/models.md, 4j).
//! `cargo run --release -p soe-pipeline --example trace -- CHECKPOINT_DIR SCENARIOS`
//! (SCENARIOS: a scenario .ron file or a folder of them).
use soe_eval::{EvalConfig, ScenarioSet, evaluate, load_scenarios};
use soe_models::planner::LearnedPlanner;
use soe_scenario::geometry::angle_diff;
use soe_scenario::{AgentMode, EgoState, Scenario, SimStep};
use std::path::PathBuf;

/// Half-width of the corridor in which an agent counts as ahead, m.
const CORRIDOR_M: f64 = 2.5;

/// Gap to the nearest agent ahead in the corridor and its speed.
fn lead(step: &SimStep) -> Option<(f64, f64)> {
    let ego = step.ego.pose;
    step.agents
        .iter()
        .filter_map(|a| {
            let p = ego.inverse_transform_point(a.pose.point());
            (p.x > 0.0 && p.y.abs() < CORRIDOR_M).then(|| (p.x - a.length / 2.0, a.speed()))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// Distance from the ego to the plan's pose `t_s` after planning, and the heading change.
fn plan_at(step: &SimStep, t_s: f64) -> Option<(f64, f64)> {
    let traj = step.trajectory.as_ref()?;
    let t0 = traj.points.first()?.timestamp_us;
    let want = t0 + (t_s * 1e6) as i64;
    let q = traj.points.iter().find(|q| q.timestamp_us >= want)?;
    let p = step.ego.pose.inverse_transform_point(q.pose.point());
    Some((p.x.hypot(p.y), angle_diff(q.pose.heading, step.ego.pose.heading)))
}

fn log_turn_1s(s: &Scenario, k: usize) -> Option<f64> {
    let (a, b): (&EgoState, &EgoState) = (s.ego.get(k)?, s.ego.get(k + 10)?);
    Some(angle_diff(b.pose.heading, a.pose.heading))
}

/// Signed lateral offset of the ego from the log's path (left positive), in the frame of the
/// nearest logged pose: how far a drive has drifted from the expert's line.
fn lateral_offset(s: &Scenario, step: &SimStep) -> Option<f64> {
    let ego = step.ego.pose.point();
    let nearest = s
        .ego
        .iter()
        .min_by(|a, b| a.pose.point().distance(ego).total_cmp(&b.pose.point().distance(ego)))?;
    Some(nearest.pose.inverse_transform_point(ego).y)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [ckpt, scenarios] = args.as_slice() else {
        return Err("usage: trace CHECKPOINT_DIR SCENARIOS".into());
    };
    let (ckpt, scenarios) = (PathBuf::from(ckpt), PathBuf::from(scenarios));
    let mut planner = LearnedPlanner::load(&ckpt, "traced")?;
    // Read once: the set simulates them, the copies give each log its scenario's expert.
    let by_id: Vec<Scenario> = load_scenarios(&scenarios)?;
    let set = ScenarioSet::from_scenarios(by_id.clone());
    let config = EvalConfig { keep_logs: true, ..EvalConfig::nuplan(AgentMode::NonReactive) };
    let run = evaluate(&mut planner, &set, &config)?;
    let f = |v: Option<f64>| v.map_or_else(|| "    -".to_string(), |x| format!("{x:5.1}"));
    let h = |v: Option<f64>| v.map_or_else(|| "     -".to_string(), |x| format!("{x:+.3}"));
    for log in &run.logs {
        let Some(s) = by_id.iter().find(|s| s.id == log.scenario_id) else { continue };
        let score = run.scores.iter().find(|x| x.scenario_id == log.scenario_id);
        println!("{} CLS {}", log.scenario_id, f(score.map(|x| 100.0 * x.score)));
        println!(
            "     t     v    ax  log v   lat |  lead gap  speed | plan 1 s   2 s   5 s  turn 1 s  log"
        );
        for step in log.steps.iter().step_by(5) {
            let k = s.log_index(step.iteration);
            let at = |t| plan_at(step, t);
            let (gap, speed) = lead(step).unzip();
            println!(
                "  {:4.1} {:5.2} {:5.2} {} {} |     {}  {} |    {} {} {}    {}  {}",
                step.iteration as f64 * 0.1,
                step.ego.vx,
                step.ego.ax,
                f(s.ego.get(k).map(|e| e.vx)),
                h(lateral_offset(s, step)).replace('+', " "),
                f(gap),
                f(speed),
                f(at(1.0).map(|p| p.0)),
                f(at(2.0).map(|p| p.0)),
                f(at(5.0).map(|p| p.0)),
                h(at(1.0).map(|p| p.1)),
                h(log_turn_1s(s, k)),
            );
        }
    }
    Ok(())
}
