//! nuPlan's LQR tracker (`simulation/controller/tracker/lqr.py`, spec section 1.5): the
//! planned poses are resampled at 0.1 s, velocity and curvature profiles are fitted to them,
//! and two decoupled one-step LQR problems give the acceleration and the steering rate.
//!
//! The work is split so that a planner can fit a proposal once ([`LqrTracker::prepare`]) and
//! then roll it out many times ([`LqrTracker::command`] on a reusable [`Reference`]).

use super::TrackError;
use super::fit::{fit_curvature_profile, fit_velocity_profile};
use crate::trajectory::TrajectoryInterpolator;
use crate::vehicle::VehicleParameters;
use soe_scenario::geometry::{Pose, angle_diff};
use soe_scenario::{EgoState, Trajectory};

use super::Command;

/// Most resampled poses [`LqrTracker::prepare`] accepts (a 100 000-sample plan is almost
/// 3 h at 0.1 s): a guard against a plan whose span would exhaust memory.
pub const MAX_SAMPLES: i64 = 100_000;

/// The devkit's `INITIAL_CURVATURE_PENALTY`: keeps the curvature fit well posed at rest.
pub const INITIAL_CURVATURE_PENALTY: f64 = 1e-10;

/// The LQR tracker's parameters (`lqr_tracker.yaml`), public so experiments can vary them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqrTracker {
    /// Velocity-error weight of the longitudinal LQR.
    pub q_longitudinal: f64,
    /// Acceleration weight of the longitudinal LQR.
    pub r_longitudinal: f64,
    /// Lateral-error, heading-error and steering-angle weights of the lateral LQR.
    pub q_lateral: [f64; 3],
    /// Steering-rate weight of the lateral LQR.
    pub r_lateral: f64,
    /// Resampling and discretisation interval, s.
    pub discretization_time: f64,
    /// Lookahead in steps of `discretization_time` (the LQR's one-step horizon).
    pub tracking_horizon: usize,
    /// Regulariser on acceleration differences in the velocity fit.
    pub jerk_penalty: f64,
    /// Regulariser on the curvature rate in the curvature fit.
    pub curvature_rate_penalty: f64,
    /// Regulariser on the initial curvature (the devkit's `INITIAL_CURVATURE_PENALTY`).
    pub initial_curvature_penalty: f64,
    /// Gain of the proportional controller used when stopping.
    pub stopping_proportional_gain: f64,
    /// Speed, m/s, at or below which (reference and ego) the stopping controller takes over.
    pub stopping_velocity: f64,
    /// Vehicle; the lateral model uses its wheel base.
    pub vehicle: VehicleParameters,
}

/// A trajectory prepared for tracking: the interpolator for the current reference pose, the
/// 0.1 s sample times, the resampled poses and the fitted velocity and curvature profiles.
/// Build once per trajectory with [`LqrTracker::prepare`]; query with
/// [`LqrTracker::command`] for any number of states.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    interp: TrajectoryInterpolator,
    times_s: Vec<f64>,
    poses: Vec<Pose>,
    velocity: Vec<f64>,
    curvature: Vec<f64>,
}

impl Reference {
    /// First time stamp of the source trajectory, us.
    pub fn start_us(&self) -> i64 {
        self.interp.start_us()
    }
    /// Last time stamp of the source trajectory, us.
    pub fn end_us(&self) -> i64 {
        self.interp.end_us()
    }
    /// Whether the source trajectory covers `timestamp_us` (a `command` precondition).
    pub fn covers(&self, timestamp_us: i64) -> bool {
        self.interp.covers(timestamp_us)
    }
    /// The source trajectory's pose at `timestamp_us` (None outside it).
    pub fn pose_at(&self, timestamp_us: i64) -> Option<Pose> {
        self.interp.pose_at(timestamp_us)
    }
    /// Resampling times, s (N entries); the profiles are aligned with the first N-1.
    pub fn sample_times_s(&self) -> &[f64] {
        &self.times_s
    }
    /// Resampled poses (N entries).
    pub fn sample_poses(&self) -> &[Pose] {
        &self.poses
    }
    /// Fitted speed profile, m/s (N-1 entries).
    pub fn velocity_profile(&self) -> &[f64] {
        &self.velocity
    }
    /// Fitted curvature profile, 1/m (N-1 entries).
    pub fn curvature_profile(&self) -> &[f64] {
        &self.curvature
    }
}

impl LqrTracker {
    /// The devkit's configuration: Q_lon 10, R_lon 1, Q_lat (1, 10, 0), R_lat 1, 0.1 s,
    /// 10 steps, jerk 1e-4, curvature rate 1e-2, stopping gain 0.5 below 0.2 m/s, Pacifica.
    pub fn nuplan() -> Self {
        Self {
            q_longitudinal: 10.0,
            r_longitudinal: 1.0,
            q_lateral: [1.0, 10.0, 0.0],
            r_lateral: 1.0,
            discretization_time: 0.1,
            tracking_horizon: 10,
            jerk_penalty: 1e-4,
            curvature_rate_penalty: 1e-2,
            initial_curvature_penalty: INITIAL_CURVATURE_PENALTY,
            stopping_proportional_gain: 0.5,
            stopping_velocity: 0.2,
            vehicle: VehicleParameters::pacifica(),
        }
    }

    /// Steps 1-2: resamples `traj` every `discretization_time` over `[start, end)` plus the
    /// end itself when it falls on the grid (`get_interpolated_reference_trajectory_poses`),
    /// then fits the velocity and curvature profiles. Fails on an invalid trajectory or one
    /// shorter than one interval (the devkit needs two resampled poses).
    pub fn prepare(&self, traj: &Trajectory) -> Result<Reference, TrackError> {
        let interp = TrajectoryInterpolator::new(traj)?;
        let (start_us, end_us) = (interp.start_us(), interp.end_us());
        // The devkit truncates with int(); rounding gives the same 100000 us for 0.1 s and
        // avoids 0.29 s becoming 289999 us.
        let step_us = (self.discretization_time * 1e6).round() as i64;
        let span_us = end_us.saturating_sub(start_us);
        if step_us <= 0 || span_us < step_us {
            return Err(TrackError::TooShort {
                duration_s: span_us as f64 * 1e-6,
                discretization_s: self.discretization_time,
            });
        }
        // arange(start, end, step) plus one sample if last + step <= end: every
        // start + k*step <= end.
        let n = span_us / step_us + 1;
        if n > MAX_SAMPLES {
            return Err(TrackError::TooLong {
                duration_s: span_us as f64 * 1e-6,
                max_samples: MAX_SAMPLES,
            });
        }
        let n = n as usize;
        let times_us: Vec<i64> = (0..n as i64).map(|k| start_us + k * step_us).collect();
        let mut poses = Vec::new();
        interp.poses_at_sorted(&times_us, &mut poses);
        let dt = self.discretization_time;
        let velocity = fit_velocity_profile(&poses, dt, self.jerk_penalty);
        let curvature = fit_curvature_profile(
            &poses,
            &velocity,
            dt,
            self.curvature_rate_penalty,
            self.initial_curvature_penalty,
        );
        let times_s = times_us.iter().map(|&t| t as f64 / 1e6).collect();
        Ok(Reference { interp, times_s, poses, velocity, curvature })
    }

    /// Steps 3-7 for `state` against a prepared reference: initial errors against the
    /// reference interpolated at `state.timestamp_us`, `v_ref` at `t + horizon*dt` and the
    /// curvature at `t + k*dt` (both with `np.interp`'s end clamping), the stopping P
    /// controller when both speeds are <= `stopping_velocity`, else the longitudinal and
    /// lateral one-step LQRs. Neither output is clipped.
    ///
    /// Preconditions (checked by [`LqrTracker::checked_command`] and [`LqrTracker::track`]):
    /// a finite state whose time stamp the reference covers. Outside the reference the
    /// current reference pose is taken at the nearest end.
    pub fn command(&self, state: &EgoState, reference: &Reference) -> Command {
        let dt = self.discretization_time;
        let horizon = self.tracking_horizon;
        let now_us = state.timestamp_us.clamp(reference.start_us(), reference.end_us());
        let current = reference.interp.pose_at(now_us).unwrap_or(reference.poses[0]);

        // Step 3: initial lateral state in the reference's frame, at the rear axle.
        let x_error = state.pose.x - current.x;
        let y_error = state.pose.y - current.y;
        let (sin_r, cos_r) = current.heading.sin_cos();
        let lateral_error = -x_error * sin_r + y_error * cos_r;
        let heading_error = angle_diff(state.pose.heading, current.heading);
        let x0 = [lateral_error, heading_error, state.steering_angle];
        let v0 = state.vx;

        // Step 4: reference speed and curvature profile.
        let t = state.timestamp_us as f64 * 1e-6;
        let m = reference.velocity.len();
        let knots = &reference.times_s[..m];
        let v_ref = np_interp(t + horizon as f64 * dt, knots, &reference.velocity);

        // Step 5: stopping.
        if v_ref <= self.stopping_velocity && v0 <= self.stopping_velocity {
            return Command {
                acceleration: -self.stopping_proportional_gain * (v0 - v_ref),
                steering_rate: 0.0,
            };
        }

        // Step 6: longitudinal one-step LQR, acceleration held over the horizon.
        let b = horizon as f64 * dt;
        let (q, r) = (self.q_longitudinal, self.r_longitudinal);
        let acceleration = -(1.0 / (b * q * b + r)) * b * q * (v0 - v_ref);

        // Step 7: lateral LQR on the composed affine time-varying dynamics.
        let wheel_base = self.vehicle.wheel_base;
        let mut a_mat = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut b_vec = [0.0; 3];
        let mut g_vec = [0.0; 3];
        let mut v_offset = 0.0;
        for k in 0..horizon {
            // Velocity profile v0 + cumsum(a*dt) (devkit's profile integration).
            if k > 0 {
                v_offset += acceleration * dt;
            }
            let v = v0 + v_offset;
            let kappa = np_interp(t + k as f64 * dt, knots, &reference.curvature);
            let mut step = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
            step[0][1] = v * dt;
            step[1][2] = v * dt / wheel_base;
            let affine = [0.0, -v * kappa * dt, 0.0];
            a_mat = mat_mul(&step, &a_mat);
            let sb = mat_vec(&step, &b_vec);
            b_vec = [sb[0], sb[1], sb[2] + dt];
            let sg = mat_vec(&step, &g_vec);
            g_vec = [sg[0] + affine[0], sg[1] + affine[1], sg[2] + affine[2]];
        }
        let ax0 = mat_vec(&a_mat, &x0);
        let mut e = [ax0[0] + g_vec[0], ax0[1] + g_vec[1], ax0[2] + g_vec[2]];
        e[1] = angle_diff(e[1], 0.0);
        e[2] = angle_diff(e[2], 0.0);
        let ql = self.q_lateral;
        let btqb: f64 = (0..3).map(|i| b_vec[i] * ql[i] * b_vec[i]).sum();
        let inv = 1.0 / (btqb + self.r_lateral);
        let steering_rate: f64 = (0..3).map(|i| -inv * b_vec[i] * ql[i] * e[i]).sum();

        Command { acceleration, steering_rate }
    }

    /// [`LqrTracker::command`] with its preconditions checked and a finite result
    /// guaranteed.
    pub fn checked_command(
        &self,
        state: &EgoState,
        reference: &Reference,
    ) -> Result<Command, TrackError> {
        if !state.is_finite() {
            return Err(TrackError::NonFiniteState);
        }
        if !reference.covers(state.timestamp_us) {
            return Err(TrackError::NotCovered {
                now_us: state.timestamp_us,
                start_us: reference.start_us(),
                end_us: reference.end_us(),
            });
        }
        let cmd = self.command(state, reference);
        if !(cmd.acceleration.is_finite() && cmd.steering_rate.is_finite()) {
            return Err(TrackError::NonFiniteCommand {
                acceleration: cmd.acceleration,
                steering_rate: cmd.steering_rate,
            });
        }
        Ok(cmd)
    }

    /// The devkit's `track_trajectory`: [`LqrTracker::prepare`] then
    /// [`LqrTracker::checked_command`].
    pub fn track(&self, state: &EgoState, traj: &Trajectory) -> Result<Command, TrackError> {
        if !state.is_finite() {
            return Err(TrackError::NonFiniteState);
        }
        let reference = self.prepare(traj)?;
        self.checked_command(state, &reference)
    }
}

impl Default for LqrTracker {
    fn default() -> Self {
        Self::nuplan()
    }
}

/// `numpy.interp` on increasing knots: the end values outside, `fp[j]` on a knot, else
/// `slope * (x - xp[j]) + fp[j]`.
fn np_interp(x: f64, xp: &[f64], fp: &[f64]) -> f64 {
    let n = xp.len().min(fp.len());
    if n == 0 {
        return f64::NAN;
    }
    if x >= xp[n - 1] {
        return fp[n - 1];
    }
    if x < xp[0] || n == 1 {
        return fp[0];
    }
    // xp[j] <= x < xp[j+1]
    let j = xp[..n].partition_point(|&v| v <= x) - 1;
    if xp[j] == x {
        return fp[j];
    }
    let slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
    slope * (x - xp[j]) + fp[j]
}

fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

fn mat_vec(a: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use soe_scenario::TrajectoryPoint;

    fn plan(now_us: i64, f: impl Fn(f64) -> Pose) -> Trajectory {
        Trajectory {
            points: (0..=80)
                .map(|k| {
                    let t_us = now_us + k * 100_000;
                    TrajectoryPoint { timestamp_us: t_us, pose: f(t_us as f64 * 1e-6) }
                })
                .collect(),
        }
    }

    /// Spec 1.5 step 6: on a constant-speed straight reference at v_ref, the first command
    /// from v0 is a = (10/11)(v_ref - v0), with no steering.
    #[test]
    fn first_step_acceleration_is_ten_elevenths_of_the_speed_error() {
        let tracker = LqrTracker::nuplan();
        let v_ref = 10.0;
        let traj = plan(0, |t| Pose::new(v_ref * t, 0.0, 0.0));
        for v0 in [0.0, 3.0, 6.0, 12.5] {
            let s = EgoState { vx: v0, ..EgoState::default() };
            let cmd = tracker.track(&s, &traj).unwrap();
            let expect = 10.0 / 11.0 * (v_ref - v0);
            assert!(
                (cmd.acceleration - expect).abs() < 1e-9,
                "v0 {v0}: {} vs {expect}",
                cmd.acceleration
            );
            assert!(cmd.steering_rate.abs() < 1e-12);
        }
    }

    #[test]
    fn fits_recover_constant_speed_and_curvature() {
        let tracker = LqrTracker::nuplan();
        let r = tracker.prepare(&plan(0, |t| Pose::new(10.0 * t, 0.0, 0.0))).unwrap();
        assert_eq!(r.sample_times_s().len(), 81);
        assert_eq!(r.velocity_profile().len(), 80);
        assert!(r.velocity_profile().iter().all(|v| (v - 10.0).abs() < 1e-9));
        assert!(r.curvature_profile().iter().all(|k| k.abs() < 1e-12));
        // A circle: heading increments v*kappa*dt exactly, chord-biased speed (~4e-5 rel).
        let (radius, v) = (50.0, 8.0);
        let circle = plan(0, |t| {
            let phi = v * t / radius;
            Pose::new(radius * phi.sin(), radius - radius * phi.cos(), phi)
        });
        let r = tracker.prepare(&circle).unwrap();
        for (&vk, &kk) in r.velocity_profile().iter().zip(r.curvature_profile()) {
            assert!((vk - v).abs() < 1e-3, "{vk}");
            assert!((kk * vk - v / radius).abs() < 1e-6, "{kk}");
        }
    }

    #[test]
    fn resampling_follows_the_devkit_grid() {
        let tracker = LqrTracker::nuplan();
        // 0..=0.75 s: arange gives 0..0.7 (8 samples); 0.8 > 0.75 adds nothing.
        let traj = Trajectory {
            points: vec![
                TrajectoryPoint { timestamp_us: 0, pose: Pose::new(0.0, 0.0, 0.0) },
                TrajectoryPoint { timestamp_us: 750_000, pose: Pose::new(7.5, 0.0, 0.0) },
            ],
        };
        let r = tracker.prepare(&traj).unwrap();
        assert_eq!(r.sample_times_s().len(), 8);
        assert!((r.sample_poses()[7].x - 7.0).abs() < 1e-12);
        // Ending on the grid adds the end sample.
        let mut traj = traj;
        traj.points[1] = TrajectoryPoint { timestamp_us: 800_000, pose: Pose::new(8.0, 0.0, 0.0) };
        assert_eq!(tracker.prepare(&traj).unwrap().sample_times_s().len(), 9);
    }

    #[test]
    fn stopping_controller_below_the_stopping_speed() {
        let tracker = LqrTracker::nuplan();
        let traj = plan(0, |_| Pose::new(5.0, 1.0, 0.3));
        let s = EgoState { pose: Pose::new(5.0, 1.5, 0.0), vx: 0.1, ..EgoState::default() };
        let cmd = tracker.track(&s, &traj).unwrap();
        assert!((cmd.acceleration - (-0.5 * 0.1)).abs() < 1e-9);
        assert_eq!(cmd.steering_rate, 0.0);
    }

    #[test]
    fn lateral_lqr_steers_towards_the_reference() {
        let tracker = LqrTracker::nuplan();
        let traj = plan(0, |t| Pose::new(10.0 * t, 0.0, 0.0));
        let left = EgoState { pose: Pose::new(0.0, 0.5, 0.0), vx: 10.0, ..EgoState::default() };
        let right = EgoState { pose: Pose::new(0.0, -0.5, 0.0), ..left };
        let (l, r) = (tracker.track(&left, &traj).unwrap(), tracker.track(&right, &traj).unwrap());
        assert!(l.steering_rate < 0.0 && r.steering_rate > 0.0);
        assert!((l.steering_rate + r.steering_rate).abs() < 1e-12);
    }

    #[test]
    fn np_interp_clamps_and_hits_knots() {
        let xp = [0.0, 1.0, 2.0];
        let fp = [1.0, 3.0, 2.0];
        assert_eq!(np_interp(-1.0, &xp, &fp), 1.0);
        assert_eq!(np_interp(5.0, &xp, &fp), 2.0);
        assert_eq!(np_interp(1.0, &xp, &fp), 3.0);
        assert!((np_interp(0.25, &xp, &fp) - 1.5).abs() < 1e-15);
        assert!((np_interp(1.5, &xp, &fp) - 2.5).abs() < 1e-15);
        assert_eq!(np_interp(3.0, &[1.0], &[7.0]), 7.0);
    }
}
