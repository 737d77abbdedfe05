//! Argoverse 2 motion-forecasting scenarios: `scenario_<id>.parquet` (one row per track and
//! 10 Hz time step) with the log map `log_map_archive_<id>.json`.
//!
//! The `AV` track is the expert ego. AV2 positions are box centres (as every track of the
//! table); the ego's rear axle is put `rear_axle_to_center` (1.461 m, the Pacifica's) behind
//! it along the heading, and its rear-axle velocity is the centre velocity less the yaw
//! rate's lateral part. AV2 gives no object sizes: [`default_size`] fills them.

use crate::assemble::{RawLog, assemble, ego_from_centre};
use crate::error::{ImportError, MAX_ROWS};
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

/// Longest id or type string read (AV2's are under 40 bytes). Bounds memory: a dictionary-
/// encoded column can repeat one long string for every row of a file of a few KB (found by
/// fuzzing: 3.7 KB decoded to gigabytes).
const MAX_STR_BYTES: usize = 128;

fn as_str(file: &Path, col: &str, row: usize, f: &Field) -> Result<String, ImportError> {
    let len = match f {
        Field::Str(s) => s.len(),
        Field::Bytes(b) => b.len(),
        _ => 0,
    };
    if len > MAX_STR_BYTES {
        return Err(ImportError::WrongType {
            file: file.to_path_buf(),
            place: format!("column `{col}`, row {row}"),
            expected: "a string of at most 128 bytes",
            found: format!("{len} bytes"),
        });
    }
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
    row: usize,
}

/// Largest uncompressed size of one column chunk, bytes.
const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// Refuses a footer that declares more rows than [`MAX_ROWS`], or column chunks that do not
/// fit in the file or would decompress to more than [`MAX_CHUNK_BYTES`], before any page is
/// read (a crafted footer could otherwise make the decoder allocate what it declares).
fn check_declared_sizes(
    file: &Path,
    meta: &parquet::file::metadata::ParquetMetaData,
    file_size: u64,
) -> Result<(), ImportError> {
    let too_large = |place: String, what: &'static str, count: u64, limit: u64| {
        ImportError::TooLarge { file: file.to_path_buf(), place, what, count, limit }
    };
    let rows = u64::try_from(meta.file_metadata().num_rows()).unwrap_or(u64::MAX);
    if rows > MAX_ROWS {
        return Err(too_large("footer num_rows".into(), "rows", rows, MAX_ROWS));
    }
    // Flat columns only: a repeated (list) column lets a few bytes of run-length levels
    // declare millions of values in one row (found by fuzzing: 3.7 KB decoded to 13 GB).
    for c in meta.file_metadata().schema_descr().columns() {
        if c.max_rep_level() > 0 {
            return Err(ImportError::WrongType {
                file: file.to_path_buf(),
                place: format!("schema, column `{}`", c.path().string()),
                expected: "a flat (non-repeated) column",
                found: "a repeated column".into(),
            });
        }
    }
    for (g, rg) in meta.row_groups().iter().enumerate() {
        let rg_rows = u64::try_from(rg.num_rows()).unwrap_or(u64::MAX);
        if rg_rows > MAX_ROWS {
            return Err(too_large(format!("row group {g}"), "rows", rg_rows, MAX_ROWS));
        }
        for c in rg.columns() {
            let place = format!("row group {g}, column `{}`", c.column_path().string());
            // parquet asserts (panics) on a negative start or length: checked here first.
            let start = c.dictionary_page_offset().unwrap_or_else(|| c.data_page_offset());
            let (Ok(start), Ok(comp)) = (u64::try_from(start), u64::try_from(c.compressed_size()))
            else {
                return Err(ImportError::Malformed {
                    file: file.to_path_buf(),
                    format: "parquet",
                    place,
                    reason: format!(
                        "negative column chunk offset {start} or length {}",
                        c.compressed_size()
                    ),
                });
            };
            if start.saturating_add(comp) > file_size {
                return Err(too_large(
                    place,
                    "compressed bytes",
                    start.saturating_add(comp),
                    file_size,
                ));
            }
            let values = u64::try_from(c.num_values()).unwrap_or(u64::MAX);
            if values > MAX_ROWS {
                return Err(too_large(place, "values", values, MAX_ROWS));
            }
            let raw = u64::try_from(c.uncompressed_size()).unwrap_or(u64::MAX);
            if raw > MAX_CHUNK_BYTES {
                return Err(too_large(place, "uncompressed bytes", raw, MAX_CHUNK_BYTES));
            }
        }
    }
    Ok(())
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
    let size = ImportError::check_size(file)?;
    let reader = SerializedFileReader::new(f).map_err(|e| malformed("footer", e))?;
    check_declared_sizes(file, reader.metadata(), size)?;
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
    // The parquet decoder still asserts on some malformed pages: a panic inside it becomes
    // this file's error, never the caller's crash.
    let decoded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        decode_rows(file, &reader, at, scenario_col)
    }));
    match decoded {
        Ok(r) => r,
        Err(p) => {
            let why = soe_scenario::panic_message(&*p).unwrap_or_else(|| "decoder panicked".into());
            Err(ImportError::Malformed {
                file: file.to_path_buf(),
                format: "parquet",
                place: "rows".into(),
                reason: format!("the decoder panicked: {why}"),
            })
        }
    }
}

/// Reads every page once before decoding: parquet-58's dictionary decoder allocates the value
/// count a dictionary page header declares (found by fuzzing: 13 GB from a 3.7 KB file), so a
/// dictionary page must not declare more values than it has bytes (every plain-encoded value
/// takes at least one).
fn check_dictionary_pages(
    file: &Path,
    reader: &SerializedFileReader<std::fs::File>,
) -> Result<(), ImportError> {
    use parquet::column::page::Page;
    let malformed = |place: String, e: parquet::errors::ParquetError| ImportError::Malformed {
        file: file.to_path_buf(),
        format: "parquet",
        place,
        reason: e.to_string(),
    };
    for g in 0..reader.num_row_groups() {
        let rg = reader.get_row_group(g).map_err(|e| malformed(format!("row group {g}"), e))?;
        for c in 0..rg.num_columns() {
            let name = rg.metadata().column(c).column_path().string();
            let place = format!("row group {g}, column `{name}`");
            let mut pages =
                rg.get_column_page_reader(c).map_err(|e| malformed(place.clone(), e))?;
            while let Some(page) = pages.get_next_page().map_err(|e| malformed(place.clone(), e))? {
                if let Page::DictionaryPage { buf, num_values, .. } = &page
                    && *num_values as usize > buf.len()
                {
                    return Err(ImportError::TooLarge {
                        file: file.to_path_buf(),
                        place: format!("{place}, dictionary page"),
                        what: "dictionary values",
                        count: u64::from(*num_values),
                        limit: buf.len() as u64,
                    });
                }
            }
        }
    }
    Ok(())
}

fn decode_rows(
    file: &Path,
    reader: &SerializedFileReader<std::fs::File>,
    at: [usize; 8],
    scenario_col: Option<usize>,
) -> Result<(Vec<Row>, Option<String>), ImportError> {
    let malformed = |place: &str, e: parquet::errors::ParquetError| ImportError::Malformed {
        file: file.to_path_buf(),
        format: "parquet",
        place: place.to_string(),
        reason: e.to_string(),
    };
    check_dictionary_pages(file, reader)?;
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
        if r as u64 >= MAX_ROWS {
            return Err(ImportError::TooLarge {
                file: file.to_path_buf(),
                place: format!("row {r}"),
                what: "rows",
                count: r as u64 + 1,
                limit: MAX_ROWS,
            });
        }
        let num = |k: usize| -> Result<f64, ImportError> {
            let v = as_f64(file, COLUMNS[k], r, get(k))?;
            ImportError::finite(file, || format!("column `{}`, row {r}", COLUMNS[k]), v)
        };
        rows.push(Row {
            track: as_str(file, COLUMNS[0], r, get(0))?,
            kind: as_str(file, COLUMNS[1], r, get(1))?,
            step: as_i64(file, COLUMNS[2], r, get(2))?,
            x: num(3)?,
            y: num(4)?,
            heading: num(5)?,
            vx: num(6)?,
            vy: num(7)?,
            row: r,
        });
    }
    Ok((rows, scenario_id))
}

/// Imports one AV2 motion-forecasting scenario and its log map.
pub fn import_av2_motion(parquet: &Path, map_json: &Path) -> Result<Scenario, ImportError> {
    let (rows, scenario_id) = read_rows(parquet)?;
    if let Some(r) = rows.iter().find(|r| !(0..10_000).contains(&r.step)) {
        return Err(ImportError::content(
            parquet,
            format!("column `timestep`, row {}", r.row),
            format!("time step {} is out of 0..10000", r.step),
        ));
    }
    let steps = rows.iter().map(|r| r.step).max().map_or(0, |m| m + 1);
    let n = steps as usize;
    let n_tracks = rows.iter().map(|r| r.track.as_str()).collect::<std::collections::BTreeSet<_>>();
    ImportError::check_cells(parquet, "columns `track_id` x `timestep`", n_tracks.len(), n)?;
    let mut tracks: BTreeMap<String, (String, Vec<Option<Row>>)> = BTreeMap::new();
    for r in rows {
        let e = tracks
            .entry(r.track.clone())
            .or_insert_with(|| (r.kind.clone(), (0..n).map(|_| None).collect()));
        let k = r.step as usize;
        if let Some(prev) = &e.1[k] {
            return Err(ImportError::NonMonotonicTime {
                file: parquet.to_path_buf(),
                place: format!(
                    "column `timestep`, row {} (track {}, also at row {})",
                    r.row, r.track, prev.row
                ),
                previous: r.step,
                time: r.step,
            });
        }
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
    let (ego, ego_velocity) = ego_from_centre(&centre, &velocity, &timestamps_us, &crate::EGO);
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
    assemble(parquet, map_json, raw, built.map)
}
