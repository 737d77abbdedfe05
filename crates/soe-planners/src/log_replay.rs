//! The expert: replays the logged ego trajectory (nuPlan's `LogFuturePlanner`).

use soe_scenario::{Pose, Trajectory, TrajectoryPoint};
use soe_sim::{Planner, PlannerError, PlannerInput};

/// Horizon of the replayed trajectory, s.
pub const LOG_HORIZON_S: f64 = 8.0;

/// Log replay: at iteration i, the expert's future rear-axle poses from the log. Past the end
/// of the log the last pose is extrapolated at the last logged speed, so that the horizon is
/// always 8 s in time, also where real logs' steps are a little shorter than 0.1 s (the
/// devkit hands over whatever the log holds).
#[derive(Debug, Default, Clone)]
pub struct LogReplayPlanner;

impl Planner for LogReplayPlanner {
    fn name(&self) -> String {
        "log".into()
    }

    fn plan(&mut self, inputs: &[PlannerInput<'_>]) -> Vec<Result<Trajectory, PlannerError>> {
        inputs
            .iter()
            .map(|inp| {
                let s = inp.scenario;
                let k0 = s.log_index(inp.iteration);
                let steps = (LOG_HORIZON_S * 10.0).round() as usize;
                let mut points = Vec::with_capacity(steps + 1);
                for k in k0..(k0 + steps + 1).min(s.ego.len()) {
                    points.push(TrajectoryPoint {
                        timestamp_us: s.timestamps_us[k],
                        pose: s.ego[k].pose,
                    });
                }
                let (Some(last), Some(e)) =
                    (points.last().copied(), s.ego.get((k0 + steps).min(s.ego.len() - 1)))
                else {
                    return Err(PlannerError::new(format!("no log ego state at log index {k0}")));
                };
                let speed = e.vx;
                let dir = last.pose.direction();
                let mut t = last.timestamp_us;
                let mut p = last.pose;
                // Real logs jitter around 0.1 s: 80 steps can fall short of 8 s in time.
                let horizon_end = s.timestamps_us[k0] + (LOG_HORIZON_S * 1e6).round() as i64;
                while points.len() < steps + 1 || t < horizon_end {
                    t += soe_scenario::LOG_INTERVAL_US;
                    p = Pose::new(p.x + dir.x * speed * 0.1, p.y + dir.y * speed * 0.1, p.heading);
                    points.push(TrajectoryPoint { timestamp_us: t, pose: p });
                }
                Ok(Trajectory { points })
            })
            .collect()
    }
}
