//! The Argoverse 2 log map (`log_map_archive_*.json`): lane segments, drivable areas and
//! pedestrian crossings, shared by the motion-forecasting and sensor-log importers.
//!
//! Only `VEHICLE` and `BUS` lane segments become lanes (soe's planners drive every lane);
//! `BIKE` segments are dropped, their area stays drivable through the drivable-area polygons.
//! Segments with `is_intersection` become lane connectors. The maps are cropped around the
//! log, so references to segments outside the crop are dropped.

use crate::error::ImportError;
use crate::mapbuild::{RawLane, RawMap};
use serde::Deserialize;
use soe_scenario::{Point, TurnType};
use std::path::Path;

#[derive(Deserialize)]
struct Xyz {
    x: f64,
    y: f64,
}

#[derive(Deserialize)]
struct LaneSegment {
    id: u64,
    is_intersection: bool,
    lane_type: String,
    left_lane_boundary: Vec<Xyz>,
    right_lane_boundary: Vec<Xyz>,
    #[serde(default)]
    centerline: Option<Vec<Xyz>>,
    successors: Vec<u64>,
    predecessors: Vec<u64>,
    left_neighbor_id: Option<u64>,
    right_neighbor_id: Option<u64>,
}

#[derive(Deserialize)]
struct DrivableArea {
    area_boundary: Vec<Xyz>,
}

#[derive(Deserialize)]
struct Crossing {
    edge1: Vec<Xyz>,
    edge2: Vec<Xyz>,
}

#[derive(Deserialize)]
struct LogMap {
    #[serde(deserialize_with = "entries")]
    lane_segments: Vec<(String, LaneSegment)>,
    #[serde(default, deserialize_with = "entries")]
    drivable_areas: Vec<(String, DrivableArea)>,
    #[serde(default, deserialize_with = "entries")]
    pedestrian_crossings: Vec<(String, Crossing)>,
}

/// A JSON object as its entries in file order, keeping repeated keys (a map type would keep
/// only the last of them silently).
fn entries<'de, D, T>(d: D) -> Result<Vec<(String, T)>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    struct V<T>(std::marker::PhantomData<T>);
    impl<'de, T: Deserialize<'de>> serde::de::Visitor<'de> for V<T> {
        type Value = Vec<(String, T)>;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("an object")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut m: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = Vec::new();
            while let Some(e) = m.next_entry::<String, T>()? {
                out.push(e);
            }
            Ok(out)
        }
    }
    d.deserialize_map(V(std::marker::PhantomData))
}

/// Refuses a key that appears twice in one object.
fn unique_keys<T>(file: &Path, object: &str, v: &[(String, T)]) -> Result<(), ImportError> {
    let mut seen = std::collections::BTreeSet::new();
    for (k, _) in v {
        if !seen.insert(k.as_str()) {
            return Err(ImportError::DuplicateId {
                file: file.to_path_buf(),
                place: format!("{object}.{k}"),
                id: k.clone(),
            });
        }
    }
    Ok(())
}

fn pts(v: &[Xyz]) -> Vec<Point> {
    v.iter().map(|p| Point::new(p.x, p.y)).collect()
}

/// Maps a serde_json error to the import error that says what kind of problem it is.
pub(crate) fn json_error(file: &Path, e: serde_json::Error) -> ImportError {
    let place = format!("line {} column {}", e.line(), e.column());
    let msg = e.to_string();
    match e.classify() {
        serde_json::error::Category::Data if msg.starts_with("missing field") => {
            ImportError::Missing { file: file.to_path_buf(), what: "key", name: msg }
        }
        serde_json::error::Category::Data => ImportError::WrongType {
            file: file.to_path_buf(),
            place,
            expected: "the Argoverse 2 map schema",
            found: msg,
        },
        serde_json::error::Category::Io => {
            ImportError::Io { file: file.to_path_buf(), source: std::io::Error::other(msg) }
        }
        _ => {
            ImportError::Malformed { file: file.to_path_buf(), format: "JSON", place, reason: msg }
        }
    }
}

/// Reads an AV2 log map into source lanes.
pub(crate) fn read_av2_map(file: &Path, name: &str) -> Result<RawMap, ImportError> {
    let text = ImportError::read_text(file)?;
    let mut m: LogMap = serde_json::from_str(&text).map_err(|e| json_error(file, e))?;
    unique_keys(file, "lane_segments", &m.lane_segments)?;
    unique_keys(file, "drivable_areas", &m.drivable_areas)?;
    unique_keys(file, "pedestrian_crossings", &m.pedestrian_crossings)?;
    // Key order, as the map types this replaced gave.
    m.lane_segments.sort_by(|a, b| a.0.cmp(&b.0));
    m.drivable_areas.sort_by(|a, b| a.0.cmp(&b.0));
    m.pedestrian_crossings.sort_by(|a, b| a.0.cmp(&b.0));
    let mut lanes = Vec::new();
    for (key, s) in &m.lane_segments {
        if key.parse::<u64>().ok() != Some(s.id) {
            return Err(ImportError::content(
                file,
                format!("lane_segments.{key}"),
                format!("key does not match its id {}", s.id),
            ));
        }
        if !matches!(s.lane_type.as_str(), "VEHICLE" | "BUS") {
            continue;
        }
        lanes.push(RawLane {
            id: s.id,
            left: pts(&s.left_lane_boundary),
            right: pts(&s.right_lane_boundary),
            centre: s.centerline.as_deref().map(pts),
            connector: s.is_intersection,
            turn: if s.is_intersection { TurnType::Unknown } else { TurnType::Straight },
            successors: s.successors.clone(),
            predecessors: s.predecessors.clone(),
            left_neighbor: s.left_neighbor_id,
            right_neighbor: s.right_neighbor_id,
            ..RawLane::default()
        });
    }
    let crosswalks = m
        .pedestrian_crossings
        .iter()
        .map(|(_, c)| {
            let mut p = pts(&c.edge1);
            p.extend(pts(&c.edge2).into_iter().rev());
            p
        })
        .collect();
    let drivable = m.drivable_areas.iter().map(|(_, d)| pts(&d.area_boundary)).collect();
    Ok(RawMap { name: name.to_string(), lanes, crosswalks, drivable, strict_refs: false })
}
