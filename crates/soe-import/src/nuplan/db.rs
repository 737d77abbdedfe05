//! The nuPlan log database (`<log>.db`, SQLite): the schema check, typed cell reads that name
//! the table, column and row, and the devkit's queries (`nuplan_scenario_queries.py`).

use crate::error::ImportError;
use rusqlite::types::ValueRef;
use rusqlite::{Connection, OpenFlags, Row};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The columns of the log-DB tables the importer reads (DEV `nuplan_db_orm`, the DDL of
/// `minimal_db_test_utils.py`); a missing table or column is an error naming it.
pub const SCHEMA: [(&str, &[&str]); 9] = [
    ("log", &["token", "map_version", "location"]),
    ("lidar", &["token", "log_token", "channel"]),
    ("lidar_pc", &["token", "ego_pose_token", "lidar_token", "scene_token", "timestamp"]),
    (
        "ego_pose",
        &[
            "token",
            "timestamp",
            "x",
            "y",
            "qw",
            "qx",
            "qy",
            "qz",
            "vx",
            "vy",
            "acceleration_x",
            "acceleration_y",
        ],
    ),
    (
        "lidar_box",
        &[
            "token",
            "lidar_pc_token",
            "track_token",
            "x",
            "y",
            "yaw",
            "width",
            "length",
            "height",
            "vx",
            "vy",
        ],
    ),
    ("track", &["token", "category_token"]),
    ("category", &["token", "name"]),
    ("scene", &["token", "name", "goal_ego_pose_token", "roadblock_ids"]),
    ("traffic_light_status", &["token", "lidar_pc_token", "lane_connector_id", "status"]),
];

/// `scenario_tag` is read by the discovery query (`token, lidar_pc_token, type`).
pub const TAG_COLUMNS: [&str; 3] = ["token", "lidar_pc_token", "type"];

/// A token as the devkit writes it: lowercase hex of the blob (any length; real tokens are
/// 8 bytes, the devkit's synthetic DB uses 4).
pub fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// The blob of a hex token; `None` when it is not hex of whole bytes.
pub fn unhex(s: &str) -> Option<Vec<u8>> {
    let s = s.trim();
    if s.len() % 2 != 0 || !s.bytes().all(|c| c.is_ascii_hexdigit()) {
        return None;
    }
    (0..s.len()).step_by(2).map(|i| u8::from_str_radix(&s[i..i + 2], 16).ok()).collect()
}

/// An open log DB (read only).
#[derive(Debug)]
pub struct LogDb {
    /// The file.
    pub file: PathBuf,
    pub(crate) conn: Connection,
}

/// A typed cell read: table, column, the row's key, and what was found.
pub(crate) struct Cells<'a, 'r> {
    pub file: &'a Path,
    pub table: &'static str,
    pub row: &'a Row<'r>,
    pub key: String,
}

fn kind(v: ValueRef<'_>) -> String {
    match v {
        ValueRef::Null => "NULL".into(),
        ValueRef::Integer(i) => format!("integer {i}"),
        ValueRef::Real(f) => format!("real {f}"),
        ValueRef::Text(t) => format!("text '{}'", String::from_utf8_lossy(t)),
        ValueRef::Blob(b) => format!("a {}-byte blob", b.len()),
    }
}

impl Cells<'_, '_> {
    fn get(&self, i: usize, col: &str) -> Result<ValueRef<'_>, ImportError> {
        self.row.get_ref(i).map_err(|e| self.sql_err(col, e))
    }
    fn sql_err(&self, col: &str, e: rusqlite::Error) -> ImportError {
        ImportError::Malformed {
            file: self.file.to_path_buf(),
            format: "SQLite",
            place: format!("table {} column {col} row {}", self.table, self.key),
            reason: e.to_string(),
        }
    }
    fn wrong(&self, col: &str, expected: &'static str, v: ValueRef<'_>) -> ImportError {
        ImportError::WrongType {
            file: self.file.to_path_buf(),
            place: format!("table {} column {col} row {}", self.table, self.key),
            expected,
            found: kind(v),
        }
    }
    /// A token blob (NULL is an error).
    pub fn token(&self, i: usize, col: &str) -> Result<Vec<u8>, ImportError> {
        self.opt_token(i, col)?.ok_or_else(|| self.wrong(col, "a token blob", ValueRef::Null))
    }
    /// A nullable token blob.
    pub fn opt_token(&self, i: usize, col: &str) -> Result<Option<Vec<u8>>, ImportError> {
        match self.get(i, col)? {
            ValueRef::Null => Ok(None),
            ValueRef::Blob(b) => Ok(Some(b.to_vec())),
            v => Err(self.wrong(col, "a token blob", v)),
        }
    }
    /// A finite number (REAL or INTEGER).
    pub fn f64(&self, i: usize, col: &str) -> Result<f64, ImportError> {
        let v = self.get(i, col)?;
        let x = match v {
            ValueRef::Real(f) => f,
            ValueRef::Integer(n) => n as f64,
            v => return Err(self.wrong(col, "a number", v)),
        };
        ImportError::finite(
            self.file,
            || format!("table {} column {col} row {}", self.table, self.key),
            x,
        )
    }
    /// An integer (a time stamp, an id).
    pub fn i64(&self, i: usize, col: &str) -> Result<i64, ImportError> {
        match self.get(i, col)? {
            ValueRef::Integer(n) => Ok(n),
            // A float column holding a whole number (pandas writes nullable ints as floats).
            ValueRef::Real(f) if f.fract() == 0.0 && f.abs() < 9.0e15 => Ok(f as i64),
            v => Err(self.wrong(col, "an integer", v)),
        }
    }
    /// A nullable text.
    pub fn opt_text(&self, i: usize, col: &str) -> Result<Option<String>, ImportError> {
        match self.get(i, col)? {
            ValueRef::Null => Ok(None),
            ValueRef::Text(t) => Ok(Some(String::from_utf8_lossy(t).into_owned())),
            v => Err(self.wrong(col, "text", v)),
        }
    }
}

/// The SQLite magic of a database file's first 16 bytes.
const MAGIC: &[u8; 16] = b"SQLite format 3\0";

/// Opens an SQLite file read only after checking its header and size (a truncated or foreign
/// file is `Malformed`, not a late query error).
pub(crate) fn open_sqlite(file: &Path, format: &'static str) -> Result<Connection, ImportError> {
    let size = std::fs::metadata(file)
        .map_err(|source| ImportError::Io { file: file.to_path_buf(), source })?
        .len();
    let mut head = [0u8; 100];
    let got = std::fs::File::open(file)
        .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
        .map_err(|source| ImportError::Io { file: file.to_path_buf(), source })?;
    let malformed = |place: &str, reason: String| ImportError::Malformed {
        file: file.to_path_buf(),
        format,
        place: place.into(),
        reason,
    };
    if got < 100 || &head[..16] != MAGIC {
        return Err(malformed("header", format!("{size} bytes without the SQLite 3 header")));
    }
    let page = match u16::from_be_bytes([head[16], head[17]]) {
        1 => 65536,
        p => u64::from(p),
    };
    let pages = u64::from(u32::from_be_bytes([head[28], head[29], head[30], head[31]]));
    if pages > 0 && page * pages > size {
        return Err(malformed(
            "header",
            format!(
                "declares {pages} pages of {page} bytes, but the file has {size} bytes (truncated?)"
            ),
        ));
    }
    let conn = Connection::open_with_flags(
        file,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|e| malformed("open", e.to_string()))?;
    conn.query_row("SELECT COUNT(*) FROM sqlite_master", [], |r| r.get::<_, i64>(0))
        .map_err(|e| malformed("sqlite_master", e.to_string()))?;
    Ok(conn)
}

/// The columns of a table, or `None` when the table does not exist.
pub(crate) fn columns(
    conn: &Connection,
    file: &Path,
    table: &str,
) -> Result<Option<Vec<String>>, ImportError> {
    let mut st = conn
        .prepare("SELECT name FROM pragma_table_info(?1)")
        .map_err(|e| sql(file, &format!("table {table}"), e))?;
    let cols: Vec<String> = st
        .query_map([table], |r| r.get::<_, String>(0))
        .and_then(|it| it.collect())
        .map_err(|e| sql(file, &format!("table {table}"), e))?;
    Ok(if cols.is_empty() { None } else { Some(cols) })
}

/// Checks that `table` exists and has `wanted` columns.
pub(crate) fn require(
    conn: &Connection,
    file: &Path,
    table: &str,
    wanted: &[&str],
) -> Result<(), ImportError> {
    let cols = columns(conn, file, table)?.ok_or_else(|| ImportError::Missing {
        file: file.to_path_buf(),
        what: "table",
        name: table.into(),
    })?;
    for w in wanted {
        if !cols.iter().any(|c| c == w) {
            return Err(ImportError::Missing {
                file: file.to_path_buf(),
                what: "column",
                name: format!("{table}.{w}"),
            });
        }
    }
    Ok(())
}

/// A query error (bad SQL, I/O, a corrupt page found late).
pub(crate) fn sql(file: &Path, place: &str, e: rusqlite::Error) -> ImportError {
    ImportError::Malformed {
        file: file.to_path_buf(),
        format: "SQLite",
        place: place.into(),
        reason: e.to_string(),
    }
}

/// One `lidar_pc` row of the channel: the 20 Hz frame clock.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// `lidar_pc.token`.
    pub token: Vec<u8>,
    /// `lidar_pc.timestamp`, µs.
    pub timestamp: i64,
    /// `lidar_pc.ego_pose_token`.
    pub ego_pose_token: Vec<u8>,
    /// `lidar_pc.scene_token` (nullable in the devkit's minimal DDL).
    pub scene_token: Option<Vec<u8>>,
}

/// A candidate scenario as `get_scenarios_from_db` returns it.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioRow {
    /// The anchor (tagged) frame's token: the scenario token.
    pub token: Vec<u8>,
    /// The anchor frame's time stamp, µs.
    pub timestamp: i64,
    /// `log.map_version`: the map name.
    pub map_name: String,
    /// `MAX(scenario_tag.type)`; `None` for an untagged frame (the devkit's `unknown`).
    pub scenario_type: Option<String>,
}

/// The filters of `get_scenarios_from_db` (each `None` = not filtered).
#[derive(Debug, Clone, Default)]
pub struct DbFilter {
    /// `scenario_tag.type IN (...)`.
    pub types: Option<Vec<String>>,
    /// `lidar_pc.token IN (...)`, hex tokens.
    pub tokens: Option<Vec<String>>,
    /// `log.map_version IN (...)`.
    pub map_names: Option<Vec<String>>,
    /// Keep scenes whose goal is NULL or dangling (the devkit's `include_invalid_mission_goals`;
    /// Val14 sets `remove_invalid_goals: true`, i.e. this `false`).
    pub include_invalid_goals: bool,
}

impl LogDb {
    /// Opens a log DB and checks the tables and columns the importer reads.
    pub fn open(file: &Path) -> Result<Self, ImportError> {
        let conn = open_sqlite(file, "SQLite")?;
        for (t, cols) in SCHEMA {
            require(&conn, file, t, cols)?;
        }
        require(&conn, file, "scenario_tag", &TAG_COLUMNS)?;
        Ok(Self { file: file.to_path_buf(), conn })
    }

    pub(crate) fn cells<'a, 'r>(
        &'a self,
        table: &'static str,
        row: &'a Row<'r>,
        key: String,
    ) -> Cells<'a, 'r> {
        Cells { file: &self.file, table, row, key }
    }

    /// `log.map_version` (the map name) and `log.location` of the first log row.
    pub fn log(&self) -> Result<(String, String), ImportError> {
        let mut st = self
            .conn
            .prepare("SELECT token, map_version, location FROM log LIMIT 1")
            .map_err(|e| sql(&self.file, "table log", e))?;
        let mut rows = st.query([]).map_err(|e| sql(&self.file, "table log", e))?;
        let row = rows
            .next()
            .map_err(|e| sql(&self.file, "table log", e))?
            .ok_or_else(|| ImportError::content(&self.file, "table log", "has no row"))?;
        let c = self.cells("log", row, "0".into());
        let map = c.opt_text(1, "map_version")?.unwrap_or_default();
        let loc = c.opt_text(2, "location")?.unwrap_or_default();
        Ok((map.trim_end_matches(".gpkg").to_string(), loc))
    }

    /// The token of the lidar on `channel` (`get_sensor_token`: the first row).
    pub fn sensor_token(&self, channel: &str) -> Result<Vec<u8>, ImportError> {
        let place = "table lidar";
        let mut st = self
            .conn
            .prepare("SELECT token FROM lidar WHERE channel = ?1")
            .map_err(|e| sql(&self.file, place, e))?;
        let mut rows = st.query([channel]).map_err(|e| sql(&self.file, place, e))?;
        match rows.next().map_err(|e| sql(&self.file, place, e))? {
            Some(r) => self.cells("lidar", r, format!("channel {channel}")).token(0, "token"),
            None => Err(ImportError::content(
                &self.file,
                place,
                format!("channel {channel} not found in table lidar"),
            )),
        }
    }

    /// Every `lidar_pc` row of the lidar `lidar_token`, ordered by time stamp (the frame clock
    /// of the windowed queries).
    pub fn frames(&self, lidar_token: &[u8]) -> Result<Vec<Frame>, ImportError> {
        let place = "table lidar_pc";
        let mut st = self
            .conn
            .prepare(
                "SELECT token, timestamp, ego_pose_token, scene_token FROM lidar_pc \
                 WHERE lidar_token = ?1 ORDER BY timestamp ASC",
            )
            .map_err(|e| sql(&self.file, place, e))?;
        let mut rows = st.query([lidar_token]).map_err(|e| sql(&self.file, place, e))?;
        let mut out = Vec::new();
        let mut n = 0usize;
        while let Some(r) = rows.next().map_err(|e| sql(&self.file, place, e))? {
            n += 1;
            let c = self.cells("lidar_pc", r, format!("{n}"));
            let token = c.token(0, "token")?;
            let c = self.cells("lidar_pc", r, hex(&token));
            out.push(Frame {
                timestamp: c.i64(1, "timestamp")?,
                ego_pose_token: c.token(2, "ego_pose_token")?,
                scene_token: c.opt_token(3, "scene_token")?,
                token,
            });
        }
        Ok(out)
    }

    /// `get_scenarios_from_db`: the anchor frames of valid scenes (ordered by name, minus two
    /// at each end), `MAX(type)` of their tags, the map name, with the devkit's filters, by
    /// time stamp. The SQL is the devkit's (window functions need SQLite >= 3.25; bundled).
    pub fn scenarios(&self, f: &DbFilter) -> Result<Vec<ScenarioRow>, ImportError> {
        let mut clauses = Vec::new();
        let mut args: Vec<rusqlite::types::Value> = Vec::new();
        let list = |n: usize| vec!["?"; n].join(",");
        if let Some(t) = &f.types {
            clauses.push(format!("st.type IN ({})", list(t.len())));
            args.extend(t.iter().map(|s| rusqlite::types::Value::Text(s.clone())));
        }
        if let Some(t) = &f.tokens {
            clauses.push(format!("lp.token IN ({})", list(t.len())));
            for s in t {
                let b = unhex(s).ok_or_else(|| {
                    ImportError::content(
                        &self.file,
                        "token filter",
                        format!("'{s}' is not a hex token"),
                    )
                })?;
                args.push(rusqlite::types::Value::Blob(b));
            }
        }
        if let Some(m) = &f.map_names {
            clauses.push(format!("l.map_version IN ({})", list(m.len())));
            args.extend(m.iter().map(|s| rusqlite::types::Value::Text(s.clone())));
        }
        let filter = if clauses.is_empty() {
            String::new()
        } else {
            format!("WHERE {}", clauses.join(" AND "))
        };
        let goals = if f.include_invalid_goals {
            ""
        } else {
            "INNER JOIN scene AS igs ON igs.token = lp.scene_token \
             INNER JOIN ego_pose AS igp ON igs.goal_ego_pose_token = igp.token"
        };
        let query = format!(
            "WITH ordered_scenes AS (SELECT token, ROW_NUMBER() OVER (ORDER BY name ASC) AS row_num FROM scene), \
             num_scenes AS (SELECT COUNT(*) AS cnt FROM scene), \
             valid_scenes AS (SELECT o.token FROM ordered_scenes AS o CROSS JOIN num_scenes AS n \
                              WHERE o.row_num >= 3 AND o.row_num < n.cnt - 1) \
             SELECT lp.token, lp.timestamp, l.map_version AS map_name, MAX(st.type) AS scenario_type \
             FROM lidar_pc AS lp \
             LEFT OUTER JOIN scenario_tag AS st ON lp.token = st.lidar_pc_token \
             INNER JOIN lidar AS ld ON ld.token = lp.lidar_token \
             INNER JOIN log AS l ON ld.log_token = l.token \
             INNER JOIN valid_scenes AS vs ON lp.scene_token = vs.token \
             {goals} {filter} \
             GROUP BY lp.token, lp.timestamp, l.map_version ORDER BY lp.timestamp ASC"
        );
        let place = "scenario discovery (lidar_pc, scene, scenario_tag, lidar, log)";
        let mut st = self.conn.prepare(&query).map_err(|e| sql(&self.file, place, e))?;
        let mut rows = st
            .query(rusqlite::params_from_iter(args.iter()))
            .map_err(|e| sql(&self.file, place, e))?;
        let mut out = Vec::new();
        while let Some(r) = rows.next().map_err(|e| sql(&self.file, place, e))? {
            let c = self.cells("lidar_pc", r, format!("{}", out.len() + 1));
            let token = c.token(0, "token")?;
            let c = self.cells("lidar_pc", r, hex(&token));
            out.push(ScenarioRow {
                timestamp: c.i64(1, "timestamp")?,
                map_name: c.opt_text(2, "log.map_version")?.unwrap_or_default(),
                scenario_type: c.opt_text(3, "scenario_tag.type")?,
                token,
            });
        }
        Ok(out)
    }

    /// Runs `query` (one `?1` .. `?n` list of blob tokens appended as `IN (...)`) in chunks and
    /// calls `f` on each row.
    pub(crate) fn by_tokens(
        &self,
        query: &str,
        tokens: &[&[u8]],
        place: &str,
        mut f: impl FnMut(&Row<'_>) -> Result<(), ImportError>,
    ) -> Result<(), ImportError> {
        for chunk in tokens.chunks(900) {
            let q = format!("{query} ({})", vec!["?"; chunk.len()].join(","));
            let mut st = self.conn.prepare_cached(&q).map_err(|e| sql(&self.file, place, e))?;
            let mut rows = st
                .query(rusqlite::params_from_iter(chunk.iter()))
                .map_err(|e| sql(&self.file, place, e))?;
            while let Some(r) = rows.next().map_err(|e| sql(&self.file, place, e))? {
                f(r)?;
            }
        }
        Ok(())
    }
}

/// `get_sampled_sensor_tokens_in_time_window_from_db` on frames ordered by time: the frames
/// with `start <= timestamp <= end`, every `step`-th from the first.
pub fn sample_window(frames: &[Frame], start: i64, end: i64, step: usize) -> Vec<usize> {
    let first = frames.partition_point(|f| f.timestamp < start);
    let last = frames.partition_point(|f| f.timestamp <= end);
    (first..last).step_by(step.max(1)).collect()
}

/// Frame indices by token.
pub(crate) fn index_by_token(frames: &[Frame]) -> HashMap<&[u8], usize> {
    frames.iter().enumerate().map(|(i, f)| (f.token.as_slice(), i)).collect()
}

/// Yaw of a quaternion (w, x, y, z): `pyquaternion.yaw_pitch_roll[0]`.
pub fn quaternion_yaw(qw: f64, qx: f64, qy: f64, qz: f64) -> f64 {
    (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_round_trip() {
        assert_eq!(hex(&[0x00, 0x00, 0x00, 0x25]), "00000025");
        assert_eq!(unhex("fa20c34947a8558d").map(|b| hex(&b)), Some("fa20c34947a8558d".into()));
        assert_eq!(unhex("abc"), None);
        assert_eq!(unhex("zz"), None);
    }

    #[test]
    fn yaw_of_a_unit_quaternion() {
        let h: f64 = 2.5;
        let y = quaternion_yaw((h / 2.0).cos(), 0.0, 0.0, (h / 2.0).sin());
        assert!((y - h).abs() < 1e-12);
    }

    #[test]
    fn window_sampling_follows_the_devkit() {
        // The devkit's test: frames at i * 1 s, window [10 s, 20 s], every 3rd -> 10, 13, 16, 19
        // (test_get_sampled_sensor_tokens_in_time_window_from_db).
        let frames: Vec<Frame> = (0..50)
            .map(|i| Frame {
                token: vec![i as u8],
                timestamp: i * 1_000_000,
                ego_pose_token: vec![],
                scene_token: None,
            })
            .collect();
        let got = sample_window(&frames, 10_000_000, 20_000_000, 3);
        assert_eq!(got, vec![10, 13, 16, 19]);
    }
}
