//! Bad inputs give errors naming the file and the place (copies go to the temp dir only).
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;
use soe_import::ImportError;

fn tmp(name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("soe-import-{}-{name}", std::process::id()));
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn truncated_files_are_malformed() {
    let d = common::real("av2-motion-forecasting");
    let pq =
        std::fs::read(d.join("scenario_0a1e6f0a-1817-4a98-b02e-db8c9327d151.parquet")).unwrap();
    let f = tmp("t.parquet", &pq[..pq.len() / 2]);
    let map = d.join("log_map_archive_0a1e6f0a-1817-4a98-b02e-db8c9327d151.json");
    let e = soe_import::import_av2_motion(&f, &map).unwrap_err();
    assert!(matches!(e, ImportError::Malformed { format: "parquet", .. }), "{e}");
    assert!(e.to_string().contains("t.parquet"), "{e}");
    let json = std::fs::read(&map).unwrap();
    let j = tmp("m.json", &json[..json.len() / 3]);
    let full = d.join("scenario_0a1e6f0a-1817-4a98-b02e-db8c9327d151.parquet");
    let e = soe_import::import_av2_motion(&full, &j).unwrap_err();
    assert!(matches!(e, ImportError::Malformed { format: "JSON", .. }), "{e}");
    let xml = std::fs::read(common::real("commonroad").join("USA_US101-4_1_T-1.xml")).unwrap();
    let x = tmp("t.xml", &xml[..xml.len() / 2]);
    let e = soe_import::import_commonroad(&x).unwrap_err();
    assert!(matches!(e, ImportError::Malformed { format: "XML", .. }), "{e}");
}

#[test]
fn unknown_lanelet_reference_is_named() {
    let xml =
        std::fs::read_to_string(common::real("commonroad").join("USA_Peach-4_8_T-1.xml")).unwrap();
    let bad = xml.replacen("<successor ref=\"43590\"/>", "<successor ref=\"999999\"/>", 1);
    assert_ne!(bad, xml);
    let e = soe_import::import_commonroad(&tmp("u.xml", bad.as_bytes())).unwrap_err();
    assert!(matches!(&e, ImportError::UnknownLane { id, .. } if id == "999999"), "{e}");
}

#[test]
fn wrong_types_and_missing_elements_are_named() {
    let xml =
        std::fs::read_to_string(common::real("commonroad").join("USA_Peach-4_8_T-1.xml")).unwrap();
    let bad = xml.replacen("<length>4.572</length>", "<length>long</length>", 1);
    let e = soe_import::import_commonroad(&tmp("w.xml", bad.as_bytes())).unwrap_err();
    assert!(matches!(&e, ImportError::WrongType { place, .. } if place.contains("line")), "{e}");
    let bad =
        xml.replacen("<orientation>", "<orient>", 1).replacen("</orientation>", "</orient>", 1);
    let e = soe_import::import_commonroad(&tmp("o.xml", bad.as_bytes())).unwrap_err();
    assert!(matches!(&e, ImportError::Missing { name, .. } if name.contains("orientation")), "{e}");
}
