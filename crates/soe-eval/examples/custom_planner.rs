//! A planner of someone else's, scored closed loop on the embedded tiny world's `val` split:
//! it keeps its current speed along the route's lane centreline and ignores everything else.
//! `cargo run --release -p soe-eval --example custom_planner`
use soe_eval::{EvalConfig, ScenarioSet, Summary, evaluate};
use soe_planners::RoutePath;
use soe_scenario::{AgentMode, Trajectory, TrajectoryPoint};
use soe_sim::{PlannerError, PlannerInput, planner_fn};

/// Constant speed along the route, 8 s at 0.1 s.
fn constant_speed(input: &PlannerInput<'_>) -> Result<Trajectory, PlannerError> {
    let ego = input.history.current_ego().ok_or_else(|| PlannerError::new("no ego state"))?;
    let route = &input.scenario.route.roadblocks;
    let path = RoutePath::for_route(input.map, route, ego.pose)
        .ok_or_else(|| PlannerError::new("no route path from the ego"))?;
    let s0 = path.project(ego.pose.point()).s;
    let mut points = vec![TrajectoryPoint { timestamp_us: input.timestamp_us, pose: ego.pose }];
    for k in 1..=80 {
        let t = k as f64 * 0.1;
        let pose = path.pose_at(s0 + ego.vx.max(0.0) * t);
        points.push(TrajectoryPoint { timestamp_us: input.timestamp_us + k * 100_000, pose });
    }
    Ok(Trajectory { points })
}

fn print_table(title: &str, summary: &Summary) {
    println!("{title}");
    println!("  {:<56} {:>3} {:>7}", "type", "n", "CLS");
    for (ty, g) in &summary.per_type {
        println!("  {:<56} {:>3} {:>7.2}", ty.name(), g.count, 100.0 * g.score);
    }
    let all = &summary.overall;
    println!("  {:<56} {:>3} {:>7.2}", "all", all.count, 100.0 * all.score);
}

/// The tiny world's `val` split, generated in memory, scored CL-NR and CL-R.
pub fn summaries() -> Result<Vec<(&'static str, Summary)>, Box<dyn std::error::Error>> {
    let world = soe_synth::SynthConfig::profile("tiny")?;
    let set =
        ScenarioSet::from_scenarios(soe_synth::generate_split(&world, soe_synth::Split::Val)?);
    let mut out = Vec::new();
    for (mode, name) in [(AgentMode::NonReactive, "CL-NR"), (AgentMode::Reactive, "CL-R")] {
        let mut planner = planner_fn("constant-speed", constant_speed);
        out.push((name, evaluate(&mut planner, &set, &EvalConfig::nuplan(mode))?.summary));
    }
    Ok(out)
}

#[allow(dead_code)] // the test calls `summaries`
fn main() -> Result<(), Box<dyn std::error::Error>> {
    for (name, summary) in summaries()? {
        print_table(&format!("{name} of constant-speed on tiny/val"), &summary);
    }
    Ok(())
}
