//! `cargo xtask sim`: closed-loop simulation of scenario files with a rule-based planner.

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use soe_scenario::{AgentMode, MapIndex, Scenario, SimLog, io};
use soe_sim::{Episode, SimConfig, simulate_batch};
use std::path::{Path, PathBuf};

#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum Mode {
    /// Non-reactive: log replay of all agents (CLS-NR).
    Nr,
    /// Reactive: IDM agents (CLS-R).
    R,
}

impl Mode {
    pub fn agent_mode(self) -> AgentMode {
        match self {
            Mode::Nr => AgentMode::NonReactive,
            Mode::R => AgentMode::Reactive,
        }
    }
}

#[derive(Args, Debug)]
pub struct SimArgs {
    /// A scenario .ron file or a folder of them.
    #[arg(long)]
    pub scenarios: PathBuf,
    /// Planner: log, idm or pdm.
    #[arg(long, default_value = "idm")]
    pub planner: String,
    /// Agent mode.
    #[arg(long, value_enum, default_value = "nr")]
    pub mode: Mode,
    /// Output folder for SimLogs and summary.csv.
    #[arg(long)]
    pub out: PathBuf,
    /// Scenarios simulated together in lockstep.
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
}

/// Loads every scenario of a file or folder; the first bad file stops with its error.
pub fn load_scenarios(path: &Path) -> Result<Vec<Scenario>> {
    load_files(&scenario_files(path)?)
}

/// The scenario files of a file or folder; none is an error naming the path.
pub fn scenario_files(path: &Path) -> Result<Vec<PathBuf>> {
    let files = io::scenario_files(path)?;
    if files.is_empty() {
        bail!("{}: no .ron scenario files", path.display());
    }
    Ok(files)
}

/// Loads scenario files in parallel; on failure, the error of the first bad file in order.
pub fn load_files(files: &[PathBuf]) -> Result<Vec<Scenario>> {
    use rayon::prelude::*;
    let loaded: Vec<_> = files.par_iter().map(|f| io::load_scenario(f)).collect();
    loaded.into_iter().map(|r| r.map_err(anyhow::Error::from)).collect()
}

/// One summary row per simulated scenario.
#[derive(Debug, serde::Serialize)]
pub struct SummaryRow {
    pub scenario: String,
    pub scenario_type: String,
    pub planner: String,
    pub mode: String,
    pub steps: usize,
    pub failed: bool,
    pub failure: String,
    pub ego_distance_m: f64,
    pub expert_distance_m: f64,
    pub final_displacement_m: f64,
    pub mean_speed_mps: f64,
}

fn summarize(s: &Scenario, log: &SimLog) -> SummaryRow {
    let dist = |pts: &mut dyn Iterator<Item = soe_scenario::Point>| {
        let mut total = 0.0;
        let mut prev: Option<soe_scenario::Point> = None;
        for p in pts {
            if let Some(q) = prev {
                total += p.distance(q);
            }
            prev = Some(p);
        }
        total
    };
    let n = log.steps.len();
    let expert: Vec<_> =
        (0..n).filter_map(|i| s.ego.get(s.log_index(i))).map(|e| e.pose.point()).collect();
    let final_disp = match (log.steps.last(), expert.last()) {
        (Some(a), Some(b)) => a.ego.pose.point().distance(*b),
        _ => f64::NAN,
    };
    SummaryRow {
        scenario: log.scenario_id.clone(),
        scenario_type: log.scenario_type.name().to_string(),
        planner: log.planner.clone(),
        mode: log.mode.short().to_string(),
        steps: n,
        failed: log.failure.is_some(),
        failure: log
            .failure
            .as_ref()
            .map(|f| format!("iteration {}: {}", f.iteration, f.reason))
            .unwrap_or_default(),
        ego_distance_m: dist(&mut log.steps.iter().map(|st| st.ego.pose.point())),
        expert_distance_m: dist(&mut expert.iter().copied()),
        final_displacement_m: final_disp,
        mean_speed_mps: if n > 0 {
            log.steps.iter().map(|st| st.ego.vx).sum::<f64>() / n as f64
        } else {
            0.0
        },
    }
}

/// Where the scenarios of a simulation come from: already in memory, or files read one
/// lockstep batch at a time (so that a run of thousands holds one batch).
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// Loaded scenarios.
    Loaded(&'a [Scenario]),
    /// Scenario files, loaded per batch.
    Files(&'a [std::path::PathBuf]),
}

impl Source<'_> {
    fn len(&self) -> usize {
        match self {
            Source::Loaded(s) => s.len(),
            Source::Files(f) => f.len(),
        }
    }
}

/// Simulates `scenarios` with `planner` and writes SimLogs plus `summary.csv` under `out`.
pub fn simulate_to(
    scenarios: Source<'_>,
    planner_name: &str,
    mode: Mode,
    out: &Path,
    batch: usize,
) -> Result<(Vec<SummaryRow>, Vec<soe_metrics::ScenarioScore>)> {
    let mut planner = soe_planners::by_name(planner_name)
        .with_context(|| format!("unknown planner '{planner_name}' (log, idm, pdm)"))?;
    simulate_with(scenarios, planner.as_mut(), mode, out, batch)
}

/// Simulates `scenarios` with any planner and writes SimLogs, `summary.csv` and `scores.csv`.
/// Each lockstep batch is simulated, written, scored and dropped before the next.
pub fn simulate_with(
    scenarios: Source<'_>,
    planner: &mut dyn soe_sim::Planner,
    mode: Mode,
    out: &Path,
    batch: usize,
) -> Result<(Vec<SummaryRow>, Vec<soe_metrics::ScenarioScore>)> {
    let planner_name = planner.name();
    let planner_name = planner_name.as_str();
    let cfg = SimConfig::nuplan(mode.agent_mode());
    let bar = ProgressBar::new(scenarios.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(format!("sim {planner_name}/{}", mode.agent_mode().short()));
    let mut rows = Vec::new();
    let mut scores = Vec::with_capacity(scenarios.len());
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let batch = batch.max(1);
    let mut run_chunk = |chunk: &[Scenario]| -> Result<()> {
        let maps: Vec<MapIndex> = {
            use rayon::prelude::*;
            chunk.par_iter().map(|s| MapIndex::new(&s.map)).collect()
        };
        let eps: Vec<Episode<'_>> =
            chunk.iter().zip(&maps).map(|(scenario, map)| Episode { scenario, map }).collect();
        let logs = simulate_batch(&eps, planner, &cfg);
        for (s, log) in chunk.iter().zip(&logs) {
            let file = out.join(format!(
                "{}.{}.{}.simlog.ron",
                s.id,
                planner_name,
                mode.agent_mode().short()
            ));
            io::save_simlog(log, &file)?;
            rows.push(summarize(s, log));
        }
        scores.extend(crate::metrics::score_logs(&logs, chunk)?);
        bar.inc(chunk.len() as u64);
        Ok(())
    };
    match scenarios {
        Source::Loaded(all) => {
            for chunk in all.chunks(batch) {
                run_chunk(chunk)?;
            }
        }
        Source::Files(files) => {
            for chunk in files.chunks(batch) {
                run_chunk(&load_files(chunk)?)?;
            }
        }
    }
    bar.finish_and_clear();
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in &rows {
        w.serialize(r)?;
    }
    let bytes = w.into_inner().context("csv buffer")?;
    io::write_atomic(&out.join("summary.csv"), &bytes)
        .with_context(|| format!("{}: cannot write summary.csv", out.display()))?;
    crate::metrics::write_scores_csv(&scores, &out.join("scores.csv"))?;
    Ok((rows, scores))
}

pub fn run(a: &SimArgs) -> Result<()> {
    let files = scenario_files(&a.scenarios)?;
    let (rows, scores) = simulate_to(Source::Files(&files), &a.planner, a.mode, &a.out, a.batch)?;
    let failed = rows.iter().filter(|r| r.failed).count();
    println!(
        "{} scenarios simulated with {} ({:?}); {} failed; SimLogs and summary.csv in {}",
        rows.len(),
        a.planner,
        a.mode,
        failed,
        a.out.display()
    );
    for r in rows.iter().filter(|r| r.failed) {
        println!("  FAILED {}: {}", r.scenario, r.failure);
    }
    crate::metrics::print_summary(
        &format!("CLS-{} of {}", a.mode.agent_mode().short().to_uppercase(), a.planner),
        &soe_metrics::summarize(&scores),
    );
    Ok(())
}
