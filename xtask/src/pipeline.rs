//! `cargo xtask pipeline`: the train-select-combine pipeline. The stages that exist today:
//! `gen` (the embedded scenario set) and `baselines` (log replay, IDM and PDM-Closed-like in
//! CLS-NR and CLS-R). Training, selection, composition and the report come with their issues.

use crate::sim::{Mode, simulate_to};
use anyhow::{Context, Result, bail};
use clap::Args;
use soe_scenario::{builder, io};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct PipelineArgs {
    /// Profile: tiny or default.
    #[arg(long, default_value = "default")]
    pub profile: String,
    /// Output root (the run goes to OUT/PROFILE).
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
}

pub fn run(a: &PipelineArgs) -> Result<()> {
    let scenarios = match a.profile.as_str() {
        "tiny" => builder::example_set().into_iter().take(2).collect::<Vec<_>>(),
        "default" => builder::example_set(),
        other => bail!("unknown profile '{other}' (tiny, default)"),
    };
    let root = a.out.join(&a.profile);
    let scen_dir = root.join("scenarios");
    for s in &scenarios {
        io::save_scenario(s, &scen_dir.join(format!("{}.ron", s.id)))
            .with_context(|| format!("gen: writing {}", s.id))?;
    }
    println!("gen: {} scenarios in {}", scenarios.len(), scen_dir.display());
    println!("{:<10} {:>4} {:>8} {:>7}", "planner", "mode", "CLS", "failed");
    for planner in ["log", "idm", "pdm"] {
        for mode in [Mode::Nr, Mode::R] {
            let out =
                root.join("baselines").join(format!("{planner}_{}", mode.agent_mode().short()));
            let (_, scores) = simulate_to(&scenarios, planner, mode, &out, 64)?;
            let sum = soe_metrics::summarize(&scores);
            println!(
                "{:<10} {:>4} {:>8.2} {:>7}",
                planner,
                mode.agent_mode().short(),
                100.0 * sum.overall.score,
                sum.overall.sim_failed
            );
        }
    }
    println!(
        "baselines: SimLogs, summary.csv and scores.csv (nuPlan CLS per scenario) per planner and mode under {}",
        root.join("baselines").display()
    );
    println!(
        "note: training, selection, SoE composition and the report are later pipeline stages (not built yet)"
    );
    Ok(())
}
