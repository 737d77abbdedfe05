//! A small pipeline run built in code for the report's tests (and the dev_traces example):
//! builder scenarios simulated with IDM (expert a), log replay (expert b) and SoE of the two,
//! scored with soe-metrics; results.json (written through soe-results' types, the schema the
//! pipeline writes) holds means of those scores and numbers derived from them, so that the tests compare the page with computed values. The
//! run has traces of both modes and the three `--with` experiments (triples, ablation,
//! robustness), their numbers derived from the same scores.
#![allow(clippy::unwrap_used, dead_code)]

use serde_json::json;
use soe_compose::{Schedule, SoePlanner};
use soe_planners::{IdmPlanner, LogReplayPlanner};
use soe_report::results::{
    Ablation, EpochRow, FailureRow, FailureSets, FailureTable, Interval, MatrixStats, PairStat,
    PairedTest, PipelineConfig, PlannerResults, Results, Robustness, RunResult, ScoreCsvRow,
    SweepRow, TableRow, TripleRow,
};
use soe_report::{Trace, TraceSet, trace::TRACE_VERSION};
use soe_scenario::{AgentMode, MapIndex, Scenario, ScenarioType, builder};
use soe_sim::{Planner, SimConfig, simulate};
use std::path::{Path, PathBuf};

pub const PLANNER: &str = "raster";
pub const A: &str = "idm";
pub const B: &str = "log";
pub const SOE: &str = "soe[idm,log]p2";

pub fn fresh(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("soe-report-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn scenarios() -> Vec<Scenario> {
    let mut v = vec![
        builder::busy_road_scenario(4),
        builder::stopped_vehicle_scenario(),
        builder::red_light_scenario(6.0),
        builder::curved_road_scenario(80.0, 9.0, 25.0),
    ];
    let types = [
        ScenarioType::FollowingLaneWithLead,
        ScenarioType::StoppingWithLead,
        ScenarioType::StartingStraightTrafficLightIntersectionTraversal,
        ScenarioType::HighLateralAcceleration,
    ];
    for (i, (s, t)) in v.iter_mut().zip(types).enumerate() {
        s.id = format!("test-{}-{i:04}", t.name());
        s.scenario_type = t;
    }
    v
}

fn planner(role: &str) -> Box<dyn Planner> {
    match role {
        "a" => Box::new(IdmPlanner::default()),
        "b" => Box::new(LogReplayPlanner),
        _ => Box::new(
            SoePlanner::new(
                SOE,
                vec![Box::new(IdmPlanner::default()), Box::new(LogReplayPlanner)],
                Schedule::period(2),
            )
            .unwrap(),
        ),
    }
}

pub fn policy(role: &str) -> &'static str {
    match role {
        "a" => A,
        "b" => B,
        _ => SOE,
    }
}

/// Writes the fixture run into `dir` (traces only when `traces`) and returns the scenarios.
pub fn write_run(dir: &Path, traces: bool) -> Vec<Scenario> {
    let scen = scenarios();
    for s in &scen {
        soe_scenario::save_scenario(s, &dir.join("data/test").join(format!("{}.ron", s.id)))
            .unwrap();
    }
    let mut csv = csv::Writer::from_writer(Vec::new());
    // role -> "test-<mode>" -> per-scenario scores
    let mut means = std::collections::BTreeMap::<(&str, String), Vec<f64>>::new();
    for role in ["a", "b", "soe"] {
        for mode in [AgentMode::NonReactive, AgentMode::Reactive] {
            let mut set = TraceSet {
                version: TRACE_VERSION,
                policy: policy(role).into(),
                split: "test".into(),
                traces: vec![],
            };
            for s in &scen {
                let log = simulate(s, planner(role).as_mut(), &SimConfig::nuplan(mode));
                let sc = soe_metrics::score_scenario(&log, s, &MapIndex::new(&s.map));
                let row = soe_metrics::ScoreRow::from(&sc);
                csv.serialize(ScoreCsvRow::of(PLANNER, policy(role), "test", mode.short(), &row))
                    .unwrap();
                means.entry((role, format!("test-{}", mode.short()))).or_default().push(sc.score);
                set.traces.push(Trace::from_log(&log, policy(role)));
            }
            if traces {
                let suffix = if mode == AgentMode::Reactive { "-r" } else { "" };
                let f = format!("{role}{suffix}.json");
                set.write(&dir.join("traces").join(PLANNER).join(f)).unwrap();
            }
        }
    }
    std::fs::write(dir.join("scores.csv"), csv.into_inner().unwrap()).unwrap();
    let mean = |role: &str, key: &str| {
        let v = &means[&(role, key.to_string())];
        v.iter().sum::<f64>() / v.len() as f64
    };
    let row = |kind: &str, role: &str| TableRow {
        kind: kind.into(),
        planner: policy(role).into(),
        scores: [("test-nr", mean(role, "test-nr")), ("test-r", mean(role, "test-r"))]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
        ms_per_step: None,
    };
    let (fa, fb, fs) = (mean("a", "test-nr"), mean("b", "test-nr"), mean("soe", "test-nr"));
    let matrix = vec![vec![fa, fs], vec![(fs + fb) / 2.0, fb]];
    let diag = (fa + fb) / 2.0;
    let lambda = (fs + (fs + fb) / 2.0) / 2.0 - diag;
    let ci = |v: f64| Interval { lo: v - 0.0123, hi: v + 0.0456, level: 0.95 };
    let theta01 = fs - fa.max(fb);
    let theta10 = (fs + fb) / 2.0 - fa.max(fb);
    let stats = MatrixStats {
        lambda,
        lambda_ci: Some(ci(lambda)),
        pairs: vec![
            PairStat { a: 0, b: 1, score: fs, theta: theta01, theta_ci: Some(ci(theta01)) },
            PairStat {
                a: 1,
                b: 0,
                score: (fs + fb) / 2.0,
                theta: theta10,
                theta_ci: Some(ci(theta10)),
            },
        ],
        best: 0,
        better_expert: if fa >= fb { 0 } else { 1 },
        best_vs_better_expert: Some(PairedTest {
            n: scen.len(),
            mean_diff: theta01,
            ci: ci(theta01),
            p_value: 0.5,
            wins: 1,
            losses: 1,
            ties: 2,
        }),
    };
    let names = vec![A.to_string(), B.to_string()];
    let triples = vec![
        TripleRow { experts: vec![A.into(), B.into(), SOE.into()], score: fs, theta: theta01 },
        TripleRow {
            experts: vec![B.into(), A.into(), SOE.into()],
            score: (fs + fb) / 2.0,
            theta: theta10,
        },
    ];
    let ablation = Ablation {
        names: vec!["raster-s0e1".into(), "raster-s0e2".into()],
        matrix: matrix.clone(),
        stats: stats.clone(),
    };
    let robustness = Robustness {
        train_val_choice: (A.into(), B.into()),
        train_val_score: fs,
        test_score_train_val_selected: fs * 0.98,
        val_choice: (B.into(), A.into()),
        test_score_val_selected: (fs + fb) / 2.0,
        train_val_names: names.clone(),
        train_val_matrix: matrix.clone(),
    };
    let families: std::collections::BTreeMap<String, f64> =
        scen.iter().map(|s| (s.scenario_type.name().to_string(), fa * 0.5)).collect();
    let epoch = |epoch: usize, loss: f64, ols: f64, cl: f64| EpochRow {
        epoch,
        train_loss: loss,
        val_loss: loss,
        val_ade: loss,
        val_ols: ols,
        cl_select: cl,
        cl_other: None,
        val_nr: None,
        val_r: None,
    };
    let fail_row =
        |set: &str, scenarios: usize, soe_fails: usize, a: f64, b: f64, s: f64| FailureRow {
            set: set.into(),
            scenarios,
            soe_fails,
            mean_a: a,
            mean_b: b,
            mean_soe: s,
            ids: vec![],
        };
    let mut config = PipelineConfig::profile("tiny").unwrap();
    config.select_split = "test".into();
    config.test_splits = vec!["test".into()];
    config.baselines = vec!["log".into()];
    config.transfer_split = None;
    let planner_results = PlannerResults {
        runs: vec![
            RunResult {
                seed: 0,
                best: A.into(),
                epochs: vec![epoch(1, 1.0, fa * 0.9, fa * 0.8), epoch(2, 0.5, fa * 0.95, fa)],
            },
            RunResult { seed: 1, best: B.into(), epochs: vec![epoch(1, 1.0, fb * 0.9, fb)] },
        ],
        models: names.clone(),
        select_split: "test".into(),
        select_mode: "nr".into(),
        matrix: matrix.clone(),
        stats,
        chosen: SOE.into(),
        single_best: if fa >= fb { A } else { B }.into(),
        table: vec![row("soe", "soe"), row("expert a", "a"), row("expert b", "b")],
        per_family: [(A.to_string(), families.clone()), (B.to_string(), families)]
            .into_iter()
            .collect(),
        seed_failure_overlap: vec![vec![1.0, 0.25], vec![0.25, 1.0]],
        failure_sets: vec![FailureTable {
            split: "test".into(),
            mode: "nr".into(),
            table: FailureSets {
                rows: vec![
                    fail_row("both", 1, 1, 0.0, 0.0, 0.0),
                    fail_row("neither", scen.len() - 1, 0, fa, fb, fs),
                ],
            },
        }],
        n_sweep: vec![
            SweepRow { n: 2, score: fs, theta: theta01, lambda: None },
            SweepRow { n: 3, score: fs * 0.99, theta: theta01 - 0.01, lambda: None },
        ],
        triples: Some(triples),
        ablation: Some(ablation),
        robustness: Some(robustness),
        transfer: None,
    };
    let mut results = Results::new("fixture", "0123abcd", "builder", config);
    results.planners.insert(PLANNER.into(), planner_results);
    let mut baseline = row("rule-based", "b");
    baseline.planner = "log".into();
    results.baselines = vec![baseline];
    std::fs::write(dir.join("results.json"), serde_json::to_string_pretty(&results).unwrap())
        .unwrap();
    let timings = json!({PLANNER: {A: 0.5, B: 0.25, SOE: 0.375}, "baselines": {"log": 0.25}});
    std::fs::write(dir.join("timings.json"), timings.to_string()).unwrap();
    scen
}
