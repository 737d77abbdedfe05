//! Argoverse 2 motion-forecasting scenarios: `scenario_<id>.parquet` (one row per track and
//! 10 Hz time step) with the log map `log_map_archive_<id>.json`.
//!
//! The `AV` track is the expert ego. AV2 positions are box centres (as every track of the
//! table); the ego's rear axle is put `rear_axle_to_center` (1.461 m, the Pacifica's) behind
//! it along the heading, and its rear-axle velocity is the centre velocity less the yaw
//! rate's lateral part. AV2 gives no object sizes: [`default_size`] fills them.

use crate::assemble::{RawLog, assemble, ego_from_centre};
use crate::error::ImportError;
use crate::mapbuild::build_map;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;
use soe_scenario::{AgentState, AgentTrack, AgentType, LOG_INTERVAL_US, Point, Pose, Scenario};
use std::collections::BTreeMap;
use std::path::Path;

/// The track id of the ego in AV2 scenarios.
pub const EGO_TRACK: &str = "AV";

/// soe type and default box (length, width, height in m) of an AV2 `object_type`. The sizes
/// are typical of each class (vehicle 4.0 x 2.0 m as av2's own plotting draws it); `None` for
/// an unknown type name.
pub fn default_size(object_type: &str) -> Option<(AgentType, f64, f64, f64)> {
    Some(match object_type {
        "vehicle" => (AgentType::Vehicle, 4.0, 2.0, 1.6),
        "bus" => (AgentType::Vehicle, 12.0, 2.6, 3.2),
        "pedestrian" => (AgentType::Pedestrian, 0.6, 0.6, 1.7),
        "cyclist" | "riderless_bicycle" => (AgentType::Bicycle, 2.0, 0.7, 1.7),
        "motorcyclist" => (AgentType::Bicycle, 2.2, 0.8, 1.6),
        "static" | "background" | "construction" | "unknown" => {
            (AgentType::GenericObject, 1.0, 1.0, 1.0)
        }
        _ => return None,
    })
}

const COLUMNS: [&str; 8] = [
    "track_id",
    "object_type",
    "timestep",
    "position_x",
    "position_y",
    "heading",
    "velocity_x",
    "velocity_y",
];

fn wrong(file: &Path, col: &str, row: usize, expected: &'static str, f: &Field) -> ImportError {
    ImportError::WrongType {
        file: file.to_path_buf(),
        place: format!("column `{col}`, row {row}"),
        expected,
        found: format!("{f:?}"),
    }
}

fn as_f64(file: &Path, col: &str, row: usize, f: &Field) -> Result<f64, ImportError> {
    match f {
        Field::Double(v) => Ok(*v),
        Field::Float(v) => Ok(f64::from(*v)),
        _ => Err(wrong(file, col, row, "a float", f)),
    }
}

fn as_i64(file: &Path, col: &str, row: usize, f: &Field) -> Result<i64, ImportError> {
    match f {
        Field::Long(v) => Ok(*v),
        Field::Int(v) => Ok(i64::from(*v)),
        Field::Short(v) => Ok(i64::from(*v)),
        _ => Err(wrong(file, col, row, "an integer", f)),
    }
}

fn as_str(file: &Path, col: &str, row: usize, f: &Field) -> Result<String, ImportError> {
    match f {
        Field::Str(s) => Ok(s.clone()),
        Field::Bytes(b) => std::str::from_utf8(b.data())
            .map(str::to_string)
            .map_err(|_| wrong(file, col, row, "a UTF-8 string", f)),
        _ => Err(wrong(file, col, row, "a string", f)),
    }
}

struct Row {
    track: String,
    kind: String,
    step: i64,
    x: f64,
    y: f64,
    heading: f64,
    vx: f64,
    vy: f64,
}

fn read_rows(file: &Path) -> Result<(Vec<Row>, Option<String>), ImportError> {
    let f = std::fs::File::open(file)
        .map_err(|source| ImportError::Io { file: file.to_path_buf(), source })?;
    let malformed = |place: &str, e: parquet::errors::ParquetError| ImportError::Malformed {
        file: file.to_path_buf(),
        format: "parquet",
        place: place.to_string(),
        reason: e.to_string(),
    };
    let reader = SerializedFileReader::new(f).map_err(|e| malformed("footer", e))?;
    let names: Vec<String> = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .root_schema()
        .get_fields()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    let mut at = [0usize; 8];
    for (k, c) in COLUMNS.iter().enumerate() {
        at[k] = names.iter().position(|n| n == c).ok_or_else(|| ImportError::Missing {
            file: file.to_path_buf(),
            what: "column",
            name: c.to_string(),
        })?;
    }
    let scenario_col = names.iter().position(|n| n == "scenario_id");
    let mut rows = Vec::new();
    let mut scenario_id = None;
    let iter = reader.get_row_iter(None).map_err(|e| malformed("rows", e))?;
    for (r, row) in iter.enumerate() {
        let row = row.map_err(|e| malformed(&format!("row {r}"), e))?;
        let fields: Vec<&Field> = row.get_column_iter().map(|(_, f)| f).collect();
        let get = |k: usize| fields.get(at[k]).copied().unwrap_or(&Field::Null);
        if let (None, Some(i)) = (&scenario_id, scenario_col)
            && let Some(f) = fields.get(i)
        {
            scenario_id = Some(as_str(file, "scenario_id", r, f)?);
        }
        rows.push(Row {
            track: as_str(file, COLUMNS[0], r, get(0))?,
            kind: as_str(file, COLUMNS[1], r, get(1))?,
            step: as_i64(file, COLUMNS[2], r, get(2))?,
            x: as_f64(file, COLUMNS[3], r, get(3))?,
            y: as_f64(file, COLUMNS[4], r, get(4))?,
            heading: as_f64(file, COLUMNS[5], r, get(5))?,
            vx: as_f64(file, COLUMNS[6], r, get(6))?,
            vy: as_f64(file, COLUMNS[7], r, get(7))?,
        });
    }
    Ok((rows, scenario_id))
}

/// Imports one AV2 motion-forecasting scenario and its log map.
pub fn import_av2_motion(parquet: &Path, map_json: &Path) -> Result<Scenario, ImportError> {
    let (rows, scenario_id) = read_rows(parquet)?;
    let steps = rows.iter().map(|r| r.step).max().map_or(0, |m| m + 1);
    if rows.iter().any(|r| r.step < 0) || steps > 10_000 {
        return Err(ImportError::content(
            parquet,
            "column `timestep`",
            "time steps out of 0..10000",
        ));
    }
    let n = steps as usize;
    let mut tracks: BTreeMap<String, (String, Vec<Option<Row>>)> = BTreeMap::new();
    for r in rows {
        let e = tracks
            .entry(r.track.clone())
            .or_insert_with(|| (r.kind.clone(), (0..n).map(|_| None).collect()));
        let k = r.step as usize;
        e.1[k] = Some(r);
    }
    let Some((_, ego_rows)) = tracks.remove(EGO_TRACK) else {
        return Err(ImportError::content(parquet, "column `track_id`", "no `AV` track (the ego)"));
    };
    let mut centre = Vec::with_capacity(n);
    let mut velocity = Vec::with_capacity(n);
    for (k, r) in ego_rows.iter().enumerate() {
        let Some(r) = r else {
            return Err(ImportError::content(
                parquet,
                format!("track AV, timestep {k}"),
                "ego row missing",
            ));
        };
        centre.push(Pose::new(r.x, r.y, r.heading));
        velocity.push(Point::new(r.vx, r.vy));
    }
    let timestamps_us: Vec<i64> = (0..n as i64).map(|k| k * LOG_INTERVAL_US).collect();
    let (ego, ego_velocity) = ego_from_centre(&centre, &velocity, &timestamps_us);
    let mut agents = Vec::new();
    for (tid, (kind, states)) in tracks {
        let Some((agent_type, length, width, height)) = default_size(&kind) else {
            return Err(ImportError::WrongType {
                file: parquet.to_path_buf(),
                place: format!("column `object_type`, track {tid}"),
                expected: "an AV2 object type",
                found: kind,
            });
        };
        let id: u32 = tid.parse().map_err(|_| ImportError::WrongType {
            file: parquet.to_path_buf(),
            place: format!("column `track_id`, track {tid}"),
            expected: "a numeric track id (or AV)",
            found: tid.clone(),
        })?;
        let states = states
            .iter()
            .map(|r| {
                r.as_ref().map(|r| AgentState {
                    x: r.x,
                    y: r.y,
                    heading: r.heading,
                    vx: r.vx,
                    vy: r.vy,
                })
            })
            .collect();
        agents.push(AgentTrack { id, agent_type, length, width, height, states });
    }
    let raw_map = crate::av2_map::read_av2_map(map_json, "av2")?;
    let built = build_map(map_json, raw_map)?;
    let sid = scenario_id.unwrap_or_else(|| {
        parquet.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
    });
    let raw = RawLog {
        id: format!("av2_{}", sid.trim_start_matches("scenario_")),
        timestamps_us,
        ego,
        ego_velocity: Some(ego_velocity),
        agents,
        lights: built.lights,
    };
    assemble(parquet, raw, built.map)
}
