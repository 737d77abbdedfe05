//! The malformed-input corpus (`tests/malformed/`, README there): every loader refuses every
//! case with the exact error kind, and the message names the file and the place. Text cases
//! are committed files; binary cases (parquet, feather, burnpack) are the valid fixtures of
//! `soe_e2e::fixtures` with one edit, written to a temporary folder; "huge" cases are sparse
//! files or footers that declare more than they hold, refused before anything is allocated.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

use soe_e2e::fixtures::{self, Column, Table};
use soe_import::ImportError;
use soe_models::ModelError;
use soe_scenario::InvalidKind;
use soe_scenario::io::FormatError;
use std::path::{Path, PathBuf};

fn corpus(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("malformed").join(rel)
}

fn tmp_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("soe-malformed-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tmp(name: &str, bytes: &[u8]) -> PathBuf {
    let p = tmp_dir().join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// A sparse file of `len` bytes: no disk, no memory, but a size the loaders must refuse.
fn sparse(name: &str, len: u64) -> PathBuf {
    let p = tmp_dir().join(name);
    std::fs::File::create(&p).unwrap().set_len(len).unwrap();
    p
}

/// The message names the file and every given piece of the place.
fn names(err: &dyn std::fmt::Display, file: &Path, place: &[&str]) {
    let msg = err.to_string();
    assert!(
        msg.contains(&file.display().to_string()),
        "message does not name {}: {msg}",
        file.display()
    );
    for p in place {
        assert!(msg.contains(p), "message does not name the place {p:?}: {msg}");
    }
}

// ------------------------------------------------------------------------------------------
// Scenario RON loader + validator
// ------------------------------------------------------------------------------------------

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

// ------------------------------------------------------------------------------------------
// AV2 motion forecasting: parquet + log map JSON
// ------------------------------------------------------------------------------------------

fn valid_map() -> PathBuf {
    corpus("valid/av2_map.json")
}

fn motion(name: &str, t: &Table) -> Result<soe_scenario::Scenario, (PathBuf, ImportError)> {
    let p = tmp(name, &fixtures::parquet_bytes(t).unwrap());
    soe_import::import_av2_motion(&p, &valid_map()).map_err(|e| (p, e))
}

fn set_f64(t: &mut Table, col: &str, row: usize, v: f64) {
    let Some(Column::F64(c)) = fixtures::column(t, col) else { panic!("{col}") };
    c[row] = v;
}

fn set_i64(t: &mut Table, col: &str, row: usize, v: i64) {
    let Some(Column::I64(c)) = fixtures::column(t, col) else { panic!("{col}") };
    c[row] = v;
}

/// Rewrites a parquet file's footer (row-group metadata) and nothing else.
fn parquet_with_footer(
    bytes: &[u8],
    edit: impl FnMut(
        parquet::file::metadata::RowGroupMetaData,
    ) -> parquet::file::metadata::RowGroupMetaData,
) -> Vec<u8> {
    use parquet::file::reader::FileReader;
    let p = tmp(&format!("footer-src-{}.parquet", bytes.len()), bytes);
    let r =
        parquet::file::reader::SerializedFileReader::new(std::fs::File::open(&p).unwrap()).unwrap();
    let meta = r.metadata().clone();
    let n = bytes.len();
    let footer_len = u32::from_le_bytes(bytes[n - 8..n - 4].try_into().unwrap()) as usize;
    let mut out = bytes[..n - 8 - footer_len].to_vec();
    let mut b = meta.into_builder();
    let rgs = b.take_row_groups().into_iter().map(edit).collect();
    let meta = b.set_row_groups(rgs).build();
    let mut footer = Vec::new();
    parquet::file::metadata::ParquetMetaDataWriter::new(&mut footer, &meta).finish().unwrap();
    out.extend_from_slice(&footer);
    out
}

#[test]
fn av2_motion_valid_base_imports() {
    let s = motion("valid.parquet", &fixtures::av2_motion_table()).unwrap();
    assert_eq!(s.timestamps_us.len(), fixtures::STEPS);
    assert_eq!(s.agents.len(), 1);
}

#[test]
fn av2_motion_truncated_and_not_parquet() {
    let bytes = fixtures::parquet_bytes(&fixtures::av2_motion_table()).unwrap();
    let p = tmp("truncated.parquet", &bytes[..bytes.len() / 2]);
    let e = soe_import::import_av2_motion(&p, &valid_map()).unwrap_err();
    assert!(matches!(e, ImportError::Malformed { format: "parquet", .. }), "{e:?}");
    names(&e, &p, &["footer"]);
    let p = tmp("json.parquet", fixtures::AV2_MAP_JSON.as_bytes());
    let e = soe_import::import_av2_motion(&p, &valid_map()).unwrap_err();
    assert!(matches!(e, ImportError::Malformed { format: "parquet", .. }), "{e:?}");
}

#[test]
fn av2_motion_wrong_type_and_missing_column() {
    let mut t = fixtures::av2_motion_table();
    let Some(c) = fixtures::column(&mut t, "timestep") else { panic!() };
    let Column::I64(v) = c.clone() else { panic!() };
    *c = Column::F64(v.iter().map(|x| *x as f64).collect());
    let (p, e) = motion("wrong_type.parquet", &t).unwrap_err();
    assert!(matches!(e, ImportError::WrongType { expected: "an integer", .. }), "{e:?}");
    names(&e, &p, &["column `timestep`", "row 0"]);
    let mut t = fixtures::av2_motion_table();
    t.retain(|(n, _)| n != "heading");
    let (p, e) = motion("missing.parquet", &t).unwrap_err();
    assert!(
        matches!(&e, ImportError::Missing { what: "column", name, .. } if name == "heading"),
        "{e:?}"
    );
    names(&e, &p, &["heading"]);
}

#[test]
fn av2_motion_non_finite_values() {
    let mut t = fixtures::av2_motion_table();
    set_f64(&mut t, "position_x", 3, f64::NAN);
    let (p, e) = motion("nan.parquet", &t).unwrap_err();
    assert!(matches!(e, ImportError::NonFinite { .. }), "{e:?}");
    names(&e, &p, &["column `position_x`, row 3"]);
    let mut t = fixtures::av2_motion_table();
    set_f64(&mut t, "velocity_y", 60, f64::INFINITY);
    let (p, e) = motion("inf.parquet", &t).unwrap_err();
    assert!(matches!(e, ImportError::NonFinite { value, .. } if value == f64::INFINITY), "{e:?}");
    names(&e, &p, &["column `velocity_y`, row 60"]);
}

#[test]
fn av2_motion_repeated_and_negative_time_steps() {
    let mut t = fixtures::av2_motion_table();
    set_i64(&mut t, "timestep", 6, 5);
    let (p, e) = motion("repeat.parquet", &t).unwrap_err();
    assert!(matches!(e, ImportError::NonMonotonicTime { previous: 5, time: 5, .. }), "{e:?}");
    names(&e, &p, &["row 6", "track AV", "row 5"]);
    let mut t = fixtures::av2_motion_table();
    set_i64(&mut t, "timestep", 8, -3);
    let (p, e) = motion("negative.parquet", &t).unwrap_err();
    assert!(matches!(e, ImportError::Content { .. }), "{e:?}");
    names(&e, &p, &["column `timestep`, row 8", "-3"]);
}

#[test]
fn av2_motion_dangling_and_unknown_values() {
    let mut t = fixtures::av2_motion_table();
    let Some(Column::Str(tr)) = fixtures::column(&mut t, "track_id") else { panic!() };
    for s in tr.iter_mut().filter(|s| s.as_str() == "AV") {
        *s = "8".into();
    }
    let (p, e) = motion("no_ego.parquet", &t).unwrap_err();
    assert!(matches!(e, ImportError::Content { .. }), "{e:?}");
    names(&e, &p, &["column `track_id`", "AV"]);
    let mut t = fixtures::av2_motion_table();
    let Some(Column::Str(k)) = fixtures::column(&mut t, "object_type") else { panic!() };
    k[50] = "hovercraft".into(); // the first row of track 7 gives its type
    let (p, e) = motion("type.parquet", &t).unwrap_err();
    assert!(matches!(&e, ImportError::WrongType { found, .. } if found == "hovercraft"), "{e:?}");
    names(&e, &p, &["column `object_type`, track 7"]);
}

#[test]
fn av2_motion_declared_billion_rows_is_refused() {
    let bytes = fixtures::parquet_bytes(&fixtures::av2_motion_table()).unwrap();
    let big = parquet_with_footer(&bytes, |rg| {
        rg.into_builder().set_num_rows(1_000_000_000).build().unwrap()
    });
    let p = tmp("billion.parquet", &big);
    let e = soe_import::import_av2_motion(&p, &valid_map()).unwrap_err();
    assert!(matches!(e, ImportError::TooLarge { what: "rows", count: 1_000_000_000, .. }), "{e:?}");
    names(&e, &p, &["footer num_rows"]);
    let big = parquet_with_footer(&bytes, |rg| {
        let cols = rg
            .columns()
            .iter()
            .map(|c| c.clone().into_builder().set_total_uncompressed_size(1 << 40).build().unwrap())
            .collect();
        rg.into_builder().set_column_metadata(cols).build().unwrap()
    });
    let p = tmp("huge_chunk.parquet", &big);
    let e = soe_import::import_av2_motion(&p, &valid_map()).unwrap_err();
    assert!(matches!(e, ImportError::TooLarge { what: "uncompressed bytes", .. }), "{e:?}");
    names(&e, &p, &["row group 0, column `observed`"]);
}

#[test]
fn av2_motion_track_grid_blowup_is_refused() {
    // 3000 one-row tracks and one at time step 9999: a 30-million-cell grid from 3000 rows.
    let n = 3000;
    let mut t = fixtures::av2_motion_table();
    for (_, c) in t.iter_mut() {
        match c {
            Column::Str(v) => v.truncate(n),
            Column::I64(v) => v.truncate(n),
            Column::F64(v) => v.truncate(n),
        }
        while c.len() < n {
            match c {
                Column::Str(v) => v.push(v[0].clone()),
                Column::I64(v) => v.push(v[0]),
                Column::F64(v) => v.push(v[0]),
            }
        }
    }
    let Some(Column::Str(tr)) = fixtures::column(&mut t, "track_id") else { panic!() };
    for (i, s) in tr.iter_mut().enumerate() {
        *s = (1000 + i).to_string();
    }
    set_i64(&mut t, "timestep", 0, 9999);
    let (p, e) = motion("grid.parquet", &t).unwrap_err();
    assert!(matches!(e, ImportError::TooLarge { count: 30_000_000, .. }), "{e:?}");
    names(&e, &p, &["track_id", "timestep"]);
}

#[test]
fn av2_huge_files_are_refused_unread() {
    let big = soe_import::MAX_FILE_BYTES + 1;
    let pq = sparse("huge.parquet", big);
    let e = soe_import::import_av2_motion(&pq, &valid_map()).unwrap_err();
    assert!(matches!(e, ImportError::TooLarge { what: "bytes", .. }), "{e:?}");
    names(&e, &pq, &["file"]);
    let ok = tmp("ok.parquet", &fixtures::parquet_bytes(&fixtures::av2_motion_table()).unwrap());
    let js = sparse("huge.json", big);
    let e = soe_import::import_av2_motion(&ok, &js).unwrap_err();
    assert!(matches!(e, ImportError::TooLarge { what: "bytes", .. }), "{e:?}");
    names(&e, &js, &["file"]);
}

// ------------------------------------------------------------------------------------------
// AV2 log map JSON
// ------------------------------------------------------------------------------------------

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

// ------------------------------------------------------------------------------------------
// AV2 sensor logs: annotations + ego poses (Arrow IPC / feather)
// ------------------------------------------------------------------------------------------

fn sensor(name: &str, ann: &Table, poses: &Table) -> Result<soe_scenario::Scenario, ImportError> {
    let d = tmp_dir().join(name);
    std::fs::create_dir_all(&d).unwrap();
    let a = d.join("annotations.feather");
    std::fs::write(&a, fixtures::feather_bytes(ann).unwrap()).unwrap();
    let p = d.join("city_SE3_egovehicle.feather");
    std::fs::write(&p, fixtures::feather_bytes(poses).unwrap()).unwrap();
    soe_import::import_av2_sensor(&a, &p, &valid_map())
}

fn ann_path(name: &str) -> PathBuf {
    tmp_dir().join(name).join("annotations.feather")
}

#[test]
fn av2_sensor_valid_base_imports() {
    let s = sensor("s-valid", &fixtures::av2_annotations_table(), &fixtures::av2_poses_table())
        .unwrap();
    assert_eq!(s.timestamps_us.len(), fixtures::STEPS);
    assert_eq!(s.agents.len(), 1);
}

#[test]
fn av2_sensor_truncated_and_declared_footer() {
    let bytes = fixtures::feather_bytes(&fixtures::av2_annotations_table()).unwrap();
    let poses =
        tmp("poses.feather", &fixtures::feather_bytes(&fixtures::av2_poses_table()).unwrap());
    let p = tmp("trunc.feather", &bytes[..bytes.len() * 2 / 3]);
    let e = soe_import::import_av2_sensor(&p, &poses, &valid_map()).unwrap_err();
    assert!(matches!(e, ImportError::Malformed { format: "Arrow IPC (feather)", .. }), "{e:?}");
    names(&e, &p, &["file magic"]);
    // The footer length says 2 GB: refused before arrow-ipc allocates it.
    let mut b = bytes.clone();
    let n = b.len();
    b[n - 10..n - 6].copy_from_slice(&0x7fff_fff0_i32.to_le_bytes());
    let p = tmp("footer_len.feather", &b);
    let e = soe_import::import_av2_sensor(&p, &poses, &valid_map()).unwrap_err();
    assert!(matches!(e, ImportError::Malformed { .. }), "{e:?}");
    names(&e, &p, &["footer length", "2147483632"]);
    let p = sparse("huge.feather", soe_import::MAX_FILE_BYTES + 1);
    let e = soe_import::import_av2_sensor(&p, &poses, &valid_map()).unwrap_err();
    assert!(matches!(e, ImportError::TooLarge { what: "bytes", .. }), "{e:?}");
    names(&e, &p, &["file"]);
}

#[test]
fn av2_sensor_types_values_and_ids() {
    let poses = fixtures::av2_poses_table();
    let mut a = fixtures::av2_annotations_table();
    let Some(c) = fixtures::column(&mut a, "timestamp_ns") else { panic!() };
    let Column::I64(v) = c.clone() else { panic!() };
    *c = Column::F64(v.iter().map(|x| *x as f64).collect());
    let e = sensor("s-type", &a, &poses).unwrap_err();
    assert!(matches!(e, ImportError::WrongType { expected: "an int64 column", .. }), "{e:?}");
    names(&e, &ann_path("s-type"), &["column `timestamp_ns`"]);

    let mut a = fixtures::av2_annotations_table();
    a.retain(|(n, _)| n != "category");
    let e = sensor("s-missing", &a, &poses).unwrap_err();
    assert!(matches!(&e, ImportError::Missing { name, .. } if name == "category"), "{e:?}");
    names(&e, &ann_path("s-missing"), &["category"]);

    // A NaN is a non-finite value, not a null (the loader used to say "null").
    let mut a = fixtures::av2_annotations_table();
    set_f64(&mut a, "tx_m", 4, f64::NAN);
    let e = sensor("s-nan", &a, &poses).unwrap_err();
    assert!(matches!(e, ImportError::NonFinite { .. }), "{e:?}");
    names(&e, &ann_path("s-nan"), &["column `tx_m`, row 4"]);

    let mut a = fixtures::av2_annotations_table();
    set_i64(&mut a, "timestamp_ns", 3, 1_200_000_000);
    let e = sensor("s-dup", &a, &poses).unwrap_err();
    assert!(matches!(&e, ImportError::DuplicateId { id, .. } if id == "car-1"), "{e:?}");
    names(&e, &ann_path("s-dup"), &["row 3", "sweep 1200000000 ns"]);

    let mut a = fixtures::av2_annotations_table();
    set_i64(&mut a, "timestamp_ns", 0, i64::MIN);
    let e = sensor("s-neg", &a, &poses).unwrap_err();
    assert!(matches!(e, ImportError::Content { .. }), "{e:?}");
    names(&e, &ann_path("s-neg"), &["column `timestamp_ns`, row 0"]);
}

#[test]
fn av2_sensor_track_grid_blowup_is_refused() {
    // 5000 tracks seen once each at 5000 distinct sweeps: a 25-million-cell grid.
    let n = 5000;
    let t: Vec<i64> = (0..n).map(|k| 1_000_000_000 + k as i64 * 100_000_000).collect();
    let mut poses = fixtures::av2_poses_table();
    for (name, c) in poses.iter_mut() {
        *c = match name.as_str() {
            "timestamp_ns" => Column::I64(t.clone()),
            "qw" => Column::F64(vec![1.0; n]),
            "tx_m" => Column::F64((0..n).map(|k| 20.0 + 0.8 * k as f64).collect()),
            _ => Column::F64(vec![0.0; n]),
        };
    }
    let mut a = fixtures::av2_annotations_table();
    for (name, c) in a.iter_mut() {
        *c = match c {
            Column::I64(_) => Column::I64(t.clone()),
            Column::Str(v) if name == "track_uuid" => {
                Column::Str((0..n).map(|k| format!("t{k}")).collect())
            }
            Column::Str(v) => Column::Str(vec![v[0].clone(); n]),
            Column::F64(v) => Column::F64(vec![v[0]; n]),
        };
    }
    let e = sensor("s-grid", &a, &poses).unwrap_err();
    assert!(matches!(e, ImportError::TooLarge { count: 25_000_000, .. }), "{e:?}");
    names(&e, &ann_path("s-grid"), &["tracks x sweeps"]);
}

// ------------------------------------------------------------------------------------------
// CommonRoad XML
// ------------------------------------------------------------------------------------------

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

// ------------------------------------------------------------------------------------------
// Checkpoints (soe-models: meta.json + model.bpk)
// ------------------------------------------------------------------------------------------

use soe_models::train::{CheckpointMeta, EpochReport, PlannerKind, TrainConfig};

fn small_config(planner: PlannerKind) -> TrainConfig {
    let mut c = TrainConfig::default_for(planner, 0);
    c.plantf.dim = 16;
    c.plantf.layers = 1;
    c.plantf.heads = 2;
    c.plantf.modes = 2;
    c.raster_cnn.widths = [4, 4, 4, 4];
    c.raster_cnn.head_hidden = 16;
    c
}

fn meta_json(cfg: &TrainConfig) -> serde_json::Value {
    let report = EpochReport {
        epoch: 1,
        train_loss: 1.0,
        val_loss: 1.0,
        val_ade: 1.0,
        val_fde: 1.0,
        val_ols: 0.5,
        samples_per_s: 1.0,
        num_params: 1,
    };
    let m = CheckpointMeta {
        format_version: soe_models::checkpoint::CHECKPOINT_FORMAT_VERSION,
        config: cfg.clone(),
        report,
    };
    serde_json::to_value(&m).unwrap()
}

fn save_model(cfg: &TrainConfig, path: &Path) {
    use burn::module::Module;
    let dev = soe_models::cpu_device();
    match cfg.planner {
        PlannerKind::Raster => cfg.raster_cnn.init(&dev).save_file(path).unwrap(),
        PlannerKind::Plantf => cfg.plantf.init(&dev).save_file(path).unwrap(),
    }
}

/// A checkpoint folder: `meta` as meta.json and a model saved from `weights`' configuration.
fn checkpoint(name: &str, meta: &serde_json::Value, weights: &TrainConfig) -> PathBuf {
    let d = tmp_dir().join(name);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("meta.json"), serde_json::to_string_pretty(meta).unwrap()).unwrap();
    save_model(weights, &d.join("model.bpk"));
    d
}

fn load_err(d: &Path) -> ModelError {
    soe_models::planner::LearnedPlanner::load(d, "t").expect_err("malformed checkpoint loaded")
}

#[test]
fn checkpoint_valid_base_loads() {
    for k in [PlannerKind::Raster, PlannerKind::Plantf] {
        let c = small_config(k);
        let d = checkpoint(&format!("ck-valid-{}", k.name()), &meta_json(&c), &c);
        soe_models::planner::LearnedPlanner::load(&d, "t").unwrap();
    }
}

#[test]
fn checkpoint_truncated_and_not_burnpack() {
    let c = small_config(PlannerKind::Plantf);
    let d = checkpoint("ck-trunc", &meta_json(&c), &c);
    let f = d.join("model.bpk");
    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(&f, &bytes[..bytes.len() / 2]).unwrap();
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointCorrupt { .. }), "{e:?}");
    names(&e, &f, &["corrupt checkpoint"]);
    std::fs::write(&f, &bytes[..6]).unwrap();
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointCorrupt { .. }), "{e:?}");
    names(&e, &f, &["truncated: 6 bytes"]);
    std::fs::write(&f, b"{\"not\": \"a burnpack\"}").unwrap();
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointCorrupt { .. }), "{e:?}");
    names(&e, &f, &["not a burnpack file"]);
}

#[test]
fn checkpoint_header_declaring_huge_metadata_is_refused() {
    let c = small_config(PlannerKind::Raster);
    let d = checkpoint("ck-huge", &meta_json(&c), &c);
    let f = d.join("model.bpk");
    let mut bytes = std::fs::read(&f).unwrap();
    bytes[6..10].copy_from_slice(&0x0600_0000u32.to_le_bytes()); // 96 MiB of metadata
    std::fs::write(&f, &bytes).unwrap();
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointCorrupt { .. }), "{e:?}");
    names(&e, &f, &["declares 100663296 bytes of metadata"]);
}

#[test]
fn checkpoint_wrong_shapes_and_wrong_model_kind() {
    let c = small_config(PlannerKind::Plantf);
    let mut wider = c.clone();
    wider.plantf.dim = 32;
    let d = checkpoint("ck-shape", &meta_json(&c), &wider);
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointMismatch { .. }), "{e:?}");
    names(&e, &d.join("model.bpk"), &["does not match", "shape"]);
    // meta.json says PlanTf, the weights are RasterCnn's: tensors are missing.
    let d = checkpoint("ck-kind", &meta_json(&c), &small_config(PlannerKind::Raster));
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointMismatch { .. }), "{e:?}");
    names(&e, &d.join("model.bpk"), &["does not match"]);
}

#[test]
fn checkpoint_missing_model_file() {
    let c = small_config(PlannerKind::Plantf);
    let d = checkpoint("ck-missing", &meta_json(&c), &c);
    std::fs::remove_file(d.join("model.bpk")).unwrap();
    let e = load_err(&d);
    assert!(matches!(e, ModelError::Checkpoint { .. }), "{e:?}");
    names(&e, &d.join("model.bpk"), &[]);
}

#[test]
fn checkpoint_meta_version_types_and_sizes() {
    let c = small_config(PlannerKind::Plantf);
    let mut m = meta_json(&c);
    m["format_version"] = 2.into();
    let d = checkpoint("ck-version", &m, &c);
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointVersion { found: 2, expected: 1, .. }), "{e:?}");
    names(&e, &d.join("meta.json"), &["version 2"]);

    let mut m = meta_json(&c);
    m["config"]["seed"] = "zero".into();
    let d = checkpoint("ck-type", &m, &c);
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointMeta { line, .. } if line > 1), "{e:?}");
    names(&e, &d.join("meta.json"), &["invalid type"]);

    let mut m = meta_json(&c);
    m["config"]["colour"] = "red".into();
    let d = checkpoint("ck-unknown", &m, &c);
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointMeta { .. }), "{e:?}");
    names(&e, &d.join("meta.json"), &["unknown field `colour`"]);

    // A billion-wide model would be allocated before its weights are read: refused.
    let mut m = meta_json(&c);
    m["config"]["plantf"]["dim"] = 1_000_000_000u64.into();
    let d = checkpoint("ck-dim", &m, &c);
    let e = load_err(&d);
    assert!(
        matches!(&e, ModelError::CheckpointConfig { field, .. } if field == "config.plantf.dim"),
        "{e:?}"
    );
    names(&e, &d.join("meta.json"), &["config.plantf.dim", "1000000000"]);

    let mut m = meta_json(&c);
    m["config"]["plantf"]["heads"] = 3.into();
    let d = checkpoint("ck-heads", &m, &c);
    let e = load_err(&d);
    assert!(
        matches!(&e, ModelError::CheckpointConfig { field, .. } if field == "config.plantf.heads"),
        "{e:?}"
    );
    names(&e, &d.join("meta.json"), &["3 heads do not divide dim 16"]);
}

/// Writes the fuzz seed corpora (`fuzz/corpus/<target>/`) and the fixed checkpoint of the
/// checkpoint target (`fuzz/seeds/checkpoint/`) from the valid fixtures and this corpus.
/// Not a test: `cargo test --release -p soe-e2e --test malformed -- --ignored write_fuzz_seeds`.
#[test]
#[ignore = "writes fuzz seeds; run by hand (docs/hardening.md)"]
fn write_fuzz_seeds() {
    let fuzz = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let put = |target: &str, name: &str, bytes: &[u8]| {
        let d = fuzz.join("corpus").join(target);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(name), bytes).unwrap();
    };
    let copy_dir = |target: &str, dir: &str| {
        for e in std::fs::read_dir(corpus(dir)).unwrap() {
            let p = e.unwrap().path();
            put(target, &p.file_name().unwrap().to_string_lossy(), &std::fs::read(&p).unwrap());
        }
    };
    put("scenario_ron", "valid.ron", fixtures::SCENARIO_RON.as_bytes());
    copy_dir("scenario_ron", "scenario");
    put("av2_map", "valid.json", fixtures::AV2_MAP_JSON.as_bytes());
    copy_dir("av2_map", "av2_map");
    put("commonroad", "valid.xml", fixtures::COMMONROAD_XML.as_bytes());
    copy_dir("commonroad", "commonroad");
    put(
        "av2_motion",
        "valid.parquet",
        &fixtures::parquet_bytes(&fixtures::av2_motion_table()).unwrap(),
    );
    put(
        "av2_sensor",
        "valid.feather",
        &fixtures::feather_bytes(&fixtures::av2_annotations_table()).unwrap(),
    );
    let c = small_config(PlannerKind::Plantf);
    let d = checkpoint("ck-seed", &meta_json(&c), &c);
    let seeds = fuzz.join("seeds/checkpoint");
    std::fs::create_dir_all(&seeds).unwrap();
    let meta = std::fs::read(d.join("meta.json")).unwrap();
    let model = std::fs::read(d.join("model.bpk")).unwrap();
    std::fs::write(seeds.join("meta.json"), &meta).unwrap();
    std::fs::write(seeds.join("model.bpk"), &model).unwrap();
    put("checkpoint", "model.bin", &[&[0u8][..], &model].concat());
    put("checkpoint", "meta.bin", &[&[1u8][..], &meta].concat());
}

// ------------------------------------------------------------------------------------------
// Regressions found by fuzzing (fuzz/, docs/hardening.md)
// ------------------------------------------------------------------------------------------

#[test]
fn fuzz_regression_parquet_negative_column_chunk() {
    // parquet-58 asserted `column start and length should not be negative` (a panic).
    let p = corpus("regression/fuzz_av2_motion_negative_chunk.parquet");
    let e = soe_import::import_av2_motion(&p, &valid_map()).unwrap_err();
    assert!(matches!(e, ImportError::Malformed { format: "parquet", .. }), "{e:?}");
    names(&e, &p, &["row group 0, column"]);
}

#[test]
fn fuzz_regression_feather_buffer_out_of_range() {
    // arrow-ipc-58 panicked slicing a buffer past its body (arrow-buffer immutable.rs:298).
    let poses =
        tmp("reg-poses.feather", &fixtures::feather_bytes(&fixtures::av2_poses_table()).unwrap());
    let p = corpus("regression/fuzz_av2_sensor_arrow_panic.feather");
    let e = soe_import::import_av2_sensor(&p, &poses, &valid_map()).unwrap_err();
    assert!(matches!(e, ImportError::Malformed { format: "Arrow IPC (feather)", .. }), "{e:?}");
    names(&e, &p, &[]);
}

#[test]
fn fuzz_regression_parquet_dictionary_declaring_a_billion_values() {
    // A 3.7 KB file whose dictionary page header declares ~1.6 billion values: parquet-58
    // allocated them (3.4 GB RSS in the fuzzer, 13 GB in a test). Now refused from the page
    // headers before decoding.
    let p = corpus("regression/fuzz_av2_motion_dictionary_oom.parquet");
    let e = soe_import::import_av2_motion(&p, &valid_map()).unwrap_err();
    assert!(matches!(e, ImportError::TooLarge { what: "dictionary values", .. }), "{e:?}");
    names(&e, &p, &["dictionary page"]);
}
