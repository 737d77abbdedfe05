//! What the stages share ([`Ctx`]: the run's folders, settings, store and loaded splits), the
//! generic stage (a list of work items, the missing ones computed `jobs` at a time), and the
//! training, selection and matrix stages that every planner goes through.

use crate::cache::{Checkpoint, Item, Policy, Record, Store};
use crate::error::{Context, PipelineError, Result, bail};
use crate::observe::Observer;
use soe_compose::{EpochScore, Schedule, ScoreMatrix, best_epoch};
use soe_eval::ScenarioSet;
use soe_models::PlannerKind;
use soe_models::data::LogData;
use soe_results::PipelineConfig;
use soe_scenario::AgentMode;
use soe_synth::Split;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// `i/N`.
#[derive(Debug, Clone, Copy)]
pub struct Shard {
    /// This shard, from 0.
    pub index: usize,
    /// Shards in all.
    pub count: usize,
}

impl Shard {
    /// Parses `i/N`.
    pub fn parse(s: &str) -> Result<Self> {
        let (i, n) = s.split_once('/').with_context(|| format!("--shard `{s}`: expected i/N"))?;
        let (index, count): (usize, usize) = (
            i.trim().parse().ok().with_context(|| format!("--shard `{s}`: bad i"))?,
            n.trim().parse().ok().with_context(|| format!("--shard `{s}`: bad N"))?,
        );
        if count == 0 || index >= count {
            bail!("--shard `{s}`: need 0 <= i < N");
        }
        Ok(Self { index, count })
    }

    fn mine(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

/// Everything the stages share.
pub(crate) struct Ctx<'a> {
    /// `OUT/PROFILE`.
    pub root: PathBuf,
    /// The scenario folders (`DATA/<split>`).
    pub data: PathBuf,
    pub profile: String,
    pub cfg: PipelineConfig,
    /// Both planners' training settings.
    pub train: soe_models::TrainProfile,
    pub store: Store,
    pub shard: Option<Shard>,
    /// Evaluations run at once.
    pub jobs: usize,
    pub splits: BTreeMap<String, ScenarioSet>,
    /// Wall time of every stage so far, in order (timings.json `stages`, the final summary).
    pub times: StageTimes,
    pub observer: &'a dyn Observer,
}

/// Wall seconds per stage, in the order the stages ran; a stage run twice adds up.
#[derive(Debug, Default, Clone)]
pub struct StageTimes(pub Vec<(String, f64)>);

impl StageTimes {
    /// Adds `secs` to stage `name`.
    pub fn add(&mut self, name: &str, secs: f64) {
        match self.0.iter_mut().find(|(n, _)| n == name) {
            Some((_, s)) => *s += secs,
            None => self.0.push((name.to_string(), secs)),
        }
    }

    /// `{"01 world": 3.2, "02 train raster": 61.0, ...}`: numbered so that the order survives
    /// a sorted map.
    pub fn numbered(&self) -> BTreeMap<String, Option<f64>> {
        self.0
            .iter()
            .enumerate()
            .map(|(i, (n, s))| (format!("{:02} {n}", i + 1), Some((s * 10.0).round() / 10.0)))
            .collect()
    }
}

/// Fault injection for the crash-safety test: `SOE_CRASH_AT=<point>` aborts the process there
/// (no destructors, no flushes), as a power cut or the OOM killer would.
pub(crate) fn crash_point(point: &str) {
    if std::env::var("SOE_CRASH_AT").is_ok_and(|p| p == point) {
        eprintln!("SOE_CRASH_AT={point}: aborting");
        std::process::abort();
    }
}

impl Ctx<'_> {
    fn split(&mut self, name: &str) -> Result<&ScenarioSet> {
        if !self.splits.contains_key(name) {
            let d =
                ScenarioSet::load_with(&self.data.join(name), crate::cache::RESIDENT_SPLIT_BYTES)?;
            self.splits.insert(name.to_string(), d);
        }
        self.splits.get(name).context("split cache")
    }

    /// Records of every item, computing the missing ones (this shard's share).
    pub(crate) fn stage(&mut self, name: &str, items: &[Item]) -> Result<Vec<Record>> {
        let t0 = std::time::Instant::now();
        let out = self.stage_items(name, items);
        self.times.add(name, t0.elapsed().as_secs_f64());
        out
    }

    fn stage_items(&mut self, name: &str, items: &[Item]) -> Result<Vec<Record>> {
        let mut out: Vec<Option<Record>> = Vec::with_capacity(items.len());
        for it in items {
            out.push(self.store.get(it)?);
        }
        let todo: Vec<usize> = (0..items.len())
            .filter(|&k| out[k].is_none() && self.shard.is_none_or(|s| s.mine(k)))
            .collect();
        if !todo.is_empty() {
            for &k in &todo {
                self.split(&items[k].split)?;
            }
            let b = self.observer.stage(name, Some(todo.len() as u64), "evaluations");
            // Items are independent and each is deterministic on its own, so they run
            // `jobs` at a time: one evaluation alone leaves the cores half idle (small tensor
            // ops, per-step simulation), two keep them busy.
            let (store, splits) = (&self.store, &self.splits);
            let results = in_parallel(self.jobs, &todo, |k| {
                let item = &items[k];
                let rec = splits
                    .get(&item.split)
                    .context("split cache")
                    .and_then(|data| store.evaluate(item, data))
                    .with_context(|| {
                        format!("{name}: {} on {} ({})", item.policy.name(), item.split, item.mode)
                    });
                b.inc(1);
                rec
            })
            .with_context(|| format!("{name}: a worker panicked"))?;
            b.finish();
            for (k, rec) in results {
                out[k] = Some(rec?);
            }
        }
        if out.iter().any(Option::is_none) {
            return Err(PipelineError::Incomplete(name.to_string()));
        }
        Ok(out.into_iter().flatten().collect())
    }
}

/// Runs `work(k)` for every `k` of `todo`, `jobs` at a time, and returns `(k, result)` in the
/// order of `todo`. Items must be independent (evaluations, training runs): each is
/// deterministic on its own, so the results do not depend on `jobs`.
pub(crate) fn in_parallel<T: Send>(
    jobs: usize,
    todo: &[usize],
    work: impl Fn(usize) -> T + Sync,
) -> Result<Vec<(usize, T)>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<(usize, T)>> = Default::default();
    std::thread::scope(|sc| {
        for _ in 0..jobs.clamp(1, todo.len().max(1)) {
            sc.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(&k) = todo.get(i) else { break };
                    let r = work(k);
                    if let Ok(mut all) = results.lock() {
                        all.push((i, r));
                    }
                }
            });
        }
    });
    let mut results =
        results.into_inner().map_err(|_| PipelineError::Invalid("a worker panicked".into()))?;
    results.sort_by_key(|(i, _)| *i);
    Ok(results.into_iter().map(|(i, r)| (todo[i], r)).collect())
}

/// One trained run's checkpoints and per-epoch reports.
pub(crate) struct TrainedRun {
    pub seed: u64,
    pub epochs: Vec<(Checkpoint, soe_models::EpochReport)>,
}

pub(crate) fn train_stage(ctx: &Ctx<'_>, kind: PlannerKind) -> Result<Vec<TrainedRun>> {
    let train_dir = ctx.data.join(Split::Train.name());
    let val_dir = ctx.data.join(Split::TrainVal.name());
    let mut waiting = false;
    // (seed, config, folder) of every run, and those this shard still has to train.
    let mut plan = Vec::new();
    let mut todo = Vec::new();
    for seed in 0..ctx.cfg.seeds as u64 {
        let cfg = ctx.train.config(kind, seed);
        let run = crate::settings::run_dir(&ctx.root, &cfg)?;
        let done = soe_models::train::last_epoch(&run).unwrap_or(0);
        if done < cfg.epochs {
            if ctx.shard.is_some_and(|s| !s.mine(seed as usize)) {
                waiting = true;
            } else {
                todo.push(plan.len());
            }
        }
        plan.push((seed, cfg, run));
    }
    if !todo.is_empty() {
        let sample = &plan[todo[0]].1.sample;
        let tr = LogData::new(soe_eval::load_scenarios(&train_dir)?, sample);
        let va = LogData::new(soe_eval::load_scenarios(&val_dir)?, sample);
        let epochs: usize = todo.iter().map(|&k| plan[k].1.epochs).sum();
        let b =
            ctx.observer.stage(&format!("train {}", kind.name()), Some(epochs as u64), "epochs");
        // Seeds train `jobs` at a time: one run keeps barely more than one core busy (small
        // tensor ops), and each run is bit-exact whatever else the pool is doing.
        let trained = in_parallel(ctx.jobs, &todo, |k| {
            let (seed, cfg, run) = &plan[k];
            let done = soe_models::train::last_epoch(run).unwrap_or(0);
            b.inc(done as u64);
            soe_models::train(cfg, &tr, &va, run, |r| {
                b.inc(1);
                b.message(&format!(
                    "  {} seed {seed} epoch {:>2}: loss {:.3} val {:.3} ADE {:.2} m OLS {:.3} ({:.0} samples/s)",
                    kind.name(),
                    r.epoch,
                    r.train_loss,
                    r.val_loss,
                    r.val_ade,
                    r.val_ols,
                    r.samples_per_s
                ));
            })
            .with_context(|| format!("training {} seed {seed} in {}", kind.name(), run.display()))
        })
        .context("training: a worker panicked")?;
        b.finish();
        for (_, r) in trained {
            r?;
        }
    }
    if waiting {
        return Err(PipelineError::Incomplete(format!("train {}", kind.name())));
    }
    let mut runs = Vec::new();
    for (seed, cfg, run) in &plan {
        let mut epochs = Vec::new();
        for e in 1..=cfg.epochs {
            let dir = soe_models::train::epoch_dir(run, e);
            let meta = soe_models::train::read_meta(&dir)?;
            epochs.push((
                Checkpoint::open(&dir, format!("{}-s{seed}e{e}", kind.name()))?,
                meta.report,
            ));
        }
        runs.push(TrainedRun { seed: *seed, epochs });
    }
    Ok(runs)
}

/// The matrix of `models` on (split, mode): every ordered pair under Period(n) and the diagonal.
pub(crate) fn matrix_stage(
    ctx: &mut Ctx<'_>,
    name: &str,
    models: &[Checkpoint],
    split: &str,
    mode: AgentMode,
    n: usize,
) -> Result<(ScoreMatrix, Vec<Vec<Record>>)> {
    let m = models.len();
    let mut items = Vec::new();
    for a in 0..m {
        for b in 0..m {
            let policy = if a == b {
                Policy::Single(models[a].clone())
            } else {
                Policy::Soe {
                    experts: vec![models[a].clone(), models[b].clone()],
                    schedule: Schedule::period(n),
                }
            };
            items.push(Item::new(policy, split, mode));
        }
    }
    let recs = ctx.stage(name, &items)?;
    let grid: Vec<Vec<Record>> = recs.chunks(m).map(|r| r.to_vec()).collect();
    let scenarios: Vec<String> = grid[0][0].rows.iter().map(|r| r.scenario_id.clone()).collect();
    let cells = grid
        .iter()
        .map(|row| row.iter().map(|r| r.rows.iter().map(|x| x.score).collect()).collect())
        .collect();
    let names = models.iter().map(|c| c.name.clone()).collect();
    Ok((ScoreMatrix::from_per_scenario(names, scenarios, cells)?, grid))
}

/// Per-run selection on (split, mode): every epoch scored, the best kept.
pub(crate) fn select_stage(
    ctx: &mut Ctx<'_>,
    name: &str,
    runs: &[TrainedRun],
    split: &str,
    mode: AgentMode,
) -> Result<Vec<(Vec<EpochScore>, Checkpoint)>> {
    let items: Vec<Item> = runs
        .iter()
        .flat_map(|r| {
            r.epochs.iter().map(|(c, _)| Item::new(Policy::Single(c.clone()), split, mode))
        })
        .collect();
    let recs = ctx.stage(name, &items)?;
    let mut out = Vec::new();
    let mut k = 0;
    for r in runs {
        let scores: Vec<EpochScore> = r
            .epochs
            .iter()
            .enumerate()
            .map(|(i, _)| EpochScore { epoch: i + 1, score: recs[k + i].mean() })
            .collect();
        k += r.epochs.len();
        let best =
            best_epoch(&scores).with_context(|| format!("seed {}: no finite score", r.seed))?;
        out.push((scores, r.epochs[best.epoch - 1].0.clone()));
    }
    Ok(out)
}
