//! The road network as the world drives it: the map index, the signal plan, and what is
//! precomputed once per map: which connectors conflict and who yields, where each lane
//! crosses each crosswalk.

use super::signals::SignalPlan;
use crate::maps::SynthMap;
use soe_scenario::geometry::{Point, distance_to_polygon};
use soe_scenario::{LaneId, LightStatus, MapIndex, SegIdx, TurnType};
use std::collections::BTreeMap;

/// Centrelines closer than this conflict (two vehicle half widths plus a margin), m.
pub const CONFLICT_DISTANCE: f64 = 2.7;

/// Two connectors whose vehicles could meet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conflict {
    /// The other connector.
    pub other: SegIdx,
    /// Conflict region on this connector (arc lengths).
    pub s_in: f64,
    /// End of the region on this connector.
    pub s_out: f64,
    /// Region start on the other connector.
    pub o_in: f64,
    /// Region end on the other connector.
    pub o_out: f64,
    /// Whether vehicles on this connector must yield to the other's.
    pub yields: bool,
}

/// Where a segment's centreline crosses a crosswalk (widened by a vehicle half width).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Index into [`SynthMap::crosswalks`].
    pub crosswalk: usize,
    /// Entry arc length on the segment.
    pub s_in: f64,
    /// Exit arc length on the segment.
    pub s_out: f64,
}

/// The network.
#[derive(Debug)]
pub struct Net {
    /// The map and its metadata.
    pub smap: SynthMap,
    /// Spatial index (segment indices are the world's lane handles).
    pub index: MapIndex,
    /// Signal plan.
    pub plan: SignalPlan,
    /// Signal group of each segment (connectors with lights only).
    pub group: Vec<Option<u32>>,
    /// Conflicts of each segment.
    pub conflicts: Vec<Vec<Conflict>>,
    /// Crosswalk crossings of each segment.
    pub crossings: Vec<Vec<Crossing>>,
    /// Whether a segment is a connector inside a junction (do not stop inside it).
    pub in_junction: Vec<bool>,
}

fn sample(pts: &[Point], cum: &[f64], step: f64) -> Vec<(f64, Point)> {
    let total = cum.last().copied().unwrap_or(0.0);
    let n = (total / step).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| {
            let s = total * i as f64 / n as f64;
            (s, soe_scenario::geometry::interpolate_polyline(pts, cum, s).point())
        })
        .collect()
}

impl Net {
    /// Indexes the map and precomputes conflicts and crossings.
    pub fn new(smap: SynthMap, plan: SignalPlan) -> Self {
        let index = MapIndex::new(&smap.map);
        let n = index.segments.len();
        let by_id: BTreeMap<LaneId, SegIdx> =
            index.segments.iter().enumerate().map(|(i, s)| (s.id, i)).collect();
        let mut group = vec![None; n];
        let mut in_junction = vec![false; n];
        for c in &smap.map.lane_connectors {
            if let Some(&i) = by_id.get(&c.id) {
                group[i] = if c.has_traffic_light { c.signal_group } else { None };
                in_junction[i] = c.intersection.is_some();
            }
        }
        let yields: Vec<(SegIdx, SegIdx)> = smap
            .yields
            .iter()
            .filter_map(|(a, b)| Some((*by_id.get(a)?, *by_id.get(b)?)))
            .collect();
        let connectors: Vec<SegIdx> = (0..n).filter(|&i| index.segments[i].is_connector).collect();
        let samples: BTreeMap<SegIdx, Vec<(f64, Point)>> = connectors
            .iter()
            .map(|&i| (i, sample(&index.segments[i].centerline, &index.segments[i].cum, 0.5)))
            .collect();
        let mut conflicts = vec![Vec::new(); n];
        for &a in &connectors {
            for &b in &connectors {
                if a == b {
                    continue;
                }
                let (sa, sb) = (&index.segments[a], &index.segments[b]);
                if sa.predecessors.iter().any(|p| sb.predecessors.contains(p)) {
                    continue; // diverging from one lane: they follow each other
                }
                let region = |xs: &[(f64, Point)], other: &[Point]| {
                    let hits: Vec<f64> = xs
                        .iter()
                        .filter(|(_, p)| {
                            soe_scenario::geometry::distance_to_polyline(other, *p)
                                < CONFLICT_DISTANCE
                        })
                        .map(|(s, _)| *s)
                        .collect();
                    Some((*hits.first()?, *hits.last()?))
                };
                let Some((s_in, s_out)) = region(&samples[&a], &sb.centerline) else { continue };
                let Some((o_in, o_out)) = region(&samples[&b], &sa.centerline) else { continue };
                let explicit = yields.contains(&(a, b));
                let same_group = group[a].is_some() && group[a] == group[b];
                let left_vs_other =
                    sa.turn_type == TurnType::Left && sb.turn_type != TurnType::Left;
                conflicts[a].push(Conflict {
                    other: b,
                    s_in,
                    s_out,
                    o_in,
                    o_out,
                    yields: explicit || (same_group && left_vs_other),
                });
            }
        }
        let mut crossings = vec![Vec::new(); n];
        for (i, seg) in index.segments.iter().enumerate() {
            for (k, cw) in smap.crosswalks.iter().enumerate() {
                let inside: Vec<f64> = sample(&seg.centerline, &seg.cum, 0.5)
                    .into_iter()
                    .filter(|(_, p)| distance_to_polygon(&cw.polygon, *p) < 1.3)
                    .map(|(s, _)| s)
                    .collect();
                if let (Some(&s_in), Some(&s_out)) = (inside.first(), inside.last()) {
                    crossings[i].push(Crossing { crosswalk: k, s_in, s_out });
                }
            }
        }
        Self { smap, index, plan, group, conflicts, crossings, in_junction }
    }

    /// Whether drivers on `other` yield to drivers on `seg` where the two conflict.
    pub fn yields_to(&self, other: SegIdx, seg: SegIdx) -> bool {
        self.conflicts[other].iter().any(|c| c.other == seg && c.yields)
    }

    /// The light a segment shows at time `t` (`None` without a light).
    pub fn light(&self, seg: SegIdx, t: f64) -> Option<LightStatus> {
        self.group[seg].map(|g| self.plan.status(g, t))
    }

    /// Speed limit of a segment (10 m/s when the map has none).
    pub fn limit(&self, seg: SegIdx) -> f64 {
        self.index.segments[seg].speed_limit.unwrap_or(10.0)
    }

    /// The segment index of a lane id.
    pub fn seg(&self, id: LaneId) -> Option<SegIdx> {
        self.index.seg_idx(id)
    }
}
