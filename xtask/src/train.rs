//! `cargo xtask train` and `cargo xtask eval`: learned planners on the synthetic world.

use crate::sim::{Mode, simulate_to};
use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use soe_eval::load_scenarios;
use soe_models::data::LogData;
use soe_models::planner::LearnedPlanner;
use soe_models::{PlannerKind, train};
use soe_pipeline::{run_dir, train_profile, world};
use soe_synth::Split;
use std::path::{Path, PathBuf};

#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum Learned {
    /// RasterCnn.
    Raster,
    /// PlanTf.
    Plantf,
}

impl Learned {
    pub fn kind(self) -> PlannerKind {
        match self {
            Learned::Raster => PlannerKind::Raster,
            Learned::Plantf => PlannerKind::Plantf,
        }
    }
}

#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Planner.
    #[arg(long, value_enum)]
    pub planner: Learned,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Profile.
    #[arg(long, default_value = "default")]
    pub profile: String,
    /// Replace the profile's training settings with a RON file (see data/train/default.ron).
    #[arg(long)]
    pub train_config: Option<PathBuf>,
    /// Output root (the run goes to OUT/PROFILE/train/PLANNER/seed-K, or with --train-config
    /// to OUT/PROFILE/train/PLANNER-KEY/seed-K, KEY a hash of the settings).
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
}

pub fn run_train(a: &TrainArgs) -> Result<()> {
    let root = a.out.join(&a.profile);
    // The settings first: a malformed --train-config is refused before the world is generated.
    let cfg =
        train_profile(&a.profile, a.train_config.as_deref())?.config(a.planner.kind(), a.seed);
    let data = world(&a.profile, &root)?;
    let tr = LogData::new(load_scenarios(&data.join(Split::Train.name()))?, &cfg.sample);
    let va = LogData::new(load_scenarios(&data.join(Split::TrainVal.name()))?, &cfg.sample);
    // The embedded profile trains into PLANNER/seed-K (a changed profile is refused there with
    // a clear error); a --train-config file into a folder keyed by its settings.
    let run = match &a.train_config {
        Some(_) => run_dir(&root, &cfg)?,
        None => root.join("train").join(a.planner.kind().name()).join(format!("seed-{}", a.seed)),
    };
    println!(
        "train {} seed {}: {} samples ({} held out), {} epochs -> {}",
        a.planner.kind().name(),
        a.seed,
        tr.len(),
        va.len(),
        cfg.epochs,
        run.display()
    );
    let bar = ProgressBar::new(cfg.epochs as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] epoch {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(format!("train {}", a.planner.kind().name()));
    if let Some(done) = soe_models::train::last_epoch(&run) {
        bar.set_position(done as u64);
    }
    let reports = train(&cfg, &tr, &va, &run, |r| {
        bar.inc(1);
        bar.suspend(|| println!(
            "  epoch {:>2}: train loss {:.4}  val loss {:.4}  val ADE {:.2} m  FDE {:.2} m  OLS {:.3}  {:.0} samples/s  {} params",
            r.epoch, r.train_loss, r.val_loss, r.val_ade, r.val_fde, r.val_ols, r.samples_per_s, r.num_params
        ));
    })?;
    bar.finish_and_clear();
    let resumed = cfg.epochs - reports.len();
    if resumed > 0 {
        println!("trained {} epochs; {resumed} were already there (resumed)", reports.len());
    } else {
        println!("trained {} epochs", reports.len());
    }
    Ok(())
}

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// `ckpt:PATH` (an epoch folder), or log, idm, pdm.
    #[arg(long)]
    pub planner: String,
    /// Split: train, train-val, val, test.
    #[arg(long, default_value = "val")]
    pub split: String,
    /// Agent mode.
    #[arg(long, value_enum, default_value = "nr")]
    pub mode: Mode,
    /// Profile.
    #[arg(long, default_value = "default")]
    pub profile: String,
    /// Output root.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
}

pub fn run_eval(a: &EvalArgs) -> Result<()> {
    let root = a.out.join(&a.profile);
    let data = world(&a.profile, &root)?;
    let split = Split::from_name(&a.split)
        .with_context(|| format!("unknown split '{}' (train, train-val, val, test)", a.split))?;
    let set = soe_eval::ScenarioSet::load(&data.join(split.name()))?;
    let (name, out) = match a.planner.strip_prefix("ckpt:") {
        Some(p) => {
            let tag = Path::new(p)
                .components()
                .rev()
                .take(3)
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .into_iter()
                .rev()
                .collect::<Vec<_>>()
                .join("_");
            (
                tag.clone(),
                root.join("eval").join(format!(
                    "{tag}_{}_{}",
                    split.name(),
                    a.mode.agent_mode().short()
                )),
            )
        }
        None => (
            a.planner.clone(),
            root.join("eval").join(format!(
                "{}_{}_{}",
                a.planner,
                split.name(),
                a.mode.agent_mode().short()
            )),
        ),
    };
    let scores = match a.planner.strip_prefix("ckpt:") {
        Some(p) => {
            let mut planner = LearnedPlanner::load(Path::new(p), name.clone())?;
            crate::sim::simulate_with(&set, &mut planner, a.mode, &out, 64)?.1
        }
        None => simulate_to(&set, &a.planner, a.mode, &out, 64)?.1,
    };
    crate::metrics::print_summary(
        &format!(
            "CLS-{} of {name} on {} ({} scenarios); per-scenario scores in {}",
            a.mode.agent_mode().short().to_uppercase(),
            split.name(),
            scores.len(),
            out.join("scores.csv").display()
        ),
        &soe_metrics::summarize(&scores),
    );
    Ok(())
}
