//! Regressions found by fuzzing (fuzz/, docs/hardening.md).

use super::*;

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
