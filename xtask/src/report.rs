//! `cargo xtask report --run runs/P`: the static HTML report of a pipeline run (also the
//! pipeline's last stage). The page and its figures come from `soe-report`; this file only
//! wires the command line and the timing.

use anyhow::{Context, Result};
use clap::Args;
use soe_report::{AnimOptions, ReportSummary};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// The pipeline run folder (holds results.json).
    #[arg(long)]
    pub run: PathBuf,
}

/// Writes `run_dir/report/index.html` with its figures, animations and downloads; returns the
/// page's path.
pub fn write_report(run_dir: &Path) -> Result<PathBuf> {
    let t0 = Instant::now();
    let s = soe_report::write_report(run_dir, &AnimOptions::default())
        .with_context(|| format!("report of {}", run_dir.display()))?;
    print_summary(&s, t0.elapsed().as_secs_f64());
    Ok(s.index)
}

/// Where the page is, what it holds and how long it took (also the pipeline's last stage).
pub fn print_summary(s: &ReportSummary, seconds: f64) {
    eprintln!(
        "report: {} ({} figures, {} animations) in {seconds:.1} s",
        s.index.display(),
        s.figures,
        s.animations,
    );
    for n in &s.notes {
        eprintln!("report: note: {n}");
    }
}

pub fn run(a: &ReportArgs) -> Result<()> {
    let index = write_report(&a.run)?;
    println!("{}", index.display());
    Ok(())
}
