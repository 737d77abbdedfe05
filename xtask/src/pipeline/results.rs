//! `runs/P/results.json` (schema in docs/results.md), `runs/P/scores.csv`, `runs/P/timings.json`
//! and the tables printed at the end. results.json holds only what the run computed
//! deterministically; wall-clock timings go to timings.json.

use super::Ctx;
use super::cache::Record;
use anyhow::{Context, Result};
use serde::Serialize;
use soe_compose::{FailureSets, MatrixStats};
use soe_scenario::io;
use std::collections::BTreeMap;

/// Bump on any change of the results.json layout.
pub const RESULTS_VERSION: u32 = 1;

#[derive(Debug, Clone, Serialize)]
pub struct EpochRow {
    pub epoch: usize,
    pub train_loss: f64,
    pub val_loss: f64,
    pub val_ade: f64,
    pub val_ols: f64,
    /// Closed-loop score on the selection split and mode.
    pub cl_select: f64,
    /// Closed-loop score in the other mode (first `curve_seeds` runs only).
    pub cl_other: Option<f64>,
    /// CL-NR on `val` (first `val_curve_seeds` runs only).
    pub val_nr: Option<f64>,
    /// CL-R on `val` (first `val_curve_seeds` runs only).
    pub val_r: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct RunResult {
    pub seed: u64,
    pub best: String,
    pub epochs: Vec<EpochRow>,
}

#[derive(Debug, Clone, Serialize)]
pub struct TableRow {
    /// soe, expert a, expert b, single best, rule-based.
    pub kind: String,
    pub planner: String,
    /// `split-mode` -> mean score in [0, 1].
    pub scores: BTreeMap<String, f64>,
    #[serde(skip)]
    pub ms_per_step: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SweepRow {
    pub n: usize,
    /// The chosen pair under Period(n).
    pub score: f64,
    pub theta: f64,
    /// Over all ordered pairs (only with `n_sweep_all_pairs`).
    pub lambda: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct TripleRow {
    pub experts: Vec<String>,
    pub score: f64,
    /// Score minus the best of its three experts.
    pub theta: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Ablation {
    pub names: Vec<String>,
    pub matrix: Vec<Vec<f64>>,
    pub stats: MatrixStats,
}

#[derive(Debug, Clone, Serialize)]
pub struct Robustness {
    pub train_val_choice: (String, String),
    pub train_val_score: f64,
    pub test_score_train_val_selected: f64,
    /// The pair chosen on val itself.
    pub val_choice: (String, String),
    pub test_score_val_selected: f64,
    pub train_val_names: Vec<String>,
    pub train_val_matrix: Vec<Vec<f64>>,
}

#[derive(Debug, Clone, Serialize)]
pub struct FailureTable {
    pub split: String,
    pub mode: String,
    pub table: FailureSets,
}

#[derive(Debug, Clone, Serialize)]
pub struct PlannerResults {
    pub runs: Vec<RunResult>,
    pub models: Vec<String>,
    pub select_split: String,
    pub select_mode: String,
    /// Means, row a, column b; diagonal = single experts.
    pub matrix: Vec<Vec<f64>>,
    pub stats: MatrixStats,
    pub chosen: String,
    pub single_best: String,
    pub table: Vec<TableRow>,
    /// Model -> family -> mean score on the selection split.
    pub per_family: BTreeMap<String, BTreeMap<String, f64>>,
    /// Jaccard overlap of the failing scenarios of the m models, on the selection split.
    pub seed_failure_overlap: Vec<Vec<f64>>,
    pub failure_sets: Vec<FailureTable>,
    pub n_sweep: Vec<SweepRow>,
    pub triples: Option<Vec<TripleRow>>,
    pub ablation: Option<Ablation>,
    pub robustness: Option<Robustness>,
    /// Whether the pair chosen on the selection split holds on a held-out split.
    pub transfer: Option<Transfer>,
    #[serde(skip)]
    pub records: Vec<Record>,
}

/// The selected models' matrix on a held-out split and its theta against the selection split's.
#[derive(Debug, Clone, Serialize)]
pub struct Transfer {
    pub split: String,
    /// Means on the held-out split, row a, column b.
    pub matrix: Vec<Vec<f64>>,
    #[serde(flatten)]
    pub result: soe_compose::SelectionTransfer,
}

#[derive(Debug, Clone, Serialize)]
pub struct Results {
    pub schema: String,
    pub version: u32,
    pub profile: String,
    pub world_hash: String,
    pub generator_version: String,
    pub config: super::config::PipelineConfig,
    pub planners: BTreeMap<String, PlannerResults>,
    pub baselines: Vec<TableRow>,
}

impl Results {
    pub fn new(ctx: &Ctx, manifest: &serde_json::Value) -> Self {
        let s = |k: &str| manifest.get(k).and_then(|v| v.as_str()).unwrap_or("").to_string();
        Self {
            schema: "soe-results".into(),
            version: RESULTS_VERSION,
            profile: ctx.profile.clone(),
            world_hash: s("content_hash"),
            generator_version: s("generator_version"),
            config: ctx.cfg.clone(),
            planners: BTreeMap::new(),
            baselines: Vec::new(),
        }
    }
}

#[derive(Serialize)]
struct CsvRow<'a> {
    planner: &'a str,
    policy: &'a str,
    split: &'a str,
    mode: &'a str,
    scenario: &'a str,
    family: &'a str,
    score: f64,
    no_ego_at_fault_collisions: f64,
    drivable_area_compliance: f64,
    driving_direction_compliance: f64,
    ego_is_making_progress: f64,
    ego_progress_along_expert_route: f64,
    time_to_collision_within_bound: f64,
    speed_limit_compliance: f64,
    ego_is_comfortable: f64,
    sim_failed: bool,
    sim_failure_reason: &'a str,
}

pub fn write(ctx: &Ctx, r: &Results) -> Result<()> {
    let json = serde_json::to_string_pretty(r)?;
    let p = ctx.root.join("results.json");
    io::write_atomic(&p, json.as_bytes()).with_context(|| format!("{}", p.display()))?;
    super::crash_point("results");
    let mut w = csv::Writer::from_writer(Vec::new());
    for (name, pr) in &r.planners {
        for rec in &pr.records {
            for row in &rec.rows {
                w.serialize(CsvRow {
                    planner: name,
                    policy: &rec.policy,
                    split: &rec.split,
                    mode: &rec.mode,
                    scenario: &row.scenario_id,
                    family: &row.scenario_type,
                    score: row.score,
                    no_ego_at_fault_collisions: row.no_ego_at_fault_collisions,
                    drivable_area_compliance: row.drivable_area_compliance,
                    driving_direction_compliance: row.driving_direction_compliance,
                    ego_is_making_progress: row.ego_is_making_progress,
                    ego_progress_along_expert_route: row.ego_progress_along_expert_route,
                    time_to_collision_within_bound: row.time_to_collision_within_bound,
                    speed_limit_compliance: row.speed_limit_compliance,
                    ego_is_comfortable: row.ego_is_comfortable,
                    sim_failed: row.sim_failed,
                    sim_failure_reason: &row.sim_failure_reason,
                })?;
            }
        }
    }
    let p = ctx.root.join("scores.csv");
    io::write_atomic(&p, &w.into_inner().context("csv")?)
        .with_context(|| format!("{}", p.display()))?;
    let mut timings: BTreeMap<String, BTreeMap<String, Option<f64>>> = BTreeMap::new();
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
    let p = ctx.root.join("timings.json");
    io::write_atomic(&p, serde_json::to_string_pretty(&timings)?.as_bytes())
        .with_context(|| format!("{}", p.display()))?;
    Ok(())
}

fn pct(v: Option<&f64>) -> String {
    v.map_or("-".into(), |x| format!("{:.2}", 100.0 * x))
}

fn signed(v: f64) -> String {
    format!("{:+.2}", 100.0 * v)
}

pub fn print_tables(ctx: &Ctx, r: &Results) {
    let splits = &ctx.cfg.test_splits;
    let mut head = format!("{:<12} {:<36}", "type", "planner");
    for s in splits {
        head.push_str(&format!(" {:>9} {:>9}", format!("{s} NR"), format!("{s} R")));
    }
    head.push_str(&format!(" {:>8}", "ms/step"));
    println!(
        "\nTable 1 (closed-loop score x100; ms/step = planner wall time per scenario-step, batched)"
    );
    println!("{head}");
    let line = |kind: &str, row: &super::results::TableRow| {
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
        let ci = |i: &Option<soe_compose::Interval>| {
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
    println!("\nresults: {}", ctx.root.join("results.json").display());
}
