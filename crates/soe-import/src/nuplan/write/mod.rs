//! A soe scenario written as a nuPlan log DB and its map as a GeoPackage, for tests and
//! fixtures (no nuPlan file may ship): 20 Hz `lidar_pc` frames on `MergedPointCloud` (the
//! 10 Hz samples and midpoints between them), 8-byte tokens, rear-axle `ego_pose` rows with
//! unit quaternions and body-frame rates stamped 333 µs after their frame (the devkit's trick
//! that catches a wrong time column) plus unreferenced poses between frames, global-frame boxes
//! whose per-box size differs from the track's, five scenes, a tag at 3 s after iteration 0 and
//! a decoy tag in an invalid scene, lights only where the status is known; the map in lon/lat
//! with `meta.projectedCoordSystem`, a boundary reversed against its centreline, mixed WKB byte
//! orders and envelopes, under `<maps>/<map>/<version>/map.gpkg` with `nuplan-maps-v1.0.json`.

use super::gpkg::{Geometry, encode};
use super::utm::UtmZone;
use crate::error::ImportError;
use rusqlite::{Connection, params};
use soe_scenario::geometry::Point;
use soe_scenario::{
    AgentType, IntersectionType, LightStatus, Map, Pose, Scenario, StopLineType, TurnType,
};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

mod gpkg_file;
mod log_db;

pub use gpkg_file::write_gpkg;
pub use log_db::{anchor_frame, write_log_db};

/// Where the written files go and how the scenario's plane maps into UTM.
#[derive(Debug, Clone)]
pub struct WriteOptions {
    /// UTM zone of the city.
    pub zone: UtmZone,
    /// UTM coordinates of the scenario's origin (added to every x, y).
    pub origin: Point,
    /// Map version folder name.
    pub map_folder: String,
    /// Seed of the tokens.
    pub seed: u64,
}

impl Default for WriteOptions {
    /// Las Vegas (UTM 11N), origin at (664000, 3999000), folder `9.15.1915`.
    fn default() -> Self {
        Self {
            zone: UtmZone { zone: 11, north: true },
            origin: Point::new(664_000.0, 3_999_000.0),
            map_folder: "9.15.1915".into(),
            seed: 1,
        }
    }
}

/// One SplitMix64 step from the state `x`.
fn splitmix(mut x: u64) -> u64 {
    soe_scenario::hash::splitmix64(&mut x)
}

/// An 8-byte token for `(table, index)`.
fn token(seed: u64, table: u64, i: u64) -> Vec<u8> {
    splitmix(seed ^ splitmix(table.wrapping_mul(1_000_003) ^ i)).to_be_bytes().to_vec()
}

fn err(file: &Path, e: rusqlite::Error) -> ImportError {
    ImportError::Malformed {
        file: file.to_path_buf(),
        format: "SQLite",
        place: "write".into(),
        reason: e.to_string(),
    }
}

/// Adds `location -> version` to `<maps_root>/nuplan-maps-v1.0.json` (atomically).
fn add_to_index(maps_root: &Path, location: &str, version: &str) -> Result<(), ImportError> {
    let index = maps_root.join(format!("{}.json", super::MAP_VERSION));
    let mut v: serde_json::Map<String, serde_json::Value> = match std::fs::read_to_string(&index) {
        Ok(t) => serde_json::from_str(&t).unwrap_or_default(),
        Err(_) => Default::default(),
    };
    v.insert(location.into(), serde_json::json!({ "version": version, "layers": {} }));
    let text = serde_json::to_string_pretty(&v).unwrap_or_default();
    let tmp = index.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(|source| ImportError::Io { file: tmp.clone(), source })?;
    std::fs::rename(&tmp, &index).map_err(|source| ImportError::Io { file: index.clone(), source })
}

/// Writes the scenario's log DB as `<db_dir>/<log_name>.db` and its map under `maps_root`;
/// returns the DB path and the scenario token.
pub fn write_nuplan(
    s: &Scenario,
    db_dir: &Path,
    log_name: &str,
    maps_root: &Path,
    opts: &WriteOptions,
) -> Result<(PathBuf, String), ImportError> {
    std::fs::create_dir_all(db_dir)
        .map_err(|source| ImportError::Io { file: db_dir.to_path_buf(), source })?;
    write_gpkg(&s.map, maps_root, opts)?;
    let db = db_dir.join(format!("{log_name}.db"));
    let token = write_log_db(s, &db, opts)?;
    Ok((db, token))
}
