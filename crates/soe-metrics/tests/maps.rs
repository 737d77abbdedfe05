//! The map-dependent metrics on hand-built maps (soe_scenario::builder): they replace the
//! devkit fixtures that need the non-public Las Vegas map (see docs/metrics.md), with values
//! worked out by hand.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

mod common;

use common::{log_of, straight_ego, vehicle};
use soe_metrics::collision::CollisionType;
use soe_metrics::compliance::{
    baseline_progress, drivable_area_compliance, driving_direction_compliance,
    speed_limit_compliance, speed_limits,
};
use soe_metrics::mapq::MapQuery;
use soe_metrics::progress::{ego_is_making_progress, ego_progress_along_expert_route};
use soe_metrics::route::{
    common_or_connected, corner_lanes, corners_route, find_lane_changes, get_route, in_lane_flags,
};
use soe_metrics::{StatType, score_scenario};
use soe_scenario::builder::{reference_line, road_map, scenario_on, signalised_road};
use soe_scenario::{
    EgoState, LaneConnector, LightStatus, Map, MapIndex, Point, Pose, Roadblock, VehicleParameters,
};

const EGO: VehicleParameters = VehicleParameters::pacifica();

fn one_lane() -> Map {
    road_map("one_lane", &reference_line(200.0, None, 2.0), 1, 3.5, Some(15.0))
}

fn two_lanes() -> Map {
    road_map("two_lanes", &reference_line(200.0, None, 2.0), 2, 3.5, Some(15.0))
}

fn centres(ego: &[EgoState]) -> Vec<Point> {
    ego.iter().map(|e| EGO.center_pose(e.pose).point()).collect()
}

fn footprints(ego: &[EgoState]) -> Vec<[Point; 4]> {
    ego.iter().map(|e| EGO.footprint(e.pose)).collect()
}

fn drivable(map: &Map, ego: &[EgoState]) -> soe_metrics::DrivableResult {
    let idx = MapIndex::new(map);
    let mq = MapQuery::new(&idx);
    let route = get_route(&mq, &centres(ego), 5.0);
    let corners = corners_route(&mq, &footprints(ego));
    drivable_area_compliance(&mq, &footprints(ego), &corners, &route, 0.3)
}

/// Replaces drivable_area_compliance/{no_,small_,}drivable_area_violation: a corner 0.2 m out
/// of the lane is tolerated (but reported), 0.5 m is a violation, the drivable-area layer
/// counts as inside, and an ego entirely off the map is far.
#[test]
fn drivable_area_small_and_large_excursions() {
    let half = EGO.width / 2.0;
    let run = |offset_out: f64| {
        let y = 1.75 - half + offset_out;
        let mut e = straight_ego(30, 10.0, 0.0, 5.0);
        e.extend(straight_ego(30, 25.0, y, 5.0));
        e
    };
    let inside = drivable(&one_lane(), &straight_ego(60, 10.0, 0.0, 5.0));
    assert_eq!(inside.score(), 1.0);
    assert!(inside.corners_in_drivable_area.iter().all(|&b| b));

    let small = drivable(&one_lane(), &run(0.2));
    assert_eq!(small.score(), 1.0);
    assert_eq!(small.corners_in_drivable_area.iter().filter(|&&b| !b).count(), 30);
    assert_eq!(small.statistics()[1][0].value, 0.0);

    let large = drivable(&one_lane(), &run(0.5));
    assert_eq!(large.score(), 0.0);
    assert_eq!(large.first_violation, Some(30));
    assert_eq!(large.statistics()[0][0].value, 0.0);

    // A shoulder in the drivable-area layer: the corner is outside the lane but drivable.
    let mut shoulder = one_lane();
    shoulder.drivable_area = vec![vec![
        Point::new(0.0, -1.75),
        Point::new(200.0, -1.75),
        Point::new(200.0, 3.0),
        Point::new(0.0, 3.0),
    ]];
    let on_shoulder = drivable(&shoulder, &run(0.5));
    assert_eq!(on_shoulder.score(), 1.0);
    assert!(on_shoulder.corners_in_drivable_area.iter().all(|&b| b));

    let off_map = drivable(&one_lane(), &straight_ego(20, 10.0, 30.0, 5.0));
    assert_eq!(off_map.score(), 0.0);
    assert_eq!(off_map.first_violation, Some(0));
}

/// Replaces driving_direction_compliance/*: reversing `d` m per 0.1 s for 2 s gives a window
/// minimum of -11 d (11 steps of motion in the n+1-term window) and scores 1 / 0.5 / 0 below
/// 2 m / below 6 m / beyond.
#[test]
fn driving_backwards_is_penalised_by_distance() {
    let idx = MapIndex::new(&one_lane());
    let mq = MapQuery::new(&idx);
    for (d, score) in [(0.15, 1.0), (0.3, 0.5), (0.6, 0.0)] {
        let mut e: Vec<EgoState> = straight_ego(5, 100.0, 0.0, 0.0);
        for k in 1..=20 {
            let mut s = e[4];
            s.timestamp_us = (4 + k) * 100_000;
            s.pose.x = 100.0 - d * k as f64;
            s.vx = -d / 0.1;
            e.push(s);
        }
        let route = get_route(&mq, &centres(&e), 5.0);
        let progress = baseline_progress(&mq, &centres(&e), &route);
        let ts: Vec<i64> = e.iter().map(|s| s.timestamp_us).collect();
        let r = driving_direction_compliance(&progress, &ts, 2.0, 6.0, 1.0);
        assert!(
            (r.min_windowed_progress + 11.0 * d).abs() < 1e-9,
            "{d}: {}",
            r.min_windowed_progress
        );
        assert_eq!(r.score, score, "d = {d}");
        assert_eq!(r.statistics()[0].kind, StatType::Value);
    }
    // Driving forward never counts.
    let e = straight_ego(60, 10.0, 0.0, 10.0);
    let route = get_route(&mq, &centres(&e), 5.0);
    let ts: Vec<i64> = e.iter().map(|s| s.timestamp_us).collect();
    let r = driving_direction_compliance(
        &baseline_progress(&mq, &centres(&e), &route),
        &ts,
        2.0,
        6.0,
        1.0,
    );
    assert_eq!((r.score, r.min_windowed_progress), (1.0, 0.0));
}

fn signalised() -> Map {
    signalised_road(300.0, 60.0, Some(12.0))
}

/// Replaces ego_progress_along_expert_route/ego_progress_along_expert_route,
/// ego_no_progress_along_expert_route and ego_is_making_progress: progress sums across the
/// lane -> connector -> lane roadblocks of the expert route, including a jump over a whole
/// roadblock, and the 0.2 making-progress gate.
#[test]
fn progress_ratio_and_making_progress() {
    let idx = MapIndex::new(&signalised());
    let mq = MapQuery::new(&idx);
    let expert = centres(&straight_ego(150, 10.0, 0.0, 10.0));
    let half = centres(&straight_ego(149, 10.0, 0.0, 5.0));
    let r = ego_progress_along_expert_route(&mq, &half, &expert, 2.0, 5.0);
    assert_eq!(r.route.len(), 3, "lane, connector, lane");
    assert!((r.expert_progress - 149.0).abs() < 1e-9, "{}", r.expert_progress);
    assert!((r.ego_progress - 74.0).abs() < 1e-9, "{}", r.ego_progress);
    assert!((r.ratio - 74.0 / 149.0).abs() < 1e-12);
    assert_eq!(ego_is_making_progress(r.ratio, 0.2), 1.0);
    let s = r.statistics();
    assert_eq!(
        s.iter().map(|s| s.kind).collect::<Vec<_>>(),
        [StatType::Value, StatType::Value, StatType::Ratio]
    );

    let slow = centres(&straight_ego(149, 10.0, 0.0, 1.0));
    let r = ego_progress_along_expert_route(&mq, &slow, &expert, 2.0, 5.0);
    assert!((r.ratio - 14.8 / 149.0).abs() < 1e-9);
    assert_eq!(ego_is_making_progress(r.ratio, 0.2), 0.0);

    // A jump from lane 1 over the whole connector into lane 3 still counts its distance.
    let jump: Vec<Point> =
        [40.0, 45.0, 50.0, 100.0, 105.0].iter().map(|&x| Point::new(x, 0.0)).collect();
    let r = ego_progress_along_expert_route(&mq, &jump, &expert, 2.0, 5.0);
    assert!((r.ego_progress - 65.0).abs() < 1e-9, "{:?}", r.ego_per_frame);
}

/// Replaces ego_progress_along_expert_route/ego_no_route: an expert no lane can be assigned
/// to (off the map) gives ratio 1 and the two-statistic form.
#[test]
fn progress_without_expert_route_is_one() {
    let idx = MapIndex::new(&signalised());
    let mq = MapQuery::new(&idx);
    let expert = centres(&straight_ego(150, 10.0, 80.0, 10.0));
    let ego = centres(&straight_ego(149, 10.0, 0.0, 1.0));
    let r = ego_progress_along_expert_route(&mq, &ego, &expert, 2.0, 5.0);
    assert!(r.route.is_empty());
    assert_eq!(r.ratio, 1.0);
    let s = r.statistics();
    assert_eq!(
        (s[0].kind, s[0].value, s[1].kind, s[1].value),
        (StatType::Value, 0.0, StatType::Ratio, 1.0)
    );
}

/// Replaces ego_progress_along_expert_route/ego_drives_backward: beyond -2 m the ratio is 0;
/// a small backward drift is floored at 2 m.
#[test]
fn progress_backwards_is_zero() {
    let idx = MapIndex::new(&signalised());
    let mq = MapQuery::new(&idx);
    let expert = centres(&straight_ego(150, 10.0, 0.0, 10.0));
    let back = centres(&straight_ego(101, 40.0, 0.0, -1.0));
    let r = ego_progress_along_expert_route(&mq, &back, &expert, 2.0, 5.0);
    assert!((r.ego_progress + 10.0).abs() < 1e-9);
    assert_eq!(r.ratio, 0.0);
    let drift = centres(&straight_ego(16, 40.0, 0.0, -1.0));
    let r = ego_progress_along_expert_route(&mq, &drift, &expert, 2.0, 5.0);
    assert!((r.ego_progress + 1.5).abs() < 1e-9);
    assert!((r.ratio - 2.0 / 149.0).abs() < 1e-12);
}

fn shift_run(n_before: usize, n_shift: usize, n_after: usize, to: f64) -> Vec<EgoState> {
    let mut poses = Vec::new();
    for i in 0..n_before + n_shift + n_after {
        let u = (i.saturating_sub(n_before) as f64 / n_shift as f64).min(1.0);
        poses.push(Pose::new(10.0 + i as f64, to * u, 0.0));
    }
    common::ego_from_poses(&poses, 0)
}

/// Replaces ego_lane_change/ego_lane_change: a move from lane 1 to lane 2 is one successful
/// lane change while the corners straddle the lanes (not "in lane"); going half way and back
/// is a failed one.
#[test]
fn lane_change_detected_on_two_lane_road() {
    let idx = MapIndex::new(&two_lanes());
    let mq = MapQuery::new(&idx);
    let e = shift_run(20, 30, 20, 3.5);
    let corners = corners_route(&mq, &footprints(&e));
    let lanes = corner_lanes(&mq, &corners);
    let ts: Vec<i64> = e.iter().map(|s| s.timestamp_us).collect();
    let changes = find_lane_changes(&mq, &ts, &lanes);
    assert_eq!(changes.len(), 1);
    assert!(changes[0].success);
    let in_lane = in_lane_flags(&lanes);
    assert!(in_lane[..20].iter().all(|&b| b) && in_lane[60..].iter().all(|&b| b));
    let straddle = in_lane.iter().filter(|&&b| !b).count();
    assert!(straddle > 5, "{straddle}");
    assert_eq!(changes[0].duration_us, straddle as i64 * 100_000);

    // Half way into lane 2 and back.
    let mut poses: Vec<Pose> = (0..60)
        .map(|i| {
            let u = if i < 20 {
                0.0
            } else if i < 30 {
                (i - 20) as f64 / 10.0
            } else if i < 40 {
                (40 - i) as f64 / 10.0
            } else {
                0.0
            };
            Pose::new(10.0 + i as f64, 1.5 * u, 0.0)
        })
        .collect();
    poses.truncate(60);
    let e = common::ego_from_poses(&poses, 0);
    let lanes = corner_lanes(&mq, &corners_route(&mq, &footprints(&e)));
    let ts: Vec<i64> = e.iter().map(|s| s.timestamp_us).collect();
    let changes = find_lane_changes(&mq, &ts, &lanes);
    assert_eq!(changes.len(), 1);
    assert!(!changes[0].success);
}

/// Replaces no_ego_at_fault_collision/{active_lateral,multiple}_collision(s): the same side
/// contact is not at fault with the ego inside its lane and at fault with the ego straddling
/// two lanes (the in-lane fact from the corner routes).
#[test]
fn lateral_contact_at_fault_only_off_lane() {
    for (ego_y, at_fault) in [(0.0, false), (1.0, true)] {
        let map = two_lanes();
        let lane1 = map.lanes[0].centerline.clone();
        let scenario = scenario_on("lateral", map, &lane1, 10.0, 5.0, vec![], LightStatus::Unknown);
        let idx = MapIndex::new(&scenario.map);
        let mut ego: Vec<EgoState> = scenario.ego[scenario.t0_index..].to_vec();
        ego.pop();
        for e in &mut ego {
            e.pose.y = ego_y;
        }
        let agents: Vec<Vec<_>> = ego
            .iter()
            .enumerate()
            .map(|(k, e)| {
                if k < 40 {
                    return vec![];
                }
                let c = EGO.center_pose(e.pose);
                vec![vehicle(7, c.x - 0.5, ego_y + 2.0, 0.0, 5.0)]
            })
            .collect();
        let log = log_of("lateral", &ego, &agents);
        let s = score_scenario(&log, &scenario, &idx);
        let d = s.details.as_ref().unwrap();
        assert_eq!(d.collisions.len(), 1);
        assert_eq!(d.collisions[0].collision_type, CollisionType::ActiveLateral);
        assert_eq!(d.collisions[0].sample, 40);
        assert_eq!(d.collisions[0].at_fault, at_fault, "ego y = {ego_y}");
        assert_eq!(s.no_ego_at_fault_collisions, if at_fault { 0.0 } else { 1.0 });
        assert_eq!(s.flags.collision, at_fault);
        // TTC is 0 at an at-fault collision only.
        assert_eq!(
            s.time_to_collision_within_bound,
            if at_fault { 0.0 } else { s.time_to_collision_within_bound }
        );
    }
}

/// Replaces speed_limit_compliance/*: a lane's own limit, a connector's limit taken as the
/// largest of its neighbouring lanes (not its own), the 2.23 m/s normaliser.
#[test]
fn speed_limit_lane_and_connector() {
    let mut map = signalised();
    map.lanes[0].speed_limit = Some(10.0);
    map.lanes[1].speed_limit = Some(15.0);
    map.lane_connectors[0].speed_limit = Some(5.0);
    let idx = MapIndex::new(&map);
    let mq = MapQuery::new(&idx);
    let e = straight_ego(149, 5.0, 0.0, 12.0);
    let route = get_route(&mq, &centres(&e), 5.0);
    let limits = speed_limits(&mq, &route);
    let on_lane1 = centres(&e).iter().filter(|c| c.x < 60.0).count();
    assert_eq!(on_lane1, 45);
    assert!(limits[..45].iter().all(|l| *l == Some(10.0)));
    let on_connector: Vec<_> =
        (0..149).filter(|&i| idx.segments[route[i][0]].is_connector).collect();
    assert!(!on_connector.is_empty());
    assert!(on_connector.iter().all(|&i| limits[i] == Some(15.0)));
    let r = speed_limit_compliance(&e, &limits, 2.23);
    assert_eq!(r.violations.len(), 1);
    assert_eq!(r.violations[0].duration_us, 45 * 100_000);
    let expected = 1.0 - 45.0 * 2.0 * 0.1 / (2.23 * 14.8);
    assert!((r.score - expected).abs() < 1e-12, "{} vs {expected}", r.score);
    assert_eq!(r.max_overspeed(), 2.0);

    // Without limits nothing is checked.
    let mut none = signalised();
    for l in &mut none.lanes {
        l.speed_limit = None;
    }
    let idx = MapIndex::new(&none);
    let mq = MapQuery::new(&idx);
    let route = get_route(&mq, &centres(&e), 5.0);
    assert!(speed_limits(&mq, &route).iter().all(Option::is_none));
}

/// A lane with two overlapping connectors out of it: the route holds both while inside them,
/// and the backward pass keeps the one the ego leaves into (`remove_extra_lane_connectors`).
#[test]
fn route_keeps_the_connector_the_ego_ends_in() {
    let mut map = signalised();
    let twin = LaneConnector {
        id: 4,
        roadblock: 103,
        successors: vec![5],
        ..map.lane_connectors[0].clone()
    };
    map.lane_connectors.push(twin);
    map.lanes[0].successors.push(4);
    let mut far_lane = map.lanes[1].clone();
    far_lane.id = 5;
    far_lane.roadblock = 104;
    far_lane.predecessors = vec![4];
    for p in far_lane
        .centerline
        .iter_mut()
        .chain(&mut far_lane.left_boundary)
        .chain(&mut far_lane.right_boundary)
    {
        p.y += 100.0;
    }
    map.lanes.push(far_lane);
    map.roadblocks.push(Roadblock {
        id: 103,
        is_connector: true,
        lanes: vec![4],
        successors: vec![104],
        predecessors: vec![100],
    });
    map.roadblocks.push(Roadblock {
        id: 104,
        is_connector: false,
        lanes: vec![5],
        successors: vec![],
        predecessors: vec![103],
    });
    let idx = MapIndex::new(&map);
    let mq = MapQuery::new(&idx);
    let pts: Vec<Point> = (0..80).map(|i| Point::new(40.0 + i as f64, 0.0)).collect();
    let route = get_route(&mq, &pts, 5.0);
    let id = |s: usize| idx.segments[s].id;
    for (p, r) in pts.iter().zip(&route) {
        let ids: Vec<u32> = r.iter().map(|&s| id(s)).collect();
        let expect = if p.x < 60.0 {
            vec![1]
        } else if p.x <= 80.0 {
            vec![2]
        } else {
            vec![3]
        };
        if (p.x - 60.0).abs() > 1e-9 && (p.x - 80.0).abs() > 1e-9 {
            assert_eq!(ids, expect, "x = {}", p.x);
        }
    }
}

/// The anti-jitter rule: a pose that leaves its connector but stays in the intersection within
/// 5 m keeps the connector.
#[test]
fn route_stays_on_the_connector_inside_the_intersection() {
    let idx = MapIndex::new(&signalised());
    let mq = MapQuery::new(&idx);
    let mut pts: Vec<Point> = (0..5).map(|i| Point::new(62.0 + 2.0 * i as f64, 0.0)).collect();
    pts.push(Point::new(73.0, 2.5));
    pts.push(Point::new(74.0, 7.0));
    let route = get_route(&mq, &pts, 5.0);
    let conn = idx.seg_idx(2).unwrap();
    assert!(route[..6].iter().all(|r| r == &vec![conn]));
    assert!(route[6].is_empty(), "beyond 5 m of the connector");
}

/// Corners on both sides of a lane -> connector boundary are "connected": in lane.
#[test]
fn corners_across_a_lane_connector_boundary_are_in_lane() {
    let idx = MapIndex::new(&signalised());
    let mq = MapQuery::new(&idx);
    let e = [EgoState { pose: Pose::new(57.0, 0.0, 0.0), ..EgoState::default() }];
    let c = corners_route(&mq, &footprints(&e));
    let ids = |v: &Vec<usize>| v.iter().map(|&s| idx.segments[s].id).collect::<Vec<_>>();
    assert_eq!(ids(&c[0][0]), vec![2]);
    assert_eq!(ids(&c[0][1]), vec![1]);
    let lanes = common_or_connected(&mq, &c[0]).unwrap();
    let mut got: Vec<u32> = lanes.iter().map(|&s| idx.segments[s].id).collect();
    got.sort_unstable();
    assert_eq!(got, vec![1, 2]);
}
