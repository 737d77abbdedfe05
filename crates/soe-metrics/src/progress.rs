//! `ego_progress_along_expert_route` and `ego_is_making_progress`
//! (`ego_progress_along_expert_route.py`, `ego_is_making_progress.py`).
//!
//! The expert route is the roadblock sequence the expert's centres pass through (all N
//! expert iterations); progress is measured per frame along the baseline of each roadblock's
//! first lane, walking forward through the route when a pose leaves the current roadblock,
//! exactly as `PerFrameProgressAlongRouteComputer` does (including its bookkeeping of skipped
//! roadblocks). The ratio floors both totals at the progress threshold (2 m).

use crate::mapq::MapQuery;
use crate::route::{RouteNode, get_route, roadblock_route, route_simplified};
use crate::stats::{StatType, Statistic};
use serde::{Deserialize, Serialize};
use soe_scenario::Point;

/// `PerFrameProgressAlongRouteComputer` over a roadblock route (non-empty).
struct FrameProgress<'q, 'm> {
    mq: &'q MapQuery<'m>,
    nodes: &'q [RouteNode],
    curr: usize,
    prev_s: f64,
    next: Option<usize>,
    skipped: Option<usize>,
}

impl FrameProgress<'_, '_> {
    fn contains(&self, n: usize, p: Point) -> bool {
        self.mq.roadblock_contains(self.nodes[n].roadblock, p)
    }
    fn project(&self, n: usize, p: Point) -> f64 {
        self.mq.project(self.nodes[n].baseline, p)
    }
    fn first_point(&self, n: usize) -> Point {
        self.mq.map().segments[self.nodes[n].baseline].centerline[0]
    }
    fn last_point(&self, n: usize) -> Point {
        let c = &self.mq.map().segments[self.nodes[n].baseline].centerline;
        c[c.len() - 1]
    }
    fn next_of(&self, n: usize) -> Option<usize> {
        (n + 1 < self.nodes.len()).then_some(n + 1)
    }

    fn skipped_progress(&mut self) -> f64 {
        let Some(next) = self.next else { return 0.0 };
        let prev_last = self.last_point(self.skipped.unwrap_or(self.curr));
        self.skipped = Some(next);
        let skipped_start = self.project(next, prev_last);
        let Some(after) = self.next_of(next) else { return 0.0 };
        self.next = Some(after);
        let next_first = self.first_point(after);
        self.project(next, next_first) - skipped_start
    }

    fn progress_including_skipped(&mut self, p: Point, skipped: f64) -> f64 {
        let Some(next) = self.next else { return 0.0 };
        let in_prev = self.mq.length(self.nodes[self.curr].baseline) - self.prev_s;
        let prev_last = self.last_point(self.curr);
        self.curr = next;
        let s = self.project(next, p);
        let last_s = self.project(next, prev_last);
        self.prev_s = s;
        in_prev + (s - last_s) + skipped
    }

    fn multi_block(&mut self, p: Point) -> f64 {
        let mut skipped = 0.0;
        self.next = self.next_of(self.curr);
        self.skipped = None;
        while let Some(n) = self.next {
            if self.contains(n, p) {
                return self.progress_including_skipped(p, skipped);
            }
            if self.next_of(n).is_none() {
                break;
            }
            skipped += self.skipped_progress();
        }
        0.0
    }

    fn run(mut self, poses: &[Point]) -> Vec<f64> {
        let mut out = Vec::with_capacity(poses.len());
        out.push(0.0);
        let Some(&p0) = poses.first() else { return Vec::new() };
        self.prev_s = self.project(self.curr, p0);
        for &p in &poses[1..] {
            if self.contains(self.curr, p) {
                let s = self.project(self.curr, p);
                out.push(s - self.prev_s);
                self.prev_s = s;
            } else {
                let m = self.multi_block(p);
                out.push(m);
            }
        }
        out
    }
}

/// Per-frame progress of `poses` along a roadblock route (first entry 0).
pub fn per_frame_progress(mq: &MapQuery<'_>, nodes: &[RouteNode], poses: &[Point]) -> Vec<f64> {
    if nodes.is_empty() {
        return vec![0.0; poses.len()];
    }
    FrameProgress { mq, nodes, curr: 0, prev_s: 0.0, next: None, skipped: None }.run(poses)
}

/// `ego_progress_along_expert_route`'s result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProgressResult {
    /// The expert's roadblock route (empty: no lane could be assigned to the expert).
    pub route: Vec<RouteNode>,
    /// Per-frame ego progress, m.
    pub ego_per_frame: Vec<f64>,
    /// Total ego progress, m.
    pub ego_progress: f64,
    /// Total expert progress, m.
    pub expert_progress: f64,
    /// The score: 0 below -threshold, else min(1, max(ego, thr) / max(expert, thr)); 1
    /// without an expert route.
    pub ratio: f64,
}

impl ProgressResult {
    /// Without a route: VALUE 0, RATIO 1; else VALUE expert, VALUE ego, RATIO.
    pub fn statistics(&self) -> Vec<Statistic> {
        if self.route.is_empty() {
            return vec![
                Statistic::new(StatType::Value, 0.0),
                Statistic::new(StatType::Ratio, 1.0),
            ];
        }
        vec![
            Statistic::new(StatType::Value, self.expert_progress),
            Statistic::new(StatType::Value, self.ego_progress),
            Statistic::new(StatType::Ratio, self.ratio),
        ]
    }
}

/// The ratio rule from two totals.
pub fn progress_ratio(ego: f64, expert: f64, threshold: f64) -> f64 {
    if ego < -threshold { 0.0 } else { (ego.max(threshold) / expert.max(threshold)).min(1.0) }
}

/// `ego_progress_along_expert_route` from ego centres (N-1) and expert centres (N).
pub fn ego_progress_along_expert_route(
    mq: &MapQuery<'_>,
    ego_centres: &[Point],
    expert_centres: &[Point],
    threshold: f64,
    jitter_radius: f64,
) -> ProgressResult {
    let expert_route = get_route(mq, expert_centres, jitter_radius);
    let nodes = roadblock_route(mq, &route_simplified(&expert_route));
    if nodes.is_empty() {
        return ProgressResult {
            route: nodes,
            ego_per_frame: vec![0.0; ego_centres.len()],
            ego_progress: 0.0,
            expert_progress: 0.0,
            ratio: 1.0,
        };
    }
    let ego_per_frame = per_frame_progress(mq, &nodes, ego_centres);
    let ego_progress: f64 = ego_per_frame.iter().sum();
    let expert_progress: f64 = per_frame_progress(mq, &nodes, expert_centres).iter().sum();
    ProgressResult {
        route: nodes,
        ego_per_frame,
        ego_progress,
        expert_progress,
        ratio: progress_ratio(ego_progress, expert_progress, threshold),
    }
}

/// `ego_is_making_progress`: 1 when the ratio reaches `min_ratio`.
pub fn ego_is_making_progress(ratio: f64, min_ratio: f64) -> f64 {
    if ratio >= min_ratio { 1.0 } else { 0.0 }
}
