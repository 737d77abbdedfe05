//! Scenario RON loader + validator.

use super::*;

fn scenario_err(case: &str) -> (PathBuf, FormatError) {
    let p = corpus(&format!("scenario/{case}.ron"));
    let e = soe_scenario::load_scenario(&p).expect_err(case);
    (p, e)
}

fn scenario_invalid(case: &str, kind: InvalidKind, location: &str) {
    let (p, e) = scenario_err(case);
    assert_eq!(e.invalid_kind(), Some(kind), "{case}: {e}");
    let FormatError::Invalid { errors, .. } = &e else { panic!("{case}: {e:?}") };
    assert_eq!(errors[0].location, location, "{case}: {e}");
    names(&e, &p, &[location]);
}

fn scenario_parse(case: &str, line: usize) {
    let (p, e) = scenario_err(case);
    let FormatError::Parse { line: l, .. } = &e else {
        panic!("{case}: expected a parse error: {e:?}")
    };
    assert_eq!(*l, line, "{case}: {e}");
    names(&e, &p, &[&format!(":{line}:")]);
}

#[test]
fn scenario_valid_base_loads() {
    soe_scenario::load_scenario(&corpus("valid/scenario.ron")).unwrap();
}

#[test]
fn scenario_self_intersecting_polygons() {
    scenario_invalid(
        "self_intersecting_crosswalk",
        InvalidKind::SelfIntersecting,
        "map.crosswalks[0].polygon",
    );
    scenario_invalid(
        "self_intersecting_drivable_area",
        InvalidKind::SelfIntersecting,
        "map.drivable_area[0]",
    );
    let (_, e) = scenario_err("self_intersecting_crosswalk");
    assert!(e.to_string().contains("edge 0 (0->1) crosses edge 2 (2->3)"), "{e}");
}

#[test]
fn scenario_empty_polylines() {
    scenario_invalid("empty_drivable_area", InvalidKind::EmptyPolyline, "map.drivable_area[0]");
    scenario_invalid("empty_centerline", InvalidKind::EmptyPolyline, "map.lanes[1].centerline");
}

#[test]
fn scenario_ids() {
    scenario_invalid("duplicate_roadblock_id", InvalidKind::DuplicateId, "map.roadblocks[2].id");
    scenario_invalid("dangling_route_lane", InvalidKind::DanglingId, "route.lanes[2]");
    scenario_invalid("dangling_neighbor", InvalidKind::DanglingId, "map.lanes[0].left_neighbor");
}

#[test]
fn scenario_numbers_and_time() {
    scenario_invalid(
        "inf_speed_limit",
        InvalidKind::NonFinite,
        "map.lane_connectors[0].speed_limit",
    );
    scenario_invalid("nan_ego_heading", InvalidKind::NonFinite, "ego[1]");
    scenario_invalid("repeated_timestamp", InvalidKind::NonMonotonicTime, "timestamps_us[2]");
    scenario_invalid("negative_agent_width", InvalidKind::NonPositiveSize, "agents[0]");
    scenario_invalid("other_version", InvalidKind::UnsupportedVersion, "format_version");
}

#[test]
fn scenario_parse_errors() {
    let valid = std::fs::read_to_string(corpus("valid/scenario.ron")).unwrap();
    let line_of = |needle: &str| valid.lines().position(|l| l.contains(needle)).unwrap() + 1;
    scenario_parse("wrong_type_t0", line_of("t0_index"));
    scenario_parse("unknown_field", line_of("t0_index") + 1);
    let (p, e) = scenario_err("truncated");
    assert!(matches!(e, FormatError::Parse { .. }), "{e:?}");
    names(&e, &p, &[]);
}

#[test]
fn scenario_huge_file_is_refused_unread() {
    let p = sparse("huge.ron", soe_scenario::io::MAX_FILE_BYTES + 1);
    let e = soe_scenario::load_scenario(&p).unwrap_err();
    assert!(
        matches!(e, FormatError::TooLarge { size, .. } if size == soe_scenario::io::MAX_FILE_BYTES + 1),
        "{e:?}"
    );
    names(&e, &p, &["bytes"]);
}
