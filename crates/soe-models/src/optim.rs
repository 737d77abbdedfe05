//! The optimiser recipe of DESIGN.md section 7: AdamW with explicit epsilon, weight decay on
//! weight matrices only (biases, norms: none), linear warm-up then cosine decay per step, and
//! PyTorch-style global-norm gradient clipping (Burn's built-in clipping is per tensor).

use burn::lr_scheduler::LrSchedulerConfig;
use burn::lr_scheduler::cosine::CosineAnnealingLrSchedulerConfig;
use burn::lr_scheduler::linear::LinearLrSchedulerConfig;
use burn::lr_scheduler::module_lr_scheduler::ModuleLrScheduler;
use burn::lr_scheduler::sequential::SequentialLrSchedulerConfig;
use burn::module::{ModuleVisitor, Param, ParamGroup, ParamId};
use burn::optim::{AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use serde::{Deserialize, Serialize};

/// Optimiser and schedule settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimConfig {
    /// Peak learning rate.
    pub lr: f64,
    /// Floor of the cosine, as a fraction of the peak.
    pub min_lr_fraction: f64,
    /// Warm-up steps (linear from 1 % of the peak).
    pub warmup_steps: usize,
    /// AdamW weight decay (weights only).
    pub weight_decay: f32,
    /// AdamW epsilon (PyTorch's 1e-8; Burn's default is 1e-5).
    pub eps: f32,
    /// Global gradient-norm clip.
    pub clip_norm: f64,
}

impl Default for OptimConfig {
    fn default() -> Self {
        Self {
            lr: 1e-3,
            min_lr_fraction: 0.01,
            warmup_steps: 20,
            weight_decay: 1e-4,
            eps: 1e-8,
            clip_norm: 5.0,
        }
    }
}

#[derive(Default)]
struct Collect {
    params: Vec<(ParamId, usize)>,
}

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.params.push((param.id, D));
    }
}

/// Float parameter ids with their ranks.
pub fn float_params<M: Module>(module: &M) -> Vec<(ParamId, usize)> {
    let mut c = Collect::default();
    module.visit(&mut c);
    c.params
}

/// AdamW over `module`, decaying only parameters of rank >= 2 (weight matrices, kernels).
pub fn optimizer<M: Module>(module: &M, cfg: &OptimConfig) -> ModuleOptimizer {
    let base = AdamWConfig::new().with_epsilon(cfg.eps).with_weight_decay(cfg.weight_decay);
    let no_decay: Vec<ParamId> =
        float_params(module).into_iter().filter(|(_, d)| *d < 2).map(|(id, _)| id).collect();
    base.init().with_group(
        ParamGroup::from_ids(no_decay),
        AdamWConfig::new().with_epsilon(cfg.eps).with_weight_decay(0.0).build(),
        None,
    )
}

/// Warm-up + cosine over `total_steps`.
pub fn scheduler(cfg: &OptimConfig, total_steps: usize) -> Result<ModuleLrScheduler, String> {
    let warm = cfg.warmup_steps.min(total_steps.saturating_sub(1)).max(1);
    let rest = total_steps.saturating_sub(warm).max(1);
    let cos = CosineAnnealingLrSchedulerConfig::new(cfg.lr, rest)
        .with_min_lr(cfg.lr * cfg.min_lr_fraction);
    let lin = LinearLrSchedulerConfig::new(cfg.lr * 0.01, cfg.lr, warm);
    SequentialLrSchedulerConfig::new(
        vec![LrSchedulerConfig::Linear(lin), LrSchedulerConfig::Cosine(cos)],
        vec![warm],
    )
    .init()
}

/// Scales all gradients so that their global L2 norm is at most `max_norm`; returns the norm
/// before clipping.
pub fn clip_global_norm<M: Module>(grads: &mut GradientsParams, module: &M, max_norm: f64) -> f64 {
    let params = float_params(module);
    let mut sq = 0.0f64;
    for (id, d) in &params {
        sq += match d {
            1 => grads.get::<1>(*id).map(|g| g.square().sum().into_scalar::<f32>() as f64),
            2 => grads.get::<2>(*id).map(|g| g.square().sum().into_scalar::<f32>() as f64),
            3 => grads.get::<3>(*id).map(|g| g.square().sum().into_scalar::<f32>() as f64),
            4 => grads.get::<4>(*id).map(|g| g.square().sum().into_scalar::<f32>() as f64),
            _ => None,
        }
        .unwrap_or(0.0);
    }
    let norm = sq.sqrt();
    if norm > max_norm && norm.is_finite() {
        let k = (max_norm / (norm + 1e-6)) as f32;
        for (id, d) in &params {
            match d {
                1 => scale::<1>(grads, *id, k),
                2 => scale::<2>(grads, *id, k),
                3 => scale::<3>(grads, *id, k),
                4 => scale::<4>(grads, *id, k),
                _ => {}
            }
        }
    }
    norm
}

fn scale<const D: usize>(grads: &mut GradientsParams, id: ParamId, k: f32) {
    if let Some(g) = grads.remove::<D>(id) {
        grads.register::<D>(id, g * k);
    }
}
