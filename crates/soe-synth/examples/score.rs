//! Scores log replay (the expert), IDM and PDM-Closed-like on a generated split with nuPlan's
//! closed-loop score, per family, in both agent modes (development aid for checking that the
//! expert scores near the top and the planners do not).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use soe_metrics::score_scenario;
use soe_planners::{IdmPlanner, LogReplayPlanner, PdmClosedPlanner};
use soe_scenario::{AgentMode, MapIndex, ScenarioType};
use soe_sim::{Episode, Planner, SimConfig, simulate_batch};
use soe_synth::{Split, SynthConfig, generate_split};
use std::collections::BTreeMap;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let profile = args.get(1).map_or("tiny", |s| s.as_str());
    let split = args.get(2).and_then(|s| Split::from_name(s)).unwrap_or(Split::Val);
    let cfg = SynthConfig::profile(profile).unwrap();
    let scenarios = generate_split(&cfg, split).unwrap();
    let maps: Vec<MapIndex> = scenarios.iter().map(|s| MapIndex::new(&s.map)).collect();
    let eps: Vec<Episode<'_>> =
        scenarios.iter().zip(&maps).map(|(scenario, map)| Episode { scenario, map }).collect();
    let planners: Vec<Box<dyn Planner>> = vec![
        Box::new(LogReplayPlanner),
        Box::new(IdmPlanner::default()),
        Box::new(PdmClosedPlanner::default()),
    ];
    for mut p in planners {
        for mode in [AgentMode::NonReactive, AgentMode::Reactive] {
            let logs = simulate_batch(&eps, p.as_mut(), &SimConfig::nuplan(mode));
            let mut per: BTreeMap<ScenarioType, Vec<f64>> = BTreeMap::new();
            let mut flags = BTreeMap::new();
            for ((s, l), m) in scenarios.iter().zip(&logs).zip(&maps) {
                let sc = score_scenario(l, s, m);
                per.entry(s.scenario_type).or_default().push(sc.score);
                for (name, v) in [
                    ("collision", sc.no_ego_at_fault_collisions),
                    ("drivable", sc.drivable_area_compliance),
                    ("direction", sc.driving_direction_compliance),
                    ("progress", sc.ego_is_making_progress),
                    ("ttc", sc.time_to_collision_within_bound),
                    ("comfort", sc.ego_is_comfortable),
                ] {
                    if v < 1.0 {
                        *flags.entry(name).or_insert(0) += 1;
                    }
                }
                if std::env::var_os("SCORE_VERBOSE").is_some() && sc.score < 0.8 {
                    println!("  {} {:?} {:.3} {:?}", s.id, mode, sc.score, sc.flags);
                }
            }
            let all: Vec<f64> = per.values().flatten().copied().collect();
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
            println!(
                "{:5} {:?}: CLS {:.3}  below-1 counts {:?}",
                p.name(),
                mode,
                mean(&all),
                flags
            );
            for (t, v) in &per {
                println!("    {:55} {:.3}", t.name(), mean(v));
            }
        }
    }
}
