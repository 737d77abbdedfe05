//! Training with a checkpoint per epoch (model, optimiser, scheduler, metadata), resumable
//! from the last complete epoch, deterministic for a seed: initialisation from
//! `device.seed`, data order from a permutation of (seed, epoch), augmentation from (seed,
//! epoch, item).

use crate::data::{Batch, LogData, make_batch, mix};
use crate::kinematic::with_cos_sin;
use crate::loss::{plantf_loss, pose_loss, rate_loss};
use crate::optim::{clip_global_norm, optimizer, scheduler};
use crate::{ModelError, PlanTf, RasterCnn};
// Moved down to break the checkpoint/train/planner cycle; re-exported so paths stay.
pub use crate::checkpoint::read_meta;
pub use crate::meta::{CheckpointMeta, EpochReport, PlannerKind, TrainConfig};
use burn::lr_scheduler::LrSchedulerRecord;
use burn::module::Module;
use burn::optim::GradientsParams;
use burn::prelude::*;
use soe_features::sample::SampleRng;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The checkpoint folder of `epoch` under a run folder.
pub fn epoch_dir(run: &Path, epoch: usize) -> PathBuf {
    run.join(format!("epoch-{epoch:03}"))
}

/// The last complete epoch under `run` (a folder with its `meta.json`).
pub fn last_epoch(run: &Path) -> Option<usize> {
    let rd = std::fs::read_dir(run).ok()?;
    rd.filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().to_str()?.strip_prefix("epoch-")?.parse::<usize>().ok())
        .filter(|&e| epoch_dir(run, e).join("meta.json").is_file())
        .max()
}

/// `(weight, step_s)` of the rate term, if it is on.
fn rate_term(cfg: &TrainConfig) -> Option<(f64, f64)> {
    (cfg.loss.rates != 0.0).then(|| (cfg.loss.rates, cfg.output_step_s(cfg.planner)))
}

/// `(step_s, decay_s)` of the pose loss's horizon decay, when it is on.
fn decay_term(cfg: &TrainConfig) -> Option<(f64, f64)> {
    (cfg.loss.decay_s > 0.0).then(|| (cfg.output_step_s(cfg.planner), cfg.loss.decay_s))
}

fn loss_of_raster(
    model: &RasterCnn,
    b: Batch,
    rates: Option<(f64, f64)>,
    decay: Option<(f64, f64)>,
) -> (Tensor<1>, Tensor<3>, Tensor<3>) {
    match b {
        Batch::Raster { raster, ego, ego_shown, target } => {
            let pred = model.forward_shown(raster, ego, ego_shown);
            let mut loss = pose_loss(pred.clone(), target.clone(), decay);
            if let Some((weight, step_s)) = rates {
                let (p, t) = (with_cos_sin(pred.clone()), with_cos_sin(target.clone()));
                loss = loss + rate_loss(p, t, step_s) * weight;
            }
            (loss, pred, target)
        }
        Batch::PlanTf { target, .. } => {
            (Tensor::zeros([1], &target.device()), target.clone(), target)
        }
    }
}

fn loss_of_plantf(
    model: &PlanTf,
    b: Batch,
    rates: Option<(f64, f64)>,
    decay: Option<(f64, f64)>,
) -> (Tensor<1>, Tensor<3>, Tensor<3>) {
    match b {
        Batch::PlanTf { input, target, agent_target, agent_mask } => {
            let out = model.forward(*input);
            let best = crate::planner::most_likely(&out);
            let l = plantf_loss(out, target.clone(), agent_target, agent_mask, rates, decay);
            (l.total, best, target)
        }
        Batch::Raster { target, .. } => {
            (Tensor::zeros([1], &target.device()), target.clone(), target)
        }
    }
}

/// Displacement errors (mean over steps, last step) between `pred [B, S, >=2]` and `target`.
fn displacement(pred: &Tensor<3>, target: &Tensor<3>) -> (f64, f64) {
    let d =
        (pred.clone().narrow(2, 0, 2) - target.clone().narrow(2, 0, 2)).square().sum_dim(2).sqrt();
    let [_, s, _] = d.dims();
    let ade = d.clone().mean().into_scalar::<f32>() as f64;
    let fde = d.narrow(1, s - 1, 1).mean().into_scalar::<f32>() as f64;
    (ade, fde)
}

/// Gives every parameter an id derived from the seed and its position, in place of Burn's
/// random ids (drawn from OS entropy), so that checkpoints of equal runs are equal byte for byte.
pub fn deterministic_ids<M: Module>(module: M, seed: u64) -> M {
    struct Ids {
        seed: u64,
        next: u64,
    }
    impl burn::module::ModuleMapper for Ids {
        fn map_float<const D: usize>(
            &mut self,
            param: burn::module::Param<Tensor<D>>,
        ) -> burn::module::Param<Tensor<D>> {
            let (_, value, mapper) = param.consume();
            self.next += 1;
            burn::module::Param::from_mapped_value(
                burn::module::ParamId::from(mix(self.seed, self.next)),
                value,
                mapper,
            )
        }
    }
    module.map(&mut Ids { seed, next: 0 })
}

fn permutation(n: usize, seed: u64, epoch: usize) -> Vec<usize> {
    let mut rng = SampleRng::new(mix(seed, 0xE90C_0000 + epoch as u64));
    let mut v: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        v.swap(i, j);
    }
    v
}

fn save_checkpoint<M: Module>(
    run: &Path,
    epoch: usize,
    model: &M,
    optim: &burn::optim::ModuleOptimizer,
    sched: &burn::lr_scheduler::module_lr_scheduler::ModuleLrScheduler,
    meta: &CheckpointMeta,
) -> Result<(), ModelError> {
    let tmp = run.join(format!(".epoch-{epoch:03}.partial"));
    let err = |p: &Path, e: String| ModelError::Checkpoint { path: p.to_path_buf(), reason: e };
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| err(&tmp, e.to_string()))?;
    }
    std::fs::create_dir_all(&tmp).map_err(|e| err(&tmp, e.to_string()))?;
    model.clone().save_file(tmp.join("model.bpk")).map_err(|e| err(&tmp, e.to_string()))?;
    optim.save(tmp.join("optim.bpk")).map_err(|e| err(&tmp, e.to_string()))?;
    sched.to_record().save(tmp.join("sched.bpk")).map_err(|e| err(&tmp, e.to_string()))?;
    let json = serde_json::to_string_pretty(meta).map_err(|e| err(&tmp, e.to_string()))?;
    std::fs::write(tmp.join("meta.json"), json).map_err(|e| err(&tmp, e.to_string()))?;
    let dst = epoch_dir(run, epoch);
    if dst.exists() {
        std::fs::remove_dir_all(&dst).map_err(|e| err(&dst, e.to_string()))?;
    }
    std::fs::rename(&tmp, &dst).map_err(|e| err(&dst, e.to_string()))
}

/// Trains (or resumes) a run into `run`, calling `on_epoch` after each epoch. Returns the
/// reports of the epochs this call trained.
pub fn train(
    cfg: &TrainConfig,
    train_data: &LogData,
    val_data: &LogData,
    run: &Path,
    on_epoch: impl FnMut(&EpochReport),
) -> Result<Vec<EpochReport>, ModelError> {
    train_from(cfg, None, train_data, val_data, run, on_epoch)
}

/// [`train`], starting from the weights of the checkpoint folder `start` (a fine-tuning run:
/// fresh optimiser and schedule) instead of `cfg.seed`'s initialisation.
pub fn train_from(
    cfg: &TrainConfig,
    start: Option<&Path>,
    train_data: &LogData,
    val_data: &LogData,
    run: &Path,
    mut on_epoch: impl FnMut(&EpochReport),
) -> Result<Vec<EpochReport>, ModelError> {
    if train_data.is_empty() {
        return Err(ModelError::Config("no training samples".into()));
    }
    // Configurations built in code get the checks a profile or meta.json gets.
    crate::checkpoint::check_model_config(cfg, run)?;
    std::fs::create_dir_all(run)
        .map_err(|e| ModelError::Checkpoint { path: run.to_path_buf(), reason: e.to_string() })?;
    let dev = crate::cpu_device().autodiff();
    let (rates, decay) = (rate_term(cfg), decay_term(cfg));
    match cfg.planner {
        PlannerKind::Raster => run_epochs(
            cfg,
            train_data,
            val_data,
            run,
            start,
            &dev,
            |m: &RasterCnn, b| loss_of_raster(m, b, rates, decay),
            |c, d| deterministic_ids(c.raster_cnn.init(d), c.seed),
            &mut on_epoch,
        ),
        PlannerKind::Plantf => run_epochs(
            cfg,
            train_data,
            val_data,
            run,
            start,
            &dev,
            |m: &PlanTf, b| loss_of_plantf(m, b, rates, decay),
            |c, d| deterministic_ids(c.plantf.init(d), c.seed),
            &mut on_epoch,
        ),
    }
}

/// Serialises seeding and weight initialisation (see `run_epochs`).
static INIT_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[allow(clippy::too_many_arguments)]
fn run_epochs<M: Module + Clone>(
    cfg: &TrainConfig,
    train_data: &LogData,
    val_data: &LogData,
    run: &Path,
    start_from: Option<&Path>,
    dev: &Device,
    loss_fn: impl Fn(&M, Batch) -> (Tensor<1>, Tensor<3>, Tensor<3>),
    init: impl Fn(&TrainConfig, &Device) -> M,
    on_epoch: &mut dyn FnMut(&EpochReport),
) -> Result<Vec<EpochReport>, ModelError> {
    let steps_per_epoch = train_data.len().div_ceil(cfg.batch_size.max(1));
    let total = steps_per_epoch * cfg.epochs.max(1);
    // Burn's CPU random source is one per process: seed it and draw the initial weights under
    // a lock, so that runs trained side by side each start from their own seed's weights.
    let init = |cfg: &TrainConfig, dev: &Device| {
        let _only_me = INIT_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        dev.seed(cfg.seed);
        init(cfg, dev)
    };
    let mut model = match start_from {
        Some(dir) => crate::checkpoint::load_module(|| init(cfg, dev), &dir.join("model.bpk"))?,
        None => init(cfg, dev),
    };
    let mut optim = optimizer(&model, &cfg.optim);
    let mut sched = scheduler(&cfg.optim, total).map_err(ModelError::Config)?;
    let mut start = 1;
    if let Some(last) = last_epoch(run) {
        let dir = epoch_dir(run, last);
        let meta = read_meta(&dir)?;
        if meta.config != *cfg {
            return Err(ModelError::Checkpoint {
                path: dir.join("meta.json"),
                reason: "the run folder holds a run with another configuration".into(),
            });
        }
        let ck =
            |e: burn::store::RecordError, f: &str| crate::checkpoint::record_error(&dir.join(f), e);
        model = crate::checkpoint::load_module(|| init(cfg, dev), &dir.join("model.bpk"))?;
        crate::checkpoint::check_burnpack(&dir.join("optim.bpk"))?;
        crate::checkpoint::check_burnpack(&dir.join("sched.bpk"))?;
        optim = optimizer(&model, &cfg.optim)
            .load(dir.join("optim.bpk"))
            .map_err(|e| ck(e, "optim.bpk"))?;
        let rec = LrSchedulerRecord::load(dir.join("sched.bpk")).map_err(|e| ck(e, "sched.bpk"))?;
        sched = scheduler(&cfg.optim, total).map_err(ModelError::Config)?.load_record(rec);
        start = last + 1;
    }
    let kind = cfg.feature_kind();
    let plain = crate::cpu_device();
    let mut reports = Vec::new();
    for epoch in start..=cfg.epochs {
        let t0 = Instant::now();
        let order = permutation(train_data.len(), cfg.seed, epoch);
        let mut sum = 0.0;
        for chunk in order.chunks(cfg.batch_size.max(1)) {
            let batch =
                make_batch(train_data, chunk, kind, &cfg.sample, cfg.seed, epoch, true, dev);
            let (loss, _, _) = loss_fn(&model, batch);
            let l = loss.clone().into_scalar::<f32>() as f64;
            if !l.is_finite() {
                return Err(ModelError::Diverged { epoch, loss: l });
            }
            sum += l * chunk.len() as f64;
            let mut grads = GradientsParams::from_grads(loss.backward(), &model);
            clip_global_norm(&mut grads, &model, cfg.optim.clip_norm);
            model = optim.step(sched.step(), model, grads);
        }
        let secs = t0.elapsed().as_secs_f64();
        let eval = model.valid();
        let (mut vl, mut ade, mut fde, mut n) = (0.0, 0.0, 0.0, 0usize);
        let (mut pf, mut ef) = (Vec::new(), Vec::new());
        let val_items: Vec<usize> = (0..val_data.len()).collect();
        for chunk in val_items.chunks(64) {
            let batch = make_batch(val_data, chunk, kind, &cfg.sample, cfg.seed, 0, false, &plain);
            let (loss, pred, target) = loss_fn(&eval, batch);
            let (a, f) = displacement(&pred, &target);
            let [b, st, c] = pred.dims();
            let as_vec = |t: Tensor<3>| t.into_data().try_into_vec::<f32>().unwrap_or_default();
            let (pv, tv) = (as_vec(pred), as_vec(target));
            if pv.len() == b * st * c && tv.len() == b * st * c {
                pf.extend(crate::openloop::frames(&pv, b, st, c));
                ef.extend(crate::openloop::frames(&tv, b, st, c));
            }
            let w = chunk.len() as f64;
            vl += loss.into_scalar::<f32>() as f64 * w;
            ade += a * w;
            fde += f * w;
            n += chunk.len();
        }
        let nn = n.max(1) as f64;
        let report = EpochReport {
            epoch,
            train_loss: sum / train_data.len() as f64,
            val_loss: vl / nn,
            val_ade: ade / nn,
            val_fde: fde / nn,
            val_ols: crate::openloop::open_loop(&pf, &ef).score,
            samples_per_s: train_data.len() as f64 / secs.max(1e-9),
            num_params: model.num_params(),
        };
        save_checkpoint(
            run,
            epoch,
            &model,
            &optim,
            &sched,
            &CheckpointMeta {
                format_version: crate::checkpoint::CHECKPOINT_FORMAT_VERSION,
                config: cfg.clone(),
                report: report.clone(),
            },
        )?;
        on_epoch(&report);
        reports.push(report);
    }
    Ok(reports)
}
