//! The map half of [`super`]: the GeoPackage's layers in lon/lat with mixed WKB encodings.

use super::*;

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
            .lanes_and_connectors()
            .map(|(_, l)| (l.id(), l.left_boundary(), l.right_boundary()))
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
