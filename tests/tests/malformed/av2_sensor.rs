//! AV2 sensor logs: annotations + ego poses (Arrow IPC / feather).

use super::*;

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
