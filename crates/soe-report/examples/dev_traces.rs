//! Development traces for a run folder whose pipeline did not write any: simulates IDM
//! ("a"), log replay ("b") and SoE of the two ("soe") on `RUN/data/test` in CL-NR and writes
//! `RUN/traces/<planner>/{a,b,soe}.json` for every planner of results.json. The policies are
//! stand-ins (named as they are, so the report notes the mismatch): for checking the report's
//! animations and timing before the pipeline's traces stage exists.
//!
//! `cargo run --release -p soe-report --example dev_traces -- runs/default`
#![allow(clippy::unwrap_used, clippy::expect_used)] // a development tool

use rayon::prelude::*;
use soe_compose::{Schedule, SoePlanner};
use soe_planners::{IdmPlanner, LogReplayPlanner};
use soe_report::results::Results;
use soe_report::trace::{TRACE_VERSION, Trace, TraceSet};
use soe_scenario::{AgentMode, MapIndex};
use soe_sim::{Episode, Planner, SimConfig, simulate_batch};
use std::path::PathBuf;

fn main() {
    let run = PathBuf::from(std::env::args().nth(1).expect("usage: dev_traces RUN_DIR"));
    let results = Results::read(&run.join("results.json")).unwrap();
    let mut files: Vec<PathBuf> = std::fs::read_dir(run.join("data/test"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    files.sort();
    let scen: Vec<_> = files.par_iter().map(|p| soe_scenario::load_scenario(p).unwrap()).collect();
    let maps: Vec<MapIndex> = scen.par_iter().map(|s| MapIndex::new(&s.map)).collect();
    let eps: Vec<Episode<'_>> =
        scen.iter().zip(&maps).map(|(scenario, map)| Episode { scenario, map }).collect();
    let cfg = SimConfig::nuplan(AgentMode::NonReactive);
    let t0 = std::time::Instant::now();
    for role in ["a", "b", "soe"] {
        let (name, mut p): (&str, Box<dyn Planner>) = match role {
            "a" => ("idm", Box::new(IdmPlanner::default())),
            "b" => ("log", Box::new(LogReplayPlanner)),
            _ => (
                "soe[idm,log]p2",
                Box::new(
                    SoePlanner::new(
                        "soe[idm,log]p2",
                        vec![Box::new(IdmPlanner::default()), Box::new(LogReplayPlanner)],
                        Schedule::period(2),
                    )
                    .unwrap(),
                ),
            ),
        };
        let logs = simulate_batch(&eps, p.as_mut(), &cfg);
        let set = TraceSet {
            version: TRACE_VERSION,
            policy: name.into(),
            split: "test".into(),
            traces: logs.iter().map(|l| Trace::from_log(l, name)).collect(),
        };
        for planner in results.planners.keys() {
            set.write(&run.join("traces").join(planner).join(format!("{role}.json"))).unwrap();
        }
    }
    eprintln!("{} scenarios x 3 policies in {:.1} s", scen.len(), t0.elapsed().as_secs_f64());
}
