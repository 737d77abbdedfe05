//! `cargo xtask`: soe's command line.

mod bench;
mod ci;
mod generate;
mod import;
mod import_nuplan;
mod metrics;
mod pipeline;
mod progress;
mod render;
mod report;
mod sim;
mod stats;
mod test_cmd;
mod train;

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
    /// Generate the synthetic world's splits (and, with --report, the difficulty table).
    Gen(generate::GenArgs),
    /// Train a learned planner (per-epoch checkpoints, resumable).
    Train(train::TrainArgs),
    /// Closed-loop evaluation of a checkpoint or a rule-based planner on a split.
    Eval(train::EvalArgs),
    /// Simulate scenarios closed loop with a rule-based planner; writes SimLogs and a summary CSV.
    Sim(sim::SimArgs),
    /// nuPlan CLS of SimLogs: per-scenario CSV and a per-type summary.
    Metrics(metrics::MetricsArgs),
    /// The train-select-combine pipeline: gen, train m seeds, select, compose, test, experiments.
    Pipeline(pipeline::PipelineArgs),
    /// lambda, theta and the best pair of any square score matrix (CSV).
    Stats(stats::StatsArgs),
    /// Join the outputs of `pipeline --shard i/N` runs into one run folder.
    Merge(stats::MergeArgs),
    /// Bird's-eye render of a scenario or a SimLog: PNG at one time, GIF of the whole run.
    Render(render::RenderArgs),
    /// The static HTML report of a pipeline run: tables, SVG figures, animations.
    Report(report::ReportArgs),
    /// Real recorded logs (Argoverse 2, CommonRoad) to soe scenario files.
    Import(import::ImportArgs),
    /// Model latency and training throughput, Burn and (--torch) PyTorch side by side.
    Bench(bench::BenchArgs),
    /// The workspace tests as CI runs them (`cargo test --workspace --release`), getting Debian's
    /// chromium for the report's browser test first when it is missing.
    Test(test_cmd::TestArgs),
    /// rustfmt --check, clippy -D warnings, then what `test` does.
    Ci,
}

/// Burn's CPU kernels allocate and free tensors at every planning step; glibc's allocator
/// hands that memory back to the kernel and faults it in again (about a fifth of an evaluation's
/// time), mimalloc keeps it.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "error".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    match Cli::parse().cmd {
        Cmd::Gen(a) => generate::run(&a),
        Cmd::Train(a) => train::run_train(&a),
        Cmd::Eval(a) => train::run_eval(&a),
        Cmd::Sim(a) => sim::run(&a),
        Cmd::Metrics(a) => metrics::run(&a),
        Cmd::Pipeline(a) => pipeline::run(&a),
        Cmd::Render(a) => render::run(&a),
        Cmd::Report(a) => report::run(&a),
        Cmd::Import(a) => import::run(&a),
        Cmd::Stats(a) => stats::run_stats(&a),
        Cmd::Merge(a) => stats::run_merge(&a),
        Cmd::Bench(a) => bench::run(&a),
        Cmd::Test(a) => test_cmd::run(&a),
        Cmd::Ci => ci::run(),
    }
}
