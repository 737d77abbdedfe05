//! MapIndex build and query times on a synthetic 50 x 50 street grid: 5000 lanes, 7350 lane
//! connectors, 2500 crosswalks and drivable-area squares (the generator of the tests).
//!
//! `cargo bench -p soe-scenario --bench index` (add `-- --quick` for a fast run).

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "../tests/common/mod.rs"]
mod common;

use common::{Rng, grid_map};
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec2;
use soe_scenario::{Layer, MapIndex};
use std::hint::black_box;

const GRID: usize = 50;

/// 1024 query points: half uniform over the map, half within 3 m of a lane's centreline.
fn query_points(idx: &MapIndex) -> Vec<DVec2> {
    let extent = GRID as f64 * common::GRID_BLOCK;
    let mut rng = Rng(17);
    (0..1024)
        .map(|k| {
            if k % 2 == 0 {
                rng.point(DVec2::splat(-20.0), DVec2::splat(extent + 20.0))
            } else {
                let s = &idx.segments[(rng.next_u64() % idx.segments.len() as u64) as usize];
                let v = (rng.next_u64() % (s.centerline.len() as u64 - 1)) as usize;
                let (a, b) = (s.centerline[v], s.centerline[v + 1]);
                a + (b - a) * rng.uniform(0.0, 1.0)
                    + DVec2::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0))
            }
        })
        .collect()
}

fn bench_index(c: &mut Criterion) {
    let map = grid_map(GRID);
    assert_eq!(map.lanes.len(), 5000);

    let mut g = c.benchmark_group("map_index");
    g.sample_size(10);
    g.bench_function("build_5000_lanes", |b| b.iter(|| MapIndex::new(black_box(&map))));
    g.finish();

    let idx = MapIndex::new(&map);
    let pts = query_points(&idx);
    let mut g = c.benchmark_group("map_index_query");
    let mut k = 0usize;
    let mut next = move || {
        k = (k + 1) & 1023;
        k
    };
    g.bench_function("containing_lane", |b| {
        b.iter(|| idx.containing(Layer::Lane, black_box(pts[next()])))
    });
    g.bench_function("nearest_segment", |b| b.iter(|| idx.nearest_segment(black_box(pts[next()]))));
    g.bench_function("within_radius_lane_50m", |b| {
        b.iter(|| idx.within_radius(Layer::Lane, black_box(pts[next()]), 50.0))
    });
    g.bench_function("is_drivable", |b| b.iter(|| idx.is_drivable(black_box(pts[next()]))));
    g.finish();
}

criterion_group!(benches, bench_index);
criterion_main!(benches);
