//! Kinematic decoding of a planner head: per-step acceleration and yaw rate, integrated from
//! the ego's current speed into poses. A head that regresses poses must learn to emit
//! coordinates of 100 m and more and headings that agree with them; one that emits controls
//! starts at constant velocity (zero outputs) and holds a curve with one steady yaw rate, so
//! a few hundred optimiser steps go further (docs/models.md, 4h). Positions and headings come
//! out consistent, which matters because the tracker steers by the plan's headings.

use burn::prelude::*;
use serde::{Deserialize, Serialize};

/// m/s^2 per unit of the head's acceleration output.
pub const ACCEL_SCALE: f64 = 1.0;
/// rad/s per unit of the head's yaw-rate output (0.2 rad/s: a 60 m curve at 12 m/s).
pub const YAW_RATE_SCALE: f64 = 0.2;
/// 1/m per unit of the head's curvature output (0.02: a 50 m radius).
pub const CURVATURE_SCALE: f64 = 0.02;

/// How a head's outputs become poses.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Decoder {
    /// (x, y, heading) per output step, regressed directly (nuPlan's raster model, PlanTF).
    #[default]
    Poses,
    /// (acceleration, yaw rate) per output step of `step_s` seconds, integrated from the
    /// ego's current speed (its speed input), heading 0, at the origin of the ego frame.
    Kinematic {
        /// Seconds per output step (the sample's log stride times 0.1 s).
        step_s: f64,
    },
    /// (acceleration, curvature) per output step of `step_s` seconds, integrated as
    /// `Kinematic` but turning by the curvature times the distance driven: the yaw rate that
    /// holds a lane is speed times curvature, so a head that emits yaw rates must know the
    /// speed (which PlanTF's state dropout hides from the encoder); a curvature is the
    /// road's shape at any speed.
    Curvature {
        /// Seconds per output step (the sample's log stride times 0.1 s).
        step_s: f64,
    },
}

/// What the second control of a kinematic head is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Steering {
    /// A yaw rate in units of [`YAW_RATE_SCALE`].
    YawRate,
    /// A curvature in units of [`CURVATURE_SCALE`].
    Curvature,
}

impl Steering {
    /// The steering of a module that stores it as a flag (Burn modules hold plain values).
    pub fn from_curvature_flag(curvature: bool) -> Self {
        if curvature { Self::Curvature } else { Self::YawRate }
    }
}

impl Decoder {
    /// Head outputs for `steps` poses of `pose_width` values (3 or 4) each.
    pub fn outputs(self, steps: usize, pose_width: usize) -> usize {
        match self {
            Self::Poses => steps * pose_width,
            Self::Kinematic { .. } | Self::Curvature { .. } => steps * 2,
        }
    }

    /// The kinematic decoder's seconds per step; `None` for the pose head.
    pub fn kinematic_step(self) -> Option<f64> {
        match self {
            Self::Poses => None,
            Self::Kinematic { step_s } | Self::Curvature { step_s } => Some(step_s),
        }
    }

    /// Whether this is the default (so that configurations without it serialise unchanged).
    pub fn is_poses(&self) -> bool {
        matches!(self, Self::Poses)
    }
}

/// Integrates `controls [B, K, 2]` (acceleration, then yaw rate or curvature as `steering`
/// says, in head units) from the speeds `v0 [B, 1]` (m/s) into poses `[B, K, 3]` (x, y,
/// heading) at the end of each step: speed and heading change linearly within a step and the
/// step's displacement uses their midpoints.
/// The speed at the end of each step, `v0` plus the summed accelerations, is clamped at zero,
/// so a plan does not reverse (beyond the first half step of an ego already rolling backwards,
/// which the simulator's bicycle allows); braking past zero and then accelerating first
/// cancels the excess, as the sum is clamped and not each step. With
/// [`Steering::Curvature`] a step turns by its curvature times its displacement.
pub fn integrate(controls: Tensor<3>, v0: Tensor<2>, step_s: f64, steering: Steering) -> Tensor<3> {
    let [b, k, _] = controls.dims();
    let device = controls.device();
    if k == 0 {
        return Tensor::zeros([b, 0, 3], &device);
    }
    let accel = controls.clone().narrow(2, 0, 1).reshape([b, k]) * (ACCEL_SCALE * step_s);
    let steer = controls.narrow(2, 1, 1).reshape([b, k]);
    let speed = (accel.cumsum(1) + v0.clone()).clamp_min(0.0);
    // Burn refuses zero-length narrows, so a one-step plan starts from v0 and 0 alone.
    let before = |t: Tensor<2>, first: Tensor<2>| {
        if k == 1 { first } else { Tensor::cat(vec![first, t.narrow(1, 0, k - 1)], 1) }
    };
    let ds = (before(speed.clone(), v0) + speed) * (0.5 * step_s);
    let turn = match steering {
        Steering::YawRate => steer * (YAW_RATE_SCALE * step_s),
        Steering::Curvature => steer * ds.clone() * CURVATURE_SCALE,
    };
    let heading = turn.cumsum(1);
    let heading_before = before(heading.clone(), Tensor::zeros([b, 1], &device));
    let mid = (heading_before + heading.clone()) * 0.5;
    let x = (ds.clone() * mid.clone().cos()).cumsum(1);
    let y = (ds * mid.sin()).cumsum(1);
    Tensor::stack(vec![x, y, heading], 2)
}

/// (x, y, heading) poses `[B, S, 3]` as (x, y, cos, sin), PlanTF's pose layout.
pub fn with_cos_sin(poses: Tensor<3>) -> Tensor<3> {
    let h = poses.clone().narrow(2, 2, 1);
    Tensor::cat(vec![poses.narrow(2, 0, 2), h.clone().cos(), h.sin()], 2)
}

/// [`integrate`] of one row of `controls` (`[K * 2]`) on plain floats, for inference on
/// plain buffers: the same steps in the same order, so the same poses up to rounding.
pub fn integrate_row(controls: &[f32], v0: f32, step_s: f64, steering: Steering) -> Vec<[f32; 3]> {
    let (da, dh) = ((ACCEL_SCALE * step_s) as f32, (YAW_RATE_SCALE * step_s) as f32);
    let (half_dt, mut cum_a) = ((0.5 * step_s) as f32, 0.0f32);
    let (mut speed_before, mut heading_before) = (v0, 0.0f32);
    let (mut x, mut y) = (0.0f32, 0.0f32);
    controls
        .chunks_exact(2)
        .map(|c| {
            cum_a += c[0] * da;
            let speed = (cum_a + v0).max(0.0);
            let ds = (speed_before + speed) * half_dt;
            let turn = match steering {
                Steering::YawRate => c[1] * dh,
                Steering::Curvature => c[1] * ds * CURVATURE_SCALE as f32,
            };
            let heading = heading_before + turn;
            let mid = (heading_before + heading) * 0.5;
            x += ds * mid.cos();
            y += ds * mid.sin();
            (speed_before, heading_before) = (speed, heading);
            [x, y, heading]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;

    fn steered(controls: Vec<f32>, k: usize, v0: f32, step_s: f64, s: Steering) -> Vec<f32> {
        let device = Device::default();
        let c = Tensor::<3>::from_data(TensorData::new(controls, [1, k, 2]), &device);
        let v = Tensor::<2>::from_data(TensorData::new(vec![v0], [1, 1]), &device);
        integrate(c, v, step_s, s).into_data().try_to_vec::<f32>().unwrap_or_default()
    }

    fn poses(controls: Vec<f32>, k: usize, v0: f32, step_s: f64) -> Vec<f32> {
        steered(controls, k, v0, step_s, Steering::YawRate)
    }

    #[test]
    fn the_row_version_gives_the_tensor_poses() {
        let controls: Vec<f32> = (0..40).map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.4).collect();
        let cases = [(0.0, 0.1), (7.5, 0.1), (13.0, 0.5), (1.0, 0.5)];
        for ((v0, step_s), s) in
            cases.into_iter().flat_map(|c| [(c, Steering::YawRate), (c, Steering::Curvature)])
        {
            let tensor = steered(controls.clone(), 20, v0, step_s, s);
            let row = integrate_row(&controls, v0, step_s, s);
            assert_eq!(row.len(), 20);
            for (j, p) in row.iter().enumerate() {
                for c in 0..3 {
                    let d = (p[c] - tensor[3 * j + c]).abs();
                    assert!(d < 1e-4 * (1.0 + p[c].abs()), "v0 {v0} step {j}.{c}: {d}");
                }
            }
        }
    }

    #[test]
    fn a_one_step_plan_integrates_like_its_row() {
        // One output step (a raster head with future_steps 1): no zero-length narrow.
        let tensor = poses(vec![-1.0, 0.5], 1, 6.0, 0.5);
        let row = integrate_row(&[-1.0, 0.5], 6.0, 0.5, Steering::YawRate);
        assert_eq!(tensor.len(), 3);
        for c in 0..3 {
            assert!((row[0][c] - tensor[c]).abs() < 1e-5, "{c}: {} vs {}", row[0][c], tensor[c]);
        }
        assert!((tensor[0] - 2.875).abs() < 0.01, "(6 + 5.5) / 2 * 0.5 m along a slight turn");
    }

    #[test]
    fn zero_controls_drive_at_constant_velocity() {
        let p = poses(vec![0.0; 8], 4, 10.0, 0.5);
        for j in 0..4 {
            let want = 5.0 * (j + 1) as f32;
            assert!((p[3 * j] - want).abs() < 1e-5, "x {} against {want}", p[3 * j]);
            assert_eq!(p[3 * j + 1], 0.0);
            assert_eq!(p[3 * j + 2], 0.0);
        }
    }

    #[test]
    fn a_steady_yaw_rate_follows_a_circle() {
        // 12 m/s at 0.2 rad/s: radius 60 m; 20 steps of 0.1 s.
        let k = 20;
        let p = poses([0.0, 1.0].repeat(k), k, 12.0, 0.1);
        for j in 0..k {
            let (x, y, h) = (p[3 * j] as f64, p[3 * j + 1] as f64, p[3 * j + 2] as f64);
            let r = (x * x + (y - 60.0).powi(2)).sqrt();
            assert!((r - 60.0).abs() < 1e-2, "step {j}: radius {r}");
            let want = 0.2 * 0.1 * (j + 1) as f64;
            assert!((h - want).abs() < 1e-5, "step {j}: heading {h} against {want}");
        }
    }

    #[test]
    fn a_steady_curvature_follows_one_circle_at_any_speed() {
        // Curvature 0.02 1/m (radius 50 m) at 5 and 15 m/s; a standing ego does not turn.
        let k = 30;
        for v0 in [5.0f32, 15.0] {
            let p = steered([0.0, 1.0].repeat(k), k, v0, 0.1, Steering::Curvature);
            for j in 0..k {
                let (x, y, h) = (p[3 * j] as f64, p[3 * j + 1] as f64, p[3 * j + 2] as f64);
                let r = (x * x + (y - 50.0).powi(2)).sqrt();
                assert!((r - 50.0).abs() < 1e-2, "{v0} m/s, step {j}: radius {r}");
                let want = v0 as f64 * 0.1 * (j + 1) as f64 / 50.0;
                assert!((h - want).abs() < 1e-4, "{v0} m/s, step {j}: heading {h} vs {want}");
            }
        }
        let p = steered([0.0, 3.0].repeat(4), 4, 0.0, 0.5, Steering::Curvature);
        assert!(p.iter().all(|&v| v == 0.0), "{p:?}");
    }

    #[test]
    fn braking_stops_and_never_reverses() {
        // 4 m/s, -4 m/s^2 for 2 s in 0.5 s steps: standing after 1 s.
        let p = poses([-4.0, 0.0].repeat(4), 4, 4.0, 0.5);
        let x: Vec<f32> = (0..4).map(|j| p[3 * j]).collect();
        assert!((x[0] - 1.5).abs() < 1e-5 && (x[1] - 2.0).abs() < 1e-5, "{x:?}");
        assert_eq!(x[2], x[1]);
        assert_eq!(x[3], x[1]);
    }
}
