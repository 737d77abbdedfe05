//! The train-select-combine pipeline of soe as a library: generate (or read) the scenario
//! splits, train m seeds per learned planner, select each run's best epoch closed loop,
//! score every ordered pair as a Sequence of Experts, test the chosen pair, run the paper's
//! experiments, write `results.json` ([`soe_results::Results`]), `scores.csv`, `timings.json`
//! and the report. `cargo xtask pipeline` is this crate plus argument parsing and progress bars.
//!
//! Every stage is a list of work items (policy, split, mode) whose records live under
//! `OUT/PROFILE/eval/`, keyed by a hash of their inputs; finished items are never redone, so
//! an interrupted run resumes, and a [`Shard`] computes every N-th item of the first
//! unfinished stage so that machines can share the work (their folders merge by copying).
//!
//! ```no_run
//! use soe_pipeline::{Options, Outcome, Quiet, run};
//!
//! let opts = Options::profile("tiny", "runs".into())?;
//! if let Outcome::Finished(done) = run(&opts, &Quiet)? {
//!     let raster = &done.results.planners["raster"];
//!     println!("lambda {:+.3}, chosen {}", raster.stats.lambda, raster.chosen);
//! }
//! # Ok::<(), soe_pipeline::PipelineError>(())
//! ```
#![deny(missing_docs)]

mod cache;
mod dagger;
mod disk;
mod error;
mod experiments;
mod observe;
mod settings;
mod stages;
mod write;

pub use cache::{Checkpoint, EVAL_VERSION, Item, Policy, Record, Store, Timing, key_of};
pub use error::{PipelineError, Result};
pub use observe::{Observer, Quiet, StageProgress};
pub use settings::{config_from_file, run_dir, train_profile, validate, world};
pub use stages::{Shard, StageTimes};

use error::{Context, bail};
use soe_models::{PlannerKind, TrainProfile};
use soe_results::{PipelineConfig, Results};
use stages::Ctx;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// What to run.
#[derive(Debug, Clone)]
pub struct Options {
    /// Profile name: the world (unless `config.data` names scenario folders) and the output
    /// folder `out/profile`.
    pub profile: String,
    /// Learned planners, in run order.
    pub planners: Vec<PlannerKind>,
    /// The pipeline's settings.
    pub config: PipelineConfig,
    /// Both planners' training settings.
    pub train: TrainProfile,
    /// Compute only this shard's share of the first unfinished stage.
    pub shard: Option<Shard>,
    /// Evaluations (and training runs) at once. Results do not depend on it.
    pub jobs: usize,
    /// Output root.
    pub out: PathBuf,
}

impl Options {
    /// A built-in profile with both planners, as many jobs as cores, no shard.
    pub fn profile(name: &str, out: PathBuf) -> Result<Self> {
        Ok(Self {
            profile: name.to_string(),
            planners: vec![PlannerKind::Raster, PlannerKind::Plantf],
            config: PipelineConfig::profile(name)?,
            train: train_profile(name, None)?,
            shard: None,
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            out,
        })
    }

    /// Switches on an experiment the profile leaves off: `curves`, `val-curves`, `triples`,
    /// `ablation`, `robustness`, `sweep-all-pairs` or `dagger`.
    pub fn with_experiment(&mut self, name: &str) -> Result<()> {
        let c = &mut self.config;
        match name {
            "triples" => c.triples = true,
            "ablation" => c.same_run_ablation = true,
            "robustness" => c.selection_robustness = true,
            "sweep-all-pairs" => c.n_sweep_all_pairs = true,
            "curves" => c.curve_seeds = c.curve_seeds.max(2),
            "val-curves" => c.val_curve_seeds = c.val_curve_seeds.max(2),
            "dagger" => c.dagger = true,
            other => bail!(
                "--with {other}: unknown experiment \
                 (curves, val-curves, triples, ablation, robustness, sweep-all-pairs, dagger)"
            ),
        }
        Ok(())
    }

    /// `OUT/PROFILE`, where the run lives.
    pub fn root(&self) -> PathBuf {
        self.out.join(&self.profile)
    }
}

/// How a run ended.
#[derive(Debug)]
pub enum Outcome {
    /// Every stage is done; results.json, scores.csv, timings.json and the report are written.
    Finished(Box<Finished>),
    /// This shard's share of `stage` is done; the other shards' items are missing. Merge the
    /// shards' folders and run again.
    ShardDone {
        /// The stage that waits.
        stage: String,
    },
}

/// A finished run.
#[derive(Debug)]
pub struct Finished {
    /// `OUT/PROFILE`.
    pub root: PathBuf,
    /// What results.json holds.
    pub results: Results,
    /// Wall time per stage.
    pub times: StageTimes,
    /// The report.
    pub report: soe_report::ReportSummary,
}

/// Runs (or resumes) the pipeline.
pub fn run(opts: &Options, observer: &dyn Observer) -> Result<Outcome> {
    validate(&opts.config)?;
    if opts.config.dagger && opts.shard.is_some() {
        bail!("--with dagger does not split into shards: run it without --shard");
    }
    let root = opts.root();
    disk::check(&opts.profile, &opts.config, &opts.train, opts.planners.len(), &root)?;
    let mut times = StageTimes::default();
    let gen_progress = observer.stage("world", None, "scenarios");
    let (data, manifest) = match &opts.config.data {
        Some(d) => (d.clone(), settings::folder_manifest(d)?),
        None => {
            let data = world(&opts.profile, &root)?;
            let p = data.join("manifest.json");
            let text = std::fs::read_to_string(&p).with_context(|| format!("{}", p.display()))?;
            (data, serde_json::from_str(&text).with_context(|| format!("{}", p.display()))?)
        }
    };
    times.add("world", gen_progress.finish().as_secs_f64());
    let world_hash =
        manifest.get("content_hash").and_then(|v| v.as_str()).unwrap_or("unknown").to_string();
    observer.message(&format!(
        "pipeline {}: world {} in {}",
        opts.profile,
        world_hash,
        data.display()
    ));
    let store =
        Store { dir: root.join("eval"), world_hash: world_hash.clone(), batch: opts.config.batch };
    let mut ctx = Ctx {
        root: root.clone(),
        data,
        profile: opts.profile.clone(),
        cfg: opts.config.clone(),
        train: opts.train.clone(),
        store,
        shard: opts.shard,
        jobs: opts.jobs.max(1),
        splits: BTreeMap::new(),
        times,
        observer,
    };
    match run_stages(&mut ctx, &opts.planners, &manifest) {
        Ok((results, report)) => {
            Ok(Outcome::Finished(Box::new(Finished { root, results, times: ctx.times, report })))
        }
        Err(e) => match e.incomplete_stage() {
            Some(stage) => Ok(Outcome::ShardDone { stage: stage.to_string() }),
            None => Err(e),
        },
    }
}

fn run_stages(
    ctx: &mut Ctx<'_>,
    planners: &[PlannerKind],
    manifest: &serde_json::Value,
) -> Result<(Results, soe_report::ReportSummary)> {
    let s = |k: &str| manifest.get(k).and_then(|v| v.as_str()).unwrap_or("").to_string();
    let mut out =
        Results::new(&ctx.profile, &s("content_hash"), &s("generator_version"), ctx.cfg.clone());
    let mut records = BTreeMap::new();
    for &p in planners {
        let t0 = std::time::Instant::now();
        let runs = stages::train_stage(ctx, p)?;
        ctx.times.add(&format!("train {}", p.name()), t0.elapsed().as_secs_f64());
        let (r, recs) = experiments::planner_results(ctx, p.name(), &runs)?;
        if ctx.cfg.dagger {
            // Each run's selected checkpoint, by the name selection reported: DAgger starts there.
            let chosen: Vec<(u64, Checkpoint)> = runs
                .iter()
                .zip(&r.runs)
                .map(|(run, rr)| {
                    let ck = run.epochs.iter().find(|(c, _)| c.name == rr.best);
                    ck.map(|(c, _)| (run.seed, c.clone()))
                        .with_context(|| format!("{}: no checkpoint named {}", p.name(), rr.best))
                })
                .collect::<Result<_>>()?;
            let t0 = std::time::Instant::now();
            let aggregated = dagger::dagger_stage(ctx, p, &chosen)?;
            ctx.times.add(&format!("dagger {}", p.name()), t0.elapsed().as_secs_f64());
            let name = dagger::planner_name(p);
            let (r, recs) = experiments::planner_results(ctx, &name, &aggregated)?;
            out.planners.insert(name.clone(), r);
            records.insert(name, recs);
        }
        out.planners.insert(p.name().to_string(), r);
        records.insert(p.name().to_string(), recs);
    }
    out.baselines = experiments::baselines(ctx)?;
    let progress = ctx.observer.stage("results", None, "files");
    write::write(&ctx.root, &out, &records)?;
    write::write_matrices(&ctx.root, &out)?;
    ctx.times.add("results", progress.finish().as_secs_f64());
    // Twice: the report copies timings.json (every stage but its own), then the report's time.
    write::write_stage_times(&ctx.root, &ctx.times)?;
    let progress = ctx.observer.stage("report", None, "files");
    let report = soe_report::write_report(&ctx.root, &soe_report::AnimOptions::default())
        .with_context(|| format!("report of {}", ctx.root.display()))?;
    ctx.times.add("report", progress.finish().as_secs_f64());
    write::write_stage_times(&ctx.root, &ctx.times)?;
    Ok((out, report))
}
