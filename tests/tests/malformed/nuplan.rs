//! nuPlan log DBs and GeoPackage maps (binary: a valid pair written by
//! `soe_import::nuplan::write` from the builder's red-light scenario, with one SQL edit) and
//! scenario-filter YAML (text cases under `malformed/nuplan_filter/`).

use super::*;
use soe_import::nuplan::write::{WriteOptions, write_nuplan};
use soe_import::nuplan::{MapCache, NuplanLog, NuplanOptions, Skip, read_map};

/// A fresh valid DB + maps root under the temporary folder.
fn valid(case: &str) -> (PathBuf, PathBuf, PathBuf) {
    let dir = tmp_dir().join(format!("nuplan-{case}"));
    let _ = std::fs::remove_dir_all(&dir);
    let s = soe_scenario::builder::red_light_scenario(4.0);
    let (db, _) =
        write_nuplan(&s, &dir.join("db"), "log", &dir.join("maps"), &WriteOptions::default())
            .unwrap();
    let gpkg = dir.join("maps/signalised_road/9.15.1915/map.gpkg");
    (db, gpkg, dir.join("maps"))
}

fn edit(file: &Path, sql: &str) {
    let c = rusqlite::Connection::open(file).unwrap();
    c.execute_batch(sql).unwrap();
}

/// Opens the DB, imports every scenario, returns the first error.
fn import_err(db: &Path, maps: &Path) -> ImportError {
    let o = NuplanOptions::default();
    let log = match NuplanLog::open(db, &o) {
        Ok(l) => l,
        Err(e) => return e,
    };
    let map = match MapCache::default().get(maps, &log.map_name, &o) {
        Ok(m) => m,
        Err(e) => return e,
    };
    for row in &log.scenarios {
        match log.import(row, &map, &o) {
            Err(Skip::Error { source, .. }) => return source,
            Err(Skip::TooShort { .. }) | Ok(_) => {}
        }
    }
    panic!("{}: every scenario imported", db.display());
}

#[test]
fn nuplan_db_structure() {
    let (db, _, maps) = valid("missing-table");
    edit(&db, "DROP TABLE track;");
    let e = import_err(&db, &maps);
    assert!(
        matches!(&e, ImportError::Missing { what: "table", name, .. } if name == "track"),
        "{e:?}"
    );
    names(&e, &db, &["table", "track"]);

    let (db, _, maps) = valid("missing-column");
    edit(&db, "ALTER TABLE ego_pose DROP COLUMN qw;");
    let e = import_err(&db, &maps);
    assert!(
        matches!(&e, ImportError::Missing { what: "column", name, .. } if name == "ego_pose.qw"),
        "{e:?}"
    );
    names(&e, &db, &["ego_pose.qw"]);

    let (db, _, maps) = valid("truncated");
    let bytes = std::fs::read(&db).unwrap();
    let t = tmp("nuplan-truncated.db", &bytes[..bytes.len() / 2]);
    let e = import_err(&t, &maps);
    assert!(matches!(e, ImportError::Malformed { format: "SQLite", .. }), "{e:?}");
    names(&e, &t, &["header", "truncated"]);

    let t = tmp("nuplan-not-sqlite.db", b"this is not a database, just text that is long enough to hold a header......................");
    let e = import_err(&t, &maps);
    assert!(matches!(e, ImportError::Malformed { format: "SQLite", .. }), "{e:?}");
    names(&e, &t, &["header"]);
}

#[test]
fn nuplan_db_values() {
    let (db, _, maps) = valid("wrong-type");
    edit(&db, "UPDATE lidar_pc SET timestamp = 'soon' WHERE rowid = 7;");
    let e = import_err(&db, &maps);
    assert!(matches!(&e, ImportError::WrongType { expected: "an integer", .. }), "{e:?}");
    names(&e, &db, &["table lidar_pc", "column timestamp", "row ", "text 'soon'"]);

    let (db, _, maps) = valid("dangling-ego-pose");
    edit(&db, "UPDATE lidar_pc SET ego_pose_token = X'DEADBEEF00000000' WHERE rowid = 100;");
    let e = import_err(&db, &maps);
    assert!(
        matches!(&e, ImportError::Dangling { what: "ego_pose token", id, .. } if id == "deadbeef00000000"),
        "{e:?}"
    );
    names(&e, &db, &["table lidar_pc", "ego_pose_token", "deadbeef00000000"]);

    let (db, _, maps) = valid("dangling-track");
    // The base has no agents: one box whose track is not in `track`.
    edit(
        &db,
        "INSERT INTO lidar_box SELECT X'01', token, X'0102', NULL, NULL, 664030.0, 3999000.0, 0, 2, 4.5, 1.5, 0, 0, 0, 0, 1 FROM lidar_pc LIMIT 1 OFFSET 120;",
    );
    let e = import_err(&db, &maps);
    assert!(
        matches!(&e, ImportError::Dangling { what: "track token", id, .. } if id == "0102"),
        "{e:?}"
    );
    names(&e, &db, &["table lidar_box", "track_token", "0102"]);

    let (db, _, maps) = valid("infinite");
    edit(&db, "UPDATE ego_pose SET x = 1e999;");
    let e = import_err(&db, &maps);
    assert!(matches!(e, ImportError::NonFinite { .. }), "{e:?}");
    names(&e, &db, &["table ego_pose", "column x"]);

    let (db, _, maps) = valid("bad-route");
    edit(&db, "UPDATE scene SET roadblock_ids = '100 one 102';");
    let e = import_err(&db, &maps);
    assert!(matches!(e, ImportError::WrongType { .. }), "{e:?}");
    names(&e, &db, &["table scene", "roadblock_ids", "'one'"]);
}

#[test]
fn nuplan_gpkg() {
    let (_, gpkg, _) = valid("not-wkb");
    edit(&gpkg, "UPDATE lanes_polygons SET geom = X'47500001E6100000DEADBEEF' WHERE fid = 3;");
    let e = read_map(&gpkg, "signalised_road").unwrap_err();
    assert!(
        matches!(e, ImportError::Malformed { format: "GeoPackage geometry (GP header + WKB)", .. }),
        "{e:?}"
    );
    names(&e, &gpkg, &["layer lanes_polygons fid 3", "geom"]);

    let (_, gpkg, _) = valid("not-gp");
    edit(&gpkg, "UPDATE boundaries SET geom = X'0102030405060708090A' WHERE fid = 1;");
    let e = read_map(&gpkg, "signalised_road").unwrap_err();
    assert!(matches!(e, ImportError::Malformed { .. }), "{e:?}");
    names(&e, &gpkg, &["layer boundaries fid 1", "magic"]);

    let (_, gpkg, _) = valid("no-meta");
    edit(&gpkg, "DELETE FROM meta WHERE key = 'projectedCoordSystem';");
    let e = read_map(&gpkg, "signalised_road").unwrap_err();
    assert!(
        matches!(&e, ImportError::Missing { what: "meta row", name, .. } if name == "projectedCoordSystem"),
        "{e:?}"
    );
    names(&e, &gpkg, &["projectedCoordSystem"]);

    let (_, gpkg, _) = valid("missing-layer");
    edit(&gpkg, "DROP TABLE lane_connectors;");
    let e = read_map(&gpkg, "signalised_road").unwrap_err();
    assert!(
        matches!(&e, ImportError::Missing { what: "table", name, .. } if name == "lane_connectors"),
        "{e:?}"
    );

    let (_, gpkg, _) = valid("dangling-boundary");
    edit(&gpkg, "UPDATE lanes_polygons SET left_boundary_fid = 99999 WHERE fid = 1;");
    let e = read_map(&gpkg, "signalised_road").unwrap_err();
    assert!(
        matches!(&e, ImportError::Dangling { what: "boundaries fid", id, .. } if id == "99999"),
        "{e:?}"
    );
    names(&e, &gpkg, &["layer lanes_polygons fid 1", "left_boundary_fid"]);

    let (_, gpkg, _) = valid("wrong-fid-type");
    edit(&gpkg, "UPDATE lanes_polygons SET lane_group_fid = 'group' WHERE fid = 1;");
    let e = read_map(&gpkg, "signalised_road").unwrap_err();
    assert!(matches!(e, ImportError::WrongType { expected: "an integer", .. }), "{e:?}");
    names(&e, &gpkg, &["layer lanes_polygons fid 1", "lane_group_fid"]);
}

#[test]
fn nuplan_scenario_filter_yaml() {
    let p = corpus("nuplan_filter/truncated.yaml");
    let e = soe_import::nuplan::read_scenario_filter(&p).unwrap_err();
    assert!(matches!(e, ImportError::Malformed { format: "YAML", .. }), "{e:?}");
    names(&e, &p, &["line", "column"]);
    let p = corpus("nuplan_filter/wrong_type_tokens.yaml");
    let e = soe_import::nuplan::read_scenario_filter(&p).unwrap_err();
    assert!(
        matches!(&e, ImportError::WrongType { place, .. } if place == "scenario_tokens"),
        "{e:?}"
    );
    names(&e, &p, &["scenario_tokens"]);
    let p = corpus("nuplan_filter/wrong_type_goals.yaml");
    let e = soe_import::nuplan::read_scenario_filter(&p).unwrap_err();
    assert!(
        matches!(&e, ImportError::WrongType { place, .. } if place == "remove_invalid_goals"),
        "{e:?}"
    );
}
