//! AV2 log map JSON.

use super::*;

fn map_err(case: &str) -> (PathBuf, ImportError) {
    let pq = tmp(
        &format!("map-{case}.parquet"),
        &fixtures::parquet_bytes(&fixtures::av2_motion_table()).unwrap(),
    );
    let p = corpus(&format!("av2_map/{case}.json"));
    let e = soe_import::import_av2_motion(&pq, &p).expect_err(case);
    (p, e)
}

#[test]
fn av2_map_syntax_and_types() {
    let (p, e) = map_err("truncated");
    assert!(matches!(e, ImportError::Malformed { format: "JSON", .. }), "{e:?}");
    names(&e, &p, &["line", "column"]);
    let (p, e) = map_err("wrong_type_id");
    assert!(matches!(e, ImportError::WrongType { .. }), "{e:?}");
    names(&e, &p, &["line", "column"]);
    let (p, e) = map_err("overflow_number");
    assert!(matches!(e, ImportError::WrongType { .. } | ImportError::Malformed { .. }), "{e:?}");
    names(&e, &p, &["line", "column"]);
    let (p, e) = map_err("missing_successors");
    assert!(
        matches!(&e, ImportError::Missing { what: "key", name, .. } if name.contains("successors")),
        "{e:?}"
    );
    names(&e, &p, &["successors"]);
}

#[test]
fn av2_map_geometry_and_ids() {
    let (p, e) = map_err("empty_polyline");
    assert!(matches!(e, ImportError::Content { .. }), "{e:?}");
    names(&e, &p, &["lane 1", "fewer than 2"]);
    let (p, e) = map_err("self_intersecting_area");
    assert!(matches!(e, ImportError::Invalid { kind: InvalidKind::SelfIntersecting, .. }), "{e:?}");
    names(&e, &p, &["map.drivable_area[0]", "crosses"]);
    let (p, e) = map_err("duplicate_segment_key");
    assert!(matches!(&e, ImportError::DuplicateId { id, .. } if id == "1"), "{e:?}");
    names(&e, &p, &["lane_segments.1"]);
}
