//! Scoring one 150-step scenario with 50 agents (target: under 1 ms on one core; run with
//! `RAYON_NUM_THREADS=1 cargo bench -p soe-metrics`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use soe_planners::LogReplayPlanner;
use soe_scenario::{AgentMode, MapIndex, builder};
use soe_sim::{EgoController, SimConfig, simulate};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let scenario = builder::busy_road_scenario(50);
    let map = MapIndex::new(&scenario.map);
    let cfg = SimConfig {
        controller: EgoController::PerfectTracking,
        ..SimConfig::nuplan(AgentMode::NonReactive)
    };
    let log = simulate(&scenario, &mut LogReplayPlanner, &cfg);
    assert_eq!(log.steps.len(), 149);
    assert!(log.steps.iter().all(|s| s.agents.len() == 50));
    c.bench_function("score_scenario busy_road(50) log replay", |b| {
        b.iter(|| soe_metrics::score_scenario(black_box(&log), &scenario, &map))
    });
    let reactive = simulate(
        &scenario,
        &mut LogReplayPlanner,
        &SimConfig { mode: AgentMode::Reactive, ..cfg.clone() },
    );
    c.bench_function("score_scenario busy_road(50) log replay, IDM agents", |b| {
        b.iter(|| soe_metrics::score_scenario(black_box(&reactive), &scenario, &map))
    });
    c.bench_function("open_loop_score busy_road(50)", |b| {
        b.iter(|| soe_metrics::open_loop_score(black_box(&log), &scenario))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
