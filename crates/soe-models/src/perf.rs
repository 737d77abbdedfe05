//! Model-only timing of both planners at their default sizes, for `cargo xtask bench`: the
//! numbers `benches/torch_models.py` measures for its PyTorch twin, on the same shapes, so that
//! the Burn/PyTorch ratio is measured in one run. Inputs are synthetic (fixed pseudo-random
//! values with the padding pattern of `synthetic_plantf`), built once; each timed call runs the
//! same code as training and `LearnedPlanner` (RasterCnn's `infer` and PlanTf's `forward` for
//! inference; `forward`, the losses, `clip_global_norm` and the AdamW groups of `optimizer`
//! for training). PlanTf's `plan` case times `PlanTfInference`, what `LearnedPlanner` runs in
//! closed loop (the most likely plan only, padding left out); the PyTorch twin has no such
//! case. Feature building is timed separately on a real scene.

use crate::batch::vector_batch;
use crate::loss::{plantf_loss, raster_loss};
use crate::optim::{clip_global_norm, optimizer};
use crate::plantf::PlanTfInput;
use crate::{PlannerKind, TrainConfig};
use burn::module::Module;
use burn::optim::GradientsParams;
use burn::prelude::*;
use burn::tensor::TensorData;
use serde::{Deserialize, Serialize};
use soe_features::VectorFeatures;
use soe_features::sample::SampleRng;
use soe_features::vector::{AGENT_CHANNELS, AGENT_TYPES, MAP_CHANNELS};
use std::hint::black_box;
use std::time::Instant;

/// How many timed calls per case (after `warmup` untimed ones).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PerfOptions {
    /// Untimed calls before each case.
    pub warmup: usize,
    /// Timed batch-1 inference calls.
    pub iters_b1: usize,
    /// Timed batch-64 inference calls.
    pub iters_b64: usize,
    /// Timed batch-32 training steps.
    pub iters_train: usize,
}

impl Default for PerfOptions {
    fn default() -> Self {
        Self { warmup: 3, iters_b1: 40, iters_b64: 8, iters_train: 8 }
    }
}

/// One timed case. The JSON layout is shared with `benches/torch_models.py`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PerfRow {
    /// `raster` or `plantf`.
    pub model: String,
    /// `infer`, `plan` (PlanTf's closed-loop `PlanTfInference`), `train` (forward, loss,
    /// backward, clipping, AdamW step) or `features`.
    pub case: String,
    /// Batch size.
    pub batch: usize,
    /// Median wall time of one call, ms.
    pub median_ms: f64,
    /// Fastest call, ms.
    pub min_ms: f64,
    /// Samples per second at the median.
    pub samples_per_s: f64,
}

/// Runs `f` `warmup` times, then times `iters` calls (at least one): (median ms, min ms).
/// Shared with the per-layer profile example so both time alike.
pub fn timed(warmup: usize, iters: usize, mut f: impl FnMut()) -> (f64, f64) {
    for _ in 0..warmup {
        f();
    }
    let mut t: Vec<f64> = (0..iters.max(1))
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[t.len() / 2], t[0])
}

fn row(model: PlannerKind, case: &str, batch: usize, (median_ms, min_ms): (f64, f64)) -> PerfRow {
    PerfRow {
        model: model.name().into(),
        case: case.into(),
        batch,
        median_ms,
        min_ms,
        samples_per_s: batch as f64 / (median_ms / 1e3).max(1e-12),
    }
}

struct Gen(SampleRng);

impl Gen {
    fn floats(&mut self, n: usize) -> Vec<f32> {
        (0..n).map(|_| (self.0.unit() * 2.0 - 1.0) as f32).collect()
    }
    fn ints(&mut self, n: usize, k: usize) -> Vec<i64> {
        (0..n).map(|_| (self.0.next_u64() % k as u64) as i64).collect()
    }
    fn f<const D: usize>(&mut self, shape: [usize; D], device: &Device) -> Tensor<D> {
        Tensor::from_data(TensorData::new(self.floats(shape.iter().product()), shape), device)
    }
}

/// Valid agents (ego included) and polylines, and valid points per valid polyline, in the
/// synthetic PlanTf inputs (the rest is padding), as in the PyTorch twin.
pub const SYNTH_VALID: (usize, usize, usize) = (9, 24, 16);

/// Synthetic PlanTf inputs of `cfg`'s shapes (`synthetic_vector` batched); `hide` draws the
/// training state dropout.
pub fn synthetic_plantf(cfg: &TrainConfig, b: usize, hide: bool, device: &Device) -> PlanTfInput {
    let mut g = Gen(SampleRng::new(8));
    let hidden = (0..b * 6).map(|i| hide && i % 6 >= 3 && g.0.unit() < 0.75).collect();
    let feats = synthetic_vector(cfg, b);
    vector_batch(&feats.iter().collect::<Vec<_>>(), hidden, device)
}

/// Synthetic vector features of `cfg`'s shapes: `SYNTH_VALID` valid agents, polylines and
/// points, the rest padding (the PyTorch twin's pattern).
pub fn synthetic_vector(cfg: &TrainConfig, b: usize) -> Vec<VectorFeatures> {
    let mut g = Gen(SampleRng::new(7));
    let (a, t) = (1 + cfg.vector.max_agents, cfg.vector.history_steps);
    let (m, p) = (cfg.vector.max_polylines, cfg.vector.polyline_points);
    let (va, vm, vp) = SYNTH_VALID;
    (0..b)
        .map(|_| VectorFeatures {
            agent_history: g.floats(a * t * AGENT_CHANNELS),
            agent_valid: (0..a).map(|i| i < va).collect(),
            agent_type: g.ints(a, AGENT_TYPES),
            agent_pos: g.floats(a * 4),
            agent_ids: (1..a as u32).collect(),
            ego_state: g.floats(6),
            map_points: g.floats(m * p * MAP_CHANNELS),
            map_point_valid: (0..m * p).map(|i| i / p < vm && i % p < vp).collect(),
            map_valid: (0..m).map(|i| i < vm).collect(),
            map_type: g.ints(m, 3),
            map_on_route: g.ints(m, 2),
            map_light: g.ints(m, 4),
            map_speed: g.floats(m),
            map_has_speed: g.ints(m, 2).into_iter().map(|x| x == 1).collect(),
            map_pos: g.floats(m * 4),
        })
        .collect()
}

/// Times inference at batch 1 and 64 and a batch-32 training step for both planners, plus
/// feature building for one scene, on the CPU device in the current rayon pool.
pub fn measure(opts: &PerfOptions) -> Vec<PerfRow> {
    let mut rows = Vec::new();
    let plain = crate::cpu_device();
    for kind in [PlannerKind::Raster, PlannerKind::Plantf] {
        let cfg = TrainConfig::default_for(kind, 0);
        let iters = |b: usize| if b == 1 { opts.iters_b1 } else { opts.iters_b64 };
        match kind {
            PlannerKind::Raster => {
                let (c, s) = (cfg.raster.channels(), cfg.raster.size_px);
                let model = cfg.raster_cnn.init(&plain);
                for b in [1usize, 64] {
                    let mut g = Gen(SampleRng::new(3));
                    let (x, e) = (g.f([b, c, s, s], &plain), g.f([b, 2], &plain));
                    let t = timed(opts.warmup, iters(b), || {
                        black_box(model.infer(x.clone(), e.clone()).into_data());
                    });
                    rows.push(row(kind, "infer", b, t));
                }
                let dev = crate::cpu_device().autodiff();
                dev.seed(0);
                let mut model = cfg.raster_cnn.init(&dev);
                let mut optim = optimizer(&model, &cfg.optim);
                let b = 32;
                let mut g = Gen(SampleRng::new(4));
                let (x, e) = (g.f([b, c, s, s], &dev), g.f([b, 2], &dev));
                let y = g.f([b, cfg.raster_cnn.future_steps, 3], &dev);
                let t = timed(opts.warmup.min(2), opts.iters_train, || {
                    let loss = raster_loss(model.forward(x.clone(), e.clone()), y.clone());
                    let mut grads = GradientsParams::from_grads(loss.backward(), &model);
                    clip_global_norm(&mut grads, &model, cfg.optim.clip_norm);
                    model = optim.step(1e-4, model.clone(), grads);
                });
                rows.push(row(kind, "train", b, t));
            }
            PlannerKind::Plantf => {
                let model = cfg.plantf.init(&plain);
                for b in [1usize, 64] {
                    let x = synthetic_plantf(&cfg, b, false, &plain);
                    let t = timed(opts.warmup, iters(b), || {
                        black_box(model.forward(x.clone()).trajectories.into_data());
                    });
                    rows.push(row(kind, "infer", b, t));
                }
                if let Some(inf) = model.inference() {
                    for b in [1usize, 64] {
                        let feats = synthetic_vector(&cfg, b);
                        let refs: Vec<_> = feats.iter().collect();
                        let t = timed(opts.warmup, iters(b), || {
                            black_box(inf.most_likely(&refs).ok());
                        });
                        rows.push(row(kind, "plan", b, t));
                    }
                }
                let dev = crate::cpu_device().autodiff();
                dev.seed(0);
                let mut model = cfg.plantf.init(&dev);
                let mut optim = optimizer(&model, &cfg.optim);
                let b = 32;
                let x = synthetic_plantf(&cfg, b, true, &dev);
                let (n, steps) = (cfg.vector.max_agents, cfg.plantf.future_steps);
                let mut g = Gen(SampleRng::new(5));
                let y = g.f([b, steps, 4], &dev);
                let at = g.f([b, n, steps, 2], &dev);
                let am = (g.f([b, n, steps, 1], &dev).sign() + 1.0) * 0.5;
                let t = timed(opts.warmup.min(2), opts.iters_train, || {
                    let out = model.forward(x.clone());
                    let l = plantf_loss(out, y.clone(), at.clone(), am.clone(), None, None);
                    let mut grads = GradientsParams::from_grads(l.total.backward(), &model);
                    clip_global_norm(&mut grads, &model, cfg.optim.clip_norm);
                    model = optim.step(1e-4, model.clone(), grads);
                });
                rows.push(row(kind, "train", b, t));
            }
        }
        rows.push(row(kind, "features", 1, features(kind, &cfg, opts)));
    }
    rows
}

/// Feature building for one real scene (busy road, 30 agents): part of each closed-loop step,
/// not part of the PyTorch comparison.
fn features(kind: PlannerKind, cfg: &TrainConfig, opts: &PerfOptions) -> (f64, f64) {
    let s = soe_scenario::builder::busy_road_scenario(30);
    let map = soe_scenario::MapIndex::new(&s.map);
    let obs = soe_features::scene::LogObservations::new(&s);
    let scene = obs.scene(&s, &map, s.t0_index, cfg.sample.history);
    let ok = match kind {
        PlannerKind::Raster => soe_features::build_raster(&scene, &cfg.raster).is_ok(),
        PlannerKind::Plantf => soe_features::build_vector(&scene, &cfg.vector).is_ok(),
    };
    if !ok {
        return (f64::NAN, f64::NAN);
    }
    timed(opts.warmup, opts.iters_b1, || match kind {
        PlannerKind::Raster => {
            black_box(soe_features::build_raster(&scene, &cfg.raster).ok());
        }
        PlannerKind::Plantf => {
            black_box(soe_features::build_vector(&scene, &cfg.vector).ok());
        }
    })
}

/// Parameter counts of the default-size planners (trainable parameters only: GroupNorm and
/// LayerNorm have no running statistics).
pub fn num_params() -> Vec<(String, usize)> {
    let d = crate::cpu_device();
    [PlannerKind::Raster, PlannerKind::Plantf]
        .into_iter()
        .map(|k| {
            let cfg = TrainConfig::default_for(k, 0);
            let n = match k {
                PlannerKind::Raster => cfg.raster_cnn.init(&d).num_params(),
                PlannerKind::Plantf => cfg.plantf.init(&d).num_params(),
            };
            (k.name().to_string(), n)
        })
        .collect()
}

/// What `benches/torch_models.py` prints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TorchReport {
    /// `pytorch`.
    pub framework: String,
    /// torch's version.
    pub version: String,
    /// Compute threads.
    pub threads: usize,
    /// Trainable parameters per model.
    pub params: std::collections::BTreeMap<String, usize>,
    /// Timed cases.
    pub rows: Vec<PerfRow>,
}

/// Parses the PyTorch script's output.
pub fn parse_torch_report(json: &[u8]) -> Result<TorchReport, String> {
    serde_json::from_slice(json).map_err(|e| e.to_string())
}

/// Every round's rows of both frameworks as one JSON document.
pub fn rounds_json(burn: &[Vec<PerfRow>], torch: &[Vec<PerfRow>]) -> String {
    serde_json::json!({ "burn": burn, "pytorch": torch }).to_string()
}
