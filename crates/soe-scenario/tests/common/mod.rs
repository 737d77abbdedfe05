//! Shared helpers of the integration tests (and the index bench): an independent brute-force
//! geometry, a synthetic grid-map generator and a tiny deterministic RNG.
//!
//! The brute-force functions deliberately do not call `soe_scenario::geometry`: they are the
//! oracle the spatial index is checked against.
#![allow(dead_code)]

use glam::DVec2;
use soe_scenario::{Crosswalk, Lane, LaneConnector, Map, Roadblock, TurnType};

/// splitmix64: deterministic, seedable, good enough for picking test points.
#[derive(Debug, Clone)]
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        soe_scenario::hash::splitmix64(&mut self.0)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
    pub fn point(&mut self, lo: DVec2, hi: DVec2) -> DVec2 {
        DVec2::new(self.uniform(lo.x, hi.x), self.uniform(lo.y, hi.y))
    }
}

// ---------------------------------------------------------------------------------------------
// Brute-force oracle
// ---------------------------------------------------------------------------------------------

/// Even-odd ray casting (ring without closing vertex); a horizontal ray towards +x.
pub fn bf_inside(poly: &[DVec2], p: DVec2) -> bool {
    if poly.len() < 3 {
        return false;
    }
    let mut inside = false;
    for k in 0..poly.len() {
        let a = poly[k];
        let b = poly[(k + 1) % poly.len()];
        let straddles = (a.y > p.y) != (b.y > p.y);
        if straddles {
            let x_cross = a.x + (b.x - a.x) * (p.y - a.y) / (b.y - a.y);
            if p.x < x_cross {
                inside = !inside;
            }
        }
    }
    inside
}

/// Distance from `p` to the segment `[a, b]`.
pub fn bf_seg_dist(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let l2 = ab.x * ab.x + ab.y * ab.y;
    let t =
        if l2 == 0.0 { 0.0 } else { (((p - a).x * ab.x + (p - a).y * ab.y) / l2).clamp(0.0, 1.0) };
    let q = a + ab * t;
    ((p.x - q.x).powi(2) + (p.y - q.y).powi(2)).sqrt()
}

/// Distance from `p` to an open polyline.
pub fn bf_polyline_dist(pts: &[DVec2], p: DVec2) -> f64 {
    if pts.len() == 1 {
        return pts[0].distance(p);
    }
    pts.windows(2).map(|w| bf_seg_dist(p, w[0], w[1])).fold(f64::INFINITY, f64::min)
}

/// Distance from `p` to a polygon: 0 inside, else the distance to its closed ring.
pub fn bf_poly_dist(poly: &[DVec2], p: DVec2) -> f64 {
    if bf_inside(poly, p) {
        return 0.0;
    }
    (0..poly.len())
        .map(|k| bf_seg_dist(p, poly[k], poly[(k + 1) % poly.len()]))
        .fold(f64::INFINITY, f64::min)
}

/// The polygon of a lane as the map defines it: left boundary, then the right one reversed.
pub fn lane_polygon(left: &[DVec2], right: &[DVec2]) -> Vec<DVec2> {
    left.iter().copied().chain(right.iter().rev().copied()).collect()
}

/// Every segment of the map in MapIndex's dense order (lanes, then connectors):
/// (id, is_connector, centreline, polygon).
pub fn bf_segments(map: &Map) -> Vec<(u32, bool, Vec<DVec2>, Vec<DVec2>)> {
    let lanes = map.lanes.iter().map(|l| {
        (l.id, false, l.centerline.clone(), lane_polygon(&l.left_boundary, &l.right_boundary))
    });
    let conns = map.lane_connectors.iter().map(|l| {
        (l.id, true, l.centerline.clone(), lane_polygon(&l.left_boundary, &l.right_boundary))
    });
    lanes.chain(conns).collect()
}

// ---------------------------------------------------------------------------------------------
// Map generators
// ---------------------------------------------------------------------------------------------

/// Offsets a polyline by `d` to its left (vertex normals from the following segment; the last
/// vertex uses the preceding one).
pub fn offset(pts: &[DVec2], d: f64) -> Vec<DVec2> {
    (0..pts.len())
        .map(|i| {
            let dir = if i + 1 < pts.len() { pts[i + 1] - pts[i] } else { pts[i] - pts[i - 1] };
            let n = DVec2::new(-dir.y, dir.x) / dir.length();
            pts[i] + n * d
        })
        .collect()
}

/// Block size of [`grid_map`], metres.
pub const GRID_BLOCK: f64 = 50.0;
/// Half-width of a grid lane, metres.
pub const GRID_HALF_WIDTH: f64 = 1.75;

fn lane(id: u32, centerline: Vec<DVec2>) -> Lane {
    Lane {
        id,
        roadblock: id,
        left_boundary: offset(&centerline, GRID_HALF_WIDTH),
        right_boundary: offset(&centerline, -GRID_HALF_WIDTH),
        centerline,
        speed_limit: Some(13.9),
        successors: vec![],
        predecessors: vec![],
        left_neighbor: None,
        right_neighbor: None,
    }
}

fn connector(id: u32, centerline: Vec<DVec2>, turn_type: TurnType) -> LaneConnector {
    LaneConnector {
        id,
        roadblock: id,
        left_boundary: offset(&centerline, GRID_HALF_WIDTH),
        right_boundary: offset(&centerline, -GRID_HALF_WIDTH),
        centerline,
        speed_limit: Some(8.0),
        successors: vec![],
        predecessors: vec![],
        turn_type,
        has_traffic_light: false,
        signal_group: None,
        stop_lines: vec![],
        intersection: None,
    }
}

/// A synthetic `g` x `g` street grid with `2 g^2` lanes: in block (i, j) an eastbound lane along
/// y = j B (x from i B + 6 to i B + B - 6, 9 vertices with a gentle 0.4 m wiggle) and a
/// northbound one along x = i B; at every interior node a straight connector each way and a
/// left-turn quarter arc of radius 6 m (east to north); a crosswalk and a drivable-area square
/// per node. Every lane and connector has its own roadblock (id = lane id).
pub fn grid_map(g: usize) -> Map {
    let b = GRID_BLOCK;
    let mut lanes = Vec::new();
    let mut conns = Vec::new();
    let mut crosswalks = Vec::new();
    let mut drivable_area = Vec::new();
    let wiggle = |t: f64| 0.4 * (t * std::f64::consts::PI).sin();
    let mut next_id = 1u32;
    let mut id = || {
        let v = next_id;
        next_id += 1;
        v
    };
    for j in 0..g {
        for i in 0..g {
            let (x0, y0) = (i as f64 * b, j as f64 * b);
            let east: Vec<DVec2> = (0..9)
                .map(|k| {
                    let t = k as f64 / 8.0;
                    DVec2::new(x0 + 6.0 + t * (b - 12.0), y0 + wiggle(t))
                })
                .collect();
            let north: Vec<DVec2> = (0..9)
                .map(|k| {
                    let t = k as f64 / 8.0;
                    DVec2::new(x0 - wiggle(t), y0 + 6.0 + t * (b - 12.0))
                })
                .collect();
            lanes.push(lane(id(), east));
            lanes.push(lane(id(), north));
        }
    }
    for j in 0..g {
        for i in 0..g {
            let (x, y) = (i as f64 * b, j as f64 * b);
            if i > 0 {
                conns.push(connector(
                    id(),
                    vec![DVec2::new(x - 6.0, y), DVec2::new(x + 6.0, y)],
                    TurnType::Straight,
                ));
                // Left turn: centre (x - 6, y + 6), radius 6, from heading +x to heading +y.
                let arc = (0..=8)
                    .map(|k| {
                        let a = k as f64 / 8.0 * std::f64::consts::FRAC_PI_2;
                        DVec2::new(x - 6.0 + 6.0 * a.sin(), y + 6.0 - 6.0 * a.cos())
                    })
                    .collect();
                conns.push(connector(id(), arc, TurnType::Left));
            }
            if j > 0 {
                conns.push(connector(
                    id(),
                    vec![DVec2::new(x, y - 6.0), DVec2::new(x, y + 6.0)],
                    TurnType::Straight,
                ));
            }
            let cw = id();
            crosswalks.push(Crosswalk {
                id: cw,
                polygon: vec![
                    DVec2::new(x + 3.0, y - 4.0),
                    DVec2::new(x + 5.0, y - 4.0),
                    DVec2::new(x + 5.0, y + 4.0),
                    DVec2::new(x + 3.0, y + 4.0),
                ],
            });
            drivable_area.push(vec![
                DVec2::new(x - 6.0, y - 6.0),
                DVec2::new(x + 6.0, y - 6.0),
                DVec2::new(x + 6.0, y + 6.0),
                DVec2::new(x - 6.0, y + 6.0),
            ]);
        }
    }
    let roadblocks = lanes
        .iter()
        .map(|l| (l.id, false))
        .chain(conns.iter().map(|c| (c.id, true)))
        .map(|(id, is_connector)| Roadblock {
            id,
            is_connector,
            lanes: vec![id],
            successors: vec![],
            predecessors: vec![],
        })
        .collect();
    Map {
        name: format!("grid_{g}x{g}"),
        lanes,
        lane_connectors: conns,
        roadblocks,
        crosswalks,
        stop_lines: vec![],
        intersections: vec![],
        drivable_area,
    }
}
