//! nuPlan's `PerfectTrackingController`: the ego jumps to the planned pose at the next time
//! stamp. Used to check log replay exactly and to separate planner from controller errors.

use crate::trajectory::pose_at;
use soe_scenario::{EgoState, Trajectory, angle_diff};

/// Why perfect tracking could not produce the next state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerfectTrackingError {
    /// The trajectory does not reach the next time stamp.
    #[error("trajectory does not cover t = {0} us")]
    NotCovered(i64),
    /// The devkit raises above 50 m/s.
    #[error("speed {0:.1} m/s exceeds the 50 m/s perfect-tracking limit")]
    TooFast(f64),
}

/// The next ego state: the planned pose at `next_us`; velocity, acceleration and yaw rate by
/// finite differences (our trajectories carry poses only).
pub fn perfect_tracking_step(
    state: &EgoState,
    traj: &Trajectory,
    next_us: i64,
) -> Result<EgoState, PerfectTrackingError> {
    let pose = pose_at(traj, next_us).ok_or(PerfectTrackingError::NotCovered(next_us))?;
    let dt = (next_us - state.timestamp_us) as f64 * 1e-6;
    let d = pose.point() - state.pose.point();
    let vx = if dt > 0.0 { d.dot(pose.direction()) / dt } else { state.vx };
    if vx.abs() >= 50.0 {
        return Err(PerfectTrackingError::TooFast(vx));
    }
    let yaw_rate = if dt > 0.0 { angle_diff(pose.heading, state.pose.heading) / dt } else { 0.0 };
    Ok(EgoState {
        timestamp_us: next_us,
        pose,
        vx,
        vy: 0.0,
        ax: if dt > 0.0 { (vx - state.vx) / dt } else { 0.0 },
        ay: 0.0,
        steering_angle: state.steering_angle,
        steering_rate: 0.0,
        angular_velocity: yaw_rate,
        angular_acceleration: if dt > 0.0 { (yaw_rate - state.angular_velocity) / dt } else { 0.0 },
    })
}
