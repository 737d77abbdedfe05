//! `cargo xtask pipeline`: gen, train (m seeds), select, compose, test, experiments, results.
//!
//! Every stage is a list of work items whose results live under `runs/P/` keyed by a hash
//! of their inputs (see [`cache`]); finished items are never redone, so an interrupted run
//! resumes, and `--shard i/N` computes every N-th item of the first unfinished stage so that
//! machines can share the work (`cargo xtask merge` joins their outputs).

pub mod cache;
pub mod config;
mod disk;
mod experiments;
pub mod results;

use crate::progress::Progress;
use crate::train::{Learned, run_dir, train_profile, world};
use anyhow::{Context, Result, bail};
use cache::{Checkpoint, Item, Policy, Record, Store};
use clap::Args;
use config::PipelineConfig;
use soe_compose::{EpochScore, Schedule, ScoreMatrix, best_epoch};
use soe_eval::ScenarioSet;
use soe_models::data::LogData;
use soe_scenario::AgentMode;
use soe_synth::Split;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct PipelineArgs {
    /// Profile: tiny, default or paper.
    #[arg(long, default_value = "default")]
    pub profile: String,
    /// Learned planners: raster, plantf or all.
    #[arg(long, default_value = "all")]
    pub planner: String,
    /// Replace the profile's pipeline settings with a RON file.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Replace the profile's training settings with a RON file (see data/train/default.ron).
    #[arg(long)]
    pub train_config: Option<PathBuf>,
    /// Switch on an experiment the profile leaves off (curves, triples, ablation, robustness,
    /// sweep-all-pairs); repeatable.
    #[arg(long = "with")]
    pub with: Vec<String>,
    /// Compute only every N-th work item, starting at i (`i/N`), of the first unfinished stage.
    #[arg(long)]
    pub shard: Option<String>,
    /// Evaluations run at once (default: the number of cores). Results do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output root (the run goes to OUT/PROFILE).
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
}

/// `i/N`.
#[derive(Debug, Clone, Copy)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub fn parse(s: &str) -> Result<Self> {
        let (i, n) = s.split_once('/').with_context(|| format!("--shard `{s}`: expected i/N"))?;
        let (index, count): (usize, usize) = (
            i.trim().parse().with_context(|| format!("--shard `{s}`: bad i"))?,
            n.trim().parse().with_context(|| format!("--shard `{s}`: bad N"))?,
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
pub struct Ctx {
    pub root: PathBuf,
    pub data: PathBuf,
    pub profile: String,
    pub cfg: PipelineConfig,
    /// Both planners' training settings.
    pub train: soe_models::TrainProfile,
    pub store: Store,
    pub shard: Option<Shard>,
    /// Evaluations run at once.
    pub jobs: usize,
    splits: BTreeMap<String, ScenarioSet>,
    /// Wall time of every stage so far, in order (timings.json `stages`, the final summary).
    pub times: StageTimes,
}

/// Wall seconds per stage, in the order the stages ran; a stage run twice adds up.
#[derive(Debug, Default, Clone)]
pub struct StageTimes(pub Vec<(String, f64)>);

impl StageTimes {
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

    /// The summary printed at the end of a run: every stage, its wall time and share.
    pub fn print(&self) {
        let total: f64 = self.0.iter().map(|(_, s)| s).sum();
        println!(
            "
Stage wall times ({} in all):",
            crate::progress::hms(secs(total))
        );
        for (n, s) in &self.0 {
            let share = if total > 0.0 { 100.0 * s / total } else { 0.0 };
            println!("  {n:<36} {:>9} {share:>5.1} %", crate::progress::hms(secs(*s)));
        }
    }
}

fn secs(s: f64) -> std::time::Duration {
    std::time::Duration::from_secs_f64(s.max(0.0))
}

/// A stage could not finish in this shard: other shards' items are missing.
#[derive(Debug)]
pub struct Incomplete(pub String);

impl std::fmt::Display for Incomplete {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "stage `{}` waits for other shards", self.0)
    }
}

impl std::error::Error for Incomplete {}

/// Fault injection for the crash-safety test: `SOE_CRASH_AT=<point>` aborts the process there
/// (no destructors, no flushes), as a power cut or the OOM killer would.
pub fn crash_point(point: &str) {
    if std::env::var("SOE_CRASH_AT").is_ok_and(|p| p == point) {
        eprintln!("SOE_CRASH_AT={point}: aborting");
        std::process::abort();
    }
}

pub fn mode_of(s: &str) -> AgentMode {
    if s == "r" { AgentMode::Reactive } else { AgentMode::NonReactive }
}

impl Ctx {
    fn split(&mut self, name: &str) -> Result<&ScenarioSet> {
        if !self.splits.contains_key(name) {
            let d = ScenarioSet::load_with(&self.data.join(name), cache::RESIDENT_SPLIT_BYTES)?;
            self.splits.insert(name.to_string(), d);
        }
        self.splits.get(name).context("split cache")
    }

    /// Records of every item, computing the missing ones (this shard's share).
    pub fn stage(&mut self, name: &str, items: &[Item]) -> Result<Vec<Record>> {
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
            let b = Progress::new(name, Some(todo.len() as u64), "evaluations");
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
            return Err(Incomplete(name.to_string()).into());
        }
        Ok(out.into_iter().flatten().collect())
    }
}

/// Runs `work(k)` for every `k` of `todo`, `jobs` at a time, and returns `(k, result)` in the
/// order of `todo`. Items must be independent (evaluations, training runs): each is
/// deterministic on its own, so the results do not depend on `jobs`.
fn in_parallel<T: Send>(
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
    let mut results = results.into_inner().map_err(|_| anyhow::anyhow!("a worker panicked"))?;
    results.sort_by_key(|(i, _)| *i);
    Ok(results.into_iter().map(|(i, r)| (todo[i], r)).collect())
}

/// One trained run's checkpoints and per-epoch reports.
pub struct TrainedRun {
    pub seed: u64,
    pub epochs: Vec<(Checkpoint, soe_models::EpochReport)>,
}

fn train_stage(ctx: &Ctx, planner: Learned) -> Result<Vec<TrainedRun>> {
    let kind = planner.kind();
    let train_dir = ctx.data.join(Split::Train.name());
    let val_dir = ctx.data.join(Split::TrainVal.name());
    let mut waiting = false;
    // (seed, config, folder) of every run, and those this shard still has to train.
    let mut plan = Vec::new();
    let mut todo = Vec::new();
    for seed in 0..ctx.cfg.seeds as u64 {
        let cfg = ctx.train.config(kind, seed);
        let run = run_dir(&ctx.root, &cfg)?;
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
        let b = Progress::new(&format!("train {}", kind.name()), Some(epochs as u64), "epochs");
        // Seeds train `jobs` at a time: one run keeps barely more than one core busy (small
        // tensor ops), and each run is bit-exact whatever else the pool is doing.
        let trained = in_parallel(ctx.jobs, &todo, |k| {
            let (seed, cfg, run) = &plan[k];
            let done = soe_models::train::last_epoch(run).unwrap_or(0);
            b.inc(done as u64);
            soe_models::train(cfg, &tr, &va, run, |r| {
                b.inc(1);
                b.suspend(|| {
                    println!(
                        "  {} seed {seed} epoch {:>2}: loss {:.3} val {:.3} ADE {:.2} m OLS {:.3} ({:.0} samples/s)",
                        kind.name(),
                        r.epoch,
                        r.train_loss,
                        r.val_loss,
                        r.val_ade,
                        r.val_ols,
                        r.samples_per_s
                    )
                });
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
        return Err(Incomplete(format!("train {}", kind.name())).into());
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
pub fn matrix_stage(
    ctx: &mut Ctx,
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
pub fn select_stage(
    ctx: &mut Ctx,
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

pub fn run(a: &PipelineArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let mut cfg = match &a.config {
        Some(p) => PipelineConfig::from_file(p)?,
        None => PipelineConfig::profile(&a.profile)?,
    };
    for w in &a.with {
        match w.as_str() {
            "triples" => cfg.triples = true,
            "ablation" => cfg.same_run_ablation = true,
            "robustness" => cfg.selection_robustness = true,
            "sweep-all-pairs" => cfg.n_sweep_all_pairs = true,
            "curves" => cfg.curve_seeds = cfg.curve_seeds.max(2),
            "val-curves" => cfg.val_curve_seeds = cfg.val_curve_seeds.max(2),
            other => bail!(
                "--with {other}: unknown experiment \
                 (curves, val-curves, triples, ablation, robustness, sweep-all-pairs)"
            ),
        }
    }
    cfg.validate()?;
    let planners: Vec<Learned> = match a.planner.as_str() {
        "raster" => vec![Learned::Raster],
        "plantf" => vec![Learned::Plantf],
        "all" => vec![Learned::Raster, Learned::Plantf],
        other => bail!("--planner {other}: expected raster, plantf or all"),
    };
    let shard = a.shard.as_deref().map(Shard::parse).transpose()?;
    let root = a.out.join(&a.profile);
    let train = train_profile(&a.profile, a.train_config.as_deref())?;
    disk::check(&a.profile, &cfg, &train, planners.len(), &root)?;
    let mut times = StageTimes::default();
    let gen_progress = Progress::new("world", None, "scenarios");
    let (data, manifest) = match &cfg.data {
        Some(d) => (d.clone(), folder_manifest(d)?),
        None => {
            let data = world(&a.profile, &root)?;
            let text =
                std::fs::read_to_string(data.join("manifest.json")).context("manifest.json")?;
            (data, serde_json::from_str(&text).context("manifest.json")?)
        }
    };
    times.add("world", gen_progress.finish().as_secs_f64());
    let world_hash =
        manifest.get("content_hash").and_then(|v| v.as_str()).unwrap_or("unknown").to_string();
    println!("pipeline {}: world {} in {}", a.profile, world_hash, data.display());
    let store = Store { dir: root.join("eval"), world_hash: world_hash.clone(), batch: cfg.batch };
    let mut ctx = Ctx {
        root: root.clone(),
        data,
        profile: a.profile.clone(),
        cfg,
        train,
        store,
        shard,
        jobs: a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        splits: BTreeMap::new(),
        times,
    };
    match run_stages(&mut ctx, &planners, &manifest) {
        Ok(()) => {
            ctx.times.print();
            println!(
                "pipeline {} finished in {:.1} min",
                a.profile,
                t0.elapsed().as_secs_f64() / 60.0
            );
            Ok(())
        }
        Err(e) if e.downcast_ref::<Incomplete>().is_some() => {
            println!(
                "shard {}: {e}; its share is done. Merge the shards' outputs \
                 (cargo xtask merge --into DIR SHARD_DIRS...) and run again.",
                a.shard.as_deref().unwrap_or("?")
            );
            Ok(())
        }
        Err(e) => Err(e),
    }
}

/// The manifest of scenario folders given by `data` in the config (imported logs): their own
/// `manifest.json` if there is one, else a content hash over every split's file names and sizes.
fn folder_manifest(data: &std::path::Path) -> Result<serde_json::Value> {
    if let Ok(text) = std::fs::read_to_string(data.join("manifest.json")) {
        return serde_json::from_str(&text).context("manifest.json");
    }
    let mut h = soe_synth::generate::Fnv::default();
    for split in ["train", "train-val", "val", "test"] {
        let dir = data.join(split);
        let Ok(entries) = std::fs::read_dir(&dir) else { continue }; // a split the run may not use
        let mut files: Vec<(String, u64)> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                Some((e.file_name().to_string_lossy().into_owned(), e.metadata().ok()?.len()))
            })
            .collect();
        files.sort();
        for (name, len) in files {
            h.write(format!("{split}/{name}:{len};").as_bytes());
        }
    }
    Ok(serde_json::json!({ "content_hash": h.hex(), "source": data.display().to_string() }))
}

fn run_stages(ctx: &mut Ctx, planners: &[Learned], manifest: &serde_json::Value) -> Result<()> {
    let mut out = results::Results::new(ctx, manifest);
    for &p in planners {
        let t0 = std::time::Instant::now();
        let runs = train_stage(ctx, p)?;
        ctx.times.add(&format!("train {}", p.kind().name()), t0.elapsed().as_secs_f64());
        let r = experiments::planner_results(ctx, p, &runs)?;
        out.planners.insert(p.kind().name().to_string(), r);
    }
    out.baselines = experiments::baselines(ctx)?;
    let progress = Progress::new("results", None, "files");
    results::write(ctx, &out)?;
    write_matrices(ctx, &out)?;
    ctx.times.add("results", progress.finish().as_secs_f64());
    results::print_tables(ctx, &out);
    // Twice: the report copies timings.json (every stage but its own), then the report's time.
    write_stage_times(ctx)?;
    let progress = Progress::new("report", None, "files");
    // write_report prints where the page is and what it holds.
    crate::report::write_report(&ctx.root)?;
    ctx.times.add("report", progress.finish().as_secs_f64());
    write_stage_times(ctx)
}

/// Adds `stages` (wall seconds per stage, numbered in run order) to `runs/P/timings.json`.
fn write_stage_times(ctx: &Ctx) -> Result<()> {
    let p = ctx.root.join("timings.json");
    let text = std::fs::read_to_string(&p).with_context(|| format!("{}", p.display()))?;
    let mut t: BTreeMap<String, BTreeMap<String, Option<f64>>> =
        serde_json::from_str(&text).with_context(|| format!("{}", p.display()))?;
    t.insert("stages".into(), ctx.times.numbered());
    soe_scenario::io::write_atomic(&p, serde_json::to_string_pretty(&t)?.as_bytes())
        .with_context(|| format!("{}", p.display()))
}

/// `runs/P/<planner>-matrix.csv`: the m x m matrix of means on the selection split, in the
/// layout `cargo xtask stats --matrix` reads.
fn write_matrices(ctx: &Ctx, out: &results::Results) -> Result<()> {
    for (name, p) in &out.planners {
        let csv = ScoreMatrix::from_means(p.models.clone(), p.matrix.clone())?.to_csv();
        let f = ctx.root.join(format!("{name}-matrix.csv"));
        soe_scenario::io::write_atomic(&f, csv.as_bytes())
            .with_context(|| format!("{}", f.display()))?;
    }
    Ok(())
}
