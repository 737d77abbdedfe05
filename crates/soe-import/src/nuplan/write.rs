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

fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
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

/// The devkit's log-DB DDL (`minimal_db_test_utils.py`), the columns the planning queries read.
const LOG_DDL: &str = "
CREATE TABLE log (token BLOB NOT NULL, vehicle_name VARCHAR(64), date VARCHAR(64), timestamp INTEGER, logfile VARCHAR(64), location VARCHAR(64), map_version VARCHAR(64), PRIMARY KEY (token));
CREATE TABLE lidar (token BLOB NOT NULL, log_token BLOB NOT NULL, channel VARCHAR(64), model VARCHAR(64), translation BLOB, rotation BLOB, PRIMARY KEY (token));
CREATE TABLE lidar_pc (token BLOB NOT NULL, next_token BLOB, prev_token BLOB, ego_pose_token BLOB NOT NULL, lidar_token BLOB NOT NULL, scene_token BLOB, filename VARCHAR(128), timestamp INTEGER, PRIMARY KEY (token));
CREATE TABLE ego_pose (token BLOB NOT NULL, timestamp INTEGER, x FLOAT, y FLOAT, z FLOAT, qw FLOAT, qx FLOAT, qy FLOAT, qz FLOAT, vx FLOAT, vy FLOAT, vz FLOAT, acceleration_x FLOAT, acceleration_y FLOAT, acceleration_z FLOAT, angular_rate_x FLOAT, angular_rate_y FLOAT, angular_rate_z FLOAT, epsg INTEGER, log_token BLOB NOT NULL, PRIMARY KEY (token));
CREATE TABLE lidar_box (token BLOB NOT NULL, lidar_pc_token BLOB NOT NULL, track_token BLOB NOT NULL, next_token BLOB, prev_token BLOB, x FLOAT, y FLOAT, z FLOAT, width FLOAT, length FLOAT, height FLOAT, vx FLOAT, vy FLOAT, vz FLOAT, yaw FLOAT, confidence FLOAT, PRIMARY KEY (token));
CREATE TABLE track (token BLOB NOT NULL, category_token BLOB NOT NULL, width FLOAT, length FLOAT, height FLOAT, PRIMARY KEY (token));
CREATE TABLE category (token BLOB NOT NULL, name VARCHAR(64), description TEXT, PRIMARY KEY (token));
CREATE TABLE scene (token BLOB NOT NULL, log_token BLOB NOT NULL, name TEXT, goal_ego_pose_token BLOB, roadblock_ids TEXT, PRIMARY KEY (token));
CREATE TABLE scenario_tag (token BLOB NOT NULL, lidar_pc_token BLOB NOT NULL, type TEXT, agent_track_token BLOB, PRIMARY KEY (token));
CREATE TABLE traffic_light_status (token BLOB NOT NULL, lidar_pc_token BLOB NOT NULL, lane_connector_id INTEGER, status VARCHAR(8), PRIMARY KEY (token));
";

/// The seven category names (DEV `common/templates.py`).
pub const CATEGORIES: [&str; 7] =
    ["vehicle", "bicycle", "pedestrian", "traffic_cone", "barrier", "czone_sign", "generic_object"];

fn category(t: AgentType) -> usize {
    match t {
        AgentType::Vehicle => 0,
        AgentType::Bicycle => 1,
        AgentType::Pedestrian => 2,
        AgentType::TrafficCone => 3,
        AgentType::Barrier => 4,
        AgentType::CzoneSign => 5,
        AgentType::GenericObject => 6,
    }
}

fn lerp_pose(a: Pose, b: Pose) -> Pose {
    let h = a.heading + soe_scenario::angle_diff(b.heading, a.heading) * 0.5;
    Pose::new((a.x + b.x) * 0.5, (a.y + b.y) * 0.5, h)
}

/// The frame index of the scenario's tagged anchor (3 s after iteration 0 at 20 Hz).
pub fn anchor_frame(s: &Scenario) -> usize {
    2 * (s.t0_index + 30)
}

/// Writes `s` as a log DB at `file` (replaced atomically); returns the scenario token (the
/// anchor frame's, hex) under which the importer finds it.
pub fn write_log_db(s: &Scenario, file: &Path, opts: &WriteOptions) -> Result<String, ImportError> {
    let tmp = file.with_extension("db.tmp");
    let _ = std::fs::remove_file(&tmp);
    let conn = Connection::open(&tmp).map_err(|e| err(file, e))?;
    conn.execute_batch(LOG_DDL).map_err(|e| err(file, e))?;
    let o = opts.origin;
    let seed = opts.seed;
    let n = s.timestamps_us.len();
    let frames = 2 * n - 1;
    let log_token = token(seed, 1, 0);
    let lidar = token(seed, 2, 0);
    let tx = conn.unchecked_transaction().map_err(|e| err(file, e))?;
    tx.execute(
        "INSERT INTO log VALUES (?1, 'veh-0', '2021.01.01', ?2, 'synthetic', ?3, ?3)",
        params![log_token, s.timestamps_us[0], s.map.name],
    )
    .map_err(|e| err(file, e))?;
    tx.execute(
        "INSERT INTO lidar VALUES (?1, ?2, 'MergedPointCloud', 'synthetic', NULL, NULL)",
        params![lidar, log_token],
    )
    .map_err(|e| err(file, e))?;
    for (i, c) in CATEGORIES.iter().enumerate() {
        tx.execute(
            "INSERT INTO category VALUES (?1, ?2, ?3)",
            params![token(seed, 3, i as u64), c, format!("{c}.")],
        )
        .map_err(|e| err(file, e))?;
    }
    // Five scenes: the anchor's is the third (by name), the only valid one with 5 scenes.
    let anchor = anchor_frame(s);
    let cuts = [0, 10, 20, frames - 20, frames - 10, frames];
    let scene_of = |f: usize| cuts.windows(2).position(|w| f >= w[0] && f < w[1]).unwrap_or(4);
    let goal_token = token(seed, 4, 1_000_000);
    for k in 0..5 {
        let goal = if k == 2 { s.mission_goal.map(|_| goal_token.clone()) } else { None };
        let route: Vec<String> = s.route.roadblocks.iter().map(|r| r.to_string()).collect();
        tx.execute(
            "INSERT INTO scene VALUES (?1, ?2, ?3, ?4, ?5)",
            params![
                token(seed, 5, k as u64),
                log_token,
                format!("scene-{k:03}"),
                goal,
                route.join(" ")
            ],
        )
        .map_err(|e| err(file, e))?;
    }
    let ego_row = |tx: &rusqlite::Transaction<'_>, tok: &[u8], ts: i64, p: Pose, v: [f64; 4]| {
        tx.execute(
            "INSERT INTO ego_pose VALUES (?1, ?2, ?3, ?4, 0.0, ?5, 0.0, 0.0, ?6, ?7, ?8, 0.0, ?9, ?10, 0.0, 0.0, 0.0, 0.0, 32611, ?11)",
            params![tok, ts, p.x + o.x, p.y + o.y, (p.heading / 2.0).cos(), (p.heading / 2.0).sin(), v[0], v[1], v[2], v[3], log_token],
        )
    };
    if let Some(g) = s.mission_goal {
        ego_row(&tx, &goal_token, s.timestamps_us[n - 1], g, [0.0; 4]).map_err(|e| err(file, e))?;
    }
    let frame_token = |f: usize| token(seed, 6, f as u64);
    for f in 0..frames {
        let (k, odd) = (f / 2, f % 2 == 1);
        let ts = if odd {
            (s.timestamps_us[k] + s.timestamps_us[k + 1]) / 2
        } else {
            s.timestamps_us[k]
        };
        let e = &s.ego[k];
        let (pose, rates) = if odd {
            let b = &s.ego[k + 1];
            let m = |a: f64, c: f64| (a + c) * 0.5;
            (
                lerp_pose(e.pose, b.pose),
                [m(e.vx, b.vx), m(e.vy, b.vy), m(e.ax, b.ax), m(e.ay, b.ay)],
            )
        } else {
            (e.pose, [e.vx, e.vy, e.ax, e.ay])
        };
        let ep = token(seed, 4, f as u64);
        ego_row(&tx, &ep, ts + 333, pose, rates).map_err(|e| err(file, e))?;
        // An unreferenced pose between frames (the real DB's ego_pose is denser than lidar_pc).
        ego_row(
            &tx,
            &token(seed, 4, 2_000_000 + f as u64),
            ts + 25_000,
            Pose::new(1e3, 1e3, 0.0),
            [0.0; 4],
        )
        .map_err(|e| err(file, e))?;
        let prev = (f > 0).then(|| frame_token(f - 1));
        let next = (f + 1 < frames).then(|| frame_token(f + 1));
        tx.execute(
            "INSERT INTO lidar_pc VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
            params![
                frame_token(f),
                next,
                prev,
                ep,
                lidar,
                token(seed, 5, scene_of(f) as u64),
                format!("pc_{f}.pcd"),
                ts
            ],
        )
        .map_err(|e| err(file, e))?;
        // Boxes: samples as they are, midpoints where both neighbours are observed.
        for (j, a) in s.agents.iter().enumerate() {
            let st = if odd {
                match (a.states[k], a.states[k + 1]) {
                    (Some(p), Some(q)) => {
                        let m = lerp_pose(
                            Pose::new(p.x, p.y, p.heading),
                            Pose::new(q.x, q.y, q.heading),
                        );
                        Some((m, (p.vx + q.vx) * 0.5, (p.vy + q.vy) * 0.5))
                    }
                    _ => None,
                }
            } else {
                a.states[k].map(|p| (Pose::new(p.x, p.y, p.heading), p.vx, p.vy))
            };
            let Some((p, vx, vy)) = st else { continue };
            // Per-box sizes spread -1 %, 0, +1 % around the track's (the median is its size).
            let d = [0.0, 0.01, -0.01][f % 3];
            tx.execute(
                "INSERT INTO lidar_box VALUES (?1, ?2, ?3, NULL, NULL, ?4, ?5, 0.0, ?6, ?7, ?8, ?9, ?10, 0.0, ?11, 0.9)",
                params![
                    token(seed, 7, (f * 10_000 + j) as u64), frame_token(f), token(seed, 8, j as u64),
                    p.x + o.x, p.y + o.y, a.width * (1.0 + d), a.length * (1.0 + d), a.height * (1.0 + d), vx, vy, p.heading
                ],
            )
            .map_err(|e| err(file, e))?;
        }
        for (j, l) in s.traffic_lights.iter().enumerate() {
            let status = match l.states[if odd { k + 1 } else { k }] {
                LightStatus::Green => "green",
                LightStatus::Yellow => "yellow",
                LightStatus::Red => "red",
                LightStatus::Unknown => continue, // no row: no status
            };
            tx.execute(
                "INSERT INTO traffic_light_status VALUES (?1, ?2, ?3, ?4)",
                params![
                    token(seed, 9, (f * 1000 + j) as u64),
                    frame_token(f),
                    i64::from(l.lane_connector),
                    status
                ],
            )
            .map_err(|e| err(file, e))?;
        }
    }
    for (j, a) in s.agents.iter().enumerate() {
        tx.execute(
            "INSERT INTO track VALUES (?1, ?2, ?3, ?4, ?5)",
            params![
                token(seed, 8, j as u64),
                token(seed, 3, category(a.agent_type) as u64),
                a.width + 0.1,
                a.length + 0.1,
                a.height + 0.1
            ],
        )
        .map_err(|e| err(file, e))?;
    }
    let tag = s.scenario_type.name();
    tx.execute(
        "INSERT INTO scenario_tag VALUES (?1, ?2, ?3, NULL)",
        params![token(seed, 10, 0), frame_token(anchor), tag],
    )
    .map_err(|e| err(file, e))?;
    // A decoy in the first (invalid) scene, which discovery must drop.
    tx.execute(
        "INSERT INTO scenario_tag VALUES (?1, ?2, ?3, NULL)",
        params![token(seed, 10, 1), frame_token(5), tag],
    )
    .map_err(|e| err(file, e))?;
    tx.commit().map_err(|e| err(file, e))?;
    drop(conn);
    std::fs::rename(&tmp, file)
        .map_err(|source| ImportError::Io { file: file.to_path_buf(), source })?;
    Ok(super::db::hex(&frame_token(anchor)))
}

/// GeoPackage bookkeeping (OGC: `gpkg_spatial_ref_sys` with 4326, -1 and 0) and the `meta` table.
const GPKG_DDL: &str = "
PRAGMA application_id = 1196444487;
PRAGMA user_version = 10300;
CREATE TABLE gpkg_spatial_ref_sys (srs_name TEXT NOT NULL, srs_id INTEGER PRIMARY KEY, organization TEXT NOT NULL, organization_coordsys_id INTEGER NOT NULL, definition TEXT NOT NULL, description TEXT);
INSERT INTO gpkg_spatial_ref_sys VALUES ('WGS 84 geodetic', 4326, 'EPSG', 4326, 'GEOGCS[\"WGS 84\",DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563]],PRIMEM[\"Greenwich\",0],UNIT[\"degree\",0.0174532925199433]]', NULL);
INSERT INTO gpkg_spatial_ref_sys VALUES ('Undefined Cartesian SRS', -1, 'NONE', -1, 'undefined', NULL);
INSERT INTO gpkg_spatial_ref_sys VALUES ('Undefined geographic SRS', 0, 'NONE', 0, 'undefined', NULL);
CREATE TABLE gpkg_contents (table_name TEXT NOT NULL PRIMARY KEY, data_type TEXT NOT NULL, identifier TEXT UNIQUE, description TEXT DEFAULT '', last_change DATETIME NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ','now')), min_x DOUBLE, min_y DOUBLE, max_x DOUBLE, max_y DOUBLE, srs_id INTEGER);
CREATE TABLE gpkg_geometry_columns (table_name TEXT NOT NULL, column_name TEXT NOT NULL, geometry_type_name TEXT NOT NULL, srs_id INTEGER NOT NULL, z TINYINT NOT NULL, m TINYINT NOT NULL, PRIMARY KEY (table_name, column_name));
CREATE TABLE meta (id INTEGER PRIMARY KEY AUTOINCREMENT, key TEXT NOT NULL, value TEXT NOT NULL);
INSERT INTO gpkg_contents (table_name, data_type, identifier) VALUES ('meta', 'attributes', 'meta');
";

/// The layers written: name, geometry type, extra columns.
const LAYERS: [(&str, &str, &str); 13] = [
    (
        "lanes_polygons",
        "POLYGON",
        "lane_group_fid INTEGER, lane_fid INTEGER, lane_index MEDIUMINT, lane_type_fid INTEGER, left_boundary_fid INTEGER, right_boundary_fid INTEGER, speed_limit_mps REAL",
    ),
    (
        "baseline_paths",
        "LINESTRING",
        "lane_fid INTEGER, lane_connector_fid INTEGER, path_type_fid INTEGER",
    ),
    ("boundaries", "LINESTRING", "boundary_type_fid INTEGER"),
    (
        "lane_connectors",
        "LINESTRING",
        "exit_lane_group_fid INTEGER, exit_lane_fid INTEGER, entry_lane_group_fid INTEGER, entry_lane_fid INTEGER, lane_group_connector_fid INTEGER, intersection_fid INTEGER, turn_type_fid INTEGER, traffic_light_stop_line_fids TEXT(256), speed_limit_mps REAL",
    ),
    (
        "gen_lane_connectors_scaled_width_polygons",
        "POLYGON",
        "baseline_path_fid INTEGER, lane_connector_fid INTEGER, left_boundary_fid INTEGER, right_boundary_fid INTEGER",
    ),
    ("lane_groups_polygons", "POLYGON", "left_boundary_fid INTEGER, right_boundary_fid INTEGER"),
    (
        "lane_group_connectors",
        "POLYGON",
        "intersection_fid INTEGER, from_lane_group_fid INTEGER, to_lane_group_fid INTEGER",
    ),
    ("intersections", "POLYGON", "intersection_type_fid INTEGER, is_mini BOOLEAN"),
    (
        "stop_polygons",
        "POLYGON",
        "stop_polygon_type_fid INTEGER, lane_fids TEXT(256), lane_connector_fids TEXT(256)",
    ),
    ("crosswalks", "POLYGON", "intersection_fids TEXT(256), is_marked BOOLEAN"),
    ("road_segments", "POLYGON", "lane_group_fids TEXT(256)"),
    ("generic_drivable_areas", "POLYGON", "creator_id TEXT(256)"),
    ("carpark_areas", "POLYGON", "heading REAL"),
];

fn stop_fid(t: StopLineType) -> i64 {
    match t {
        StopLineType::PedCrossing => 0,
        StopLineType::StopSign => 1,
        StopLineType::TrafficLight => 2,
        StopLineType::TurnStop => 3,
        StopLineType::Yield => 4,
        StopLineType::Unknown => 5,
    }
}

fn inter_fid(t: IntersectionType) -> i64 {
    match t {
        IntersectionType::Default => 0,
        IntersectionType::TrafficLight => 1,
        IntersectionType::StopSign => 2,
        IntersectionType::LaneBranch => 3,
        IntersectionType::LaneMerge => 4,
        IntersectionType::PassThrough => 5,
    }
}

fn turn_fid(t: TurnType) -> i64 {
    match t {
        TurnType::Straight => 0,
        TurnType::Left => 1,
        TurnType::Right => 2,
        TurnType::UTurn => 3,
        TurnType::Unknown => 4,
    }
}

/// Writes `map` as `<maps_root>/<map.name>/<opts.map_folder>/map.gpkg` (atomically) and adds
/// it to `<maps_root>/nuplan-maps-v1.0.json`; returns the GeoPackage path.
pub fn write_gpkg(
    map: &Map,
    maps_root: &Path,
    opts: &WriteOptions,
) -> Result<PathBuf, ImportError> {
    let dir = maps_root.join(&map.name).join(&opts.map_folder);
    std::fs::create_dir_all(&dir)
        .map_err(|source| ImportError::Io { file: dir.clone(), source })?;
    let file = dir.join("map.gpkg");
    let tmp = dir.join("map.gpkg.tmp");
    let _ = std::fs::remove_file(&tmp);
    let conn = Connection::open(&tmp).map_err(|e| err(&file, e))?;
    conn.execute_batch(GPKG_DDL).map_err(|e| err(&file, e))?;
    let zone_name =
        format!("epsg:{}", if opts.zone.north { 32600 } else { 32700 } + u32::from(opts.zone.zone));
    conn.execute("INSERT INTO meta (key, value) VALUES ('geographicCoordSystem', 'epsg:4326'), ('projectedCoordSystem', ?1)", [zone_name])
        .map_err(|e| err(&file, e))?;
    for (name, gtype, cols) in LAYERS {
        conn.execute_batch(&format!(
            "CREATE TABLE \"{name}\" (fid INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, \"geom\" {gtype}, {cols});
             INSERT INTO gpkg_contents (table_name, data_type, identifier, srs_id) VALUES ('{name}', 'features', '{name}', 4326);
             INSERT INTO gpkg_geometry_columns VALUES ('{name}', 'geom', '{gtype}', 4326, 0, 0);"
        ))
        .map_err(|e| err(&file, e))?;
    }
    let ll = |pts: &[Point]| -> Vec<[f64; 2]> {
        pts.iter()
            .map(|p| {
                let (lon, lat) = opts.zone.inverse(p.x + opts.origin.x, p.y + opts.origin.y);
                [lon, lat]
            })
            .collect()
    };
    let mut count = 0u64;
    // Alternate envelopes and WKB byte orders over the rows.
    let mut blob = |g: Geometry| {
        count += 1;
        encode(&g, count % 2 == 0, count % 3 != 0)
    };
    let ring = |pts: &[Point]| {
        let mut r = ll(pts);
        if let Some(&first) = r.first() {
            r.push(first);
        }
        r
    };
    let poly = |pts: &[Point]| Geometry::Polygon(vec![ring(pts)]);
    let lane_poly = |l: &[Point], r: &[Point]| {
        let mut p = l.to_vec();
        p.extend(r.iter().rev());
        poly(&p)
    };
    let tx = conn.unchecked_transaction().map_err(|e| err(&file, e))?;
    let mut bfid = 0i64;
    let mut boundary = |tx: &rusqlite::Transaction<'_>,
                        pts: &[Point],
                        reverse: bool,
                        blob: &mut dyn FnMut(Geometry) -> Vec<u8>| {
        bfid += 1;
        let mut p = pts.to_vec();
        if reverse {
            p.reverse();
        }
        tx.execute(
            "INSERT INTO boundaries (fid, geom, boundary_type_fid) VALUES (?1, ?2, 2)",
            params![bfid, blob(Geometry::LineString(ll(&p)))],
        )
        .map(|_| bfid)
    };
    // lane_index: left to right along the neighbour chain of each roadblock.
    let mut index: HashMap<u32, i64> = HashMap::new();
    for rb in &map.roadblocks {
        let lanes: Vec<&soe_scenario::Lane> =
            map.lanes.iter().filter(|l| l.roadblock == rb.id).collect();
        let mut i = 0;
        for start in lanes
            .iter()
            .filter(|l| l.left_neighbor.is_none_or(|n| !lanes.iter().any(|m| m.id == n)))
        {
            let mut cur = Some(*start);
            while let Some(l) = cur {
                if index.insert(l.id, i).is_some() {
                    break;
                }
                i += 1;
                cur = l.right_neighbor.and_then(|n| lanes.iter().find(|m| m.id == n).copied());
            }
        }
    }
    let lane_ids: std::collections::HashSet<u32> = map.lanes.iter().map(|l| l.id).collect();
    for (k, l) in map.lanes.iter().enumerate() {
        if let Some(n) = l.successors.iter().chain(&l.predecessors).find(|n| lane_ids.contains(n)) {
            return Err(ImportError::content(
                &file,
                format!("lane {}", l.id),
                format!(
                    "links lane {n} directly: nuPlan lanes connect only through lane connectors"
                ),
            ));
        }
        let lb =
            boundary(&tx, &l.left_boundary, k % 3 == 1, &mut blob).map_err(|e| err(&file, e))?;
        let rb = boundary(&tx, &l.right_boundary, false, &mut blob).map_err(|e| err(&file, e))?;
        tx.execute(
            "INSERT INTO lanes_polygons (fid, geom, lane_group_fid, lane_fid, lane_index, lane_type_fid, left_boundary_fid, right_boundary_fid, speed_limit_mps) VALUES (?1, ?2, ?3, ?1, ?4, 0, ?5, ?6, ?7)",
            params![l.id, blob(lane_poly(&l.left_boundary, &l.right_boundary)), l.roadblock, index.get(&l.id).copied().unwrap_or(0), lb, rb, l.speed_limit],
        )
        .map_err(|e| err(&file, e))?;
        tx.execute("INSERT INTO baseline_paths (geom, lane_fid, lane_connector_fid, path_type_fid) VALUES (?1, ?2, NULL, 0)", params![blob(Geometry::LineString(ll(&l.centerline))), l.id])
            .map_err(|e| err(&file, e))?;
    }
    let roadblock_of: HashMap<u32, u32> = map.lanes.iter().map(|l| (l.id, l.roadblock)).collect();
    for c in &map.lane_connectors {
        let (Some(&exit), Some(&entry)) = (c.predecessors.first(), c.successors.first()) else {
            return Err(ImportError::content(
                &file,
                format!("lane connector {}", c.id),
                "a nuPlan connector needs one predecessor and one successor",
            ));
        };
        let stops: Vec<String> = c.stop_lines.iter().map(|s| s.to_string()).collect();
        tx.execute(
            "INSERT INTO lane_connectors (fid, geom, exit_lane_group_fid, exit_lane_fid, entry_lane_group_fid, entry_lane_fid, lane_group_connector_fid, intersection_fid, turn_type_fid, traffic_light_stop_line_fids, speed_limit_mps) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
            params![c.id, blob(Geometry::LineString(ll(&c.centerline))), roadblock_of.get(&exit), exit, roadblock_of.get(&entry), entry, c.roadblock, c.intersection, turn_fid(c.turn_type), stops.join(","), c.speed_limit],
        )
        .map_err(|e| err(&file, e))?;
        tx.execute("INSERT INTO baseline_paths (geom, lane_fid, lane_connector_fid, path_type_fid) VALUES (?1, NULL, ?2, 0)", params![blob(Geometry::LineString(ll(&c.centerline))), c.id])
            .map_err(|e| err(&file, e))?;
        let lb = boundary(&tx, &c.left_boundary, false, &mut blob).map_err(|e| err(&file, e))?;
        let rb = boundary(&tx, &c.right_boundary, true, &mut blob).map_err(|e| err(&file, e))?;
        // Its own fid space (TPD): fids from 1 in connector order.
        tx.execute(
            "INSERT INTO gen_lane_connectors_scaled_width_polygons (geom, lane_connector_fid, left_boundary_fid, right_boundary_fid) VALUES (?1, ?2, ?3, ?4)",
            params![blob(lane_poly(&c.left_boundary, &c.right_boundary)), c.id, lb, rb],
        )
        .map_err(|e| err(&file, e))?;
    }
    let outline = |ids: &[u32]| -> Vec<Point> {
        let pts: Vec<Point> = map
            .lanes
            .iter()
            .map(|l| (l.id, &l.left_boundary, &l.right_boundary))
            .chain(map.lane_connectors.iter().map(|l| (l.id, &l.left_boundary, &l.right_boundary)))
            .filter(|(id, _, _)| ids.contains(id))
            .flat_map(|(_, a, b)| a.iter().chain(b.iter()).copied())
            .collect();
        let (lo, hi) = soe_scenario::geometry::bounds(&pts);
        vec![lo, Point::new(hi.x, lo.y), hi, Point::new(lo.x, hi.y)]
    };
    for b in &map.roadblocks {
        if b.is_connector {
            let from = b.predecessors.first();
            let to = b.successors.first();
            let inter = map
                .lane_connectors
                .iter()
                .find(|c| c.roadblock == b.id)
                .and_then(|c| c.intersection);
            tx.execute(
                "INSERT INTO lane_group_connectors (fid, geom, intersection_fid, from_lane_group_fid, to_lane_group_fid) VALUES (?1, ?2, ?3, ?4, ?5)",
                params![b.id, blob(poly(&outline(&b.lanes))), inter, from, to],
            )
            .map_err(|e| err(&file, e))?;
        } else {
            tx.execute(
                "INSERT INTO lane_groups_polygons (fid, geom) VALUES (?1, ?2)",
                params![b.id, blob(poly(&outline(&b.lanes)))],
            )
            .map_err(|e| err(&file, e))?;
        }
    }
    for i in &map.intersections {
        tx.execute("INSERT INTO intersections (fid, geom, intersection_type_fid, is_mini) VALUES (?1, ?2, ?3, 0)", params![i.id, blob(poly(&i.polygon)), inter_fid(i.kind)])
            .map_err(|e| err(&file, e))?;
    }
    for s in &map.stop_lines {
        tx.execute(
            "INSERT INTO stop_polygons (fid, geom, stop_polygon_type_fid) VALUES (?1, ?2, ?3)",
            params![s.id, blob(poly(&s.polygon)), stop_fid(s.kind)],
        )
        .map_err(|e| err(&file, e))?;
    }
    for c in &map.crosswalks {
        tx.execute(
            "INSERT INTO crosswalks (fid, geom, is_marked) VALUES (?1, ?2, 1)",
            params![c.id, blob(poly(&c.polygon))],
        )
        .map_err(|e| err(&file, e))?;
    }
    for p in &map.drivable_area {
        tx.execute("INSERT INTO road_segments (geom) VALUES (?1)", params![blob(poly(p))])
            .map_err(|e| err(&file, e))?;
    }
    tx.commit().map_err(|e| err(&file, e))?;
    drop(conn);
    std::fs::rename(&tmp, &file)
        .map_err(|source| ImportError::Io { file: file.clone(), source })?;
    add_to_index(maps_root, &map.name, &opts.map_folder)?;
    Ok(file)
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
