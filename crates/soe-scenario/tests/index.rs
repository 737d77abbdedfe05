//! MapIndex on the builder maps, against values worked out by hand.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec2;
use soe_scenario::builder::{reference_line, road_map, signalised_road};
use soe_scenario::{Crosswalk, Layer, Map, MapIndex};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

fn p(x: f64, y: f64) -> DVec2 {
    DVec2::new(x, y)
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Two parallel straight lanes along +x, 100 m long, 3.5 m wide: lane 1 (segment 0) centred on
/// y = 0 (y in -1.75..1.75), lane 2 (segment 1) on y = 3.5 (y in 1.75..5.25); the drivable
/// area is the rectangle x 0..100, y -1.75..5.25.
fn two_lane_road() -> MapIndex {
    MapIndex::new(&road_map("two", &reference_line(100.0, None, 10.0), 2, 3.5, Some(15.0)))
}

#[test]
fn straight_road_point_in_lane() {
    let idx = two_lane_road();
    assert_eq!(idx.segments.len(), 2);
    assert_eq!(idx.segments[0].id, 1);
    assert_eq!(idx.segments[1].id, 2);
    assert_eq!(idx.containing(Layer::Lane, p(50.0, 1.0)), vec![0]);
    assert_eq!(idx.containing(Layer::Lane, p(50.0, -1.7)), vec![0]);
    assert_eq!(idx.containing(Layer::Lane, p(50.0, 4.0)), vec![1]);
    assert_eq!(idx.containing(Layer::Lane, p(0.5, 5.2)), vec![1]);
    assert!(idx.containing(Layer::Lane, p(50.0, 5.3)).is_empty());
    assert!(idx.containing(Layer::Lane, p(50.0, -1.8)).is_empty());
    assert!(idx.containing(Layer::Lane, p(-0.1, 0.0)).is_empty());
    assert!(idx.containing(Layer::Lane, p(100.1, 0.0)).is_empty());
    assert!(idx.containing(Layer::LaneConnector, p(50.0, 1.0)).is_empty());
    assert!(idx.is_in_layer(Layer::Lane, p(99.9, 3.0)));
    assert!(!idx.is_in_layer(Layer::Lane, p(99.9, 5.5)));
}

#[test]
fn straight_road_nearest_lane_and_arc_length() {
    let idx = two_lane_road();
    let (i, pr) = idx.nearest_segment(p(37.5, 1.0)).unwrap();
    assert_eq!(i, 0);
    assert!(close(pr.s, 37.5, 1e-9) && close(pr.distance, 1.0, 1e-9), "{pr:?}");
    assert!(pr.point.distance(p(37.5, 0.0)) < 1e-9);
    assert_eq!(pr.segment, 3, "37.5 m lies on the 4th 10 m segment");

    let (i, pr) = idx.nearest_segment(p(62.0, 2.5)).unwrap();
    assert_eq!(i, 1);
    assert!(close(pr.s, 62.0, 1e-9) && close(pr.distance, 1.0, 1e-9), "{pr:?}");

    // Beyond the end: the projection clamps to s = 100, the distance is to the end point.
    let (i, pr) = idx.nearest_segment(p(105.0, -0.5)).unwrap();
    assert_eq!(i, 0);
    assert!(close(pr.s, 100.0, 1e-9), "{pr:?}");
    assert!(close(pr.distance, (25.0f64 + 0.25).sqrt(), 1e-9), "{pr:?}");

    // Before the start of lane 2.
    let (i, pr) = idx.nearest_segment(p(-3.0, 7.5)).unwrap();
    assert_eq!(i, 1);
    assert!(close(pr.s, 0.0, 1e-12) && close(pr.distance, 5.0, 1e-9), "{pr:?}");

    let near = idx.nearest_segments(p(30.0, 3.0), 5);
    let order: Vec<usize> = near.iter().map(|(i, _)| *i).collect();
    assert_eq!(order, vec![1, 0]);
    assert!(close(near[0].1.distance, 0.5, 1e-9) && close(near[1].1.distance, 3.0, 1e-9));
}

#[test]
fn straight_road_neighbours_and_speed_limit() {
    let idx = two_lane_road();
    let (a, b) = (&idx.segments[0], &idx.segments[1]);
    assert_eq!(a.left_neighbor, Some(1));
    assert_eq!(a.right_neighbor, None);
    assert_eq!(b.right_neighbor, Some(0));
    assert_eq!(a.speed_limit, Some(15.0));
    assert!(close(a.length(), 100.0, 1e-9));
    assert_eq!(idx.roadblocks.get(&100), Some(&vec![0, 1]));
    assert_eq!(idx.seg_idx(2), Some(1));
    assert_eq!(idx.seg_idx(3), None);
}

#[test]
fn straight_road_radius_and_distance() {
    let idx = two_lane_road();
    // From y = -3: lane 1's edge is 1.25 m away, lane 2's 4.75 m.
    assert_eq!(idx.within_radius(Layer::Lane, p(50.0, -3.0), 1.2), Vec::<usize>::new());
    assert_eq!(idx.within_radius(Layer::Lane, p(50.0, -3.0), 1.3), vec![0]);
    assert_eq!(idx.within_radius(Layer::Lane, p(50.0, -3.0), 4.7), vec![0]);
    assert_eq!(idx.within_radius(Layer::Lane, p(50.0, -3.0), 4.8), vec![0, 1]);
    // Inside lane 2: distance 0 to it, radius 0 still finds it.
    assert_eq!(idx.within_radius(Layer::Lane, p(50.0, 4.0), 0.0), vec![1]);
    // Past the corner (100, 5.25): distance sqrt(3^2 + 4^2) = 5.
    assert_eq!(idx.within_radius(Layer::Lane, p(103.0, 9.25), 4.9), Vec::<usize>::new());
    assert_eq!(idx.within_radius(Layer::Lane, p(103.0, 9.25), 5.1), vec![1]);

    let d = idx.distance_to_layer(Layer::Lane, p(50.0, 8.0), 10.0).unwrap();
    assert!(close(d, 8.0 - 5.25, 1e-9), "{d}");
    assert_eq!(idx.distance_to_layer(Layer::Lane, p(50.0, 1.0), 10.0), Some(0.0));
    let d = idx.distance_to_layer(Layer::DrivableArea, p(-3.0, 0.0), 10.0).unwrap();
    assert!(close(d, 3.0, 1e-9), "{d}");
    assert_eq!(idx.distance_to_layer(Layer::Lane, p(50.0, 30.0), 10.0), None);
    assert_eq!(idx.distance_to_layer(Layer::Crosswalk, p(50.0, 0.0), 1e6), None);
}

#[test]
fn straight_road_drivable_area() {
    let idx = two_lane_road();
    assert!(idx.is_drivable(p(50.0, 0.0)));
    assert!(idx.is_drivable(p(50.0, 5.0)));
    assert!(!idx.is_drivable(p(50.0, 5.5)));
    assert!(!idx.is_drivable(p(50.0, -2.0)));
    assert!(!idx.is_drivable(p(101.0, 0.0)));
    assert!(idx.is_in_layer(Layer::DrivableArea, p(0.5, -1.5)));
    assert!(idx.roadblock_contains(100, p(10.0, 3.0)));
    assert!(!idx.roadblock_contains(100, p(10.0, 6.0)));
    assert!(!idx.roadblock_contains(999, p(10.0, 3.0)));
}

/// signalised_road(200, 100): lane 1 (segment 0) x 0..100, lane 3 (segment 1) x 120..200,
/// connector 2 (segment 2) x 100..120, all 3.5 m wide on y = 0; stop line x 99.5..100;
/// intersection x 100..120, y -10..10; drivable area x 0..200, y -1.75..1.75.
#[test]
fn signalised_road_layers() {
    let idx = MapIndex::new(&signalised_road(200.0, 100.0, Some(15.0)));
    let ids: Vec<u32> = idx.segments.iter().map(|s| s.id).collect();
    assert_eq!(ids, vec![1, 3, 2], "lanes first, then connectors");
    assert!(idx.segments[2].is_connector && idx.segments[2].has_traffic_light);
    assert_eq!(idx.segments[0].successors, vec![2]);
    assert_eq!(idx.segments[2].successors, vec![1]);
    assert_eq!(idx.segments[2].predecessors, vec![0]);
    assert_eq!(idx.segments[1].predecessors, vec![2]);
    assert_eq!(idx.segments[2].stop_lines, vec![0]);

    assert_eq!(idx.containing(Layer::LaneConnector, p(110.0, 0.0)), vec![2]);
    assert!(idx.containing(Layer::Lane, p(110.0, 0.0)).is_empty());
    assert_eq!(idx.containing(Layer::Lane, p(150.0, -1.0)), vec![1]);
    assert_eq!(idx.containing(Layer::StopLine, p(99.8, 0.0)), vec![0]);
    assert!(idx.containing(Layer::StopLine, p(99.3, 0.0)).is_empty());
    assert!(idx.containing(Layer::StopLine, p(100.5, 0.0)).is_empty());
    assert_eq!(idx.containing(Layer::Intersection, p(110.0, 8.0)), vec![0]);
    assert!(idx.containing(Layer::Intersection, p(121.0, 0.0)).is_empty());

    let (i, pr) = idx.nearest_segment(p(110.0, 1.0)).unwrap();
    assert_eq!(i, 2);
    assert!(close(pr.s, 10.0, 1e-9) && close(pr.distance, 1.0, 1e-9), "{pr:?}");
    let (i, pr) = idx.nearest_segment(p(187.0, -2.0)).unwrap();
    assert_eq!(i, 1);
    assert!(close(pr.s, 67.0, 1e-9) && close(pr.distance, 2.0, 1e-9), "{pr:?}");

    // The stop line starts 4.5 m ahead of x = 95.
    assert!(idx.within_radius(Layer::StopLine, p(95.0, 0.0), 4.4).is_empty());
    assert_eq!(idx.within_radius(Layer::StopLine, p(95.0, 0.0), 4.6), vec![0]);
    let d = idx.distance_to_layer(Layer::StopLine, p(95.0, 0.0), 50.0).unwrap();
    assert!(close(d, 4.5, 1e-9), "{d}");
    let d = idx.distance_to_layer(Layer::Intersection, p(90.0, 0.0), 50.0).unwrap();
    assert!(close(d, 10.0, 1e-9), "{d}");

    assert!(idx.roadblock_contains(101, p(110.0, 0.0)));
    assert!(!idx.roadblock_contains(100, p(110.0, 0.0)));
    assert!(idx.is_drivable(p(150.0, 1.0)));
    assert!(idx.is_drivable(p(110.0, 1.7)));
    assert!(!idx.is_drivable(p(150.0, 2.0)));
    // Inside the intersection polygon but off every lane and the drivable area.
    assert!(!idx.is_drivable(p(110.0, 8.0)));
}

/// A quarter circle of radius 50 m, turning left from the origin heading +x, centre (0, 50);
/// one 4 m lane on it: left boundary at radius 48, right boundary at radius 52.
fn arc_lane() -> MapIndex {
    let length = 50.0 * FRAC_PI_2;
    MapIndex::new(&road_map("arc", &reference_line(length, Some(50.0), 1.0), 1, 4.0, None))
}

/// The point at radius `r` from the arc centre, at angle `theta` along the arc.
fn on_arc(r: f64, theta: f64) -> DVec2 {
    p(r * theta.sin(), 50.0 - r * theta.cos())
}

#[test]
fn arc_lane_projection() {
    let idx = arc_lane();
    let seg = &idx.segments[0];
    // Chords of ~1 m on r = 50: arc vs chord length differ by 1.7e-5 relative, sagitta 2.5 mm.
    assert!(close(seg.length(), 50.0 * FRAC_PI_2, 0.01), "{}", seg.length());
    for (r, theta) in [(50.5, FRAC_PI_4), (49.0, 0.3), (51.9, 1.2), (48.2, 1.5)] {
        let q = on_arc(r, theta);
        assert_eq!(idx.containing(Layer::Lane, q), vec![0], "r {r} theta {theta}");
        let (i, pr) = idx.nearest_segment(q).unwrap();
        assert_eq!(i, 0);
        // Projecting a point |r - 50| off the arc onto a chord that turns by up to half a
        // chord angle (0.0099 rad) shifts s by up to |r - 50| * 0.0099.
        let tol = 0.002 + (r - 50.0).abs() * 0.0099;
        assert!(close(pr.s, 50.0 * theta, tol), "s {} for {}", pr.s, 50.0 * theta);
        assert!(close(pr.distance, (r - 50.0).abs(), 0.005), "d {} r {r}", pr.distance);
        let pose = seg.nearest_pose(q);
        assert!(close(pose.heading, theta, 0.02), "heading {} theta {theta}", pose.heading);
        let k = seg.curvature_at(pr.s);
        assert!(close(k, 1.0 / 50.0, 1e-3), "curvature {k}");
    }
}

#[test]
fn arc_lane_outside_points() {
    let idx = arc_lane();
    // Outside the right boundary (r > 52) and inside the left one (r < 48).
    for (r, theta, dist) in [(53.0, 0.5, 1.0), (47.5, 1.0, 0.5), (55.0, 1.4, 3.0)] {
        let q = on_arc(r, theta);
        assert!(idx.containing(Layer::Lane, q).is_empty(), "r {r}");
        assert!(!idx.is_drivable(q), "r {r}");
        let d = idx.distance_to_layer(Layer::Lane, q, 10.0).unwrap();
        assert!(close(d, dist, 0.005), "d {d} want {dist}");
        assert!(idx.within_radius(Layer::Lane, q, dist - 0.01).is_empty());
        assert_eq!(idx.within_radius(Layer::Lane, q, dist + 0.01), vec![0]);
    }
    // Near the arc centre: 48 m from the lane.
    let d = idx.distance_to_layer(Layer::Lane, p(0.0, 50.0), 60.0).unwrap();
    assert!(close(d, 48.0, 0.005), "{d}");
    assert!(idx.is_drivable(on_arc(51.0, 0.7)));
}

/// The search of `distance_to_layer` is bounded by `max_radius`: an object whose bounding box
/// meets the search square but which is farther than `max_radius` is not reported, since a
/// nearer object outside the square might exist (here: one at 11 m while the far one is at
/// 30 / sqrt(2) = 21.2 m).
#[test]
fn distance_to_layer_respects_max_radius() {
    let map = Map {
        name: "far".into(),
        crosswalks: vec![
            // Bounding box x 0..31, y 0..31 meets the square |x|, |y| <= 10; the triangle's
            // nearest edge, x + y = 30, is 21.2 m from the origin.
            Crosswalk { id: 1, polygon: vec![p(30.0, 0.0), p(31.0, 31.0), p(0.0, 30.0)] },
            // 11 m away, its box outside the square.
            Crosswalk {
                id: 2,
                polygon: vec![p(11.0, -1.0), p(12.0, -1.0), p(12.0, 1.0), p(11.0, 1.0)],
            },
        ],
        ..Map::default()
    };
    let idx = MapIndex::new(&map);
    assert_eq!(idx.distance_to_layer(Layer::Crosswalk, DVec2::ZERO, 10.0), None);
    let d = idx.distance_to_layer(Layer::Crosswalk, DVec2::ZERO, 11.5).unwrap();
    assert!(close(d, 11.0, 1e-12), "{d}");
    let d = idx.distance_to_layer(Layer::Crosswalk, p(20.0, 20.0), 1.0).unwrap();
    assert_eq!(d, 0.0);
    assert_eq!(idx.within_radius(Layer::Crosswalk, DVec2::ZERO, 10.0), Vec::<usize>::new());
    assert_eq!(idx.within_radius(Layer::Crosswalk, DVec2::ZERO, 22.0), vec![0, 1]);
}

#[test]
fn empty_map_answers_nothing() {
    let idx = MapIndex::new(&Map::default());
    assert!(idx.nearest_segment(DVec2::ZERO).is_none());
    assert!(idx.nearest_segments(DVec2::ZERO, 3).is_empty());
    assert!(idx.containing(Layer::Lane, DVec2::ZERO).is_empty());
    assert!(!idx.is_drivable(DVec2::ZERO));
    assert_eq!(idx.distance_to_layer(Layer::DrivableArea, DVec2::ZERO, 100.0), None);
}
