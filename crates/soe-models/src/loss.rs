//! Training objectives: RasterCnn regresses poses (smooth L1); PlanTf is trained
//! winner-takes-all (smooth L1 on the best mode, cross-entropy on its index) plus smooth L1 on
//! the other agents' futures where they are observed (PlanTF's reg + cls + pred).

use crate::plantf::PlanTfOutput;
use burn::nn::loss::{CrossEntropyLossConfig, Reduction, SmoothL1LossConfig};
use burn::prelude::*;

/// RasterCnn loss: smooth L1 over (x, y, heading), mean.
pub fn raster_loss(pred: Tensor<3>, target: Tensor<3>) -> Tensor<1> {
    SmoothL1LossConfig::new().init().forward_with_reduction(pred, target, Reduction::Mean)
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
/// `agent_mask [B, A-1, steps, 1]` (1.0 where observed).
pub fn plantf_loss(
    out: PlanTfOutput,
    target: Tensor<3>,
    agent_target: Tensor<4>,
    agent_mask: Tensor<4>,
) -> PlanTfLoss {
    let device = target.device();
    let [b, k, steps, _] = out.trajectories.dims();
    let gt = target.clone().reshape([b, 1, steps, 4]);
    let dxy = out.trajectories.clone().narrow(3, 0, 2) - gt.clone().narrow(3, 0, 2);
    let dist = dxy.square().sum_dim(3).sqrt().sum_dim(2).reshape([b, k]);
    let best = dist.argmin(1).reshape([b]);
    let idx = best.clone().reshape([b, 1, 1, 1]).repeat_dim(2, steps).repeat_dim(3, 4);
    let chosen = out.trajectories.gather(1, idx).reshape([b, steps, 4]);
    let reg =
        SmoothL1LossConfig::new().init().forward_with_reduction(chosen, target, Reduction::Mean);
    let cls = CrossEntropyLossConfig::new().init(&device).forward(out.logits, best);
    let n_obs = agent_mask.clone().sum().clamp_min(1.0);
    let diff = (out.predictions - agent_target) * agent_mask;
    let abs = diff.abs();
    let sl1 = abs.clone().clamp_max(1.0).square() * 0.5 + (abs - 1.0).clamp_min(0.0);
    let pred = sl1.sum() / (n_obs * 2.0);
    PlanTfLoss { total: reg.clone() + cls.clone() + pred.clone(), reg, cls, pred }
}
