//! Training objectives: RasterCnn regresses poses (smooth L1); PlanTf is trained
//! winner-takes-all (smooth L1 on the best mode, cross-entropy on its index) plus smooth L1 on
//! the other agents' futures where they are observed (PlanTF's reg + cls + pred). Either may
//! add [`rate_loss`] on the plan's speed and yaw rate per step.

use crate::plantf::PlanTfOutput;
use burn::nn::loss::{CrossEntropyLossConfig, Reduction, SmoothL1LossConfig};
use burn::prelude::*;

/// RasterCnn loss: smooth L1 over (x, y, heading), mean.
pub fn raster_loss(pred: Tensor<3>, target: Tensor<3>) -> Tensor<1> {
    SmoothL1LossConfig::new().init().forward_with_reduction(pred, target, Reduction::Mean)
}

/// Weights `[1, S, 1]` of a plan's steps (`step_s` apart, the first at `step_s`) that decay
/// as `exp(-t / decay_s)`, scaled to a mean of 1 so that the loss keeps its size.
pub fn horizon_weights(steps: usize, step_s: f64, decay_s: f64, device: &Device) -> Tensor<3> {
    let w: Vec<f32> =
        (1..=steps).map(|i| (-(i as f64) * step_s / decay_s.max(1e-9)).exp() as f32).collect();
    let mean = w.iter().sum::<f32>() / steps.max(1) as f32;
    let w: Vec<f32> = w.into_iter().map(|x| x / mean.max(f32::MIN_POSITIVE)).collect();
    Tensor::<1>::from_floats(w.as_slice(), device).reshape([1, steps, 1])
}

/// Smooth L1 (beta 1) of each element of a difference, unreduced.
fn smooth_l1_terms<const D: usize>(diff: Tensor<D>) -> Tensor<D> {
    let abs = diff.abs();
    abs.clone().clamp_max(1.0).square() * 0.5 + (abs - 1.0).clamp_min(0.0)
}

/// Smooth L1 (beta 1) between `pred` and `target` (`[B, S, C]`), each step weighted by
/// `weights` (`[1, S, 1]`), mean over all elements: [`raster_loss`] when the weights are 1.
pub fn weighted_smooth_l1(pred: Tensor<3>, target: Tensor<3>, weights: Tensor<3>) -> Tensor<1> {
    (smooth_l1_terms(pred - target) * weights).mean()
}

/// The pose term of both planners' losses (`[B, S, C]`): [`raster_loss`], or with `decay`
/// (`(step_s, decay_s)`) each step weighted by [`horizon_weights`].
pub fn pose_loss(pred: Tensor<3>, target: Tensor<3>, decay: Option<(f64, f64)>) -> Tensor<1> {
    match decay {
        Some((step_s, decay_s)) => {
            let [_, steps, _] = pred.dims();
            let w = horizon_weights(steps, step_s, decay_s, &pred.device());
            weighted_smooth_l1(pred, target, w)
        }
        None => raster_loss(pred, target),
    }
}

/// Per-step speed (m/s) and yaw rate (units of `kinematic::YAW_RATE_SCALE`) of poses
/// `[B, S, 4]` (x, y, cos, sin) that are `step_s` apart, starting from the ego at the origin,
/// heading 0: `[B, S, 2]`. The yaw rate is the sine of each step's heading change over the
/// step, exact to 0.1 % below 0.1 rad per step. `S` must be at least 1 ([`rate_loss`] checks).
fn rates(poses: Tensor<3>, step_s: f64) -> Tensor<3> {
    let [b, s, _] = poses.dims();
    let device = poses.device();
    let origin = Tensor::<1>::from_floats([0.0, 0.0, 1.0, 0.0], &device).reshape([1, 1, 4]);
    let origin = origin.repeat_dim(0, b);
    // Burn refuses zero-length narrows: a one-step plan starts from the origin alone.
    let before = if s > 1 {
        Tensor::cat(vec![origin, poses.clone().narrow(1, 0, s - 1)], 1)
    } else {
        origin
    };
    let d = poses.clone() - before.clone();
    let dist = d.narrow(2, 0, 2).square().sum_dim(2).add_scalar(1e-6).sqrt();
    let (c0, s0) = (before.clone().narrow(2, 2, 1), before.narrow(2, 3, 1));
    let (c1, s1) = (poses.clone().narrow(2, 2, 1), poses.narrow(2, 3, 1));
    let turn = c0 * s1 - s0 * c1;
    Tensor::cat(vec![dist / step_s, turn / (step_s * crate::kinematic::YAW_RATE_SCALE)], 2)
}

/// Smooth L1 between the per-step speeds and yaw rates of `pred` and `target` (both `[B, S,
/// 4]`, x, y, cos, sin, `step_s` apart). Each step weighs the same, so the near-term controls
/// that the tracker follows are not drowned by the far poses' errors, which they are only a
/// lever on (docs/models.md, 4j). Empty plans give 0.
pub fn rate_loss(pred: Tensor<3>, target: Tensor<3>, step_s: f64) -> Tensor<1> {
    let [_, s, _] = pred.dims();
    if s == 0 {
        return Tensor::zeros([1], &pred.device());
    }
    SmoothL1LossConfig::new().init().forward_with_reduction(
        rates(pred, step_s),
        rates(target, step_s),
        Reduction::Mean,
    )
}

/// PlanTf loss parts.
#[derive(Debug, Clone)]
pub struct PlanTfLoss {
    /// Sum of the parts (what is minimised).
    pub total: Tensor<1>,
    /// Best-mode regression.
    pub reg: Tensor<1>,
    /// Mode classification.
    pub cls: Tensor<1>,
    /// Agent prediction.
    pub pred: Tensor<1>,
}

/// `target [B, steps, 4]` (x, y, cos, sin); `agent_target [B, A-1, steps, 2]` with
/// `agent_mask [B, A-1, steps, 1]` (1.0 where observed). `rates` is `(weight, step_s)` of
/// [`rate_loss`] on the best mode, added to `reg`; `decay` is `(step_s, decay_s)` of
/// [`horizon_weights`] on `reg`'s pose term.
pub fn plantf_loss(
    out: PlanTfOutput,
    target: Tensor<3>,
    agent_target: Tensor<4>,
    agent_mask: Tensor<4>,
    rates: Option<(f64, f64)>,
    decay: Option<(f64, f64)>,
) -> PlanTfLoss {
    let device = target.device();
    let [b, k, steps, _] = out.trajectories.dims();
    let gt = target.clone().reshape([b, 1, steps, 4]);
    let dxy = out.trajectories.clone().narrow(3, 0, 2) - gt.clone().narrow(3, 0, 2);
    let dist = dxy.square().sum_dim(3).sqrt().sum_dim(2).reshape([b, k]);
    let best = dist.argmin(1).reshape([b]);
    let idx = best.clone().reshape([b, 1, 1, 1]).repeat_dim(2, steps).repeat_dim(3, 4);
    let chosen = out.trajectories.gather(1, idx).reshape([b, steps, 4]);
    let mut reg = pose_loss(chosen.clone(), target.clone(), decay);
    if let Some((weight, step_s)) = rates {
        reg = reg + rate_loss(chosen, target, step_s) * weight;
    }
    let cls = CrossEntropyLossConfig::new().init(&device).forward(out.logits, best);
    let n_obs = agent_mask.clone().sum().clamp_min(1.0);
    let diff = (out.predictions - agent_target) * agent_mask;
    let pred = smooth_l1_terms(diff).sum() / (n_obs * 2.0);
    PlanTfLoss { total: reg.clone() + cls.clone() + pred.clone(), reg, cls, pred }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematic::{integrate, with_cos_sin};
    use burn::tensor::TensorData;

    /// Kinematic poses of constant controls (acceleration, yaw rate in head units) as
    /// (x, y, cos, sin), `[1, k, 4]`.
    fn plan(accel: f32, turn: f32, v0: f32, k: usize, step_s: f64) -> Tensor<3> {
        let device = Device::default();
        let c =
            Tensor::<3>::from_data(TensorData::new([accel, turn].repeat(k), [1, k, 2]), &device);
        let v = Tensor::<2>::from_data(TensorData::new(vec![v0], [1, 1]), &device);
        with_cos_sin(integrate(c, v, step_s, crate::kinematic::Steering::YawRate))
    }

    fn values(t: Tensor<3>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap_or_default()
    }

    #[test]
    fn rates_read_back_the_speed_and_yaw_rate_of_a_kinematic_plan() {
        let step_s = 0.1;
        // A steady curve at 8 m/s, 0.15 rad/s (0.75 head units).
        let r = values(rates(plan(0.0, 0.75, 8.0, 20, step_s), step_s));
        for step in r.chunks_exact(2) {
            assert!((step[0] - 8.0).abs() < 1e-3, "speed {}", step[0]);
            assert!((step[1] - 0.75).abs() < 1e-3, "yaw rate {}", step[1]);
        }
        // Braking at 1 m/s^2 from 5 m/s: the midpoint speed of step j is 5 - (j + 0.5) * 0.5.
        let r = values(rates(plan(-1.0, 0.0, 5.0, 8, 0.5), 0.5));
        for (j, step) in r.chunks_exact(2).enumerate() {
            let want = 5.0 - (j as f32 + 0.5) * 0.5;
            assert!((step[0] - want).abs() < 1e-3, "step {j}: {} against {want}", step[0]);
            assert!(step[1].abs() < 1e-4);
        }
    }

    #[test]
    fn rate_loss_is_zero_for_the_target_and_grows_with_a_near_term_error() {
        let target = plan(0.0, 0.5, 10.0, 80, 0.1);
        let same = rate_loss(target.clone(), target.clone(), 0.1).into_scalar::<f32>();
        assert!(same.abs() < 1e-6, "{same}");
        let straight = plan(0.0, 0.0, 10.0, 80, 0.1);
        let off = rate_loss(straight, target.clone(), 0.1).into_scalar::<f32>();
        // Every step's yaw rate is 0.5 units off: smooth L1 0.125, halved over the 2 channels.
        assert!((off - 0.0625).abs() < 1e-3, "{off}");
        let one = rate_loss(plan(0.0, 0.0, 10.0, 1, 0.1), plan(0.0, 0.5, 10.0, 1, 0.1), 0.1);
        assert!((one.into_scalar::<f32>() - 0.0625).abs() < 1e-3, "a one-step plan");
        let empty = Tensor::<3>::zeros([1, 0, 4], &Device::default());
        assert_eq!(rate_loss(empty.clone(), empty, 0.1).into_scalar::<f32>(), 0.0);
    }

    #[test]
    fn horizon_weights_decay_with_mean_one_and_flat_weights_give_the_plain_loss() {
        let device = Device::default();
        let w = values(horizon_weights(16, 0.5, 3.0, &device));
        assert_eq!(w.len(), 16);
        assert!((w.iter().sum::<f32>() / 16.0 - 1.0).abs() < 1e-5, "{w:?}");
        assert!(w.windows(2).all(|p| p[1] < p[0]), "{w:?}");
        assert!((w[0] / w[15] - (7.5f32 / 3.0).exp()).abs() < 1e-2, "{w:?}");
        // Errors on both sides of smooth L1's knee.
        let t = |v: Vec<f32>| Tensor::<3>::from_data(TensorData::new(v, [1, 2, 2]), &device);
        let (pred, target) = (t(vec![0.3, -2.0, 1.5, 0.0]), t(vec![0.0, 0.5, 0.0, 0.2]));
        let flat = Tensor::<3>::ones([1, 2, 1], &device);
        let a = weighted_smooth_l1(pred.clone(), target.clone(), flat).into_scalar::<f32>();
        let b = raster_loss(pred.clone(), target.clone()).into_scalar::<f32>();
        assert!((a - b).abs() < 1e-6, "{a} against {b}");
        // All the weight on the second step: the loss is that step's alone, doubled.
        let second = Tensor::<3>::from_data(TensorData::new(vec![0.0f32, 2.0], [1, 2, 1]), &device);
        let c = weighted_smooth_l1(pred, target, second).into_scalar::<f32>();
        assert!((c - (1.0 + 0.02) / 2.0).abs() < 1e-6, "{c}");
    }
}
