//! A small pipeline run built in code for the report's tests (and the dev_traces example):
//! builder scenarios simulated with IDM (expert a), log replay (expert b) and SoE of the two,
//! scored with soe-metrics; results.json's aggregates are means of those scores, its other
//! numbers derived from them, so that the tests compare the page with computed values. The
//! run has traces of both modes and the three `--with` experiments (triples, ablation,
//! robustness), their numbers derived from the same scores.
#![allow(clippy::unwrap_used, dead_code)]

use serde_json::{Value, json};
use soe_compose::{Schedule, SoePlanner};
use soe_planners::{IdmPlanner, LogReplayPlanner};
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
    let mut csv = String::from(
        "planner,policy,split,mode,scenario,family,score,sim_failed,sim_failure_reason\n",
    );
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
                csv += &format!(
                    "{PLANNER},\"{}\",test,{},{},{},{},{},\n",
                    policy(role),
                    mode.short(),
                    s.id,
                    s.scenario_type.name(),
                    sc.score,
                    log.failure.is_some()
                );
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
    std::fs::write(dir.join("scores.csv"), csv).unwrap();
    let mean = |role: &str, key: &str| {
        let v = &means[&(role, key.to_string())];
        v.iter().sum::<f64>() / v.len() as f64
    };
    let row = |kind: &str, role: &str| {
        json!({"kind": kind, "planner": policy(role),
               "scores": {"test-nr": mean(role, "test-nr"), "test-r": mean(role, "test-r")}})
    };
    let (fa, fb, fs) = (mean("a", "test-nr"), mean("b", "test-nr"), mean("soe", "test-nr"));
    let matrix = vec![vec![fa, fs], vec![(fs + fb) / 2.0, fb]];
    let diag = (fa + fb) / 2.0;
    let lambda = (fs + (fs + fb) / 2.0) / 2.0 - diag;
    let ci = |v: f64| json!({"lo": v - 0.0123, "hi": v + 0.0456, "level": 0.95});
    let theta01 = fs - fa.max(fb);
    let theta10 = (fs + fb) / 2.0 - fa.max(fb);
    let stats = json!({"lambda": lambda, "lambda_ci": ci(lambda),
                      "pairs": [{"a": 0, "b": 1, "score": fs, "theta": theta01, "theta_ci": ci(theta01)},
                                {"a": 1, "b": 0, "score": (fs + fb) / 2.0, "theta": theta10, "theta_ci": ci(theta10)}],
                      "best": 0, "better_expert": if fa >= fb { 0 } else { 1 },
                      "best_vs_better_expert": {"n": scen.len(), "mean_diff": theta01, "ci": ci(theta01), "p_value": 0.5, "wins": 1, "losses": 1, "ties": 2}});
    let triples = json!([
        {"experts": [A, B, SOE], "score": fs, "theta": theta01},
        {"experts": [B, A, SOE], "score": (fs + fb) / 2.0, "theta": theta10}]);
    let ablation =
        json!({"names": ["raster-s0e1", "raster-s0e2"], "matrix": matrix, "stats": stats});
    let robustness = json!({"train_val_choice": [A, B], "train_val_score": fs,
        "test_score_train_val_selected": fs * 0.98, "val_choice": [B, A],
        "test_score_val_selected": (fs + fb) / 2.0, "train_val_names": [A, B], "train_val_matrix": matrix});
    let families: Value = scen
        .iter()
        .map(|s| (s.scenario_type.name().to_string(), json!(fa * 0.5)))
        .collect::<serde_json::Map<_, _>>()
        .into();
    let results = json!({
        "schema": "soe-results", "version": 1, "profile": "fixture", "world_hash": "0123abcd",
        "generator_version": "builder",
        "config": {"seeds": 2, "select_split": "test", "select_mode": "nr", "period": 2, "curve_seeds": 0,
                   "test_splits": ["test"], "baselines": ["log"], "n_sweep": [2, 3]},
        "planners": {PLANNER: {
            "runs": [
                {"seed": 0, "best": A, "epochs": [
                    {"epoch": 1, "train_loss": 1.0, "val_loss": 1.0, "val_ade": 1.0, "val_ols": fa * 0.9, "cl_select": fa * 0.8, "cl_other": null},
                    {"epoch": 2, "train_loss": 0.5, "val_loss": 0.5, "val_ade": 0.5, "val_ols": fa * 0.95, "cl_select": fa, "cl_other": null}]},
                {"seed": 1, "best": B, "epochs": [
                    {"epoch": 1, "train_loss": 1.0, "val_loss": 1.0, "val_ade": 1.0, "val_ols": fb * 0.9, "cl_select": fb, "cl_other": null}]}],
            "models": [A, B], "select_split": "test", "select_mode": "nr",
            "matrix": matrix,
            "stats": stats,
            "chosen": SOE, "single_best": if fa >= fb { A } else { B },
            "table": [row("soe", "soe"), row("expert a", "a"), row("expert b", "b")],
            "per_family": {A: families.clone(), B: families},
            "seed_failure_overlap": [[1.0, 0.25], [0.25, 1.0]],
            "failure_sets": [{"split": "test", "mode": "nr", "table": {"rows": [
                {"set": "both", "scenarios": 1, "soe_fails": 1, "mean_a": 0.0, "mean_b": 0.0, "mean_soe": 0.0, "ids": []},
                {"set": "neither", "scenarios": scen.len() - 1, "soe_fails": 0, "mean_a": fa, "mean_b": fb, "mean_soe": fs, "ids": []}]}}],
            "n_sweep": [{"n": 2, "score": fs, "theta": theta01, "lambda": null}, {"n": 3, "score": fs * 0.99, "theta": theta01 - 0.01, "lambda": null}],
            "triples": triples, "ablation": ablation, "robustness": robustness
        }},
        "baselines": [{"kind": "rule-based", "planner": "log", "scores": {"test-nr": fb, "test-r": mean("b", "test-r")}}]
    });
    std::fs::write(dir.join("results.json"), serde_json::to_string_pretty(&results).unwrap())
        .unwrap();
    let timings = json!({PLANNER: {A: 0.5, B: 0.25, SOE: 0.375}, "baselines": {"log": 0.25}});
    std::fs::write(dir.join("timings.json"), timings.to_string()).unwrap();
    scen
}
