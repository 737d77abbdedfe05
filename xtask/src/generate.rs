//! `cargo xtask gen`: the synthetic world's splits and manifest; with `--report`, the
//! difficulty table (CLS-NR and CLS-R of log replay, IDM and PDM-Closed-like per family on
//! `val`), printed and written to `OUT/difficulty.md`.

use crate::sim::{Mode, simulate_to};
use anyhow::{Context, Result};
use clap::Args;
use soe_scenario::{ScenarioType, io};
use soe_synth::{Split, SynthConfig, generate, generate_split};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct GenArgs {
    /// Profile: tiny, default, research or paper.
    #[arg(long, default_value = "default")]
    pub profile: String,
    /// A world config in RON (a `SynthConfig`: seed, per-split and per-family counts, test
    /// shift) used instead of `--profile`, e.g. to generate a few families only.
    #[arg(long, conflicts_with = "profile")]
    pub config: Option<PathBuf>,
    /// Output folder (splits, manifest.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Also simulate the rule-based planners on `val` and print the difficulty table.
    #[arg(long)]
    pub report: bool,
}

pub fn run(a: &GenArgs) -> Result<()> {
    let cfg = match &a.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading world config {}", path.display()))?;
            SynthConfig::from_ron(&text)
                .with_context(|| format!("world config {}", path.display()))?
        }
        None => SynthConfig::profile(&a.profile)?,
    };
    let t0 = std::time::Instant::now();
    let manifest = generate(&cfg, &a.out)?;
    println!(
        "gen: profile {} seed {}: {} scenarios ({:.1} MB) in {} in {:.1} s; content hash {}",
        manifest.profile,
        manifest.seed,
        manifest.files.len(),
        manifest.bytes as f64 / 1e6,
        a.out.display(),
        t0.elapsed().as_secs_f64(),
        manifest.content_hash
    );
    for (split, counts) in &manifest.counts {
        println!("  {split:<10} {}", counts.values().sum::<usize>());
    }
    if a.report {
        let table = difficulty(&cfg, &a.out)?;
        println!("{table}");
        io::write_atomic(&a.out.join("difficulty.md"), table.as_bytes())
            .context("difficulty.md")?;
    }
    Ok(())
}

/// The difficulty table of the `val` split as Markdown.
pub fn difficulty(cfg: &SynthConfig, out: &std::path::Path) -> Result<String> {
    // Indexed once for the six runs.
    let val = soe_eval::ScenarioSet::from_scenarios(generate_split(cfg, Split::Val)?);
    let mut cols: Vec<(String, BTreeMap<ScenarioType, f64>, f64)> = Vec::new();
    for planner in ["log", "idm", "pdm"] {
        for mode in [Mode::Nr, Mode::R] {
            let dir =
                out.join("difficulty").join(format!("{planner}_{}", mode.agent_mode().short()));
            let (_, scores) = simulate_to(&val, planner, mode, &dir, 64)?;
            let s = soe_metrics::summarize(&scores);
            let per: BTreeMap<ScenarioType, f64> =
                s.per_type.iter().map(|(t, g)| (*t, 100.0 * g.score)).collect();
            cols.push((
                format!("{planner} {}", mode.agent_mode().short().to_uppercase()),
                per,
                100.0 * s.overall.score,
            ));
        }
    }
    let mut t = String::new();
    let _ = writeln!(
        t,
        "Difficulty of the `val` split (profile `{}`, seed {}, {} scenarios): CLS x100 per family.\n",
        cfg_name(cfg),
        cfg.seed,
        val.len()
    );
    let _ = write!(t, "| family |");
    for (name, _, _) in &cols {
        let _ = write!(t, " {name} |");
    }
    let _ = writeln!(t);
    let _ = writeln!(t, "|---|{}", "---:|".repeat(cols.len()));
    for ty in ScenarioType::CHALLENGE {
        let _ = write!(t, "| {} |", ty.name());
        for (_, per, _) in &cols {
            match per.get(&ty) {
                Some(v) => {
                    let _ = write!(t, " {v:.1} |");
                }
                None => {
                    let _ = write!(t, " - |");
                }
            }
        }
        let _ = writeln!(t);
    }
    let _ = write!(t, "| **all** |");
    for (_, _, all) in &cols {
        let _ = write!(t, " **{all:.1}** |");
    }
    let _ = writeln!(t);
    Ok(t)
}

fn cfg_name(cfg: &SynthConfig) -> String {
    cfg.name.clone()
}
