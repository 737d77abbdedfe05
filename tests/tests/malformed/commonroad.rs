//! CommonRoad XML.

use super::*;

/// "line N" of the first line of a file holding `needle` (found by text search, independent of
/// the parser under test).
fn line_of(file: &Path, needle: &str) -> String {
    let text = std::fs::read_to_string(file).unwrap();
    let n = text.lines().position(|l| l.contains(needle)).unwrap() + 1;
    format!("line {n}:")
}

fn cr_err(case: &str) -> (PathBuf, ImportError) {
    let p = corpus(&format!("commonroad/{case}.xml"));
    let e = soe_import::import_commonroad(&p).expect_err(case);
    (p, e)
}

#[test]
fn commonroad_valid_base_imports() {
    let s = soe_import::import_commonroad(&corpus("valid/commonroad.xml")).unwrap();
    assert_eq!(s.timestamps_us.len(), 50);
    assert_eq!(s.agents.len(), 1);
}

#[test]
fn commonroad_syntax_and_types() {
    let (p, e) = cr_err("truncated");
    assert!(matches!(e, ImportError::Malformed { format: "XML", .. }), "{e:?}");
    names(&e, &p, &[":"]);
    let (p, e) = cr_err("wrong_type_length");
    assert!(matches!(&e, ImportError::WrongType { found, .. } if found == "\"long\""), "{e:?}");
    names(&e, &p, &[&line_of(&p, ">long<"), "<length>"]);
    let (p, e) = cr_err("missing_orientation");
    assert!(
        matches!(&e, ImportError::Missing { name, .. } if name.contains("orientation")),
        "{e:?}"
    );
    names(&e, &p, &["orientation", &line_of(&p, "<initialState>"), "<initialState>"]);
}

#[test]
fn commonroad_non_finite_numbers() {
    let (p, e) = cr_err("nan_position");
    assert!(matches!(e, ImportError::NonFinite { value, .. } if value.is_nan()), "{e:?}");
    names(&e, &p, &[&line_of(&p, ">NaN<"), "<x>"]);
    let (p, e) = cr_err("inf_velocity");
    assert!(matches!(e, ImportError::NonFinite { value, .. } if value == f64::INFINITY), "{e:?}");
    names(&e, &p, &[&line_of(&p, ">inf<"), "<exact>"]);
}

#[test]
fn commonroad_ids_and_time() {
    let (p, e) = cr_err("dangling_successor");
    assert!(matches!(&e, ImportError::UnknownLane { id, .. } if id == "99"), "{e:?}");
    names(&e, &p, &["lane 1 successors[0]"]);
    let (p, e) = cr_err("duplicate_obstacle_id");
    assert!(matches!(&e, ImportError::DuplicateId { id, .. } if id == "101"), "{e:?}");
    names(&e, &p, &["<dynamicObstacle>", "attribute `id`"]);
    let (p, e) = cr_err("nonmonotonic_time");
    assert!(matches!(e, ImportError::NonMonotonicTime { previous: 6, time: 5, .. }), "{e:?}");
    names(&e, &p, &["obstacle 101", "<state>"]);
    let (p, e) = cr_err("empty_bound");
    assert!(matches!(e, ImportError::Content { .. }), "{e:?}");
    names(&e, &p, &["lane 1", "fewer than 2"]);
}

#[test]
fn commonroad_huge_counts_are_refused() {
    let (p, e) = cr_err("huge_time_step");
    assert!(matches!(e, ImportError::Content { .. }), "{e:?}");
    names(&e, &p, &["<exact>", "1000000000", "out of 0..=99999"]);
    let big = sparse("huge.xml", soe_import::MAX_FILE_BYTES + 1);
    let e = soe_import::import_commonroad(&big).unwrap_err();
    assert!(matches!(e, ImportError::TooLarge { what: "bytes", .. }), "{e:?}");
    names(&e, &big, &["file"]);
}
