//! `cargo xtask bench [--torch]`: model latency and training throughput of both learned planners
//! (soe_models::perf, the code paths of training and LearnedPlanner) and, with `--torch`, of
//! their PyTorch twin (`benches/torch_models.py`) back to back in the same rounds, on the same
//! CPU and thread count, with the Burn/PyTorch ratios and their spread over the rounds.

use anyhow::{Context, Result, bail};
use clap::Args;
use soe_models::perf::{
    PerfOptions, PerfRow, TorchReport, measure, num_params, parse_torch_report, rounds_json,
};
use std::path::PathBuf;
use std::process::Command;

/// Arguments of `bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Also time the PyTorch twin (skipped with a message when `import torch` fails).
    #[arg(long)]
    torch: bool,
    /// Rounds (Burn then PyTorch in each); the table shows the median round and the spread.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Compute threads for both frameworks.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Fewer timed calls per case (a smoke run).
    #[arg(long)]
    quick: bool,
    /// Also write every round's rows as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

fn torch_available() -> bool {
    Command::new("python3").args(["-c", "import torch"]).output().is_ok_and(|o| o.status.success())
}

fn run_torch(opts: &PerfOptions, threads: usize) -> Result<TorchReport> {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../benches/torch_models.py");
    let out = Command::new("python3")
        .arg(&script)
        .args(["--threads", &threads.to_string()])
        .args(["--warmup", &opts.warmup.to_string()])
        .args(["--iters-b1", &opts.iters_b1.to_string()])
        .args(["--iters-b64", &opts.iters_b64.to_string()])
        .args(["--iters-train", &opts.iters_train.to_string()])
        .env("OMP_NUM_THREADS", threads.to_string())
        .output()
        .with_context(|| format!("running {}", script.display()))?;
    if !out.status.success() {
        bail!("{} failed: {}", script.display(), String::from_utf8_lossy(&out.stderr));
    }
    parse_torch_report(&out.stdout).map_err(|e| anyhow::anyhow!("parsing the PyTorch JSON: {e}"))
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

fn spread(v: &[f64]) -> String {
    let (lo, hi) =
        v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
    format!("{lo:.2}-{hi:.2}")
}

fn find<'a>(rows: &'a [PerfRow], r: &PerfRow) -> Option<&'a PerfRow> {
    rows.iter().find(|x| x.model == r.model && x.case == r.case && x.batch == r.batch)
}

pub fn run(a: &BenchArgs) -> Result<()> {
    let opts = if a.quick {
        PerfOptions { warmup: 1, iters_b1: 10, iters_b64: 3, iters_train: 3 }
    } else {
        PerfOptions::default()
    };
    let torch = a.torch && torch_available();
    if a.torch && !torch {
        eprintln!("bench: `python3 -c \"import torch\"` failed; timing Burn only");
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(a.threads).build()?;
    for (m, n) in num_params() {
        eprintln!("burn {m}: {n} parameters");
    }
    let mut burn_rounds: Vec<Vec<PerfRow>> = Vec::new();
    let mut torch_rounds: Vec<Vec<PerfRow>> = Vec::new();
    for round in 1..=a.rounds.max(1) {
        eprintln!("round {round}/{}: burn ({} threads)", a.rounds, a.threads);
        burn_rounds.push(pool.install(|| measure(&opts)));
        if torch {
            eprintln!("round {round}/{}: pytorch ({} threads)", a.rounds, a.threads);
            let t = run_torch(&opts, a.threads)?;
            if round == 1 {
                eprintln!("pytorch {}: parameters {:?}", t.version, t.params);
            }
            torch_rounds.push(t.rows);
        }
    }
    println!(
        "\n{:<8} {:<9} {:>5} | {:>10} {:>13} {:>9} | {:>10} {:>13} | {:>6} {:>11}",
        "model",
        "case",
        "batch",
        "burn ms",
        "spread",
        "samples/s",
        "torch ms",
        "spread",
        "ratio",
        "spread"
    );
    for r in &burn_rounds[0] {
        let mut b: Vec<f64> =
            burn_rounds.iter().filter_map(|rs| find(rs, r)).map(|x| x.median_ms).collect();
        let b_spread = spread(&b);
        let bm = median(&mut b);
        let mut line = format!(
            "{:<8} {:<9} {:>5} | {:>10.2} {:>13} {:>9.1} |",
            r.model,
            r.case,
            r.batch,
            bm,
            b_spread,
            r.batch as f64 / (bm / 1e3)
        );
        let mut t: Vec<f64> =
            torch_rounds.iter().filter_map(|rs| find(rs, r)).map(|x| x.median_ms).collect();
        if t.is_empty() {
            line += &format!(" {:>10} {:>13} | {:>6} {:>11}", "-", "", "-", "");
        } else {
            let mut ratios: Vec<f64> = burn_rounds
                .iter()
                .zip(&torch_rounds)
                .filter_map(|(br, tr)| Some(find(br, r)?.median_ms / find(tr, r)?.median_ms))
                .collect();
            let (t_spread, r_spread) = (spread(&t), spread(&ratios));
            line += &format!(
                " {:>10.2} {:>13} | {:>6.2} {:>11}",
                median(&mut t),
                t_spread,
                median(&mut ratios),
                r_spread
            );
        }
        println!("{line}");
    }
    println!(
        "\nms: median call of the median round; spread: min-max of the per-round medians; ratio: \
         burn/pytorch per round (same CPU, {} threads each, {} rounds).",
        a.threads, a.rounds
    );
    if let Some(p) = &a.json {
        std::fs::write(p, rounds_json(&burn_rounds, &torch_rounds))
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
