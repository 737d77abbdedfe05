//! The validator's other branches, by editing the parsed example scenario in code: each edit
//! must give exactly the listed (kind, location) problems.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec2;
use soe_scenario::{
    InvalidKind, InvalidKind::*, Pose, Scenario, load_scenario, validate_map, validate_scenario,
};
use std::path::Path;

fn tiny() -> Scenario {
    load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tiny.ron")).unwrap()
}

fn problems(s: &Scenario) -> Vec<(InvalidKind, String)> {
    validate_scenario(s).into_iter().map(|e| (e.kind, e.location)).collect()
}

fn expect(edit: impl FnOnce(&mut Scenario), want: &[(InvalidKind, &str)]) {
    let mut s = tiny();
    edit(&mut s);
    let want: Vec<(InvalidKind, String)> = want.iter().map(|(k, l)| (*k, l.to_string())).collect();
    assert_eq!(problems(&s), want);
}

#[test]
fn the_base_is_valid() {
    assert_eq!(problems(&tiny()), vec![]);
    assert!(validate_map(&tiny().map).is_empty());
}

#[test]
fn speed_limits() {
    expect(
        |s| s.map.lanes[1].speed_limit = Some(0.0),
        &[(NonPositiveSize, "map.lanes[1].speed_limit")],
    );
    expect(
        |s| s.map.lane_connectors[0].speed_limit = Some(f64::INFINITY),
        &[(NonFinite, "map.lane_connectors[0].speed_limit")],
    );
    expect(|s| s.map.lanes[0].speed_limit = None, &[]);
}

#[test]
fn polygons() {
    expect(
        |s| s.map.crosswalks[0].polygon.truncate(2),
        &[(EmptyPolyline, "map.crosswalks[0].polygon")],
    );
    // Three collinear points: zero area.
    expect(
        |s| {
            s.map.stop_lines[0].polygon =
                vec![DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0), DVec2::new(2.0, 2.0)]
        },
        &[(DegeneratePolyline, "map.stop_lines[0].polygon")],
    );
    expect(|s| s.map.drivable_area[0][2].y = f64::NAN, &[(NonFinite, "map.drivable_area[0][2]")]);
    // A clockwise ring is as good as a counter-clockwise one.
    expect(|s| s.map.intersections[0].polygon.reverse(), &[]);
}

#[test]
fn map_references() {
    expect(|s| s.map.lanes[0].roadblock = 99, &[(DanglingId, "map.lanes[0].roadblock")]);
    expect(
        |s| s.map.lanes[1].predecessors = vec![2, 5],
        &[(DanglingId, "map.lanes[1].predecessors[1]")],
    );
    expect(
        |s| s.map.lanes[0].left_neighbor = Some(42),
        &[(DanglingId, "map.lanes[0].left_neighbor")],
    );
    // A neighbour may be any lane or connector id (one id space).
    expect(|s| s.map.lanes[0].right_neighbor = Some(3), &[]);
    expect(
        |s| s.map.lane_connectors[0].stop_lines = vec![1, 2],
        &[(DanglingId, "map.lane_connectors[0].stop_lines[1]")],
    );
    expect(
        |s| s.map.lane_connectors[0].intersection = Some(9),
        &[(DanglingId, "map.lane_connectors[0].intersection")],
    );
    expect(|s| s.map.roadblocks[1].lanes.push(4), &[(DanglingId, "map.roadblocks[1].lanes[1]")]);
    expect(
        |s| s.map.roadblocks[1].predecessors = vec![10, 77],
        &[(DanglingId, "map.roadblocks[1].predecessors[1]")],
    );
    expect(|s| s.route.lanes.push(8), &[(DanglingId, "route.lanes[3]")]);
}

#[test]
fn duplicate_ids() {
    expect(
        |s| s.map.roadblocks[2].id = 10,
        &[
            (DuplicateId, "map.roadblocks[2].id"),
            // Lane 3 still names roadblock 12, which is gone.
            (DanglingId, "map.lanes[1].roadblock"),
            (DanglingId, "map.roadblocks[1].successors[0]"),
            (DanglingId, "route.roadblocks[2]"),
        ],
    );
    // A connector reusing a lane's id.
    expect(
        |s| s.map.lane_connectors[0].id = 3,
        &[
            (DuplicateId, "map.lane_connectors[0].id"),
            (DanglingId, "map.lanes[0].successors[0]"),
            (DanglingId, "map.lanes[1].predecessors[0]"),
            (DanglingId, "map.roadblocks[1].lanes[0]"),
            (DanglingId, "traffic_lights[0].lane_connector"),
            (DanglingId, "route.lanes[1]"),
        ],
    );
}

#[test]
fn time_line() {
    expect(
        |s| {
            s.timestamps_us.truncate(1);
            s.ego.truncate(1);
            s.agents.clear();
            s.traffic_lights.clear();
            s.t0_index = 0;
        },
        &[(OutOfRange, "timestamps_us"), (OutOfRange, "t0_index")],
    );
    // 0.1 s +- 20 ms is accepted at both ends, not beyond.
    expect(
        |s| {
            s.timestamps_us = vec![0, 80_000, 200_000];
            for (e, t) in s.ego.iter_mut().zip([0, 80_000, 200_000]) {
                e.timestamp_us = t;
            }
        },
        &[],
    );
    expect(
        |s| {
            s.timestamps_us = vec![0, 79_999, 200_000];
            for (e, t) in s.ego.iter_mut().zip([0, 79_999, 200_000]) {
                e.timestamp_us = t;
            }
        },
        &[(IrregularTime, "timestamps_us[1]"), (IrregularTime, "timestamps_us[2]")],
    );
    expect(|s| s.ego[2].timestamp_us += 1, &[(LengthMismatch, "ego[2].timestamp_us")]);
    expect(
        |s| {
            s.ego.pop();
        },
        &[(LengthMismatch, "ego")],
    );
    expect(
        |s| s.traffic_lights[0].states.push(Default::default()),
        &[(LengthMismatch, "traffic_lights[0].states")],
    );
    // t0_index = len - 2 is the last one that leaves an iteration.
    expect(|s| s.t0_index = 1, &[]);
    expect(|s| s.t0_index = 0, &[]);
}

#[test]
fn ego_agents_and_goal() {
    expect(|s| s.ego[0].steering_rate = f64::NAN, &[(NonFinite, "ego[0]")]);
    expect(|s| s.ego[1].pose.heading = f64::NEG_INFINITY, &[(NonFinite, "ego[1]")]);
    expect(|s| s.agents[1].height = -1.0, &[(NonPositiveSize, "agents[1]")]);
    expect(|s| s.agents[0].length = f64::NAN, &[(NonFinite, "agents[0].length")]);
    expect(
        |s| s.agents[1].states[2].as_mut().unwrap().vy = f64::NAN,
        &[(NonFinite, "agents[1].states[2]")],
    );
    // An unobserved state is never checked.
    expect(|s| s.agents[0].states[0] = None, &[]);
    expect(
        |s| s.mission_goal = Some(Pose::new(1.0, f64::NAN, 0.0)),
        &[(NonFinite, "mission_goal.y")],
    );
    expect(|s| s.mission_goal = None, &[]);
}

#[test]
fn every_problem_is_reported_not_just_the_first() {
    let mut s = tiny();
    s.map.lanes[0].centerline[0].x = f64::NAN;
    s.agents[0].width = 0.0;
    s.route.roadblocks[0] = 1;
    let errors = validate_scenario(&s);
    let kinds: Vec<InvalidKind> = errors.iter().map(|e| e.kind).collect();
    assert_eq!(kinds, vec![NonFinite, NonPositiveSize, DanglingId]);
    assert_eq!(errors[0].to_string(), "map.lanes[0].centerline[0]: point (NaN, 0) is not finite");
}
