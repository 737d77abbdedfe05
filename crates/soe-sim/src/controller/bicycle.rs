//! nuPlan's kinematic bicycle motion model referenced at the rear axle
//! (`simulation/controller/motion_model/kinematic_bicycle.py`): first-order lags on the
//! acceleration and steering commands, then one forward-Euler step with the *old* speed and
//! steering angle.

use super::Command;
use crate::vehicle::VehicleParameters;
use soe_scenario::EgoState;
use soe_scenario::geometry::{Pose, wrap_angle};
use std::f64::consts::PI;

/// The motion model that turns tracker commands into the next ego state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicBicycle {
    /// Vehicle geometry; only the wheel base enters the dynamics.
    pub vehicle: VehicleParameters,
    /// Steering angle limit, rad (the angle is clipped to +-this).
    pub max_steering_angle: f64,
    /// Time constant of the acceleration lag, s.
    pub accel_time_constant: f64,
    /// Time constant of the steering-angle lag, s.
    pub steering_angle_time_constant: f64,
}

impl KinematicBicycle {
    /// The devkit's defaults (the YAML passes only the vehicle): Pacifica, pi/3, 0.2 s, 0.05 s.
    pub fn nuplan() -> Self {
        Self {
            vehicle: VehicleParameters::pacifica(),
            max_steering_angle: PI / 3.0,
            accel_time_constant: 0.2,
            steering_angle_time_constant: 0.05,
        }
    }

    /// Propagates `state` by `dt_s` seconds (> 0) under `cmd`, exactly as the devkit's
    /// `propagate_state`:
    /// 1. `a_f = a + dt/(dt+tau_a) (a_cmd - a)`;
    /// 2. `delta_f = delta + dt/(dt+tau_d) (delta + dt*rate_cmd - delta)`, rate `(delta_f - delta)/dt`;
    /// 3. Euler with the old `v` and `delta`: `x += v cos(th) dt`, `y += v sin(th) dt`,
    ///    `th = wrap(th + v tan(delta)/L dt)`, `v += a_f dt` (no clamp, may go negative),
    ///    `delta = clip(delta + rate_f dt, +-max)`;
    /// 4. stored: `omega = v' tan(delta')/L`, `alpha = (omega - omega_prev)/dt`,
    ///    acceleration `(a_f, 0)`, velocity `(v', 0)`, steering rate `rate_f`, time
    ///    `t + round(dt * 1e6)` us.
    ///
    /// The heading is wrapped only when it leaves [-pi, pi), which gives the devkit's
    /// `principal_value` without its one-ulp jitter on headings already in range.
    pub fn propagate(&self, state: &EgoState, cmd: Command, dt_s: f64) -> EgoState {
        let dt = dt_s;
        let wheel_base = self.vehicle.wheel_base;
        let accel = state.ax;
        let delta = state.steering_angle;

        // Command lags (`_update_commands`).
        let ideal_delta = dt * cmd.steering_rate + delta;
        let accel_f = dt / (dt + self.accel_time_constant) * (cmd.acceleration - accel) + accel;
        let delta_f = dt / (dt + self.steering_angle_time_constant) * (ideal_delta - delta) + delta;
        let rate_f = (delta_f - delta) / dt;

        // State derivative at the old state (`get_state_dot`).
        let v = state.vx;
        let (sin_h, cos_h) = state.pose.heading.sin_cos();
        let x_dot = v * cos_h;
        let y_dot = v * sin_h;
        let yaw_dot = v * delta.tan() / wheel_base;

        // Forward Euler (`forward_integrate`).
        let x = state.pose.x + x_dot * dt;
        let y = state.pose.y + y_dot * dt;
        let h = state.pose.heading + yaw_dot * dt;
        let heading = if (-PI..PI).contains(&h) { h } else { wrap_angle(h) };
        let vx = v + accel_f * dt;
        let steering_angle =
            (delta + rate_f * dt).clamp(-self.max_steering_angle, self.max_steering_angle);
        let angular_velocity = vx * steering_angle.tan() / wheel_base;
        let angular_acceleration = (angular_velocity - state.angular_velocity) / dt;

        EgoState {
            timestamp_us: state.timestamp_us.saturating_add((dt * 1e6).round() as i64),
            pose: Pose::new(x, y, heading),
            vx,
            vy: 0.0,
            ax: accel_f,
            ay: 0.0,
            steering_angle,
            steering_rate: rate_f,
            angular_velocity,
            angular_acceleration,
        }
    }
}

impl Default for KinematicBicycle {
    fn default() -> Self {
        Self::nuplan()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn at_rest(x: f64, y: f64, h: f64, delta: f64) -> EgoState {
        EgoState { pose: Pose::new(x, y, h), steering_angle: delta, ..EgoState::default() }
    }

    /// A constant acceleration command from a = 0 gives the discrete first-order step
    /// response a_k = a_cmd (1 - (1-g)^k), g = dt/(dt+tau).
    #[test]
    fn acceleration_lag_is_a_first_order_step_response() {
        let m = KinematicBicycle::nuplan();
        for dt in [0.1, 0.05, 0.25] {
            let g = dt / (dt + 0.2);
            let a_cmd = 2.5;
            let mut s = at_rest(0.0, 0.0, 0.0, 0.0);
            for k in 1..=60 {
                s = m.propagate(&s, Command { acceleration: a_cmd, steering_rate: 0.0 }, dt);
                let expect = a_cmd * (1.0 - (1.0 - g).powi(k));
                assert!((s.ax - expect).abs() < 1e-12, "dt {dt} k {k}: {} vs {expect}", s.ax);
            }
        }
    }

    /// Commanding the rate that would reach a target angle in one step,
    /// rate = (delta* - delta_k)/dt, makes the angle a first-order step response
    /// delta_k = delta* (1 - (1-g)^k) with g = dt/(dt+0.05) (2/3 at 0.1 s); a constant rate
    /// command comes out scaled by g.
    #[test]
    fn steering_lag_is_a_first_order_step_response() {
        let m = KinematicBicycle::nuplan();
        for dt in [0.1, 0.05] {
            let g = dt / (dt + 0.05);
            let target = 0.3;
            let mut s = at_rest(0.0, 0.0, 0.0, 0.0);
            s.vx = 3.0;
            for k in 1..=40 {
                let rate = (target - s.steering_angle) / dt;
                s = m.propagate(&s, Command { acceleration: 0.0, steering_rate: rate }, dt);
                let expect = target * (1.0 - (1.0 - g).powi(k));
                assert!(
                    (s.steering_angle - expect).abs() < 1e-12,
                    "dt {dt} k {k}: {} vs {expect}",
                    s.steering_angle
                );
            }
            // Constant rate: effective rate g * cmd, angle ramps by g * cmd * dt per step.
            let mut s = at_rest(0.0, 0.0, 0.0, 0.0);
            for k in 1..=10 {
                s = m.propagate(&s, Command { acceleration: 0.0, steering_rate: 0.2 }, dt);
                assert!((s.steering_rate - g * 0.2).abs() < 1e-12);
                assert!((s.steering_angle - k as f64 * g * 0.2 * dt).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn euler_uses_the_old_speed_and_steering() {
        let m = KinematicBicycle::nuplan();
        let s = EgoState {
            timestamp_us: 1_000_000,
            pose: Pose::new(1.0, 2.0, 0.3),
            vx: 5.0,
            ax: 1.0,
            steering_angle: 0.1,
            angular_velocity: 0.05,
            ..EgoState::default()
        };
        let n = m.propagate(&s, Command { acceleration: 2.0, steering_rate: 0.3 }, 0.1);
        let l = 3.089;
        assert!((n.pose.x - (1.0 + 5.0 * 0.3f64.cos() * 0.1)).abs() < 1e-12);
        assert!((n.pose.y - (2.0 + 5.0 * 0.3f64.sin() * 0.1)).abs() < 1e-12);
        assert!((n.pose.heading - (0.3 + 5.0 * 0.1f64.tan() / l * 0.1)).abs() < 1e-12);
        let a_f = 1.0 + (2.0 - 1.0) / 3.0;
        assert!((n.ax - a_f).abs() < 1e-12);
        assert!((n.vx - (5.0 + a_f * 0.1)).abs() < 1e-12);
        let delta = 0.1 + 0.1 * 0.3 * 2.0 / 3.0;
        assert!((n.steering_angle - delta).abs() < 1e-12);
        let w = n.vx * delta.tan() / l;
        assert!((n.angular_velocity - w).abs() < 1e-12);
        assert!((n.angular_acceleration - (w - 0.05) / 0.1).abs() < 1e-9);
        assert_eq!((n.vy, n.ay), (0.0, 0.0));
        assert_eq!(n.timestamp_us, 1_100_000);
    }

    #[test]
    fn steering_is_clipped_and_speed_is_not() {
        let m = KinematicBicycle::nuplan();
        let mut s = at_rest(0.0, 0.0, 0.0, 1.0);
        s.vx = 0.1;
        let n = m.propagate(&s, Command { acceleration: -10.0, steering_rate: 10.0 }, 0.1);
        assert_eq!(n.steering_angle, PI / 3.0);
        assert!(n.vx < 0.0);
    }

    proptest! {
        /// Zero commands from rest keep position, heading, speed and steering exactly.
        #[test]
        fn zero_command_from_rest_keeps_the_state(x in -1e4f64..1e4, y in -1e4f64..1e4, h in -PI..PI,
                                                  delta in -1.0f64..1.0, dt in 0.01f64..1.0) {
            let m = KinematicBicycle::nuplan();
            let s = at_rest(x, y, h, delta);
            let n = m.propagate(&s, Command { acceleration: 0.0, steering_rate: 0.0 }, dt);
            prop_assert_eq!(n.pose.x, x);
            prop_assert_eq!(n.pose.y, y);
            prop_assert_eq!(n.pose.heading, h);
            prop_assert_eq!(n.vx, 0.0);
            prop_assert_eq!(n.ax, 0.0);
            prop_assert_eq!(n.steering_angle, delta);
        }

        /// Whatever the input heading and command, the output heading is in [-pi, pi).
        #[test]
        fn heading_stays_wrapped(h in -100.0f64..100.0, v in -30.0f64..30.0, delta in -1.2f64..1.2,
                                 a in -10.0f64..10.0, rate in -5.0f64..5.0, dt in 0.01f64..1.0) {
            let m = KinematicBicycle::nuplan();
            let mut s = at_rest(0.0, 0.0, h, delta);
            s.vx = v;
            let n = m.propagate(&s, Command { acceleration: a, steering_rate: rate }, dt);
            prop_assert!((-PI..PI).contains(&n.pose.heading), "{}", n.pose.heading);
            prop_assert!(n.steering_angle.abs() <= PI / 3.0);
        }
    }
}
