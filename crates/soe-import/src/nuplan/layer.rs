//! Reading one GeoPackage feature layer: the rows' fids, geometries (decoded and projected to
//! UTM) and typed columns, with errors that name the layer, the fid and the column.

use super::db::{columns, require, sql};
use super::gpkg::{Geometry, decode};
use super::utm::UtmZone;
use crate::error::ImportError;
use soe_scenario::Polygon;
use soe_scenario::geometry::Point;
use std::path::Path;

/// One feature row: fid, geometry (projected), the named columns.
pub(crate) struct Feature {
    pub fid: i64,
    pub geom: Option<Geometry>,
    pub vals: Vec<rusqlite::types::Value>,
}

pub(crate) struct Reader<'a> {
    pub file: &'a Path,
    pub conn: rusqlite::Connection,
    pub zone: UtmZone,
}

fn project(zone: UtmZone, g: Geometry) -> Geometry {
    let p = |q: [f64; 2]| {
        let (x, y) = zone.forward(q[0], q[1]);
        [x, y]
    };
    let line = |l: Vec<[f64; 2]>| l.into_iter().map(p).collect::<Vec<_>>();
    match g {
        Geometry::Point(q) => Geometry::Point(p(q)),
        Geometry::LineString(l) => Geometry::LineString(line(l)),
        Geometry::Polygon(r) => Geometry::Polygon(r.into_iter().map(line).collect()),
        Geometry::MultiLineString(r) => {
            Geometry::MultiLineString(r.into_iter().map(line).collect())
        }
        Geometry::MultiPolygon(ps) => Geometry::MultiPolygon(
            ps.into_iter().map(|r| r.into_iter().map(line).collect()).collect(),
        ),
    }
}

impl Reader<'_> {
    /// Reads `layer` with `cols` (required) and `optional` columns (NULL where absent).
    /// `Ok(None)` for an absent layer when `may_miss`.
    pub(crate) fn layer(
        &self,
        layer: &'static str,
        cols: &[&str],
        optional: &[&str],
        may_miss: bool,
    ) -> Result<Option<Vec<Feature>>, ImportError> {
        let have = match columns(&self.conn, self.file, layer)? {
            None if may_miss => return Ok(None),
            _ => {
                let mut need = vec!["fid", "geom"];
                need.extend(cols);
                require(&self.conn, self.file, layer, &need)?;
                columns(&self.conn, self.file, layer)?.unwrap_or_default()
            }
        };
        let select: Vec<String> = cols
            .iter()
            .chain(optional)
            .map(|c| if have.iter().any(|h| h == c) { format!("\"{c}\"") } else { "NULL".into() })
            .collect();
        let q = format!(
            "SELECT fid, geom{}{} FROM \"{layer}\" ORDER BY fid",
            if select.is_empty() { "" } else { ", " },
            select.join(", ")
        );
        let place = format!("layer {layer}");
        let mut st = self.conn.prepare(&q).map_err(|e| sql(self.file, &place, e))?;
        let n = 2 + select.len();
        let mut rows = st.query([]).map_err(|e| sql(self.file, &place, e))?;
        let mut out = Vec::new();
        while let Some(r) = rows.next().map_err(|e| sql(self.file, &place, e))? {
            let fid: i64 = r.get(0).map_err(|e| ImportError::WrongType {
                file: self.file.to_path_buf(),
                place: format!("layer {layer} column fid row {}", out.len() + 1),
                expected: "an integer fid",
                found: e.to_string(),
            })?;
            let blob = r.get_ref(1).map_err(|e| sql(self.file, &place, e))?;
            let geom = match blob {
                rusqlite::types::ValueRef::Null => None,
                rusqlite::types::ValueRef::Blob(b) => {
                    decode(b).map_err(|reason| ImportError::Malformed {
                        file: self.file.to_path_buf(),
                        format: "GeoPackage geometry (GP header + WKB)",
                        place: format!("layer {layer} fid {fid} column geom"),
                        reason,
                    })?
                }
                other => {
                    return Err(ImportError::WrongType {
                        file: self.file.to_path_buf(),
                        place: format!("layer {layer} fid {fid} column geom"),
                        expected: "a GeoPackage geometry blob",
                        found: format!("{:?}", other.data_type()),
                    });
                }
            };
            let vals = (2..n)
                .map(|i| r.get::<_, rusqlite::types::Value>(i))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| sql(self.file, &place, e))?;
            out.push(Feature { fid, geom: geom.map(|g| project(self.zone, g)), vals });
        }
        Ok(Some(out))
    }

    /// An integer column (NULL -> `None`; pandas-style whole floats and integer text accepted).
    pub(crate) fn int(
        &self,
        layer: &str,
        f: &Feature,
        i: usize,
        col: &str,
    ) -> Result<Option<i64>, ImportError> {
        use rusqlite::types::Value;
        match &f.vals[i] {
            Value::Null => Ok(None),
            Value::Integer(n) => Ok(Some(*n)),
            Value::Real(x) if x.is_nan() => Ok(None),
            Value::Real(x) if x.fract() == 0.0 && x.abs() < 9.0e15 => Ok(Some(*x as i64)),
            Value::Text(t) if t.trim().parse::<i64>().is_ok() => Ok(t.trim().parse().ok()),
            v => Err(ImportError::WrongType {
                file: self.file.to_path_buf(),
                place: format!("layer {layer} fid {} column {col}", f.fid),
                expected: "an integer",
                found: format!("{v:?}"),
            }),
        }
    }
    pub(crate) fn real(
        &self,
        layer: &str,
        f: &Feature,
        i: usize,
        col: &str,
    ) -> Result<Option<f64>, ImportError> {
        use rusqlite::types::Value;
        match &f.vals[i] {
            Value::Null => Ok(None),
            Value::Integer(n) => Ok(Some(*n as f64)),
            Value::Real(x) if x.is_finite() => Ok(Some(*x)),
            Value::Real(_) => Ok(None),
            v => Err(ImportError::WrongType {
                file: self.file.to_path_buf(),
                place: format!("layer {layer} fid {} column {col}", f.fid),
                expected: "a number",
                found: format!("{v:?}"),
            }),
        }
    }
    /// A comma-separated fid list (TEXT), empty items dropped.
    pub(crate) fn list(
        &self,
        layer: &str,
        f: &Feature,
        i: usize,
        col: &str,
    ) -> Result<Vec<i64>, ImportError> {
        use rusqlite::types::Value;
        match &f.vals[i] {
            Value::Null => Ok(Vec::new()),
            Value::Integer(n) => Ok(vec![*n]),
            Value::Text(t) => t
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(|s| {
                    s.parse::<i64>().map_err(|_| ImportError::WrongType {
                        file: self.file.to_path_buf(),
                        place: format!("layer {layer} fid {} column {col}", f.fid),
                        expected: "a comma-separated list of integer fids",
                        found: format!("'{t}'"),
                    })
                })
                .collect(),
            v => Err(ImportError::WrongType {
                file: self.file.to_path_buf(),
                place: format!("layer {layer} fid {} column {col}", f.fid),
                expected: "a comma-separated list of integer fids",
                found: format!("{v:?}"),
            }),
        }
    }
    pub(crate) fn shape(
        &self,
        layer: &str,
        f: &Feature,
        want: &'static str,
    ) -> Result<Geometry, ImportError> {
        f.geom.clone().ok_or_else(|| ImportError::WrongType {
            file: self.file.to_path_buf(),
            place: format!("layer {layer} fid {} column geom", f.fid),
            expected: want,
            found: "an empty or NULL geometry".into(),
        })
    }
    pub(crate) fn line(&self, layer: &str, f: &Feature) -> Result<Vec<Point>, ImportError> {
        match self.shape(layer, f, "a LINESTRING")? {
            Geometry::LineString(l) => Ok(crate::mapbuild::dedup(&to_points(&l))),
            Geometry::MultiLineString(ls) => Ok(crate::mapbuild::dedup(&to_points(&ls.concat()))),
            g => Err(self.wrong_geom(layer, f, "a LINESTRING", &g)),
        }
    }
    /// The exterior rings of a polygon layer row (holes are dropped: soe polygons have none).
    pub(crate) fn rings(&self, layer: &str, f: &Feature) -> Result<Vec<Polygon>, ImportError> {
        let ring = |r: &Vec<[f64; 2]>| {
            let mut p = crate::mapbuild::dedup(&to_points(r));
            if p.len() > 1 && p.first().zip(p.last()).is_some_and(|(a, b)| a.distance(*b) < 1e-6) {
                p.pop();
            }
            p
        };
        match self.shape(layer, f, "a POLYGON")? {
            Geometry::Polygon(rs) => Ok(rs.first().map(ring).into_iter().collect()),
            Geometry::MultiPolygon(ps) => {
                Ok(ps.iter().filter_map(|p| p.first().map(ring)).collect())
            }
            g => Err(self.wrong_geom(layer, f, "a POLYGON", &g)),
        }
    }
    pub(crate) fn wrong_geom(
        &self,
        layer: &str,
        f: &Feature,
        want: &'static str,
        g: &Geometry,
    ) -> ImportError {
        let found = match g {
            Geometry::Point(_) => "a POINT",
            Geometry::LineString(_) => "a LINESTRING",
            Geometry::Polygon(_) => "a POLYGON",
            Geometry::MultiLineString(_) => "a MULTILINESTRING",
            Geometry::MultiPolygon(_) => "a MULTIPOLYGON",
        };
        ImportError::WrongType {
            file: self.file.to_path_buf(),
            place: format!("layer {layer} fid {} column geom", f.fid),
            expected: want,
            found: found.into(),
        }
    }
    pub(crate) fn dangling(&self, place: String, what: &'static str, id: i64) -> ImportError {
        ImportError::Dangling { file: self.file.to_path_buf(), place, what, id: id.to_string() }
    }
}

pub(crate) fn to_points(l: &[[f64; 2]]) -> Vec<Point> {
    l.iter().map(|p| Point::new(p[0], p[1])).collect()
}
