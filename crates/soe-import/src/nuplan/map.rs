//! A nuPlan `map.gpkg` (GeoPackage) to a soe [`Map`] in the city's UTM frame: the layers the
//! devkit reads (`nuplan_map.py`), GeoPackage geometry, lon/lat reprojected to the UTM zone of
//! `meta.projectedCoordSystem`, the devkit's graph semantics (a connector runs from
//! `exit_lane_fid` to `entry_lane_fid`; neighbours by `lane_index`).

use super::db::{open_sqlite, require, sql};
use super::layer::{Feature, Reader};
use super::utm::UtmZone;
use crate::error::ImportError;
use soe_scenario::geometry::Point;
use soe_scenario::{
    Crosswalk, Intersection, IntersectionType, Lane, LaneConnector, LaneId, Map, Roadblock,
    StopLine, StopLineType, TurnType,
};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Added to a lane-connector (or lane-group-connector) fid when the map's connector fids
/// overlap its lane (lane-group) fids: soe's lanes and connectors share one id space.
pub const CONNECTOR_ID_OFFSET: i64 = 1_000_000_000;

/// A whole decoded map and the id translations the log needs.
#[derive(Debug, Clone)]
pub struct NuplanMap {
    /// The file.
    pub file: PathBuf,
    /// The projected zone from `meta`.
    pub zone: UtmZone,
    /// Every object of the map, UTM metres.
    pub map: Map,
    /// Offset added to `lane_connectors.fid` (0 or [`CONNECTOR_ID_OFFSET`]).
    pub connector_offset: i64,
    /// Offset added to `lane_group_connectors.fid` (0 or [`CONNECTOR_ID_OFFSET`]).
    pub roadblock_connector_offset: i64,
}

impl NuplanMap {
    /// The soe lane-connector id of a `traffic_light_status.lane_connector_id`.
    pub fn connector_id(&self, fid: i64) -> Option<LaneId> {
        LaneId::try_from(fid + self.connector_offset).ok()
    }
    /// The soe roadblock id of a route id (`scene.roadblock_ids`): a lane group first, else a
    /// lane-group connector (the devkit's `_get_roadblock` then `_get_roadblock_connector`).
    pub fn roadblock_id(&self, fid: i64, groups: &HashSet<u32>) -> Option<u32> {
        let direct = u32::try_from(fid).ok();
        match direct {
            Some(d) if groups.contains(&d) => Some(d),
            _ => u32::try_from(fid + self.roadblock_connector_offset).ok(),
        }
    }
}

/// A boundary oriented along the centreline (reversed when its reverse fits the centreline's
/// ends better, as py123d's `align_boundary_direction`).
fn align(boundary: Vec<Point>, centre: &[Point]) -> Vec<Point> {
    let (Some(&c0), Some(&c1), Some(&b0), Some(&b1)) =
        (centre.first(), centre.last(), boundary.first(), boundary.last())
    else {
        return boundary;
    };
    if c0.distance(b1) + c1.distance(b0) < c0.distance(b0) + c1.distance(b1) {
        boundary.into_iter().rev().collect()
    } else {
        boundary
    }
}

/// A polyline offset sideways by `d` (left positive): the connector-boundary fallback when the
/// map has no `gen_lane_connectors_scaled_width_polygons` row (nuplan-devkit issue #55).
fn offset(pts: &[Point], d: f64) -> Vec<Point> {
    (0..pts.len())
        .map(|i| {
            let a = pts[i.saturating_sub(1)];
            let b = pts[(i + 1).min(pts.len() - 1)];
            let t = (b - a).normalize_or_zero();
            pts[i] + Point::new(-t.y, t.x) * d
        })
        .collect()
}

fn stop_kind(v: Option<i64>) -> StopLineType {
    match v {
        Some(0) => StopLineType::PedCrossing,
        Some(1) => StopLineType::StopSign,
        Some(2) => StopLineType::TrafficLight,
        Some(3) => StopLineType::TurnStop,
        Some(4) => StopLineType::Yield,
        _ => StopLineType::Unknown,
    }
}

fn intersection_kind(v: Option<i64>) -> IntersectionType {
    match v {
        Some(1) => IntersectionType::TrafficLight,
        Some(2) => IntersectionType::StopSign,
        Some(3) => IntersectionType::LaneBranch,
        Some(4) => IntersectionType::LaneMerge,
        Some(5) => IntersectionType::PassThrough,
        _ => IntersectionType::Default,
    }
}

fn turn(v: Option<i64>) -> TurnType {
    match v {
        Some(0) => TurnType::Straight,
        Some(1) => TurnType::Left,
        Some(2) => TurnType::Right,
        Some(3) => TurnType::UTurn,
        _ => TurnType::Unknown,
    }
}

fn id32(r: &Reader<'_>, place: String, v: i64) -> Result<u32, ImportError> {
    u32::try_from(v)
        .map_err(|_| ImportError::content(r.file, place, format!("id {v} does not fit in 32 bits")))
}

/// Reads the projected zone from `meta` (`key = 'projectedCoordSystem'`).
fn read_zone(file: &Path, conn: &rusqlite::Connection) -> Result<UtmZone, ImportError> {
    require(conn, file, "meta", &["key", "value"])?;
    let v: Option<String> = conn
        .query_row("SELECT value FROM meta WHERE key = 'projectedCoordSystem'", [], |r| r.get(0))
        .map(Some)
        .or_else(
            |e| if matches!(e, rusqlite::Error::QueryReturnedNoRows) { Ok(None) } else { Err(e) },
        )
        .map_err(|e| sql(file, "table meta", e))?;
    let v = v.ok_or_else(|| ImportError::Missing {
        file: file.to_path_buf(),
        what: "meta row",
        name: "projectedCoordSystem".into(),
    })?;
    UtmZone::from_epsg_name(&v).ok_or_else(|| ImportError::WrongType {
        file: file.to_path_buf(),
        place: "table meta key projectedCoordSystem".into(),
        expected: "a WGS84 UTM CRS (epsg:326zz or epsg:327zz)",
        found: format!("'{v}'"),
    })
}

/// Reads a whole `map.gpkg`.
pub fn read_map(file: &Path, name: &str) -> Result<NuplanMap, ImportError> {
    let conn = open_sqlite(file, "GeoPackage (SQLite)")?;
    let zone = read_zone(file, &conn)?;
    let r = Reader { file, conn, zone };
    let must = |v: Option<Vec<Feature>>| v.unwrap_or_default();
    let lanes = must(r.layer(
        "lanes_polygons",
        &["lane_group_fid", "lane_index", "left_boundary_fid", "right_boundary_fid"],
        &["speed_limit_mps"],
        false,
    )?);
    let paths = must(r.layer("baseline_paths", &["lane_fid", "lane_connector_fid"], &[], false)?);
    let bounds = must(r.layer("boundaries", &[], &[], false)?);
    let conns = must(r.layer(
        "lane_connectors",
        &["exit_lane_fid", "entry_lane_fid", "lane_group_connector_fid"],
        &["intersection_fid", "turn_type_fid", "traffic_light_stop_line_fids", "speed_limit_mps"],
        false,
    )?);
    let conn_polys = r.layer(
        "gen_lane_connectors_scaled_width_polygons",
        &["lane_connector_fid", "left_boundary_fid", "right_boundary_fid"],
        &[],
        true,
    )?;
    let groups = must(r.layer("lane_groups_polygons", &[], &[], false)?);
    let group_conns = must(r.layer(
        "lane_group_connectors",
        &["from_lane_group_fid", "to_lane_group_fid"],
        &[],
        false,
    )?);
    let inters = must(r.layer("intersections", &[], &["intersection_type_fid"], false)?);
    let stops = must(r.layer("stop_polygons", &[], &["stop_polygon_type_fid"], false)?);
    let walks = must(r.layer("crosswalks", &[], &[], false)?);
    let mut drivable = Vec::new();
    for (layer, may_miss) in
        [("road_segments", false), ("generic_drivable_areas", true), ("carpark_areas", true)]
    {
        for f in r.layer(layer, &[], &[], may_miss)?.unwrap_or_default() {
            drivable.extend(r.rings(layer, &f)?);
        }
    }

    let boundary: HashMap<i64, &Feature> = bounds.iter().map(|f| (f.fid, f)).collect();
    let get_boundary = |place: String, fid: Option<i64>| -> Result<Vec<Point>, ImportError> {
        let fid =
            fid.ok_or_else(|| ImportError::content(file, place.clone(), "boundary fid is NULL"))?;
        let f = boundary.get(&fid).ok_or_else(|| r.dangling(place, "boundaries fid", fid))?;
        r.line("boundaries", f)
    };
    let mut lane_path: HashMap<i64, Vec<Point>> = HashMap::new();
    let mut conn_path: HashMap<i64, Vec<Point>> = HashMap::new();
    for f in &paths {
        let line = r.line("baseline_paths", f)?;
        if let Some(l) = r.int("baseline_paths", f, 0, "lane_fid")? {
            lane_path.insert(l, line);
        } else if let Some(c) = r.int("baseline_paths", f, 1, "lane_connector_fid")? {
            conn_path.insert(c, line);
        }
    }

    let lane_fids: HashSet<i64> = lanes.iter().map(|f| f.fid).collect();
    let conn_fids: HashSet<i64> = conns.iter().map(|f| f.fid).collect();
    let group_fids: HashSet<i64> = groups.iter().map(|f| f.fid).collect();
    let gconn_fids: HashSet<i64> = group_conns.iter().map(|f| f.fid).collect();
    let connector_offset = if lane_fids.is_disjoint(&conn_fids) { 0 } else { CONNECTOR_ID_OFFSET };
    let roadblock_connector_offset =
        if group_fids.is_disjoint(&gconn_fids) { 0 } else { CONNECTOR_ID_OFFSET };

    // Lane connectors: from exit_lane_fid to entry_lane_fid.
    let mut out_of: BTreeMap<i64, Vec<u32>> = BTreeMap::new();
    let mut into: BTreeMap<i64, Vec<u32>> = BTreeMap::new();
    let poly_of: HashMap<i64, &Feature> = conn_polys
        .iter()
        .flatten()
        .filter_map(|f| {
            r.int("gen_lane_connectors_scaled_width_polygons", f, 0, "lane_connector_fid")
                .ok()
                .flatten()
                .map(|c| (c, f))
        })
        .collect();
    let mut lane_connectors = Vec::new();
    let mut gconn_members: BTreeMap<i64, Vec<u32>> = BTreeMap::new();
    for f in &conns {
        let l = "lane_connectors";
        let place = |c: &str| format!("layer {l} fid {} column {c}", f.fid);
        let exit = r
            .int(l, f, 0, "exit_lane_fid")?
            .ok_or_else(|| ImportError::content(file, place("exit_lane_fid"), "is NULL"))?;
        let entry = r
            .int(l, f, 1, "entry_lane_fid")?
            .ok_or_else(|| ImportError::content(file, place("entry_lane_fid"), "is NULL"))?;
        for (lane, c) in [(exit, "exit_lane_fid"), (entry, "entry_lane_fid")] {
            if !lane_fids.contains(&lane) {
                return Err(r.dangling(place(c), "lanes_polygons fid", lane));
            }
        }
        let gconn = r.int(l, f, 2, "lane_group_connector_fid")?.ok_or_else(|| {
            ImportError::content(file, place("lane_group_connector_fid"), "is NULL")
        })?;
        if !gconn_fids.contains(&gconn) {
            return Err(r.dangling(
                place("lane_group_connector_fid"),
                "lane_group_connectors fid",
                gconn,
            ));
        }
        let id = id32(&r, place("fid"), f.fid + connector_offset)?;
        let centerline = match conn_path.remove(&f.fid) {
            Some(p) => p,
            None => r.line(l, f)?,
        };
        let (left, right) = match poly_of.get(&f.fid) {
            Some(p) => {
                let lp = "gen_lane_connectors_scaled_width_polygons";
                let pl = |c: &str| format!("layer {lp} fid {} column {c}", p.fid);
                (
                    align(
                        get_boundary(
                            pl("left_boundary_fid"),
                            r.int(lp, p, 1, "left_boundary_fid")?,
                        )?,
                        &centerline,
                    ),
                    align(
                        get_boundary(
                            pl("right_boundary_fid"),
                            r.int(lp, p, 2, "right_boundary_fid")?,
                        )?,
                        &centerline,
                    ),
                )
            }
            None => (offset(&centerline, 1.75), offset(&centerline, -1.75)),
        };
        let stop_lines: Vec<u32> = r
            .list(l, f, 5, "traffic_light_stop_line_fids")?
            .into_iter()
            .filter_map(|s| u32::try_from(s).ok())
            .collect();
        out_of.entry(exit).or_default().push(id);
        into.entry(entry).or_default().push(id);
        let rb = id32(&r, place("lane_group_connector_fid"), gconn + roadblock_connector_offset)?;
        gconn_members.entry(gconn).or_default().push(id);
        lane_connectors.push(LaneConnector {
            id,
            roadblock: rb,
            centerline,
            left_boundary: left,
            right_boundary: right,
            speed_limit: r.real(l, f, 6, "speed_limit_mps")?.filter(|v| *v > 0.0),
            successors: vec![id32(&r, place("entry_lane_fid"), entry)?],
            predecessors: vec![id32(&r, place("exit_lane_fid"), exit)?],
            turn_type: turn(r.int(l, f, 4, "turn_type_fid")?),
            has_traffic_light: !stop_lines.is_empty(),
            signal_group: None,
            stop_lines,
            intersection: r.int(l, f, 3, "intersection_fid")?.and_then(|v| u32::try_from(v).ok()),
        });
    }

    // Lanes, grouped by lane_group_fid, neighbours by lane_index (left = index - 1).
    let mut by_group: BTreeMap<i64, Vec<(i64, i64)>> = BTreeMap::new();
    let mut lanes_out = Vec::new();
    for f in &lanes {
        let l = "lanes_polygons";
        let place = |c: &str| format!("layer {l} fid {} column {c}", f.fid);
        let group = r
            .int(l, f, 0, "lane_group_fid")?
            .ok_or_else(|| ImportError::content(file, place("lane_group_fid"), "is NULL"))?;
        if !group_fids.contains(&group) {
            return Err(r.dangling(place("lane_group_fid"), "lane_groups_polygons fid", group));
        }
        let index = r.int(l, f, 1, "lane_index")?.unwrap_or(0);
        by_group.entry(group).or_default().push((index, f.fid));
        let centerline = lane_path.remove(&f.fid).ok_or_else(|| ImportError::Missing {
            file: file.to_path_buf(),
            what: "baseline path",
            name: format!("layer baseline_paths row with lane_fid {}", f.fid),
        })?;
        lanes_out.push(Lane {
            id: id32(&r, place("fid"), f.fid)?,
            roadblock: id32(&r, place("lane_group_fid"), group)?,
            left_boundary: align(
                get_boundary(place("left_boundary_fid"), r.int(l, f, 2, "left_boundary_fid")?)?,
                &centerline,
            ),
            right_boundary: align(
                get_boundary(place("right_boundary_fid"), r.int(l, f, 3, "right_boundary_fid")?)?,
                &centerline,
            ),
            centerline,
            speed_limit: r.real(l, f, 4, "speed_limit_mps")?.filter(|v| *v > 0.0),
            successors: out_of.get(&f.fid).cloned().unwrap_or_default(),
            predecessors: into.get(&f.fid).cloned().unwrap_or_default(),
            left_neighbor: None,
            right_neighbor: None,
        });
    }
    let mut members: BTreeMap<i64, Vec<u32>> = BTreeMap::new();
    let pos: HashMap<u32, usize> = lanes_out.iter().enumerate().map(|(i, l)| (l.id, i)).collect();
    for (group, mut v) in by_group {
        v.sort();
        for w in v.windows(2) {
            if w[1].0 == w[0].0 + 1 {
                let (left, right) = (w[0].1 as u32, w[1].1 as u32);
                if let (Some(&a), Some(&b)) = (pos.get(&left), pos.get(&right)) {
                    lanes_out[b].left_neighbor = Some(left);
                    lanes_out[a].right_neighbor = Some(right);
                }
            }
        }
        members.insert(group, v.iter().map(|x| x.1 as u32).collect());
    }

    // Roadblocks (lane groups) and roadblock connectors (lane-group connectors).
    let mut roadblocks = Vec::new();
    let mut from_of: BTreeMap<i64, Vec<u32>> = BTreeMap::new();
    let mut to_of: BTreeMap<i64, Vec<u32>> = BTreeMap::new();
    for f in &group_conns {
        let l = "lane_group_connectors";
        let place = |c: &str| format!("layer {l} fid {} column {c}", f.fid);
        let id = id32(&r, place("fid"), f.fid + roadblock_connector_offset)?;
        let from = r.int(l, f, 0, "from_lane_group_fid")?;
        let to = r.int(l, f, 1, "to_lane_group_fid")?;
        for (g, c) in [(from, "from_lane_group_fid"), (to, "to_lane_group_fid")] {
            if let Some(g) = g.filter(|g| !group_fids.contains(g)) {
                return Err(r.dangling(place(c), "lane_groups_polygons fid", g));
            }
        }
        if let Some(g) = from {
            from_of.entry(g).or_default().push(id);
        }
        if let Some(g) = to {
            to_of.entry(g).or_default().push(id);
        }
        roadblocks.push(Roadblock {
            id,
            is_connector: true,
            lanes: gconn_members.get(&f.fid).cloned().unwrap_or_default(),
            successors: to.map(|g| vec![g as u32]).unwrap_or_default(),
            predecessors: from.map(|g| vec![g as u32]).unwrap_or_default(),
        });
    }
    for f in &groups {
        roadblocks.push(Roadblock {
            id: id32(&r, format!("layer lane_groups_polygons fid {}", f.fid), f.fid)?,
            is_connector: false,
            lanes: members.get(&f.fid).cloned().unwrap_or_default(),
            successors: from_of.get(&f.fid).cloned().unwrap_or_default(),
            predecessors: to_of.get(&f.fid).cloned().unwrap_or_default(),
        });
    }
    roadblocks.sort_by_key(|b| b.id);

    let mut intersections = Vec::new();
    for f in &inters {
        let kind = intersection_kind(r.int("intersections", f, 0, "intersection_type_fid")?);
        for polygon in r.rings("intersections", f)? {
            drivable.push(polygon.clone());
            intersections.push(Intersection {
                id: id32(&r, format!("layer intersections fid {}", f.fid), f.fid)?,
                kind,
                polygon,
            });
        }
        intersections.dedup_by_key(|i| i.id);
    }
    let mut stop_lines = Vec::new();
    for f in &stops {
        let kind = stop_kind(r.int("stop_polygons", f, 0, "stop_polygon_type_fid")?);
        if let Some(polygon) = r.rings("stop_polygons", f)?.into_iter().next() {
            stop_lines.push(StopLine {
                id: id32(&r, format!("layer stop_polygons fid {}", f.fid), f.fid)?,
                kind,
                polygon,
            });
        }
    }
    let mut crosswalks = Vec::new();
    for f in &walks {
        if let Some(polygon) = r.rings("crosswalks", f)?.into_iter().next() {
            crosswalks.push(Crosswalk {
                id: id32(&r, format!("layer crosswalks fid {}", f.fid), f.fid)?,
                polygon,
            });
        }
    }
    Ok(NuplanMap {
        file: file.to_path_buf(),
        zone,
        map: Map {
            name: name.to_string(),
            lanes: lanes_out,
            lane_connectors,
            roadblocks,
            crosswalks,
            stop_lines,
            intersections,
            drivable_area: drivable,
        },
        connector_offset,
        roadblock_connector_offset,
    })
}
