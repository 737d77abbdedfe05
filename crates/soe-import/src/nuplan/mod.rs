//! nuPlan log databases and GeoPackage maps (feature `nuplan`, `docs/import.md`): scenario
//! discovery and windowing as the devkit's `NuPlanScenario` does them, the ego, boxes and
//! lights of each frame, the scene's goal and route (repaired by BFS when broken), the city
//! map reprojected to UTM and cropped around the scenario.

mod crop;
mod db;
mod filter;
mod gpkg;
mod layer;
mod log;
mod map;
mod queries;
mod utm;
mod values;
pub mod write;

pub use crop::{Region, RouteRepair, crop, repair_route};
pub use db::{
    DbFilter, Frame, LogDb, SCHEMA, ScenarioRow, hex, quaternion_yaw, sample_window, unhex,
};
pub use filter::{ScenarioFilter, parse_scenario_filter, read_scenario_filter};
pub use gpkg::{Geometry, decode as decode_geometry, encode as encode_geometry};
pub use log::{HISTORY_SAMPLES, SUBSAMPLE_STEP, WINDOW_DURATION_US, WINDOW_OFFSET_US};
pub use map::{CONNECTOR_ID_OFFSET, NuplanMap, read_map};
pub use queries::{BoxRow, LightRow, SceneInfo};
pub use utm::UtmZone;
pub use values::{category_type, light_status, parse_roadblock_ids};

use crate::error::ImportError;
use soe_scenario::{FORMAT_VERSION, Route, Scenario, ScenarioType, TrafficLightSeries};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The lidar whose frames are the clock (`get_lidarpc_sensor_data`).
pub const MERGED_POINT_CLOUD: &str = "MergedPointCloud";
/// The map version the devkit's scenario builder uses (`nuplan.yaml`).
pub const MAP_VERSION: &str = "nuplan-maps-v1.0";
/// Default crop radius around the expert's positions, m.
pub const CROP_RADIUS_M: f64 = 150.0;

/// Import settings.
#[derive(Debug, Clone)]
pub struct NuplanOptions {
    /// The lidar channel of the frame clock ([`MERGED_POINT_CLOUD`]; the devkit's synthetic
    /// test DB names it `channel`).
    pub channel: String,
    /// The devkit's discovery filters.
    pub filter: DbFilter,
    /// The maps index name (`<maps>/<map_version>.json`).
    pub map_version: String,
    /// Crop radius around the expert's positions, m.
    pub crop_radius_m: f64,
    /// Keep the city's UTM coordinates; by default the scenario is moved by a whole-kilometre
    /// origin near the ego's start ([`Imported::origin`]): the subtraction is exact, and the
    /// simulator then works on metre-sized numbers as it does on the synthetic world.
    pub keep_utm: bool,
}

impl Default for NuplanOptions {
    fn default() -> Self {
        Self {
            channel: MERGED_POINT_CLOUD.into(),
            filter: DbFilter::default(),
            map_version: MAP_VERSION.into(),
            crop_radius_m: CROP_RADIUS_M,
            keep_utm: false,
        }
    }
}

/// One imported scenario and what the route repair did.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The scenario (id = the anchor frame's token, hex).
    pub scenario: Scenario,
    /// The route repair's report (empty when the scene's route was fine).
    pub route_repair: RouteRepair,
    /// The UTM point subtracted from every coordinate (zero with `keep_utm`); also written at
    /// the end of the map name (`<map> utm11n+664000+3999000`).
    pub origin: soe_scenario::geometry::Point,
}

/// An open log DB with its frame clock and discovered scenarios.
#[derive(Debug)]
pub struct NuplanLog {
    /// The database.
    pub db: LogDb,
    /// The log name (the file stem).
    pub name: String,
    /// `log.map_version`: the map name.
    pub map_name: String,
    /// The channel's frames by time.
    pub frames: Vec<Frame>,
    /// The scenarios the filter keeps, by time.
    pub scenarios: Vec<ScenarioRow>,
}

/// Why a discovered scenario was not imported.
#[derive(Debug, thiserror::Error)]
pub enum Skip {
    /// The log holds too little around the anchor (window or history).
    #[error("{token}: too short: {reason}")]
    TooShort {
        /// The scenario token.
        token: String,
        /// What is missing.
        reason: String,
    },
    /// The data could not be converted.
    #[error("{token}: {source}")]
    Error {
        /// The scenario token.
        token: String,
        /// The error.
        source: ImportError,
    },
}

impl Skip {
    /// A short reason class for counts (`too short`, `invalid`, `content`, ...).
    pub fn class(&self) -> &'static str {
        match self {
            Self::TooShort { .. } => "too short (window or history)",
            Self::Error { source, .. } => match source {
                ImportError::Invalid { .. } => "converted scenario invalid",
                ImportError::Content { .. } => "content",
                ImportError::Dangling { .. } => "dangling reference",
                ImportError::WrongType { .. } | ImportError::NonFinite { .. } => "bad value",
                _ => "read error",
            },
        }
    }
}

impl NuplanLog {
    /// Opens a log DB, reads its frame clock and discovers its scenarios.
    pub fn open(file: &Path, opts: &NuplanOptions) -> Result<Self, ImportError> {
        let db = LogDb::open(file)?;
        let (map_name, _) = db.log()?;
        let lidar = db.sensor_token(&opts.channel)?;
        let frames = db.frames(&lidar)?;
        let scenarios = db.scenarios(&opts.filter)?;
        let name = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Ok(Self { db, name, map_name, frames, scenarios })
    }

    /// Imports one discovered scenario on its (whole, uncropped) map.
    pub fn import(
        &self,
        row: &ScenarioRow,
        map: &NuplanMap,
        opts: &NuplanOptions,
    ) -> Result<Imported, Skip> {
        let token = hex(&row.token);
        let log = log::read_scenario(&self.db, &self.frames, row).map_err(|e| match e {
            log::ReadError::Short(reason) => Skip::TooShort { token: token.clone(), reason },
            log::ReadError::Import(source) => Skip::Error { token: token.clone(), source },
        })?;
        assemble(&self.db.file, map, row, log, opts).map_err(|source| Skip::Error { token, source })
    }
}

fn assemble(
    file: &Path,
    nmap: &NuplanMap,
    row: &ScenarioRow,
    log: log::ScenarioLog,
    opts: &NuplanOptions,
) -> Result<Imported, ImportError> {
    let pts: Vec<_> = log.ego.iter().map(|e| e.pose.point()).collect();
    let mut map = crop(&nmap.map, Region::around(&pts, opts.crop_radius_m));
    let mut log = log;
    let t0 = log.ego.get(log.t0_index).map(|e| e.pose.point()).unwrap_or_default();
    let origin = if opts.keep_utm {
        soe_scenario::geometry::Point::ZERO
    } else {
        (t0 / 1000.0).floor() * 1000.0
    };
    if origin != soe_scenario::geometry::Point::ZERO {
        shift(&mut map, &mut log, -origin);
        map.name = format!(
            "{} utm{}{}+{:.0}+{:.0}",
            map.name,
            nmap.zone.zone,
            if nmap.zone.north { "n" } else { "s" },
            origin.x,
            origin.y
        );
    }
    let connectors: HashSet<u32> = map.lane_connectors.iter().map(|c| c.id).collect();
    let traffic_lights: Vec<TrafficLightSeries> = log
        .lights
        .into_iter()
        .filter_map(|(fid, states)| {
            let id = nmap.connector_id(fid)?;
            connectors.contains(&id).then_some(TrafficLightSeries { lane_connector: id, states })
        })
        .collect();
    let groups: HashSet<u32> =
        map.roadblocks.iter().filter(|b| !b.is_connector).map(|b| b.id).collect();
    let ids: Vec<u32> =
        log.roadblock_ids.iter().filter_map(|&f| nmap.roadblock_id(f, &groups)).collect();
    let start = log.ego.get(log.t0_index).map(|e| e.pose).unwrap_or_default();
    let (roadblocks, route_repair) = repair_route(&map, &ids, start);
    let scenario_type = row
        .scenario_type
        .as_deref()
        .and_then(|t| ScenarioType::CHALLENGE.iter().find(|c| c.name() == t).copied())
        .unwrap_or(ScenarioType::Other);
    let scenario = Scenario {
        format_version: FORMAT_VERSION,
        id: hex(&row.token),
        scenario_type,
        map,
        timestamps_us: log.timestamps_us,
        t0_index: log.t0_index,
        ego: log.ego,
        agents: log.agents,
        traffic_lights,
        route: Route { roadblocks, lanes: Vec::new() },
        mission_goal: log.goal,
    };
    let errors = soe_scenario::validate_scenario(&scenario);
    if let Some(first) = errors.first() {
        return Err(ImportError::Invalid {
            file: if first.location.starts_with("map.") {
                nmap.file.clone()
            } else {
                file.to_path_buf()
            },
            kind: first.kind,
            first: first.to_string(),
            count: errors.len(),
        });
    }
    if scenario.route.roadblocks.is_empty() {
        return Err(ImportError::content(
            file,
            format!("scenario {}", scenario.id),
            "no route roadblock on the map",
        ));
    }
    Ok(Imported { scenario, route_repair, origin })
}

/// Moves the map and the log by `d`.
fn shift(
    map: &mut soe_scenario::Map,
    log: &mut log::ScenarioLog,
    d: soe_scenario::geometry::Point,
) {
    let f = |v: &mut Vec<soe_scenario::geometry::Point>| v.iter_mut().for_each(|p| *p += d);
    for l in map.lanes_and_connectors_mut() {
        f(l.centerline);
        f(l.left_boundary);
        f(l.right_boundary);
    }
    map.drivable_area.iter_mut().for_each(f);
    map.crosswalks.iter_mut().for_each(|c| f(&mut c.polygon));
    map.stop_lines.iter_mut().for_each(|c| f(&mut c.polygon));
    map.intersections.iter_mut().for_each(|c| f(&mut c.polygon));
    for e in &mut log.ego {
        (e.pose.x, e.pose.y) = (e.pose.x + d.x, e.pose.y + d.y);
    }
    if let Some(g) = log.goal.as_mut() {
        (g.x, g.y) = (g.x + d.x, g.y + d.y);
    }
    for s in log.agents.iter_mut().flat_map(|a| a.states.iter_mut().flatten()) {
        (s.x, s.y) = (s.x + d.x, s.y + d.y);
    }
}

/// The `map.gpkg` of a map name under the maps root: `<root>/<map_version>.json` gives the
/// location's version folder (`{"<location>": {"version": "..."}}`); without the JSON, the
/// single version folder under `<root>/<map_name>/`.
pub fn find_map(root: &Path, map_name: &str, map_version: &str) -> Result<PathBuf, ImportError> {
    let index = root.join(format!("{map_version}.json"));
    if index.is_file() {
        let text = ImportError::read_text(&index)?;
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| ImportError::Malformed {
                file: index.clone(),
                format: "JSON",
                place: format!("line {} column {}", e.line(), e.column()),
                reason: e.to_string(),
            })?;
        let version =
            v.get(map_name).and_then(|l| l.get("version")).and_then(|s| s.as_str()).ok_or_else(
                || ImportError::Missing {
                    file: index.clone(),
                    what: "key",
                    name: format!("{map_name}.version"),
                },
            )?;
        return Ok(root.join(map_name).join(version).join("map.gpkg"));
    }
    let dir = root.join(map_name);
    let found: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|source| ImportError::Io { file: dir.clone(), source })?
        .filter_map(|e| e.ok().map(|e| e.path().join("map.gpkg")))
        .filter(|p| p.is_file())
        .collect();
    match found.as_slice() {
        [one] => Ok(one.clone()),
        _ => Err(ImportError::content(
            &dir,
            "maps root",
            format!("{} map.gpkg files under it and no {map_version}.json", found.len()),
        )),
    }
}

/// Decoded maps by name, read once per import run.
#[derive(Debug, Default)]
pub struct MapCache {
    maps: HashMap<String, Arc<NuplanMap>>,
}

impl MapCache {
    /// The map of `name` (read on first use).
    pub fn get(
        &mut self,
        root: &Path,
        name: &str,
        opts: &NuplanOptions,
    ) -> Result<Arc<NuplanMap>, ImportError> {
        if let Some(m) = self.maps.get(name) {
            return Ok(m.clone());
        }
        let m = Arc::new(read_map(&find_map(root, name, &opts.map_version)?, name)?);
        self.maps.insert(name.to_string(), m.clone());
        Ok(m)
    }
}

/// Imports every scenario the filter keeps from one log DB: the imported ones and the skipped
/// ones with their reasons (an error of the DB or its map as a whole is `Err`).
pub fn import_nuplan_db(
    file: &Path,
    maps_root: &Path,
    opts: &NuplanOptions,
    cache: &mut MapCache,
) -> Result<Vec<Result<Imported, Skip>>, ImportError> {
    let log = NuplanLog::open(file, opts)?;
    if log.scenarios.is_empty() {
        return Ok(Vec::new());
    }
    let map = cache.get(maps_root, &log.map_name, opts)?;
    Ok(log.scenarios.iter().map(|row| log.import(row, &map, opts)).collect())
}
