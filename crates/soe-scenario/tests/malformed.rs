//! Every validator error kind and every kind of parse error, each from a committed malformed
//! file under `tests/data/malformed/`. Each file is `tests/data/tiny_compact.ron` (which is
//! valid, see `control_file_is_valid`) with one hand edit.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use soe_scenario::io::{load_scenario, parse_scenario};
use soe_scenario::{FormatError, InvalidKind};
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

fn malformed(name: &str) -> PathBuf {
    data("malformed").join(name)
}

/// Loads a file that must fail validation; checks the first problem's kind, location and reason
/// and that the Display message names the file, the place and the reason.
fn expect_invalid(file: &str, kind: InvalidKind, location: &str, reason: &str) -> FormatError {
    let path = malformed(file);
    let err = match load_scenario(&path) {
        Ok(_) => panic!("{file} loaded although it is malformed"),
        Err(e) => e,
    };
    assert_eq!(err.invalid_kind(), Some(kind), "{file}: {err}");
    let FormatError::Invalid { path: p, errors } = &err else {
        panic!("{file}: expected a validation error, got {err:?}");
    };
    assert_eq!(p, &path);
    assert_eq!(errors[0].kind, kind);
    assert_eq!(errors[0].location, location, "{file}");
    assert_eq!(errors[0].reason, reason, "{file}");
    let msg = err.to_string();
    let path_text = path.display().to_string();
    assert!(msg.starts_with(&format!("{path_text}: ")), "{msg}");
    assert!(msg.contains(&format!("{location}: {reason}")), "{msg}");
    let n = errors.len();
    let tail =
        if n == 1 { "(1 problem in all)".to_string() } else { format!("({n} problems in all)") };
    assert!(msg.ends_with(&tail), "{msg}");
    err
}

/// Loads a file that must fail to parse; checks line, column, reason and the Display message.
fn expect_parse(file: &str, line: usize, cols: std::ops::RangeInclusive<usize>, reason: &str) {
    let path = malformed(file);
    let err = match load_scenario(&path) {
        Ok(_) => panic!("{file} loaded although it is malformed"),
        Err(e) => e,
    };
    assert_eq!(err.invalid_kind(), None);
    let FormatError::Parse { path: p, line: l, col: c, reason: r } = &err else {
        panic!("{file}: expected a parse error, got {err:?}");
    };
    assert_eq!(p, &path);
    assert_eq!(*l, line, "{file}: {err}");
    assert!(cols.contains(c), "{file}: column {c} not in {cols:?}: {err}");
    assert!(r.contains(reason), "{file}: {r:?} does not mention {reason:?}");
    let msg = err.to_string();
    assert!(msg.starts_with(&format!("{}:{line}:{c}: ", path.display())), "{msg}");
    assert!(msg.contains(reason), "{msg}");
}

/// 1-based (line, column) of the first occurrence of `needle` in a file, found by text search
/// (independent of the parser under test).
fn position_of(file: &Path, needle: &str) -> (usize, usize) {
    let text = std::fs::read_to_string(file).unwrap();
    for (i, l) in text.lines().enumerate() {
        if let Some(c) = l.find(needle) {
            return (i + 1, c + 1);
        }
    }
    panic!("{needle:?} not in {}", file.display());
}

#[test]
fn control_file_is_valid() {
    let s = load_scenario(&data("tiny_compact.ron")).unwrap();
    assert_eq!(s.id, "tiny");
    assert_eq!(s.timestamps_us, vec![1_000_000, 1_100_000, 1_200_000]);
    assert_eq!(s.map.lanes.len(), 2);
    assert_eq!(s.map.lane_connectors.len(), 1);
    assert_eq!(s.agents.len(), 2);
    assert!(s.agents[1].states[0].is_none());
}

#[test]
fn non_finite_map_point() {
    expect_invalid(
        "nonfinite_map_polyline.ron",
        InvalidKind::NonFinite,
        "map.lanes[0].centerline[1]",
        "point (NaN, 0) is not finite",
    );
}

#[test]
fn non_finite_agent_state() {
    expect_invalid(
        "nonfinite_agent_state.ron",
        InvalidKind::NonFinite,
        "agents[0].states[1]",
        "has a non-finite field",
    );
}

#[test]
fn non_monotonic_time() {
    expect_invalid(
        "nonmonotonic_time.ron",
        InvalidKind::NonMonotonicTime,
        "timestamps_us[2]",
        "1050000 does not follow 1100000",
    );
}

#[test]
fn irregular_time() {
    expect_invalid(
        "irregular_time.ron",
        InvalidKind::IrregularTime,
        "timestamps_us[2]",
        "step of 150000 us is not 0.1 s +- 20000 us",
    );
}

#[test]
fn empty_polyline() {
    expect_invalid(
        "empty_polyline.ron",
        InvalidKind::EmptyPolyline,
        "map.lanes[0].left_boundary",
        "needs at least 2 points, has 1",
    );
}

#[test]
fn self_intersecting_polygon() {
    expect_invalid(
        "self_intersecting_polygon.ron",
        InvalidKind::SelfIntersecting,
        "map.crosswalks[0].polygon",
        "edge 0 (0->1) crosses edge 2 (2->3)",
    );
}

#[test]
fn degenerate_polyline() {
    expect_invalid(
        "degenerate_polyline.ron",
        InvalidKind::DegeneratePolyline,
        "map.lane_connectors[0].centerline",
        "has zero length (0 m)",
    );
}

#[test]
fn dangling_successor() {
    expect_invalid(
        "dangling_successor.ron",
        InvalidKind::DanglingId,
        "map.lane_connectors[0].successors[0]",
        "lane id 4 does not exist",
    );
}

#[test]
fn dangling_route_roadblock() {
    expect_invalid(
        "dangling_route_roadblock.ron",
        InvalidKind::DanglingId,
        "route.roadblocks[2]",
        "roadblock id 13 does not exist",
    );
}

#[test]
fn dangling_traffic_light_connector() {
    // Id 3 exists, but as a lane: lights are keyed by lane connectors only.
    expect_invalid(
        "dangling_light_connector.ron",
        InvalidKind::DanglingId,
        "traffic_lights[0].lane_connector",
        "lane connector id 3 does not exist",
    );
}

#[test]
fn duplicate_lane_id() {
    // The second lane's id 3 became 1; the references to 3 now dangle too.
    let err = expect_invalid(
        "duplicate_lane_id.ron",
        InvalidKind::DuplicateId,
        "map.lanes[1].id",
        "lane id 1 is also used by map.lanes[0]",
    );
    let FormatError::Invalid { errors, .. } = err else { unreachable!() };
    let got: Vec<(InvalidKind, &str)> =
        errors.iter().map(|e| (e.kind, e.location.as_str())).collect();
    assert_eq!(
        got,
        vec![
            (InvalidKind::DuplicateId, "map.lanes[1].id"),
            (InvalidKind::DanglingId, "map.lane_connectors[0].successors[0]"),
            (InvalidKind::DanglingId, "map.roadblocks[2].lanes[0]"),
            (InvalidKind::DanglingId, "route.lanes[2]"),
        ]
    );
}

#[test]
fn duplicate_agent_id() {
    expect_invalid(
        "duplicate_agent_id.ron",
        InvalidKind::DuplicateId,
        "agents[1].id",
        "track id 7 is used twice",
    );
}

#[test]
fn non_positive_box() {
    expect_invalid(
        "nonpositive_size.ron",
        InvalidKind::NonPositiveSize,
        "agents[0]",
        "box 4.8 x 0 x 1.8 m must be positive",
    );
}

#[test]
fn agent_states_length_mismatch() {
    expect_invalid(
        "length_mismatch.ron",
        InvalidKind::LengthMismatch,
        "agents[0].states",
        "has 2 entries for 3 time stamps",
    );
}

#[test]
fn t0_index_out_of_range() {
    expect_invalid(
        "out_of_range_t0.ron",
        InvalidKind::OutOfRange,
        "t0_index",
        "t0_index 2 leaves no iteration to simulate in 3 time stamps",
    );
}

#[test]
fn unsupported_version() {
    let err = expect_invalid(
        "unsupported_version.ron",
        InvalidKind::UnsupportedVersion,
        "format_version",
        "version 2 is not supported (this build reads 1)",
    );
    // The version check stops validation: nothing else is reported.
    let FormatError::Invalid { errors, .. } = err else { unreachable!() };
    assert_eq!(errors.len(), 1);
}

#[test]
fn unknown_field_names_line_and_column() {
    let path = malformed("unknown_field.ron");
    let (line, col) = position_of(&path, "colour:");
    assert_eq!((line, col), (35, 9), "the hand edit moved");
    expect_parse("unknown_field.ron", line, col..=col, "Unexpected field named `colour`");
}

#[test]
fn wrong_type_names_line_and_column() {
    let path = malformed("wrong_type.ron");
    let (line, col) = position_of(&path, "\"one\"");
    assert_eq!((line, col), (65, 13), "the hand edit moved");
    // ron's span starts at the whitespace before the value: accept the value's column or the
    // one before it.
    expect_parse("wrong_type.ron", line, col - 1..=col, "Expected integer");
}

#[test]
fn missing_field_is_a_parse_error() {
    // `scenario_type` has no default; ron reports it at the closing parenthesis (last line).
    let path = malformed("missing_field.ron");
    let last = std::fs::read_to_string(&path).unwrap().lines().count();
    assert_eq!(last, 119);
    expect_parse("missing_field.ron", last, 1..=1, "missing field named `scenario_type`");
}

#[test]
fn truncated_file_is_a_parse_error_at_its_end() {
    let path = malformed("truncated.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let last_line = text.lines().count();
    let last_len = text.lines().last().unwrap().len();
    assert_eq!((last_line, last_len), (74, 19));
    // The file ends inside `pose: (x: 5.8`: the error is on the last line, at the cut number
    // (column 17) or after it.
    expect_parse("truncated.ron", last_line, 17..=last_len + 1, "Expected");
}

#[test]
fn unreadable_file_is_a_read_error_naming_the_path() {
    let path = malformed("does_not_exist.ron");
    let err = load_scenario(&path).unwrap_err();
    assert!(matches!(err, FormatError::Read { .. }), "{err:?}");
    assert!(err.to_string().starts_with(&format!("{}: cannot read: ", path.display())));
}

#[test]
fn every_file_differs_from_the_valid_control_by_a_small_edit() {
    // Guards the premise of this suite: each malformed file is the control file with one local
    // edit (so that the asserted problem is the only cause).
    let base = std::fs::read_to_string(data("tiny_compact.ron")).unwrap();
    let base_lines: Vec<&str> = base.lines().collect();
    let mut names: Vec<PathBuf> = std::fs::read_dir(data("malformed"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    names.sort();
    assert_eq!(names.len(), 20);
    for p in names {
        let text = std::fs::read_to_string(&p).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        if p.ends_with("truncated.ron") {
            assert!(base.starts_with(&text));
            continue;
        }
        let common_prefix = base_lines.iter().zip(&lines).take_while(|(a, b)| a == b).count();
        let common_suffix =
            base_lines.iter().rev().zip(lines.iter().rev()).take_while(|(a, b)| a == b).count();
        let changed_base = base_lines.len().saturating_sub(common_prefix + common_suffix);
        let changed_new = lines.len().saturating_sub(common_prefix + common_suffix);
        // One changed hunk, except the time files, which edit a time stamp and the ego's.
        let time_file = p.ends_with("nonmonotonic_time.ron") || p.ends_with("irregular_time.ron");
        let limit = if time_file { 15 } else { 1 };
        assert!(
            changed_base <= limit && changed_new <= limit && (changed_base + changed_new) > 0,
            "{}: {changed_base} lines -> {changed_new} lines",
            p.display()
        );
    }
}

#[test]
fn parse_scenario_names_the_given_path() {
    let text = std::fs::read_to_string(malformed("out_of_range_t0.ron")).unwrap();
    let err = parse_scenario(&text, Path::new("somewhere/else.ron")).unwrap_err();
    assert!(err.to_string().starts_with("somewhere/else.ron: t0_index: "), "{err}");
}

#[test]
fn huge_t0_index_is_out_of_range() {
    // t0_index = usize::MAX once overflowed `t0_index + 1` (a wrap in release builds hid the
    // problem, a panic in debug builds).
    let text = std::fs::read_to_string(data("tiny_compact.ron"))
        .unwrap()
        .replace("t0_index: 1,", &format!("t0_index: {},", usize::MAX));
    let err = parse_scenario(&text, Path::new("huge.ron")).unwrap_err();
    assert_eq!(err.invalid_kind(), Some(InvalidKind::OutOfRange), "{err}");
}

#[test]
fn extreme_time_stamps_do_not_overflow() {
    // A step from i64::MIN to i64::MAX once overflowed the subtraction in the validator.
    let text = std::fs::read_to_string(data("tiny_compact.ron")).unwrap().replace(
        "timestamps_us: [1000000, 1100000, 1200000]",
        &format!("timestamps_us: [{}, {}, 1200000]", i64::MIN, i64::MAX),
    );
    let err = parse_scenario(&text, Path::new("extreme.ron")).unwrap_err();
    let FormatError::Invalid { errors, .. } = &err else { panic!("{err:?}") };
    assert_eq!(errors[0].kind, InvalidKind::IrregularTime, "{err}");
    assert_eq!(errors[0].location, "timestamps_us[1]");
    assert_eq!(errors[1].kind, InvalidKind::NonMonotonicTime, "{err}");
    assert_eq!(errors[1].location, "timestamps_us[2]");
}
