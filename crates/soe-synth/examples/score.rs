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
    // Optional family filter (third argument): only that family's jobs, in parallel.
    let scenarios = match args.get(3) {
        Some(f) => {
            use rayon::prelude::*;
            let jobs: Vec<_> = soe_synth::generate::split_jobs(&cfg, split)
                .into_iter()
                .filter(|(t, _)| t.name() == f.as_str())
                .collect();
            jobs.par_iter()
                .map(|&(t, i)| soe_synth::generate::generate_one(&cfg, split, t, i).unwrap())
                .collect()
        }
        None => generate_split(&cfg, split).unwrap(),
    };
    if std::env::var_os("SCORE_VERBOSE").is_some() {
        for s in &scenarios {
            let w = &s.ego[s.t0_index..];
            let vmin = w.iter().map(|e| e.vx).fold(f64::INFINITY, f64::min);
            let (a, b) = (w[0].pose, w[w.len() - 1].pose);
            println!(
                "  {} v0 {:.1} vmin {:.1} vend {:.1} moved {:.0} m, route lanes {:?} stopped {}",
                s.id,
                w[0].vx,
                vmin,
                w[w.len() - 1].vx,
                a.point().distance(b.point()),
                s.route.lanes,
                s.agents
                    .iter()
                    .filter(|a| {
                        let v: Vec<f64> =
                            a.states.iter().flatten().map(|x| x.vx.hypot(x.vy)).collect();
                        v.len() > 20 && v[0] > 4.0 && v[v.len() - 1] < 0.1
                    })
                    .count()
            );
        }
    }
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
                    for c in sc.details.iter().flat_map(|d| &d.collisions).filter(|c| c.at_fault) {
                        let st = &l.steps[c.sample.min(l.steps.len() - 1)];
                        let e = &st.ego;
                        let a = st.agents.iter().find(|a| a.track_id == c.track_id);
                        println!(
                            "    t {:.1} track {} {:?} {:?} ego v {:.2} agent {:?}",
                            c.timestamp_us as f64 * 1e-6,
                            c.track_id,
                            c.agent_type,
                            c.collision_type,
                            e.vx,
                            a.map(|a| (a.pose, a.vx, a.vy))
                        );
                    }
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
