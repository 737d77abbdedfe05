//! `cargo xtask sim`: closed-loop simulation of scenario files with a rule-based planner.

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use soe_eval::{EvalConfig, ScenarioSet, evaluate_batches};
use soe_scenario::{AgentMode, Scenario, SimLog, io};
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

/// Simulates `set` with `planner` and writes SimLogs plus `summary.csv` under `out`.
pub fn simulate_to(
    set: &ScenarioSet,
    planner_name: &str,
    mode: Mode,
    out: &Path,
    batch: usize,
) -> Result<(Vec<SummaryRow>, Vec<soe_metrics::ScenarioScore>)> {
    let mut planner = soe_planners::by_name(planner_name)
        .with_context(|| format!("unknown planner '{planner_name}' (log, idm, pdm)"))?;
    simulate_with(set, planner.as_mut(), mode, out, batch)
}

/// Simulates `set` with any planner and writes SimLogs, `summary.csv` and `scores.csv`.
/// Each lockstep batch is simulated, written, scored and dropped before the next.
pub fn simulate_with(
    set: &ScenarioSet,
    planner: &mut dyn soe_sim::Planner,
    mode: Mode,
    out: &Path,
    batch: usize,
) -> Result<(Vec<SummaryRow>, Vec<soe_metrics::ScenarioScore>)> {
    let planner_name = planner.name();
    let planner_name = planner_name.as_str();
    let cfg = EvalConfig { batch: batch.max(1), ..EvalConfig::nuplan(mode.agent_mode()) };
    let bar = ProgressBar::new(set.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(format!("sim {planner_name}/{}", mode.agent_mode().short()));
    let mut rows = Vec::new();
    let mut scores = Vec::with_capacity(set.len());
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    evaluate_batches(planner, set, &cfg, |b| -> Result<()> {
        for (s, log) in b.scenarios.iter().zip(b.logs) {
            let file = out.join(format!(
                "{}.{}.{}.simlog.ron",
                s.id,
                planner_name,
                mode.agent_mode().short()
            ));
            io::save_simlog(log, &file)?;
            rows.push(summarize(s, log));
        }
        scores.extend_from_slice(b.scores);
        bar.inc(b.scenarios.len() as u64);
        Ok(())
    })?;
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
    // Streamed a batch at a time: a folder of thousands holds one batch.
    let set = ScenarioSet::load_with(&a.scenarios, 0)?;
    let (rows, scores) = simulate_to(&set, &a.planner, a.mode, &a.out, a.batch)?;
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
