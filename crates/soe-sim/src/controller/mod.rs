//! nuPlan's `TwoStageController`: the LQR tracker turns the planned trajectory into an
//! acceleration and a steering rate, and the kinematic bicycle model integrates them over
//! one simulation step (spec sections 1.5-1.6).

pub mod bicycle;
pub mod fit;
pub mod lqr;

pub use bicycle::KinematicBicycle;
pub use lqr::{LqrTracker, Reference};

use crate::trajectory::TrajectoryError;
use soe_scenario::{EgoState, Trajectory};
use thiserror::Error;

/// The tracker's output and the motion model's input (the devkit's `DynamicCarState` with
/// rear-axle acceleration `(acceleration, 0)` and a tire steering rate).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Longitudinal rear-axle acceleration, m/s^2.
    pub acceleration: f64,
    /// Steering angle rate, rad/s.
    pub steering_rate: f64,
}

/// Why the controller cannot produce the next state.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TrackError {
    /// The trajectory itself is malformed (too few points, non-finite, unordered).
    #[error("invalid trajectory: {0}")]
    Trajectory(#[from] TrajectoryError),
    /// The trajectory spans less than one resampling interval, so no velocity can be fitted.
    #[error(
        "trajectory spans {duration_s} s, less than one {discretization_s} s resampling interval"
    )]
    TooShort {
        /// Span of the trajectory, s.
        duration_s: f64,
        /// The tracker's discretisation time, s.
        discretization_s: f64,
    },
    /// The trajectory spans so long that resampling it would exhaust memory.
    #[error("trajectory spans {duration_s} s, more than {max_samples} resampled poses")]
    TooLong {
        /// Span of the trajectory, s.
        duration_s: f64,
        /// The limit, [`lqr::MAX_SAMPLES`].
        max_samples: i64,
    },
    /// The current time is outside the trajectory.
    #[error("trajectory [{start_us}, {end_us}] us does not cover the current time {now_us} us")]
    NotCovered {
        /// Current time, us.
        now_us: i64,
        /// First trajectory time stamp, us.
        start_us: i64,
        /// Last trajectory time stamp, us.
        end_us: i64,
    },
    /// The ego state has a NaN or infinite field.
    #[error("ego state has a non-finite field")]
    NonFiniteState,
    /// The next time stamp is not after the current one.
    #[error("next time stamp {next_us} us is not after the current {now_us} us")]
    NonPositiveStep {
        /// Current time, us.
        now_us: i64,
        /// Requested next time, us.
        next_us: i64,
    },
    /// Finite inputs still overflowed to a non-finite command.
    #[error(
        "tracker produced a non-finite command (acceleration {acceleration}, steering rate {steering_rate})"
    )]
    NonFiniteCommand {
        /// The acceleration computed.
        acceleration: f64,
        /// The steering rate computed.
        steering_rate: f64,
    },
}

/// nuPlan's closed-loop ego controller: LQR tracker + kinematic bicycle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TwoStageController {
    /// Computes the commands from the plan.
    pub tracker: LqrTracker,
    /// Integrates the commands.
    pub model: KinematicBicycle,
}

impl TwoStageController {
    /// The benchmark's configuration (`two_stage_controller.yaml`).
    pub fn nuplan() -> Self {
        Self { tracker: LqrTracker::nuplan(), model: KinematicBicycle::nuplan() }
    }

    /// This controller for `vehicle`: the tracker's and the motion model's geometry, so that
    /// the two never disagree with the vehicle a run records.
    pub fn with_vehicle(&self, vehicle: &crate::vehicle::VehicleParameters) -> Self {
        let mut c = *self;
        c.tracker.vehicle = *vehicle;
        c.model.vehicle = *vehicle;
        c
    }

    /// One simulation step: tracks `traj` from `state` and propagates to
    /// `next_timestamp_us`, with `dt` the difference of the time stamps (as the devkit's
    /// `update_state`). The result carries exactly `next_timestamp_us`.
    pub fn step(
        &self,
        state: &EgoState,
        traj: &Trajectory,
        next_timestamp_us: i64,
    ) -> Result<EgoState, TrackError> {
        let dt_s = self.step_seconds(state, next_timestamp_us)?;
        let cmd = self.tracker.track(state, traj)?;
        Ok(self.propagate(state, cmd, dt_s, next_timestamp_us))
    }

    /// [`TwoStageController::step`] against a reference prepared once with
    /// [`LqrTracker::prepare`], for planners that roll a proposal out many times.
    pub fn step_with_reference(
        &self,
        state: &EgoState,
        reference: &Reference,
        next_timestamp_us: i64,
    ) -> Result<EgoState, TrackError> {
        let dt_s = self.step_seconds(state, next_timestamp_us)?;
        let cmd = self.tracker.checked_command(state, reference)?;
        Ok(self.propagate(state, cmd, dt_s, next_timestamp_us))
    }

    fn step_seconds(&self, state: &EgoState, next_us: i64) -> Result<f64, TrackError> {
        let now_us = state.timestamp_us;
        match next_us.checked_sub(now_us) {
            Some(d) if d > 0 => Ok(d as f64 * 1e-6),
            _ => Err(TrackError::NonPositiveStep { now_us, next_us }),
        }
    }

    fn propagate(&self, state: &EgoState, cmd: Command, dt_s: f64, next_us: i64) -> EgoState {
        let mut next = self.model.propagate(state, cmd, dt_s);
        next.timestamp_us = next_us;
        next
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use soe_scenario::TrajectoryPoint;
    use soe_scenario::geometry::Pose;

    const STEP_US: i64 = 100_000;

    /// An 8 s, 81-pose plan starting at `now_us`, sampled from `f(t_s)`.
    fn plan(now_us: i64, f: impl Fn(f64) -> Pose) -> Trajectory {
        Trajectory {
            points: (0..=80)
                .map(|k| {
                    let t_us = now_us + k * STEP_US;
                    TrajectoryPoint { timestamp_us: t_us, pose: f(t_us as f64 * 1e-6) }
                })
                .collect(),
        }
    }

    /// Runs `steps` closed-loop steps, re-planning from `f` at every step as a planner would,
    /// and calls `observe` on every state (the initial one included).
    fn closed_loop(
        start: EgoState,
        steps: usize,
        f: impl Fn(f64) -> Pose + Copy,
        mut observe: impl FnMut(&EgoState),
    ) -> EgoState {
        let c = TwoStageController::nuplan();
        let mut s = start;
        observe(&s);
        for _ in 0..steps {
            let traj = plan(s.timestamp_us, f);
            s = c.step(&s, &traj, s.timestamp_us + STEP_US).unwrap();
            observe(&s);
        }
        s
    }

    /// Straight reference along +x at 10 m/s; the ego starts 0.5 m to the left and 1 m/s
    /// slow. Both errors vanish: no steady-state error.
    ///
    /// The speed error is below 1e-3 m/s after 10 s. The lateral error is not: nuPlan's
    /// one-step lateral LQR, which ignores the steering lag, is lightly damped (oscillation
    /// period ~4.5 s, envelope time constant ~2.9 s), so ~1 cm is left at 10 s, exactly as
    /// in a numpy transcription of the devkit (see `matches_the_devkit_transcription`). The
    /// test therefore asks for < 2 cm at 10 s, < 1 mm from 20 s on and < 0.1 mm at 30 s.
    #[test]
    fn straight_reference_converges_without_steady_state_error() {
        let v_ref = 10.0;
        let start =
            EgoState { pose: Pose::new(0.0, 0.5, 0.0), vx: v_ref - 1.0, ..EgoState::default() };
        let mut states = Vec::new();
        closed_loop(start, 300, |t| Pose::new(v_ref * t, 0.0, 0.0), |s| states.push(*s));
        let at_10s = states[100];
        assert!((at_10s.vx - v_ref).abs() < 1e-3, "speed error at 10 s {}", at_10s.vx - v_ref);
        assert!(at_10s.pose.y.abs() < 0.02, "lateral error at 10 s {}", at_10s.pose.y);
        for s in &states[200..] {
            assert!(s.pose.y.abs() < 1e-3, "lateral error {} at {} us", s.pose.y, s.timestamp_us);
            assert!((s.vx - v_ref).abs() < 1e-6);
        }
        let end = states[300];
        assert!(end.pose.y.abs() < 1e-4, "lateral error at 30 s {}", end.pose.y);
        assert!(end.pose.heading.abs() < 1e-4, "heading error at 30 s {}", end.pose.heading);
    }

    /// Circle of radius R = 50 m driven at v = 8 m/s (curvature 0.02 1/m), the ego starting
    /// on it at the steady-state steering angle atan(L/R); 15 s closed loop.
    ///
    /// Bound on the cross-track error |r - R| over the whole run: 0.125 m. Why the error is
    /// not ~0: the motion model's Euler step moves along the heading, so an ego whose
    /// positions stay on the circle must head along the chord, v dt / (2R) = 0.008 rad ahead
    /// of the reference tangent. The tracker sees that as a heading error e_th and holds a
    /// zero steering rate (B^T Q (A x0 + g) = 0) only with a lateral offset
    /// e_y = -(A[0][1] + 10 B[1] / B[0]) e_th = -(8 + 10 * 1.1654 / 2.4862) * 0.008
    /// = -0.0998 m (for v = 8 m/s the composed 10-step B = (2.486, 1.165, 1.0),
    /// A[0][1] = N v dt = 8), i.e. ~10 cm outside the circle; the small-angle steering
    /// model (delta/L for tan(delta)/L) shifts that by +0.0017 m. The time-indexed
    /// reference then lets the ego fall behind, which slowly cancels e_th, so the error
    /// peaks at about 0.102 m after 2-3 s (the devkit transcription gives the same) and
    /// decays. 0.125 m covers the 0.10 m quasi-static offset with its overshoot; a lost
    /// or wrong-signed curvature feed-forward drifts metres away and fails.
    #[test]
    fn circular_reference_keeps_the_lateral_error_bounded() {
        let (radius, v) = (50.0, 8.0);
        let wheel_base = TwoStageController::nuplan().model.vehicle.wheel_base;
        let on_circle = move |t: f64| {
            let phi = v * t / radius;
            Pose::new(radius * phi.sin(), radius - radius * phi.cos(), phi)
        };
        let start = EgoState {
            pose: Pose::new(0.0, 0.0, 0.0),
            vx: v,
            steering_angle: (wheel_base / radius).atan(),
            angular_velocity: v / radius,
            ..EgoState::default()
        };
        let mut worst: f64 = 0.0;
        closed_loop(start, 150, on_circle, |s| {
            let r = s.pose.x.hypot(s.pose.y - radius);
            worst = worst.max((r - radius).abs());
        });
        assert!(worst < 0.125, "cross-track error reached {worst} m");
    }

    /// Golden values from a line-by-line numpy transcription of the devkit's `lqr.py`,
    /// `tracker_utils.py` (dense `pinv` fits) and `kinematic_bicycle.py`, run on the two
    /// scenarios above (101 and 151 steps): the final (x, y, heading, v, a, delta, omega).
    #[test]
    fn matches_the_devkit_transcription() {
        let wheel_base = TwoStageController::nuplan().model.vehicle.wheel_base;
        let check = |s: &EgoState, want: [f64; 7]| {
            let got = [
                s.pose.x,
                s.pose.y,
                s.pose.heading,
                s.vx,
                s.ax,
                s.steering_angle,
                s.angular_velocity,
            ];
            for (i, (g, w)) in got.iter().zip(want).enumerate() {
                assert!((g - w).abs() < 1e-8, "component {i}: {g} vs devkit {w}");
            }
        };
        let start = EgoState { pose: Pose::new(0.0, 0.5, 0.0), vx: 9.0, ..EgoState::default() };
        let end = closed_loop(start, 101, |t| Pose::new(10.0 * t, 0.0, 0.0), |_| {});
        check(
            &end,
            [
                99.88991777247733,
                0.008234310358699405,
                -0.0018752960345085334,
                9.999998364398257,
                2.429571273730565e-06,
                -7.618742560668295e-05,
                -0.000246641027170168,
            ],
        );
        let (radius, v) = (50.0, 8.0);
        let on_circle = move |t: f64| {
            let phi = v * t / radius;
            Pose::new(radius * phi.sin(), radius - radius * phi.cos(), phi)
        };
        let start = EgoState {
            pose: Pose::new(0.0, 0.0, 0.0),
            vx: v,
            steering_angle: (wheel_base / radius).atan(),
            angular_velocity: v / radius,
            ..EgoState::default()
        };
        let end = closed_loop(start, 151, on_circle, |_| {});
        check(
            &end,
            [
                33.35102249401165,
                87.32785973339733,
                2.4206573828007443,
                7.999658671036225,
                -7.898147767934086e-13,
                0.06163734470973982,
                0.15982618869206686,
            ],
        );
    }

    fn straight_plan() -> Trajectory {
        plan(0, |t| Pose::new(10.0 * t, 0.0, 0.0))
    }

    fn corrupt(v: f64, which: usize) -> f64 {
        [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][which % 3] + v
    }

    proptest! {
        /// A NaN or infinite pose anywhere in the plan is an error, never a panic or a NaN.
        #[test]
        fn non_finite_trajectory_is_rejected(index in 0usize..81, field in 0usize..3, kind in 0usize..3) {
            let mut traj = straight_plan();
            let p = &mut traj.points[index].pose;
            match field {
                0 => p.x = corrupt(p.x, kind),
                1 => p.y = corrupt(p.y, kind),
                _ => p.heading = corrupt(p.heading, kind),
            }
            let state = EgoState { vx: 10.0, ..EgoState::default() };
            let c = TwoStageController::nuplan();
            prop_assert!(c.tracker.track(&state, &traj).is_err());
            prop_assert!(c.tracker.prepare(&traj).is_err());
            prop_assert!(c.step(&state, &traj, STEP_US).is_err());
        }

        /// A NaN or infinite field anywhere in the ego state is an error.
        #[test]
        fn non_finite_state_is_rejected(field in 0usize..11, kind in 0usize..3) {
            let mut s = EgoState { vx: 10.0, ..EgoState::default() };
            let bad = corrupt(0.0, kind);
            match field {
                0 => s.pose.x = bad,
                1 => s.pose.y = bad,
                2 => s.pose.heading = bad,
                3 => s.vx = bad,
                4 => s.vy = bad,
                5 => s.ax = bad,
                6 => s.ay = bad,
                7 => s.steering_angle = bad,
                8 => s.steering_rate = bad,
                9 => s.angular_velocity = bad,
                _ => s.angular_acceleration = bad,
            }
            let c = TwoStageController::nuplan();
            let traj = straight_plan();
            prop_assert_eq!(c.tracker.track(&s, &traj), Err(TrackError::NonFiniteState));
            prop_assert!(c.step(&s, &traj, STEP_US).is_err());
        }

        /// Arbitrary finite plans and states give a finite command or an error, never a
        /// panic or a NaN.
        #[test]
        fn finite_inputs_give_finite_commands_or_errors(
            pts in proptest::collection::vec((-1e3f64..1e3, -1e3f64..1e3, -10.0f64..10.0, 1i64..400_000), 0..40),
            x in -1e3f64..1e3, y in -1e3f64..1e3, h in -10.0f64..10.0, v in -40.0f64..40.0,
            delta in -1.0f64..1.0, now in -100_000i64..2_000_000,
        ) {
            let mut t = 0;
            let traj = Trajectory {
                points: pts.iter().map(|&(px, py, ph, dt)| {
                    let p = TrajectoryPoint { timestamp_us: t, pose: Pose::new(px, py, ph) };
                    t += dt;
                    p
                }).collect(),
            };
            let state = EgoState { timestamp_us: now, pose: Pose::new(x, y, h), vx: v, steering_angle: delta, ..EgoState::default() };
            let c = TwoStageController::nuplan();
            if let Ok(cmd) = c.tracker.track(&state, &traj) {
                prop_assert!(cmd.acceleration.is_finite() && cmd.steering_rate.is_finite());
            }
            if let Ok(next) = c.step(&state, &traj, now + STEP_US) {
                prop_assert!(next.is_finite());
            }
        }
    }

    #[test]
    fn step_rejects_bad_time_stamps_and_uncovered_times() {
        let c = TwoStageController::nuplan();
        let traj = straight_plan();
        let s = EgoState { timestamp_us: 0, vx: 10.0, ..EgoState::default() };
        assert!(matches!(c.step(&s, &traj, 0), Err(TrackError::NonPositiveStep { .. })));
        let late = EgoState { timestamp_us: 9_000_000, ..s };
        assert!(matches!(c.step(&late, &traj, 9_100_000), Err(TrackError::NotCovered { .. })));
        let short = Trajectory { points: traj.points[..1].to_vec() };
        assert!(matches!(c.step(&s, &short, STEP_US), Err(TrackError::Trajectory(_))));
        let tiny = Trajectory {
            points: vec![
                traj.points[0],
                TrajectoryPoint { timestamp_us: 50_000, pose: Pose::new(0.5, 0.0, 0.0) },
            ],
        };
        assert!(matches!(c.step(&s, &tiny, STEP_US), Err(TrackError::TooShort { .. })));
        let next = c.step(&s, &traj, 100_000).unwrap();
        assert_eq!(next.timestamp_us, 100_000);
    }

    #[test]
    fn step_with_reference_equals_step() {
        let c = TwoStageController::nuplan();
        let traj = plan(0, |t| Pose::new(8.0 * t, 0.3 * t * t, 0.075 * t));
        let r = c.tracker.prepare(&traj).unwrap();
        let s = EgoState { pose: Pose::new(0.2, -0.1, 0.02), vx: 7.0, ..EgoState::default() };
        assert_eq!(
            c.step(&s, &traj, STEP_US).unwrap(),
            c.step_with_reference(&s, &r, STEP_US).unwrap()
        );
    }
}
