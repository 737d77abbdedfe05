//! Per planner: select, compose, test and the paper's experiments, from work items.

use crate::cache::{Checkpoint, Item, Policy, Record, mode_of};
use crate::error::{Context, Result};
use crate::stages::{Ctx, TrainedRun, matrix_stage, select_stage};
use soe_compose::{FailureSets, Schedule, ScoreMatrix};
use soe_results::{
    Ablation, EpochRow, FailureTable, PlannerResults, Robustness, RunResult, SweepRow, TableRow,
    Transfer, TripleRow,
};
use soe_scenario::AgentMode;
use std::collections::BTreeMap;

const MODES: [AgentMode; 2] = [AgentMode::NonReactive, AgentMode::Reactive];

fn other(m: AgentMode) -> AgentMode {
    match m {
        AgentMode::NonReactive => AgentMode::Reactive,
        AgentMode::Reactive => AgentMode::NonReactive,
    }
}

fn soe(a: &Checkpoint, b: &Checkpoint, n: usize) -> Policy {
    Policy::Soe { experts: vec![a.clone(), b.clone()], schedule: Schedule::period(n) }
}

/// Mean score per family of a record.
fn per_family(r: &Record) -> BTreeMap<String, f64> {
    let mut acc: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for row in &r.rows {
        let e = acc.entry(row.scenario_type.clone()).or_default();
        e.0 += row.score;
        e.1 += 1;
    }
    acc.into_iter().map(|(k, (s, n))| (k, s / n as f64)).collect()
}

/// Jaccard overlap of the failing scenarios of two records (1 when neither fails any).
fn overlap(a: &Record, b: &Record) -> f64 {
    let fa: std::collections::BTreeSet<String> =
        a.outcomes().into_iter().filter(|o| o.failed).map(|o| o.id).collect();
    let fb: std::collections::BTreeSet<String> =
        b.outcomes().into_iter().filter(|o| o.failed).map(|o| o.id).collect();
    let union = fa.union(&fb).count();
    if union == 0 { 1.0 } else { fa.intersection(&fb).count() as f64 / union as f64 }
}

/// Puts `from` at `to` (a hard link: the traces are tens of MB; a copy where links fail),
/// replacing what is there atomically.
fn link_or_copy(from: &std::path::Path, to: &std::path::Path) -> Result<()> {
    let dir = to.parent().context("trace path")?;
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let tmp = dir.join(format!(".link.tmp{}", std::process::id()));
    let _ = std::fs::remove_file(&tmp);
    if std::fs::hard_link(from, &tmp).is_err() {
        let bytes =
            std::fs::read(from).with_context(|| format!("{}: cannot read", from.display()))?;
        return soe_scenario::io::write_atomic(to, &bytes)
            .with_context(|| format!("{}: cannot write", to.display()));
    }
    std::fs::rename(&tmp, to).with_context(|| format!("{}: cannot write", to.display()))
}

/// The planner's results and the records of its test evaluations (the rows of scores.csv).
pub(crate) fn planner_results(
    ctx: &mut Ctx<'_>,
    name: &str,
    runs: &[TrainedRun],
) -> Result<(PlannerResults, Vec<Record>)> {
    let cfg = ctx.cfg.clone();
    let (sel_split, sel_mode) = (cfg.select_split.as_str(), mode_of(&cfg.select_mode));

    // select (plus the other mode for the first curve_seeds runs: the OL/CL figure)
    let selected = select_stage(ctx, &format!("select {name}"), runs, sel_split, sel_mode)?;
    let curve_runs = &runs[..cfg.curve_seeds.min(runs.len())];
    let curves =
        select_stage(ctx, &format!("curves {name}"), curve_runs, sel_split, other(sel_mode))?;
    // every epoch on val in both modes (val-curves)
    let vc_runs = &runs[..cfg.val_curve_seeds.min(runs.len())];
    let (val_nr, val_r) = if vc_runs.is_empty() {
        (Vec::new(), Vec::new())
    } else {
        let nr =
            select_stage(ctx, &format!("val curves nr {name}"), vc_runs, "val", mode_of("nr"))?;
        let r = select_stage(ctx, &format!("val curves r {name}"), vc_runs, "val", mode_of("r"))?;
        (nr, r)
    };
    let run_results: Vec<RunResult> = runs
        .iter()
        .zip(&selected)
        .enumerate()
        .map(|(i, (r, (scores, best)))| RunResult {
            seed: r.seed,
            best: best.name.clone(),
            epochs: r
                .epochs
                .iter()
                .zip(scores)
                .enumerate()
                .map(|(e, ((_, rep), s))| EpochRow {
                    epoch: rep.epoch,
                    train_loss: rep.train_loss,
                    val_loss: rep.val_loss,
                    val_ade: rep.val_ade,
                    val_ols: rep.val_ols,
                    cl_select: s.score,
                    cl_other: curves.get(i).map(|(c, _)| c[e].score),
                    val_nr: val_nr.get(i).map(|(c, _)| c[e].score),
                    val_r: val_r.get(i).map(|(c, _)| c[e].score),
                })
                .collect(),
        })
        .collect();
    let models: Vec<Checkpoint> = selected.iter().map(|(_, c)| c.clone()).collect();

    // compose
    let (matrix, grid) =
        matrix_stage(ctx, &format!("compose {name}"), &models, sel_split, sel_mode, cfg.period)?;
    let stats = matrix.stats(&cfg.stats)?;
    let best = &stats.pairs[stats.best];
    // selection transfer: the same models' matrix on a held-out split
    let transfer = match cfg.transfer_split.as_deref() {
        Some(split) if split != sel_split => {
            let (held, _) = matrix_stage(
                ctx,
                &format!("transfer {name}"),
                &models,
                split,
                sel_mode,
                cfg.period,
            )?;
            Some(Transfer {
                split: split.to_string(),
                result: soe_compose::SelectionTransfer::new(&matrix, &held)?,
                matrix: held.means,
            })
        }
        _ => None,
    };
    let (a, b) = (models[best.a].clone(), models[best.b].clone());
    let diag: Vec<f64> = (0..models.len()).map(|i| matrix.means[i][i]).collect();
    let single = (0..models.len()).fold(0, |bi, i| if diag[i] > diag[bi] { i } else { bi });
    let per_fam: BTreeMap<String, BTreeMap<String, f64>> =
        (0..models.len()).map(|i| (models[i].name.clone(), per_family(&grid[i][i]))).collect();
    let mut seed_overlap = Vec::new();
    for i in 0..models.len() {
        seed_overlap.push((0..models.len()).map(|j| overlap(&grid[i][i], &grid[j][j])).collect());
    }

    // test: the chosen SoE, its experts, the single best model
    let soe_policy = soe(&a, &b, cfg.period);
    let mut rows: Vec<(String, Policy)> = vec![
        ("soe".into(), soe_policy.clone()),
        ("expert a".into(), Policy::Single(a.clone())),
        ("expert b".into(), Policy::Single(b.clone())),
    ];
    if single != best.a && single != best.b {
        rows.push(("single best".into(), Policy::Single(models[single].clone())));
    }
    // The report animates the chosen pair and its SoE on one held-out split in CL-NR and CL-R
    // (a CL-R trace keeps its IDM agents; a CL-NR run's are the log's).
    let trace_split = cfg.test_splits.iter().find(|s| *s == "test").or(cfg.test_splits.first());
    let roles = ["soe", "a", "b"];
    let mut items = Vec::new();
    let mut traced = Vec::new();
    for (k, (_, pol)) in rows.iter().enumerate() {
        for s in &cfg.test_splits {
            for m in MODES {
                let item = Item::new(pol.clone(), s, m);
                if k < roles.len() && Some(s) == trace_split {
                    let suffix = if m == AgentMode::Reactive { "-r" } else { "" };
                    traced.push((format!("{}{suffix}", roles[k]), items.len()));
                    items.push(item.with_traces());
                } else {
                    items.push(item);
                }
            }
        }
    }
    let recs = ctx.stage(&format!("test {name}"), &items)?;
    for (role, k) in traced {
        let from = ctx.store.trace_path(&items[k]);
        let to = ctx.root.join("traces").join(name).join(format!("{role}.json"));
        link_or_copy(&from, &to)?;
    }
    let per = cfg.test_splits.len() * MODES.len();
    let mut table = Vec::new();
    for (k, (kind, pol)) in rows.iter().enumerate() {
        let mut scores = BTreeMap::new();
        for r in &recs[k * per..(k + 1) * per] {
            scores.insert(format!("{}-{}", r.split, r.mode), r.mean());
        }
        let ms = ctx.store.timing(&items[k * per]).map(|t| t.ms_per_step);
        table.push(TableRow { kind: kind.clone(), planner: pol.name(), scores, ms_per_step: ms });
    }
    // failure sets of the chosen pair on every test split and mode
    let mut failure_sets = Vec::new();
    for s in &cfg.test_splits {
        for m in MODES {
            let find = |pol: &Policy| {
                items
                    .iter()
                    .position(|it| it.policy == *pol && it.split == *s && it.mode == m.short())
                    .map(|i| &recs[i])
            };
            if let (Some(ra), Some(rb), Some(rs)) = (
                find(&Policy::Single(a.clone())),
                find(&Policy::Single(b.clone())),
                find(&soe_policy),
            ) {
                failure_sets.push(FailureTable {
                    split: s.clone(),
                    mode: m.short().to_string(),
                    table: FailureSets::new(&ra.outcomes(), &rb.outcomes(), &rs.outcomes()),
                });
            }
        }
    }
    let test_records: Vec<Record> = recs;

    // n sweep: the chosen pair under every period, as one stage (items run in parallel)
    let sweep_items: Vec<Item> =
        cfg.n_sweep.iter().map(|&n| Item::new(soe(&a, &b, n), sel_split, sel_mode)).collect();
    let sweep = ctx.stage(&format!("sweep {name}"), &sweep_items)?;
    let mut n_sweep = Vec::new();
    for (&n, r) in cfg.n_sweep.iter().zip(&sweep) {
        let lambda = if cfg.n_sweep_all_pairs {
            let (mx, _) =
                matrix_stage(ctx, &format!("sweep {name} n={n}"), &models, sel_split, sel_mode, n)?;
            Some(mx.lambda())
        } else {
            None
        };
        let score = r.mean();
        n_sweep.push(SweepRow {
            n,
            score,
            theta: score - matrix.means[best.a][best.a].max(matrix.means[best.b][best.b]),
            lambda,
        });
    }

    // three experts under round robin
    let triples = if cfg.triples && models.len() >= 3 {
        let mut items = Vec::new();
        let m = models.len();
        for i in 0..m {
            for j in (0..m).filter(|&j| j != i) {
                for k in (0..m).filter(|&k| k != i && k != j) {
                    items.push((
                        [i, j, k],
                        Item::new(
                            Policy::Soe {
                                experts: vec![
                                    models[i].clone(),
                                    models[j].clone(),
                                    models[k].clone(),
                                ],
                                schedule: Schedule::RoundRobin,
                            },
                            sel_split,
                            sel_mode,
                        ),
                    ));
                }
            }
        }
        let its: Vec<Item> = items.iter().map(|(_, i)| i.clone()).collect();
        let recs = ctx.stage(&format!("triples {name}"), &its)?;
        Some(
            items
                .iter()
                .zip(&recs)
                .map(|((ix, _), r)| TripleRow {
                    experts: ix.iter().map(|&i| models[i].name.clone()).collect(),
                    score: r.mean(),
                    theta: r.mean() - ix.iter().map(|&i| diag[i]).fold(f64::MIN, f64::max),
                })
                .collect(),
        )
    } else {
        None
    };

    // ablation: the m best checkpoints of the first run
    let ablation = if cfg.same_run_ablation && runs[0].epochs.len() >= 2 {
        let mut ranked: Vec<(usize, f64)> =
            selected[0].0.iter().map(|s| (s.epoch, s.score)).collect();
        ranked.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
        let pick: Vec<Checkpoint> =
            ranked.iter().take(cfg.seeds).map(|(e, _)| runs[0].epochs[e - 1].0.clone()).collect();
        let (mx, _) =
            matrix_stage(ctx, &format!("ablation {name}"), &pick, sel_split, sel_mode, cfg.period)?;
        Some(Ablation { stats: mx.stats(&cfg.stats)?, matrix: mx.means.clone(), names: mx.names })
    } else {
        None
    };

    // selection robustness: the pair chosen on train-val (held-out scenarios of the training
    // distribution) against the pair chosen on val itself (the paper's best case), both
    // scored on val
    let robustness = if cfg.selection_robustness {
        let choose = |ctx: &mut Ctx<'_>, split: &str| -> Result<(Vec<Checkpoint>, ScoreMatrix)> {
            if split == sel_split {
                return Ok((models.clone(), matrix.clone()));
            }
            let sel =
                select_stage(ctx, &format!("robust-select {name} {split}"), runs, split, sel_mode)?;
            let ms: Vec<Checkpoint> = sel.iter().map(|(_, c)| c.clone()).collect();
            let (mx, _) = matrix_stage(
                ctx,
                &format!("robust-compose {name} {split}"),
                &ms,
                split,
                sel_mode,
                cfg.period,
            )?;
            Ok((ms, mx))
        };
        let (tv_models, tv_matrix) = choose(ctx, "train-val")?;
        let (v_models, v_matrix) = choose(ctx, "val")?;
        let (ta, tb) = tv_matrix.best_pair().context("robustness: fewer than two models")?;
        let (va, vb) = v_matrix.best_pair().context("robustness: fewer than two models")?;
        let on_val = ctx.stage(
            &format!("robust-test {name}"),
            &[Item::new(soe(&tv_models[ta], &tv_models[tb], cfg.period), "val", sel_mode)],
        )?;
        Some(Robustness {
            train_val_choice: (tv_models[ta].name.clone(), tv_models[tb].name.clone()),
            train_val_score: tv_matrix.means[ta][tb],
            test_score_train_val_selected: on_val[0].mean(),
            val_choice: (v_models[va].name.clone(), v_models[vb].name.clone()),
            test_score_val_selected: v_matrix.means[va][vb],
            train_val_matrix: tv_matrix.means.clone(),
            train_val_names: tv_matrix.names.clone(),
        })
    } else {
        None
    };

    let results = PlannerResults {
        runs: run_results,
        models: models.iter().map(|c| c.name.clone()).collect(),
        select_split: sel_split.to_string(),
        select_mode: sel_mode.short().to_string(),
        matrix: matrix.means.clone(),
        stats,
        chosen: soe_policy.name(),
        single_best: models[single].name.clone(),
        table,
        per_family: per_fam,
        seed_failure_overlap: seed_overlap,
        failure_sets,
        n_sweep,
        triples,
        ablation,
        robustness,
        transfer,
    };
    Ok((results, test_records))
}

/// The rule-based baselines' Table-1 rows.
pub(crate) fn baselines(ctx: &mut Ctx<'_>) -> Result<Vec<TableRow>> {
    let cfg = ctx.cfg.clone();
    let mut items = Vec::new();
    for b in &cfg.baselines {
        for s in &cfg.test_splits {
            for m in MODES {
                items.push(Item::new(Policy::Baseline(b.clone()), s, m));
            }
        }
    }
    let recs = ctx.stage("baselines", &items)?;
    let per = cfg.test_splits.len() * MODES.len();
    Ok(cfg
        .baselines
        .iter()
        .enumerate()
        .map(|(k, b)| TableRow {
            kind: "rule-based".into(),
            planner: b.clone(),
            scores: recs[k * per..(k + 1) * per]
                .iter()
                .map(|r| (format!("{}-{}", r.split, r.mode), r.mean()))
                .collect(),
            ms_per_step: ctx.store.timing(&items[k * per]).map(|t| t.ms_per_step),
        })
        .collect())
}
