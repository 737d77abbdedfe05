//! `cargo xtask stats --matrix FILE.csv`: lambda, theta for every ordered pair and the best
//! pair of any square score matrix (model names in the first row and column, diagonal =
//! single experts), so results from elsewhere are analysed with the same code.
//! `cargo xtask merge`: joins the outputs of `pipeline --shard i/N` runs.

use anyhow::{Context, Result, bail};
use clap::Args;
use soe_compose::{ScoreMatrix, StatsConfig};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct StatsArgs {
    /// A square CSV score matrix.
    #[arg(long)]
    pub matrix: PathBuf,
}

pub fn run_stats(a: &StatsArgs) -> Result<()> {
    let m = ScoreMatrix::from_csv_file(&a.matrix)?;
    let s = m.stats(&StatsConfig::default())?;
    println!("{} models: {}", m.len(), m.names.join(", "));
    println!("lambda = {:+.4} (mean of the SoE policies minus mean of the experts)", s.lambda);
    println!("{:<16} {:<16} {:>10} {:>10}", "a", "b", "score", "theta");
    for p in &s.pairs {
        println!("{:<16} {:<16} {:>10.4} {:>+10.4}", m.names[p.a], m.names[p.b], p.score, p.theta);
    }
    let b = &s.pairs[s.best];
    println!(
        "best pair: ({}, {}) = {:.4}, theta = {:+.4} over its better expert {}",
        m.names[b.a], m.names[b.b], b.score, b.theta, m.names[s.better_expert]
    );
    println!("(a matrix of means has no per-scenario scores: no intervals or tests)");
    Ok(())
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The run folder to merge into (e.g. runs/default).
    #[arg(long)]
    pub into: PathBuf,
    /// Shard run folders (each a runs/P of one shard).
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
}

/// Copies every file of `src` missing in `dst`; a file present in both must be identical
/// (records are keyed by content, so a difference is a bug or a mixed-up folder). Temp files
/// of interrupted writes are skipped.
fn merge_tree(src: &Path, dst: &Path, copied: &mut usize) -> Result<()> {
    for e in std::fs::read_dir(src).with_context(|| format!("{}: cannot read", src.display()))? {
        let e = e?;
        let name = e.file_name();
        let n = name.to_string_lossy();
        if n.starts_with('.') && n.contains(".tmp") {
            continue;
        }
        let (s, d) = (e.path(), dst.join(&name));
        if e.file_type()?.is_dir() {
            merge_tree(&s, &d, copied)?;
        } else if d.exists() {
            // Timings and per-epoch meta (wall-clock samples/s) legitimately differ.
            let volatile = s.components().any(|c| c.as_os_str() == "timings")
                || n == "meta.json"
                || n == "optim.bpk"
                || n == "results.json"
                || n == "timings.json"
                || n == "scores.csv";
            if !volatile && std::fs::read(&s)? != std::fs::read(&d)? {
                bail!("{} and {} differ", s.display(), d.display());
            }
        } else {
            let bytes = std::fs::read(&s).with_context(|| format!("{}", s.display()))?;
            soe_scenario::io::write_atomic(&d, &bytes)
                .with_context(|| format!("{}: cannot write", d.display()))?;
            *copied += 1;
        }
    }
    Ok(())
}

pub fn run_merge(a: &MergeArgs) -> Result<()> {
    let mut copied = 0;
    for s in &a.shards {
        for sub in ["eval", "train", "data"] {
            let src = s.join(sub);
            if src.is_dir() {
                merge_tree(&src, &a.into.join(sub), &mut copied)?;
            }
        }
    }
    println!(
        "merged {} shard folders into {}: {copied} files copied",
        a.shards.len(),
        a.into.display()
    );
    Ok(())
}
