//! `cargo xtask pipeline`: the arguments, progress bars and printed tables around
//! `soe_pipeline::run` (the stages, cache, experiments and results live in that crate).

use crate::progress::{Progress, hms};
use anyhow::{Result, bail};
use clap::Args;
use soe_models::PlannerKind;
use soe_pipeline::{Observer, Options, Outcome, Shard, StageProgress, StageTimes};
use soe_results::{Interval, Results, TableRow};
use std::path::PathBuf;
use std::time::Duration;

#[derive(Args, Debug)]
pub struct PipelineArgs {
    /// Profile: tiny, default, research or paper.
    #[arg(long, default_value = "default")]
    pub profile: String,
    /// Learned planners: raster, plantf or all.
    #[arg(long, default_value = "all")]
    pub planner: String,
    /// Replace the profile's pipeline settings with a RON file.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Replace the profile's training settings with a RON file (see data/train/default.ron).
    #[arg(long)]
    pub train_config: Option<PathBuf>,
    /// Switch on an experiment the profile leaves off (curves, val-curves, triples, ablation,
    /// robustness, sweep-all-pairs, dagger); repeatable.
    #[arg(long = "with")]
    pub with: Vec<String>,
    /// Compute only every N-th work item, starting at i (`i/N`), of the first unfinished stage.
    #[arg(long)]
    pub shard: Option<String>,
    /// Evaluations run at once (default: the number of cores). Results do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output root (the run goes to OUT/PROFILE).
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
}

/// Progress bars on a terminal, log lines otherwise.
struct Bars;

struct Bar(Progress);

impl Observer for Bars {
    fn stage(&self, name: &str, total: Option<u64>, unit: &'static str) -> Box<dyn StageProgress> {
        Box::new(Bar(Progress::new(name, total, unit)))
    }
    fn message(&self, line: &str) {
        println!("{line}");
    }
}

impl StageProgress for Bar {
    fn inc(&self, n: u64) {
        self.0.inc(n);
    }
    fn message(&self, line: &str) {
        self.0.suspend(|| println!("{line}"));
    }
    fn finish(self: Box<Self>) -> Duration {
        self.0.finish()
    }
}

pub fn run(a: &PipelineArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let mut opts = Options::profile(&a.profile, a.out.clone())?;
    if let Some(p) = &a.config {
        opts.config = soe_pipeline::config_from_file(p)?;
    }
    for w in &a.with {
        opts.with_experiment(w)?;
    }
    opts.planners = match a.planner.as_str() {
        "raster" => vec![PlannerKind::Raster],
        "plantf" => vec![PlannerKind::Plantf],
        "all" => vec![PlannerKind::Raster, PlannerKind::Plantf],
        other => bail!("--planner {other}: expected raster, plantf or all"),
    };
    opts.shard = a.shard.as_deref().map(Shard::parse).transpose()?;
    if a.train_config.is_some() {
        opts.train = soe_pipeline::train_profile(&a.profile, a.train_config.as_deref())?;
    }
    if let Some(j) = a.jobs {
        opts.jobs = j;
    }
    match soe_pipeline::run(&opts, &Bars)? {
        Outcome::Finished(done) => {
            let report_s = done.times.0.iter().find(|(n, _)| n == "report").map_or(0.0, |x| x.1);
            crate::report::print_summary(&done.report, report_s);
            print_tables(&done.results);
            println!("\nresults: {}", done.root.join("results.json").display());
            print_times(&done.times);
            println!(
                "pipeline {} finished in {:.1} min",
                a.profile,
                t0.elapsed().as_secs_f64() / 60.0
            );
        }
        Outcome::ShardDone { stage } => println!(
            "shard {}: stage `{stage}` waits for other shards; its share is done. Merge the \
             shards' outputs (cargo xtask merge --into DIR SHARD_DIRS...) and run again.",
            a.shard.as_deref().unwrap_or("?")
        ),
    }
    Ok(())
}

/// The summary printed at the end of a run: every stage, its wall time and share.
fn print_times(t: &StageTimes) {
    let secs = |s: f64| Duration::from_secs_f64(s.max(0.0));
    let total: f64 = t.0.iter().map(|(_, s)| s).sum();
    println!("\nStage wall times ({} in all):", hms(secs(total)));
    for (n, s) in &t.0 {
        let share = if total > 0.0 { 100.0 * s / total } else { 0.0 };
        println!("  {n:<36} {:>9} {share:>5.1} %", hms(secs(*s)));
    }
}

fn pct(v: Option<&f64>) -> String {
    v.map_or("-".into(), |x| format!("{:.2}", 100.0 * x))
}

fn signed(v: f64) -> String {
    format!("{:+.2}", 100.0 * v)
}

fn print_tables(r: &Results) {
    let splits = &r.config.test_splits;
    let mut head = format!("{:<12} {:<36}", "type", "planner");
    for s in splits {
        head.push_str(&format!(" {:>9} {:>9}", format!("{s} NR"), format!("{s} R")));
    }
    head.push_str(&format!(" {:>8}", "ms/step"));
    println!(
        "\nTable 1 (closed-loop score x100; ms/step = planner wall time per scenario-step, batched)"
    );
    println!("{head}");
    let line = |kind: &str, row: &TableRow| {
        let mut l = format!("{kind:<12} {:<36}", row.planner);
        for s in splits {
            l.push_str(&format!(
                " {:>9} {:>9}",
                pct(row.scores.get(&format!("{s}-nr"))),
                pct(row.scores.get(&format!("{s}-r")))
            ));
        }
        l.push_str(&format!(" {:>8}", row.ms_per_step.map_or("-".into(), |m| format!("{m:.2}"))));
        println!("{l}");
    };
    for row in &r.baselines {
        line("rule-based", row);
    }
    for (name, pr) in &r.planners {
        for row in &pr.table {
            line(name, row);
        }
    }
    for (name, pr) in &r.planners {
        println!(
            "\n{name}: score matrix on {} ({}) x100, row = expert a, column = expert b, diagonal = single model",
            pr.select_split, pr.select_mode
        );
        print!("{:>14}", "");
        for m in &pr.models {
            print!(" {m:>14}");
        }
        println!();
        for (m, row) in pr.models.iter().zip(&pr.matrix) {
            print!("{m:>14}");
            for v in row {
                print!(" {:>14.2}", 100.0 * v);
            }
            println!();
        }
        let s = &pr.stats;
        let ci = |i: &Option<Interval>| {
            i.map_or(String::new(), |i| format!(" [{}, {}]", signed(i.lo), signed(i.hi)))
        };
        println!("lambda = {}{}", signed(s.lambda), ci(&s.lambda_ci));
        let b = &s.pairs[s.best];
        println!(
            "best pair ({}, {}): {:.2}, theta = {}{}",
            pr.models[b.a],
            pr.models[b.b],
            100.0 * b.score,
            signed(b.theta),
            ci(&b.theta_ci)
        );
        if let Some(t) = &s.best_vs_better_expert {
            println!(
                "  vs better expert {}: mean diff {} [{}, {}], wins {} losses {} ties {}, sign-flip p = {:.4}",
                pr.models[s.better_expert],
                signed(t.mean_diff),
                signed(t.ci.lo),
                signed(t.ci.hi),
                t.wins,
                t.losses,
                t.ties,
                t.p_value
            );
        }
        if !pr.n_sweep.is_empty() {
            let cells: Vec<String> = pr
                .n_sweep
                .iter()
                .map(|s| format!("n={}: {:.2} ({})", s.n, 100.0 * s.score, signed(s.theta)))
                .collect();
            println!("n sweep of the best pair: {}", cells.join(", "));
        }
        if let Some(t) = &pr.transfer {
            let r = &t.result;
            println!(
                "selection transfer to {}: Spearman rho of theta over {} ordered pairs = {:+.2}; chosen pair theta {} on {} and {} on {}",
                t.split,
                r.pairs.len(),
                r.spearman,
                signed(r.chosen_theta_select),
                pr.select_split,
                signed(r.chosen_theta_heldout),
                t.split
            );
        }
        if let Some(rb) = &pr.robustness {
            println!(
                "selection robustness on val: pair chosen on train-val ({}, {}) {:.2}, pair chosen on val ({}, {}) {:.2}",
                rb.train_val_choice.0,
                rb.train_val_choice.1,
                100.0 * rb.test_score_train_val_selected,
                rb.val_choice.0,
                rb.val_choice.1,
                100.0 * rb.test_score_val_selected
            );
        }
        if let Some(t) = &pr.triples {
            println!("triples under round robin: {} scored", t.len());
        }
        for f in &pr.failure_sets {
            let cells: Vec<String> = f
                .table
                .rows
                .iter()
                .map(|r| format!("{} {} (SoE fails {})", r.set, r.scenarios, r.soe_fails))
                .collect();
            println!("failure sets {} {}: {}", f.split, f.mode, cells.join(", "));
        }
    }
}
