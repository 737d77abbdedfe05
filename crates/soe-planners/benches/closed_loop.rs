//! Closed-loop cost with the IDM planner: one simulation step and one whole 15 s scenario
//! (149 planner calls), non-reactive and reactive, on a 3-lane road with 30 vehicles.
//! Run single-threaded for the per-core numbers: `RAYON_NUM_THREADS=1 cargo bench -p soe-planners`.

use criterion::{Criterion, criterion_group, criterion_main};
use soe_planners::{IdmPlanner, PdmClosedPlanner};
use soe_scenario::{AgentMode, MapIndex, builder};
use soe_sim::{Episode, SimConfig, simulate_batch};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let scenario = builder::busy_road_scenario(30);
    let map = MapIndex::new(&scenario.map);
    let ep = [Episode { scenario: &scenario, map: &map }];
    for (mode, tag) in [(AgentMode::NonReactive, "nr"), (AgentMode::Reactive, "r")] {
        let cfg = SimConfig::nuplan(mode);
        c.bench_function(&format!("scenario_150_steps_idm_{tag}_30_agents"), |b| {
            b.iter(|| black_box(simulate_batch(&ep, &mut IdmPlanner::default(), &cfg)))
        });
        // One step: the whole-scenario cost over its 149 planner calls is the mean step; this
        // measures a two-iteration scenario (set-up + one propagated step) for the fixed costs.
        let mut short = scenario.clone();
        let keep = short.t0_index + 3;
        short.timestamps_us.truncate(keep);
        short.ego.truncate(keep);
        for a in &mut short.agents {
            a.states.truncate(keep);
        }
        let ep1 = [Episode { scenario: &short, map: &map }];
        c.bench_function(&format!("setup_plus_one_step_idm_{tag}_30_agents"), |b| {
            b.iter(|| black_box(simulate_batch(&ep1, &mut IdmPlanner::default(), &cfg)))
        });
    }
    let cfg = SimConfig::nuplan(AgentMode::Reactive);
    let mut g = c.benchmark_group("pdm");
    g.sample_size(10);
    g.bench_function("scenario_150_steps_pdm_r_30_agents", |b| {
        b.iter(|| black_box(simulate_batch(&ep, &mut PdmClosedPlanner::default(), &cfg)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
