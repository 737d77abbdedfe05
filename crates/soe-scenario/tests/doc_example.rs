//! The example in docs/scenario-format.md loads and validates, and the page's error table
//! quotes what the validator really says.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use glam::DVec2;
use soe_scenario::io::{load_scenario, parse_scenario};
use soe_scenario::{
    AgentType, FormatError, InvalidKind, Layer, LightStatus, MapIndex, Pose, ScenarioType, TurnType,
};
use std::path::{Path, PathBuf};

fn doc_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scenario-format.md")
}

fn doc() -> String {
    std::fs::read_to_string(doc_path()).unwrap()
}

/// The body of the first fenced block opened by exactly "```ron".
fn ron_block(md: &str) -> String {
    let mut lines = md.lines();
    let mut out = String::new();
    for l in lines.by_ref() {
        if l.trim_end() == "```ron" {
            break;
        }
    }
    let mut closed = false;
    for l in lines {
        if l.trim_end() == "```" {
            closed = true;
            break;
        }
        out.push_str(l);
        out.push('\n');
    }
    assert!(closed && !out.is_empty(), "no complete ```ron block in the doc");
    out
}

#[test]
fn doc_example_loads_and_validates() {
    let md = doc();
    let text = ron_block(&md);
    let s = parse_scenario(&text, &doc_path()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.format_version, 1);
    assert_eq!(s.id, "tiny_crossing_0001");
    assert_eq!(s.scenario_type, ScenarioType::StartingStraightTrafficLightIntersectionTraversal);
    // Map counts.
    assert_eq!(s.map.name, "tiny_crossing");
    assert_eq!(s.map.lanes.len(), 2);
    assert_eq!(s.map.lane_connectors.len(), 1);
    assert_eq!(s.map.roadblocks.len(), 3);
    assert_eq!(s.map.crosswalks.len(), 1);
    assert_eq!(s.map.stop_lines.len(), 1);
    assert_eq!(s.map.intersections.len(), 1);
    assert_eq!(s.map.drivable_area.len(), 1);
    assert_eq!(s.map.lanes[1].centerline.len(), 3);
    // Omitted fields take their defaults.
    assert!(s.map.lanes[1].successors.is_empty() && s.map.lanes[1].left_neighbor.is_none());
    assert_eq!(s.map.roadblocks[0].predecessors, Vec::<u32>::new());
    assert_eq!(s.ego[1].ax, 0.0);
    let c = &s.map.lane_connectors[0];
    assert_eq!((c.id, c.turn_type, c.has_traffic_light), (2, TurnType::Straight, true));
    // Time line: 3 stamps, 1 history sample, 2 iterations.
    assert_eq!(s.timestamps_us, vec![1_000_000, 1_100_000, 1_200_000]);
    assert_eq!(s.t0_index, 1);
    assert_eq!(s.num_iterations(), 2);
    assert_eq!(s.ego.len(), 3);
    assert_eq!(s.ego[s.log_index(0)].pose, Pose::new(5.8, 0.0, 0.0));
    // Agents: a car seen throughout, a pedestrian from the second stamp.
    assert_eq!(s.agents.len(), 2);
    assert_eq!(s.agents[0].agent_type, AgentType::Vehicle);
    assert!(s.agents[0].states.iter().all(Option::is_some));
    assert_eq!(s.agents[1].agent_type, AgentType::Pedestrian);
    assert!(s.agents[1].states[0].is_none());
    assert_eq!(s.agents[1].states[2].map(|a| (a.y, a.vy)), Some((-3.88, 1.2)));
    // Lights and route.
    assert_eq!(s.traffic_lights.len(), 1);
    assert_eq!(s.lights_at(0), vec![(2, LightStatus::Red)]);
    assert_eq!(s.lights_at(2), vec![(2, LightStatus::Green)]);
    assert_eq!(s.route.roadblocks, vec![10, 11, 12]);
    assert_eq!(s.route.lanes, vec![1, 2, 3]);
    assert_eq!(s.mission_goal, Some(Pose::new(45.0, 0.0, 0.0)));

    // The geometry means what the prose says.
    let idx = MapIndex::new(&s.map);
    let ego_t0 = s.ego[s.t0_index].pose.point();
    let lanes: Vec<u32> =
        idx.containing(Layer::Lane, ego_t0).iter().map(|&i| idx.segments[i].id).collect();
    assert_eq!(lanes, vec![1], "the ego starts in lane 1");
    let car = s.agents[0].states[1].unwrap();
    assert_eq!(
        idx.nearest_segment(DVec2::new(car.x, car.y)).map(|(i, _)| idx.segments[i].id),
        Some(1)
    );
    let ped = s.agents[1].states[2].unwrap();
    // The pedestrian walks towards the crosswalk (y -3..3): 0.88 m short of it at the end.
    assert!(idx.containing(Layer::Crosswalk, DVec2::new(ped.x, ped.y)).is_empty());
    assert_eq!(idx.within_radius(Layer::Crosswalk, DVec2::new(ped.x, ped.y), 0.9), vec![0]);
    assert!(idx.within_radius(Layer::Crosswalk, DVec2::new(ped.x, ped.y), 0.85).is_empty());
    assert_eq!(idx.containing(Layer::Crosswalk, DVec2::new(ped.x, -2.5)), vec![0]);
    assert_eq!(idx.containing(Layer::LaneConnector, DVec2::new(25.0, 0.0)).len(), 1);
    assert_eq!(idx.containing(Layer::StopLine, DVec2::new(19.8, 0.0)), vec![0]);
    assert!(idx.is_drivable(s.mission_goal.unwrap().point()));
}

#[test]
fn doc_example_with_an_edit_is_rejected() {
    // The test above is not vacuous: the same text with one wrong id fails.
    let text = ron_block(&doc()).replace("lane_connector: 2,", "lane_connector: 1,");
    let err = parse_scenario(&text, Path::new("doc.ron")).unwrap_err();
    assert_eq!(err.invalid_kind(), Some(InvalidKind::DanglingId), "{err}");
}

/// Every kind, by an exhaustive match: adding a variant breaks the build here until the doc
/// and this list are updated.
fn all_kinds() -> Vec<InvalidKind> {
    use InvalidKind::*;
    let v = vec![
        UnsupportedVersion,
        NonFinite,
        NonMonotonicTime,
        IrregularTime,
        EmptyPolyline,
        DegeneratePolyline,
        DanglingId,
        DuplicateId,
        NonPositiveSize,
        LengthMismatch,
        OutOfRange,
        SelfIntersecting,
    ];
    for k in &v {
        match k {
            UnsupportedVersion | NonFinite | NonMonotonicTime | IrregularTime | EmptyPolyline
            | DegeneratePolyline | DanglingId | DuplicateId | NonPositiveSize | LengthMismatch
            | OutOfRange | SelfIntersecting => {}
        }
    }
    v
}

#[test]
fn doc_lists_every_error_kind() {
    let md = doc();
    for k in all_kinds() {
        let row = format!("| `{k:?}` |");
        assert!(md.contains(&row), "the error table has no row for {k:?}");
    }
}

#[test]
fn doc_quotes_the_real_messages() {
    let md = doc();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/malformed");
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let mut kinds_seen = Vec::new();
    for f in files {
        match load_scenario(&f) {
            Ok(_) => panic!("{} is valid", f.display()),
            Err(FormatError::Invalid { errors, .. }) => {
                let first = errors[0].to_string();
                assert!(md.contains(&format!("`{first}`")), "the doc does not quote {first:?}");
                kinds_seen.push(errors[0].kind);
            }
            Err(FormatError::Parse { line, col, reason, .. }) => {
                let head: String = reason.chars().take(30).collect();
                let quoted = format!("s.ron:{line}:{col}: {head}");
                assert!(md.contains(&quoted), "the doc does not quote {quoted:?}");
            }
            Err(e) => panic!("{e}"),
        }
    }
    // The malformed files cover every kind.
    for k in all_kinds() {
        assert!(kinds_seen.contains(&k), "no malformed file produces {k:?}");
    }
}
