//! Interpolation and validation of planned trajectories, as nuPlan's `InterpolatedTrajectory`.
//!
//! The devkit interpolates linearly in time (`scipy.interpolate.interp1d`) for x and y, and
//! unwraps the headings over the whole trajectory, interpolates them, then wraps the result
//! (`AngularInterpolator`). Queries outside `[start, end]` are an assertion failure in the
//! devkit; here they give `None`.

use soe_scenario::Trajectory;
use soe_scenario::geometry::{Pose, unwrap_angles, wrap_angle};
use thiserror::Error;

/// Why a planned trajectory cannot be executed (what is wrong, and where).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TrajectoryError {
    /// nuPlan needs at least two states to interpolate.
    #[error("trajectory has {count} point(s); at least 2 are required")]
    TooFewPoints {
        /// Number of points given.
        count: usize,
    },
    /// A pose component is NaN or infinite.
    #[error("trajectory point {index} has a non-finite pose (x {x}, y {y}, heading {heading})")]
    NonFinite {
        /// Index of the offending point.
        index: usize,
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
        /// Its heading.
        heading: f64,
    },
    /// Time stamps must increase strictly for the interpolation to be defined.
    #[error(
        "trajectory time stamps must increase strictly, but point {index} is at {timestamp_us} us \
         after {previous_us} us"
    )]
    NotIncreasing {
        /// Index of the offending point.
        index: usize,
        /// Time stamp of point `index - 1`, us.
        previous_us: i64,
        /// Time stamp of point `index`, us.
        timestamp_us: i64,
    },
    /// The trajectory begins after the current time, so the current reference is undefined.
    #[error("trajectory starts at {start_us} us, after the current time {now_us} us")]
    StartsAfterNow {
        /// First time stamp, us.
        start_us: i64,
        /// Current time, us.
        now_us: i64,
    },
    /// The trajectory ends before the current time.
    #[error("trajectory ends at {end_us} us, before the current time {now_us} us")]
    EndsBeforeNow {
        /// Last time stamp, us.
        end_us: i64,
        /// Current time, us.
        now_us: i64,
    },
    /// The trajectory does not reach far enough past the current time.
    #[error(
        "trajectory covers {horizon_s} s after the current time; at least {min_horizon_s} s are required"
    )]
    HorizonTooShort {
        /// Time covered after now, s.
        horizon_s: f64,
        /// Required horizon, s.
        min_horizon_s: f64,
    },
    /// The required horizon itself is NaN, infinite or negative.
    #[error("the minimum horizon must be finite and non-negative, got {min_horizon_s} s")]
    InvalidMinHorizon {
        /// The value given.
        min_horizon_s: f64,
    },
}

/// Checks the structure every interpolation needs: at least two points, finite poses,
/// strictly increasing time stamps.
pub fn validate_points(traj: &Trajectory) -> Result<(), TrajectoryError> {
    let pts = &traj.points;
    if pts.len() < 2 {
        return Err(TrajectoryError::TooFewPoints { count: pts.len() });
    }
    for (index, p) in pts.iter().enumerate() {
        if !p.pose.is_finite() {
            let Pose { x, y, heading } = p.pose;
            return Err(TrajectoryError::NonFinite { index, x, y, heading });
        }
        if index > 0 && p.timestamp_us <= pts[index - 1].timestamp_us {
            return Err(TrajectoryError::NotIncreasing {
                index,
                previous_us: pts[index - 1].timestamp_us,
                timestamp_us: p.timestamp_us,
            });
        }
    }
    Ok(())
}

/// Checks that a planner's trajectory can be executed at `now_us`: at least 2 points, all
/// finite, strictly increasing time stamps, `start <= now_us <= end`, and
/// `end >= now_us + min_horizon_s` (nuPlan's competition asks for 8 s).
pub fn validate_trajectory(
    traj: &Trajectory,
    now_us: i64,
    min_horizon_s: f64,
) -> Result<(), TrajectoryError> {
    if !min_horizon_s.is_finite() || min_horizon_s < 0.0 {
        return Err(TrajectoryError::InvalidMinHorizon { min_horizon_s });
    }
    validate_points(traj)?;
    let (start_us, end_us) = match (traj.points.first(), traj.points.last()) {
        (Some(a), Some(b)) => (a.timestamp_us, b.timestamp_us),
        _ => return Err(TrajectoryError::TooFewPoints { count: traj.points.len() }),
    };
    if start_us > now_us {
        return Err(TrajectoryError::StartsAfterNow { start_us, now_us });
    }
    if end_us < now_us {
        return Err(TrajectoryError::EndsBeforeNow { end_us, now_us });
    }
    let required_us = (min_horizon_s * 1e6).round();
    let covered_us = end_us.saturating_sub(now_us);
    if (covered_us as f64) < required_us {
        return Err(TrajectoryError::HorizonTooShort {
            horizon_s: covered_us as f64 * 1e-6,
            min_horizon_s,
        });
    }
    Ok(())
}

/// A validated trajectory prepared for repeated queries: time stamps as f64 microseconds
/// and headings unwrapped once over the whole trajectory, as the devkit's interpolators hold
/// them.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryInterpolator {
    times_us: Vec<i64>,
    t: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    heading: Vec<f64>,
}

impl TrajectoryInterpolator {
    /// Prepares `traj` for interpolation; fails as [`validate_points`] does.
    pub fn new(traj: &Trajectory) -> Result<Self, TrajectoryError> {
        validate_points(traj)?;
        let raw: Vec<f64> = traj.points.iter().map(|p| p.pose.heading).collect();
        Ok(Self {
            times_us: traj.points.iter().map(|p| p.timestamp_us).collect(),
            t: traj.points.iter().map(|p| p.timestamp_us as f64).collect(),
            x: traj.points.iter().map(|p| p.pose.x).collect(),
            y: traj.points.iter().map(|p| p.pose.y).collect(),
            heading: unwrap_angles(&raw),
        })
    }

    /// First time stamp, us.
    pub fn start_us(&self) -> i64 {
        self.times_us[0]
    }

    /// Last time stamp, us.
    pub fn end_us(&self) -> i64 {
        self.times_us[self.times_us.len() - 1]
    }

    /// Whether `timestamp_us` lies in `[start, end]`.
    pub fn covers(&self, timestamp_us: i64) -> bool {
        (self.start_us()..=self.end_us()).contains(&timestamp_us)
    }

    /// The interpolated pose at `timestamp_us`, `None` outside `[start, end]`.
    pub fn pose_at(&self, timestamp_us: i64) -> Option<Pose> {
        if !self.covers(timestamp_us) {
            return None;
        }
        // scipy's interp1d: searchsorted(side="left"), clipped to [1, n-1].
        let tq = timestamp_us as f64;
        let idx = self.times_us.partition_point(|&t| t < timestamp_us);
        Some(self.eval(idx, tq))
    }

    /// Poses at increasing time stamps, all inside `[start, end]` (checked by the caller),
    /// with a forward-moving segment search: O(n + m) instead of O(m log n).
    pub(crate) fn poses_at_sorted(&self, times_us: &[i64], out: &mut Vec<Pose>) {
        out.clear();
        out.reserve(times_us.len());
        let n = self.times_us.len();
        let mut idx = 0;
        for &tq in times_us {
            while idx < n && self.times_us[idx] < tq {
                idx += 1;
            }
            out.push(self.eval(idx, tq as f64));
        }
    }

    /// scipy's linear `interp1d` on segment `[idx-1, idx]` (idx clipped to [1, n-1]):
    /// `slope * (t - t_lo) + y_lo`; the heading is then wrapped (`principal_value`).
    fn eval(&self, idx: usize, tq: f64) -> Pose {
        let hi = idx.clamp(1, self.t.len() - 1);
        let lo = hi - 1;
        let dt = self.t[hi] - self.t[lo];
        let f = |v: &[f64]| (v[hi] - v[lo]) / dt * (tq - self.t[lo]) + v[lo];
        Pose::new(f(&self.x), f(&self.y), wrap_angle(f(&self.heading)))
    }
}

/// The pose of `traj` at `timestamp_us`, interpolated as nuPlan's `InterpolatedTrajectory`
/// (linear in time for x and y; heading unwrapped over the whole trajectory, interpolated,
/// wrapped into [-pi, pi)). `None` outside `[start, end]`, with fewer than 2 points, or when
/// the trajectory fails [`validate_points`]. Builds a [`TrajectoryInterpolator`] each call;
/// keep one for repeated queries.
pub fn pose_at(traj: &Trajectory, timestamp_us: i64) -> Option<Pose> {
    TrajectoryInterpolator::new(traj).ok()?.pose_at(timestamp_us)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use soe_scenario::TrajectoryPoint;
    use std::f64::consts::PI;

    fn traj(pts: &[(i64, f64, f64, f64)]) -> Trajectory {
        Trajectory {
            points: pts
                .iter()
                .map(|&(t, x, y, h)| TrajectoryPoint { timestamp_us: t, pose: Pose::new(x, y, h) })
                .collect(),
        }
    }

    #[test]
    fn linear_in_time() {
        let tr = traj(&[(0, 0.0, 0.0, 0.0), (1_000_000, 10.0, -2.0, 0.5)]);
        let p = pose_at(&tr, 250_000).unwrap();
        assert!((p.x - 2.5).abs() < 1e-12 && (p.y + 0.5).abs() < 1e-12);
        assert!((p.heading - 0.125).abs() < 1e-12);
        assert_eq!(pose_at(&tr, 0).unwrap().x, 0.0);
        assert!((pose_at(&tr, 1_000_000).unwrap().x - 10.0).abs() < 1e-12);
        assert!(pose_at(&tr, -1).is_none());
        assert!(pose_at(&tr, 1_000_001).is_none());
        assert!(pose_at(&traj(&[(0, 0.0, 0.0, 0.0)]), 0).is_none());
    }

    #[test]
    fn heading_is_unwrapped_across_pi() {
        // 3.0 -> -3.0 is a +0.283 rad turn through pi, not a -6 rad one.
        let tr = traj(&[(0, 0.0, 0.0, 3.0), (100_000, 1.0, 0.0, -3.0), (200_000, 2.0, 0.0, -2.9)]);
        let p = pose_at(&tr, 50_000).unwrap();
        let expect = wrap_angle(3.0 + (2.0 * PI - 6.0) / 2.0);
        assert!((p.heading - expect).abs() < 1e-12, "{} vs {}", p.heading, expect);
        assert!((-PI..PI).contains(&p.heading));
        let q = pose_at(&tr, 150_000).unwrap();
        assert!((q.heading - (-2.95)).abs() < 1e-12);
    }

    #[test]
    fn validation_names_the_problem() {
        let ok =
            traj(&[(0, 0.0, 0.0, 0.0), (4_000_000, 1.0, 0.0, 0.0), (8_000_000, 2.0, 0.0, 0.0)]);
        assert_eq!(validate_trajectory(&ok, 0, 8.0), Ok(()));
        assert!(matches!(
            validate_trajectory(&ok, 100_000, 8.0),
            Err(TrajectoryError::HorizonTooShort { .. })
        ));
        let nan = traj(&[(0, 0.0, 0.0, 0.0), (100_000, f64::NAN, 0.0, 0.0)]);
        let e = validate_trajectory(&nan, 0, 0.0).unwrap_err();
        assert!(matches!(e, TrajectoryError::NonFinite { index: 1, .. }));
        assert!(e.to_string().contains("point 1"), "{e}");
        let dup = traj(&[(0, 0.0, 0.0, 0.0), (0, 1.0, 0.0, 0.0)]);
        assert!(matches!(
            validate_trajectory(&dup, 0, 0.0),
            Err(TrajectoryError::NotIncreasing { index: 1, .. })
        ));
        assert!(matches!(
            validate_trajectory(&ok, -1, 0.0),
            Err(TrajectoryError::StartsAfterNow { .. })
        ));
        assert!(matches!(
            validate_trajectory(&ok, 8_000_001, 0.0),
            Err(TrajectoryError::EndsBeforeNow { .. })
        ));
        assert!(matches!(
            validate_trajectory(&traj(&[(0, 0.0, 0.0, 0.0)]), 0, 0.0),
            Err(TrajectoryError::TooFewPoints { count: 1 })
        ));
        assert!(matches!(
            validate_trajectory(&ok, 0, f64::NAN),
            Err(TrajectoryError::InvalidMinHorizon { .. })
        ));
        assert!(pose_at(&nan, 0).is_none());
    }

    #[test]
    fn sorted_batch_matches_single_queries() {
        let tr = traj(&[
            (0, 0.0, 0.0, 3.0),
            (130_000, 1.0, 0.5, -3.0),
            (170_000, 2.0, 0.0, -2.0),
            (400_000, 3.0, 1.0, 1.0),
        ]);
        let it = TrajectoryInterpolator::new(&tr).unwrap();
        let times: Vec<i64> = (0..=40).map(|k| k * 10_000).collect();
        let mut out = Vec::new();
        it.poses_at_sorted(&times, &mut out);
        for (t, p) in times.iter().zip(&out) {
            assert_eq!(Some(*p), it.pose_at(*t));
        }
    }
}
