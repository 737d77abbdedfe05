//! Every indexed MapIndex query against an independent brute-force linear scan: on random maps
//! (proptest) and on a synthetic grid of 2048 lanes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{Rng, bf_inside, bf_polyline_dist, bf_segments, grid_map, offset};
use glam::DVec2;
use proptest::prelude::*;
use soe_scenario::{Crosswalk, Lane, LaneConnector, Layer, Map, MapIndex, TurnType, validate_map};

/// Within this distance of a threshold (a polygon edge, a radius) float rounding may decide
/// either way; such cases are left out of the comparison.
const AMBIGUOUS: f64 = 1e-9;

/// The polygons of `layer` in the index's numbering (segment indices for lanes/connectors,
/// `None` for slots that are not in the layer).
fn layer_polygons(map: &Map, layer: Layer) -> Vec<Option<Vec<DVec2>>> {
    match layer {
        Layer::Lane | Layer::LaneConnector => bf_segments(map)
            .into_iter()
            .map(|(_, conn, _, poly)| (conn == (layer == Layer::LaneConnector)).then_some(poly))
            .collect(),
        Layer::Crosswalk => map.crosswalks.iter().map(|c| Some(c.polygon.clone())).collect(),
        Layer::StopLine => map.stop_lines.iter().map(|c| Some(c.polygon.clone())).collect(),
        Layer::Intersection => map.intersections.iter().map(|c| Some(c.polygon.clone())).collect(),
        Layer::DrivableArea => map.drivable_area.iter().map(|c| Some(c.clone())).collect(),
    }
}

/// Distance from `p` to a polygon's ring (never 0 inside), for the ambiguity test.
fn ring_dist(poly: &[DVec2], p: DVec2) -> f64 {
    let mut closed = poly.to_vec();
    closed.push(poly[0]);
    bf_polyline_dist(&closed, p)
}

/// Checks `got` equals the brute-force set `{i : pred(i)}` except for ambiguous indices.
fn same_set(
    got: &[usize],
    n: usize,
    pred: impl Fn(usize) -> bool,
    ambiguous: impl Fn(usize) -> bool,
) -> Result<(), String> {
    if got.windows(2).any(|w| w[0] >= w[1]) {
        return Err(format!("not strictly ascending: {got:?}"));
    }
    for i in 0..n {
        if ambiguous(i) {
            continue;
        }
        let want = pred(i);
        let has = got.contains(&i);
        if want != has {
            return Err(format!("index {i}: brute force says {want}, index says {has} ({got:?})"));
        }
    }
    if let Some(bad) = got.iter().find(|&&i| i >= n) {
        return Err(format!("index {bad} out of range {n}"));
    }
    Ok(())
}

/// The brute-force view of a map: every layer's polygons and every centreline, in the index's
/// numbering.
struct Oracle {
    layers: Vec<(Layer, Vec<Option<Vec<DVec2>>>)>,
    segments: Vec<(u32, bool, Vec<DVec2>, Vec<DVec2>)>,
}

impl Oracle {
    fn new(map: &Map) -> Self {
        let layers = [Layer::Lane, Layer::LaneConnector, Layer::Crosswalk, Layer::DrivableArea]
            .into_iter()
            .map(|l| (l, layer_polygons(map, l)))
            .collect();
        Self { layers, segments: bf_segments(map) }
    }
}

/// All queries at one point, compared with the brute force. Returns a description of the
/// first disagreement.
fn check_point(oracle: &Oracle, idx: &MapIndex, p: DVec2, radius: f64) -> Result<(), String> {
    let mut inside_any_drivable = false;
    let mut drivable_ambiguous = false;
    for (layer, polys) in &oracle.layers {
        let layer = *layer;
        let n = polys.len();
        // (inside, distance to the ring) of every polygon of the layer.
        let info: Vec<Option<(bool, f64)>> =
            polys.iter().map(|q| q.as_ref().map(|q| (bf_inside(q, p), ring_dist(q, p)))).collect();
        let inside = |i: usize| info[i].is_some_and(|(inside, _)| inside);
        let near_edge = |i: usize| info[i].is_some_and(|(_, d)| d < AMBIGUOUS);
        // containing()
        same_set(&idx.containing(layer, p), n, inside, near_edge)
            .map_err(|e| format!("containing({layer:?}, {p}): {e}"))?;
        // is_in_layer()
        if !(0..n).any(near_edge) && idx.is_in_layer(layer, p) != (0..n).any(inside) {
            return Err(format!("is_in_layer({layer:?}, {p}) disagrees"));
        }
        if layer != Layer::Crosswalk {
            inside_any_drivable |= (0..n).any(inside);
            drivable_ambiguous |= (0..n).any(near_edge);
        }
        // within_radius()
        let dist = |i: usize| info[i].map(|(inside, d)| if inside { 0.0 } else { d });
        same_set(
            &idx.within_radius(layer, p, radius),
            n,
            |i| dist(i).is_some_and(|d| d <= radius),
            |i| near_edge(i) || dist(i).is_some_and(|d| (d - radius).abs() < AMBIGUOUS),
        )
        .map_err(|e| format!("within_radius({layer:?}, {p}, {radius}): {e}"))?;
        // distance_to_layer(): the nearest object within `radius`, or None.
        let want = (0..n)
            .filter_map(dist)
            .filter(|&d| d <= radius)
            .fold(None, |a: Option<f64>, d| Some(a.map_or(d, |a| a.min(d))));
        let got = idx.distance_to_layer(layer, p, radius);
        let borderline = (0..n).filter_map(dist).any(|d| (d - radius).abs() < AMBIGUOUS);
        let ok = match (got, want) {
            (Some(g), Some(w)) => (g - w).abs() <= 1e-9 * (1.0 + w),
            (None, None) => true,
            _ => borderline,
        };
        if !ok {
            return Err(format!(
                "distance_to_layer({layer:?}, {p}, {radius}) = {got:?}, brute force {want:?}"
            ));
        }
    }
    if !drivable_ambiguous && idx.is_drivable(p) != inside_any_drivable {
        return Err(format!(
            "is_drivable({p}) = {}, brute force {inside_any_drivable}",
            idx.is_drivable(p)
        ));
    }
    // nearest_segment(): the distance is the brute-force minimum over all centrelines.
    let segs = &oracle.segments;
    let dists: Vec<f64> = segs.iter().map(|(_, _, c, _)| bf_polyline_dist(c, p)).collect();
    let best = dists.iter().copied().fold(f64::INFINITY, f64::min);
    match idx.nearest_segment(p) {
        None => {
            if !segs.is_empty() {
                return Err(format!(
                    "nearest_segment({p}) = None on a map with {} segments",
                    segs.len()
                ));
            }
        }
        Some((i, pr)) => {
            let tol = 1e-9 * (1.0 + best);
            if (pr.distance - best).abs() > tol || (dists[i] - best).abs() > tol {
                return Err(format!(
                    "nearest_segment({p}) = segment {i} at {} (its centreline {}), brute force {best}",
                    pr.distance, dists[i]
                ));
            }
            if (pr.point.distance(p) - pr.distance).abs() > tol {
                return Err(format!(
                    "nearest_segment({p}): point {} is not at distance {}",
                    pr.point, pr.distance
                ));
            }
            // The arc length is that of the projected point along the centreline (any of its
            // occurrences, should the centreline pass through it twice).
            let c = &segs[i].2;
            let mut acc = 0.0;
            let mut candidates = Vec::new();
            for w in c.windows(2) {
                let (a, b) = (w[0], w[1]);
                if common::bf_seg_dist(pr.point, a, b) < 1e-7 {
                    candidates.push(acc + a.distance(pr.point));
                }
                acc += a.distance(b);
            }
            if !candidates.iter().any(|s| (s - pr.s).abs() < 1e-6) {
                return Err(format!(
                    "nearest_segment({p}): s = {}, brute force {candidates:?}",
                    pr.s
                ));
            }
        }
    }
    // nearest_segments(): the k smallest per-segment distances, nearest first.
    let k = 4;
    let mut sorted = dists.clone();
    sorted.sort_by(f64::total_cmp);
    let got = idx.nearest_segments(p, k);
    if got.len() != k.min(segs.len()) {
        return Err(format!("nearest_segments({p}, {k}) returned {} segments", got.len()));
    }
    for (r, (i, pr)) in got.iter().enumerate() {
        let tol = 1e-9 * (1.0 + sorted[r]);
        if (pr.distance - sorted[r]).abs() > tol || (dists[*i] - sorted[r]).abs() > tol {
            return Err(format!(
                "nearest_segments({p}, {k})[{r}] = {i} at {}, brute force {}",
                pr.distance, sorted[r]
            ));
        }
    }
    let mut ids: Vec<usize> = got.iter().map(|(i, _)| *i).collect();
    ids.sort_unstable();
    ids.dedup();
    if ids.len() != got.len() {
        return Err(format!("nearest_segments({p}, {k}) repeats a segment"));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Random maps
// ---------------------------------------------------------------------------------------------

/// A turtle walk: start, heading, then (step length, turn) pairs.
#[derive(Debug, Clone)]
struct Walk {
    start: (f64, f64),
    heading: f64,
    steps: Vec<(f64, f64)>,
    half_width: f64,
    connector: bool,
}

fn walk() -> impl Strategy<Value = Walk> {
    (
        (-100.0f64..100.0, -100.0f64..100.0),
        -std::f64::consts::PI..std::f64::consts::PI,
        prop::collection::vec((1.0f64..25.0, -0.7f64..0.7), 1..6),
        0.5f64..3.0,
        any::<bool>(),
    )
        .prop_map(|(start, heading, steps, half_width, connector)| Walk {
            start,
            heading,
            steps,
            half_width,
            connector,
        })
}

/// A star-shaped polygon: centre and 3..7 radii at even angles.
fn star() -> impl Strategy<Value = Vec<DVec2>> {
    ((-100.0f64..100.0, -100.0f64..100.0), prop::collection::vec(0.5f64..15.0, 3..8)).prop_map(
        |((cx, cy), radii)| {
            let n = radii.len();
            radii
                .iter()
                .enumerate()
                .map(|(k, r)| {
                    let a = k as f64 / n as f64 * std::f64::consts::TAU;
                    DVec2::new(cx + r * a.cos(), cy + r * a.sin())
                })
                .collect()
        },
    )
}

fn build_map(walks: &[Walk], crosswalks: Vec<Vec<DVec2>>, drivable: Vec<Vec<DVec2>>) -> Map {
    let mut map = Map { name: "random".into(), ..Map::default() };
    for (k, w) in walks.iter().enumerate() {
        let mut pts = vec![DVec2::new(w.start.0, w.start.1)];
        let mut h = w.heading;
        for &(len, turn) in &w.steps {
            let last = pts[pts.len() - 1];
            pts.push(last + DVec2::new(h.cos(), h.sin()) * len);
            h += turn;
        }
        let (left, right) = (offset(&pts, w.half_width), offset(&pts, -w.half_width));
        let id = k as u32 + 1;
        if w.connector {
            map.lane_connectors.push(LaneConnector {
                id,
                roadblock: 0,
                centerline: pts,
                left_boundary: left,
                right_boundary: right,
                speed_limit: None,
                successors: vec![],
                predecessors: vec![],
                turn_type: TurnType::Unknown,
                has_traffic_light: false,
                signal_group: None,
                stop_lines: vec![],
                intersection: None,
            });
        } else {
            map.lanes.push(Lane {
                id,
                roadblock: 0,
                centerline: pts,
                left_boundary: left,
                right_boundary: right,
                speed_limit: None,
                successors: vec![],
                predecessors: vec![],
                left_neighbor: None,
                right_neighbor: None,
            });
        }
    }
    map.crosswalks = crosswalks
        .into_iter()
        .enumerate()
        .map(|(k, polygon)| Crosswalk { id: k as u32, polygon })
        .collect();
    map.drivable_area = drivable;
    map
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn random_maps_agree_with_brute_force(
        walks in prop::collection::vec(walk(), 1..25),
        crosswalks in prop::collection::vec(star(), 0..5),
        drivable in prop::collection::vec(star(), 0..4),
        points in prop::collection::vec((-150.0f64..150.0, -150.0f64..150.0), 1..30),
        radius in 0.0f64..40.0,
    ) {
        let map = build_map(&walks, crosswalks, drivable);
        let idx = MapIndex::new(&map);
        let oracle = Oracle::new(&map);
        for (x, y) in points {
            let r = check_point(&oracle, &idx, DVec2::new(x, y), radius);
            prop_assert!(r.is_ok(), "{}", r.unwrap_err());
        }
    }
}

/// Points picked on vertices and edges hit every boundary rule at once; the comparison then
/// only covers the unambiguous layers, so this mainly checks nothing panics or goes missing.
#[test]
fn vertices_of_random_map() {
    let mut rng = Rng(7);
    let walks: Vec<Walk> = (0..20)
        .map(|k| Walk {
            start: (rng.uniform(-50.0, 50.0), rng.uniform(-50.0, 50.0)),
            heading: rng.uniform(-3.0, 3.0),
            steps: (0..4).map(|_| (rng.uniform(2.0, 20.0), rng.uniform(-0.5, 0.5))).collect(),
            half_width: 1.75,
            connector: k % 3 == 0,
        })
        .collect();
    let map = build_map(&walks, vec![], vec![]);
    let idx = MapIndex::new(&map);
    let oracle = Oracle::new(&map);
    let mut n = 0;
    for (_, _, c, poly) in bf_segments(&map) {
        for q in c.iter().chain(poly.iter()) {
            check_point(&oracle, &idx, *q, 5.0).unwrap();
            n += 1;
        }
    }
    assert!(n > 200);
}

// ---------------------------------------------------------------------------------------------
// Large map
// ---------------------------------------------------------------------------------------------

#[test]
fn large_grid_agrees_with_brute_force() {
    let g = 32;
    let map = grid_map(g);
    assert_eq!(map.lanes.len(), 2 * g * g);
    assert!(map.lanes.len() >= 2000);
    assert_eq!(map.lane_connectors.len(), 2 * (g - 1) * g + (g - 1) * g);
    assert!(validate_map(&map).is_empty(), "{:?}", &validate_map(&map)[..1]);
    let idx = MapIndex::new(&map);
    assert_eq!(idx.segments.len(), map.lanes.len() + map.lane_connectors.len());
    let oracle = Oracle::new(&map);

    let extent = g as f64 * common::GRID_BLOCK;
    let mut rng = Rng(2024);
    let mut in_lane = 0;
    let mut in_connector = 0;
    for k in 0..1200 {
        // Half the points uniform over the map, half within 3 m of a random lane's centreline
        // (lanes are thin: uniform points would rarely test containment).
        let p = if k % 2 == 0 {
            rng.point(DVec2::splat(-20.0), DVec2::splat(extent + 20.0))
        } else {
            let segs = &idx.segments;
            let s = &segs[(rng.next_u64() % segs.len() as u64) as usize];
            let c = &s.centerline;
            let v = (rng.next_u64() % (c.len() as u64 - 1)) as usize;
            let t = rng.uniform(0.0, 1.0);
            let base = c[v] + (c[v + 1] - c[v]) * t;
            base + DVec2::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0))
        };
        let radius = rng.uniform(0.0, 60.0);
        check_point(&oracle, &idx, p, radius).unwrap_or_else(|e| panic!("point {k}: {e}"));
        in_lane += usize::from(!idx.containing(Layer::Lane, p).is_empty());
        in_connector += usize::from(!idx.containing(Layer::LaneConnector, p).is_empty());
    }
    // The sample must actually exercise containment.
    assert!(in_lane > 200, "{in_lane}");
    assert!(in_connector > 20, "{in_connector}");
}

#[test]
fn grid_hand_checked_points() {
    // A few points of grid_map(4) whose answers follow from its layout: block 50 m, eastbound
    // lanes on y = 50 j from x = 50 i + 6 to 50 i + 44, northbound lanes on x = 50 i.
    let map = grid_map(4);
    let idx = MapIndex::new(&map);
    // Eastbound lane of block (1, 2): id 2 * (2 * 4 + 1) + 1 = 19, its middle at x = 75,
    // where the wiggle 0.4 sin(pi t) peaks at t = 0.5: centre y = 100.4.
    let (i, pr) = idx.nearest_segment(DVec2::new(75.0, 100.0)).unwrap();
    assert_eq!(idx.segments[i].id, 19);
    // 0.4 m to the peak vertex, a hair less (8e-6 m) to the slightly sloping chords beside it.
    assert!((pr.distance - 0.4).abs() < 1e-4, "{pr:?}");
    assert!((pr.s - 19.0).abs() < 0.05, "{pr:?}");
    assert_eq!(idx.containing(Layer::Lane, DVec2::new(75.0, 100.0)), vec![i]);
    // The node (100, 100) is in a drivable-area square but in no lane; connectors cross it.
    assert!(idx.is_in_layer(Layer::DrivableArea, DVec2::new(100.0, 100.0)));
    assert!(idx.containing(Layer::Lane, DVec2::new(100.0, 100.0)).is_empty());
    assert!(!idx.containing(Layer::LaneConnector, DVec2::new(100.0, 100.0)).is_empty());
    // The middle of a block is off the road.
    assert!(!idx.is_drivable(DVec2::new(125.0, 125.0)));
    let d = idx.distance_to_layer(Layer::Lane, DVec2::new(125.0, 125.0), 100.0).unwrap();
    // Nearest lane edges: the northbound lanes at x = 100 and 150 (edge 1.75 m off the
    // centre, wiggle at most 0.4 m) and the eastbound ones at y = 100 and 150.
    assert!(d > 25.0 - 1.75 - 0.4 - 1e-3 && d < 25.0 - 1.75 + 1e-9, "{d}");
}
