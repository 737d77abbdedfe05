//! `cargo xtask`: soe's command line.

mod ci;
mod metrics;
mod pipeline;
mod render;
mod sim;

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "xtask",
    about = "soe: Sequence of Experts on a nuPlan-faithful closed-loop simulator"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Simulate scenarios closed loop with a rule-based planner; writes SimLogs and a summary CSV.
    Sim(sim::SimArgs),
    /// nuPlan CLS of SimLogs: per-scenario CSV and a per-type summary.
    Metrics(metrics::MetricsArgs),
    /// Run the pipeline on a profile (today: scenario generation and the rule-based baselines).
    Pipeline(pipeline::PipelineArgs),
    /// Bird's-eye render of a scenario or a SimLog: PNG at one time, GIF of the whole run.
    Render(render::RenderArgs),
    /// rustfmt --check, clippy -D warnings and the workspace tests, as CI runs them.
    Ci,
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "error".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    match Cli::parse().cmd {
        Cmd::Sim(a) => sim::run(&a),
        Cmd::Metrics(a) => metrics::run(&a),
        Cmd::Pipeline(a) => pipeline::run(&a),
        Cmd::Render(a) => render::run(&a),
        Cmd::Ci => ci::run(),
    }
}
