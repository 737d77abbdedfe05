//! AV2 motion forecasting: parquet + log map JSON.

use super::*;

fn motion(name: &str, t: &Table) -> Result<soe_scenario::Scenario, (PathBuf, ImportError)> {
    let p = tmp(name, &fixtures::parquet_bytes(t).unwrap());
    soe_import::import_av2_motion(&p, &valid_map()).map_err(|e| (p, e))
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
