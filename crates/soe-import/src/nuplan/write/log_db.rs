//! The log DB half of [`super`]: tables, frames, poses, boxes, scenes, tags and lights.

use super::*;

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
    Ok(super::super::db::hex(&frame_token(anchor)))
}
