//! `runs/P/results.json` (schema: soe-results, docs/results.md), `runs/P/scores.csv`,
//! `runs/P/timings.json` and the matrices as CSV. results.json holds only what the run
//! computed deterministically; wall-clock timings go to timings.json.

use crate::cache::Record;
use crate::error::{Context, Result};
use crate::stages::StageTimes;
use soe_compose::ScoreMatrix;
use soe_results::{Results, ScoreCsvRow, Timings};
use soe_scenario::io;
use std::collections::BTreeMap;
use std::path::Path;

/// Writes results.json, then scores.csv (every record's rows) and timings.json, each atomically.
pub(crate) fn write(
    root: &Path,
    r: &Results,
    records: &BTreeMap<String, Vec<Record>>,
) -> Result<()> {
    let json = serde_json::to_string_pretty(r)?;
    let p = root.join("results.json");
    io::write_atomic(&p, json.as_bytes()).with_context(|| format!("{}", p.display()))?;
    crate::stages::crash_point("results");
    let mut w = csv::Writer::from_writer(Vec::new());
    for (name, recs) in records {
        for rec in recs {
            for row in &rec.rows {
                w.serialize(ScoreCsvRow::of(name, &rec.policy, &rec.split, &rec.mode, row))?;
            }
        }
    }
    let p = root.join("scores.csv");
    io::write_atomic(&p, &w.into_inner().map_err(|e| e.into_error())?)
        .with_context(|| format!("{}", p.display()))?;
    let mut timings = Timings::new();
    for (name, pr) in &r.planners {
        let t = timings.entry(name.clone()).or_default();
        for row in &pr.table {
            t.insert(row.planner.clone(), row.ms_per_step);
        }
    }
    let t = timings.entry("baselines".into()).or_default();
    for row in &r.baselines {
        t.insert(row.planner.clone(), row.ms_per_step);
    }
    let p = root.join("timings.json");
    io::write_atomic(&p, serde_json::to_string_pretty(&timings)?.as_bytes())
        .with_context(|| format!("{}", p.display()))?;
    Ok(())
}

/// Adds `stages` (wall seconds per stage, numbered in run order) to `runs/P/timings.json`.
pub(crate) fn write_stage_times(root: &Path, times: &StageTimes) -> Result<()> {
    let p = root.join("timings.json");
    let mut t = soe_results::read_timings(&p)?;
    t.insert("stages".into(), times.numbered());
    io::write_atomic(&p, serde_json::to_string_pretty(&t)?.as_bytes())
        .with_context(|| format!("{}", p.display()))
}

/// `runs/P/<planner>-matrix.csv`: the m x m matrix of means on the selection split, in the
/// layout `cargo xtask stats --matrix` reads.
pub(crate) fn write_matrices(root: &Path, out: &Results) -> Result<()> {
    for (name, p) in &out.planners {
        let csv = ScoreMatrix::from_means(p.models.clone(), p.matrix.clone())?.to_csv();
        let f = root.join(format!("{name}-matrix.csv"));
        io::write_atomic(&f, csv.as_bytes()).with_context(|| format!("{}", f.display()))?;
    }
    Ok(())
}
