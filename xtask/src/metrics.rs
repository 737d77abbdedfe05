//! `cargo xtask metrics`: nuPlan scores of SimLogs, one CSV row per scenario, a per-type
//! summary on stdout.

use anyhow::{Context, Result, bail};
use clap::Args;
use soe_metrics::{ScenarioScore, ScoreRow, Summary, score_batch, summarize};
use soe_scenario::{MapIndex, Scenario, SimLog, io};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct MetricsArgs {
    /// Folder of `*.simlog.ron` files.
    #[arg(long)]
    pub simlogs: PathBuf,
    /// The scenarios they simulate (file or folder).
    #[arg(long)]
    pub scenarios: PathBuf,
    /// Output CSV.
    #[arg(long)]
    pub out: PathBuf,
}

/// Scores SimLogs against their scenarios (matched by id).
pub fn score_logs(logs: &[SimLog], scenarios: &[Scenario]) -> Result<Vec<ScenarioScore>> {
    let by_id: HashMap<&str, &Scenario> = scenarios.iter().map(|s| (s.id.as_str(), s)).collect();
    let maps: HashMap<&str, MapIndex> = {
        use rayon::prelude::*;
        scenarios.par_iter().map(|s| (s.id.as_str(), MapIndex::new(&s.map))).collect()
    };
    let mut items = Vec::with_capacity(logs.len());
    for l in logs {
        let (Some(s), Some(m)) =
            (by_id.get(l.scenario_id.as_str()), maps.get(l.scenario_id.as_str()))
        else {
            bail!("SimLog of scenario '{}' has no scenario among the given ones", l.scenario_id);
        };
        items.push((l, *s, m));
    }
    Ok(score_batch(&items, &soe_metrics::MetricConfig::nuplan()))
}

/// Writes the per-scenario CSV atomically.
pub fn write_scores_csv(scores: &[ScenarioScore], out: &Path) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for s in scores {
        w.serialize(ScoreRow::from(s))?;
    }
    let bytes = w.into_inner().context("csv buffer")?;
    io::write_atomic(out, &bytes).with_context(|| format!("{}: cannot write", out.display()))
}

/// The per-type table, scores x100 as papers print them.
pub fn print_summary(title: &str, summary: &Summary) {
    println!("{title}");
    println!(
        "  {:<56} {:>5} {:>6} {:>7}  {:>5} {:>5} {:>5} {:>5} {:>5} {:>5} {:>5} {:>5}",
        "type",
        "n",
        "failed",
        "CLS",
        "coll",
        "driv",
        "dir",
        "mprog",
        "prog",
        "ttc",
        "speed",
        "comf"
    );
    let row = |name: &str, g: &soe_metrics::GroupSummary| {
        let m = g.metrics;
        println!(
            "  {:<56} {:>5} {:>6} {:>7.2}  {:>5.2} {:>5.2} {:>5.2} {:>5.2} {:>5.2} {:>5.2} {:>5.2} {:>5.2}",
            name,
            g.count,
            g.sim_failed,
            100.0 * g.score,
            m[0],
            m[1],
            m[2],
            m[3],
            m[4],
            m[5],
            m[6],
            m[7]
        );
    };
    for (t, g) in &summary.per_type {
        row(t.name(), g);
    }
    row("all", &summary.overall);
}

pub fn run(a: &MetricsArgs) -> Result<()> {
    let scenarios = soe_eval::load_scenarios(&a.scenarios)?;
    let rd = std::fs::read_dir(&a.simlogs)
        .with_context(|| format!("{}: cannot read", a.simlogs.display()))?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".simlog.ron"))
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("{}: no *.simlog.ron files", a.simlogs.display());
    }
    let logs: Vec<SimLog> = files
        .iter()
        .map(|f| io::load_simlog(f).map_err(anyhow::Error::from))
        .collect::<Result<_>>()?;
    let scores = score_logs(&logs, &scenarios)?;
    write_scores_csv(&scores, &a.out)?;
    print_summary(
        &format!("{} SimLogs scored; rows in {}", scores.len(), a.out.display()),
        &summarize(&scores),
    );
    Ok(())
}
