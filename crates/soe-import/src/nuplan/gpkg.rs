//! GeoPackage binary geometry ("StandardGeoPackageBinary": the `GP` header, an optional
//! envelope, then ISO WKB) for the 2-D points, line strings and polygons of nuPlan's maps, read
//! and written. Coordinates stay as stored (lon, lat in degrees for nuPlan maps).

/// A decoded geometry (2-D; z and m ordinates, where present, are dropped).
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    /// WKB type 1.
    Point([f64; 2]),
    /// WKB type 2.
    LineString(Vec<[f64; 2]>),
    /// WKB type 3: the exterior ring first, then the holes (each ring closed as stored).
    Polygon(Vec<Vec<[f64; 2]>>),
    /// WKB type 6: polygons.
    MultiPolygon(Vec<Vec<Vec<[f64; 2]>>>),
    /// WKB type 5: line strings.
    MultiLineString(Vec<Vec<[f64; 2]>>),
}

/// Most points or rings one geometry may declare (a real nuPlan polygon has a few thousand
/// vertices): a corrupt count is refused before anything is allocated.
const MAX_COUNT: u32 = 10_000_000;

struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
    le: bool,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.b.len()).ok_or_else(|| {
            format!("truncated at byte {} (needs {n} more of {})", self.pos, self.b.len())
        })?;
        let s = &self.b[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, String> {
        let mut a = [0u8; 4];
        a.copy_from_slice(self.take(4)?);
        Ok(if self.le { u32::from_le_bytes(a) } else { u32::from_be_bytes(a) })
    }
    fn f64(&mut self) -> Result<f64, String> {
        let mut a = [0u8; 8];
        a.copy_from_slice(self.take(8)?);
        Ok(if self.le { f64::from_le_bytes(a) } else { f64::from_be_bytes(a) })
    }
    fn count(&mut self, per_item: usize) -> Result<usize, String> {
        let n = self.u32()?;
        let left = (self.b.len() - self.pos) / per_item.max(1);
        if n > MAX_COUNT || n as usize > left {
            return Err(format!(
                "count {n} at byte {} exceeds the {left} the rest can hold (truncated or corrupt)",
                self.pos - 4
            ));
        }
        Ok(n as usize)
    }
}

/// Decodes one WKB geometry at the reader's position.
fn wkb(r: &mut Reader<'_>) -> Result<Geometry, String> {
    let order = r.u8()?;
    r.le = match order {
        0 => false,
        1 => true,
        o => {
            return Err(format!(
                "WKB byte-order byte {o} at byte {} is neither 0 nor 1",
                r.pos - 1
            ));
        }
    };
    let raw = r.u32()?;
    // ISO WKB: 1000s add z, 2000s m, 3000s zm; EWKB-style high flags are also accepted.
    let (base, dims) = match raw {
        t @ 1..=7 => (t, 2),
        t @ 1001..=1007 => (t - 1000, 3),
        t @ 2001..=2007 => (t - 2000, 3),
        t @ 3001..=3007 => (t - 3000, 4),
        t if t & 0x8000_0000 != 0 || t & 0x4000_0000 != 0 => {
            let d = 2 + usize::from(t & 0x8000_0000 != 0) + usize::from(t & 0x4000_0000 != 0);
            (t & 0x0fff_ffff, d as u32)
        }
        t => return Err(format!("unsupported WKB geometry type {t}")),
    };
    let dims = dims as usize;
    let point = |r: &mut Reader<'_>| -> Result<[f64; 2], String> {
        let x = r.f64()?;
        let y = r.f64()?;
        for _ in 2..dims {
            r.f64()?;
        }
        Ok([x, y])
    };
    let line = |r: &mut Reader<'_>| -> Result<Vec<[f64; 2]>, String> {
        let n = r.count(8 * dims)?;
        (0..n).map(|_| point(r)).collect()
    };
    let poly = |r: &mut Reader<'_>| -> Result<Vec<Vec<[f64; 2]>>, String> {
        let n = r.count(4)?;
        (0..n).map(|_| line(r)).collect()
    };
    Ok(match base {
        1 => Geometry::Point(point(r)?),
        2 => Geometry::LineString(line(r)?),
        3 => Geometry::Polygon(poly(r)?),
        5 | 6 => {
            let n = r.count(9)?;
            let mut parts = Vec::with_capacity(n);
            for _ in 0..n {
                parts.push(wkb(r)?);
            }
            let mut lines = Vec::new();
            let mut polys = Vec::new();
            for p in parts {
                match (base, p) {
                    (5, Geometry::LineString(l)) => lines.push(l),
                    (6, Geometry::Polygon(p)) => polys.push(p),
                    (_, other) => {
                        return Err(format!("a multi-geometry of type {base} holds a {other:?}"));
                    }
                }
            }
            if base == 5 { Geometry::MultiLineString(lines) } else { Geometry::MultiPolygon(polys) }
        }
        t => return Err(format!("unsupported WKB geometry type {t}")),
    })
}

/// Decodes a GeoPackage geometry blob: the `GP` magic, version 0, the flags (byte order,
/// envelope kind 0-4, empty flag), the srs id, the envelope, then WKB. `Ok(None)` for an
/// empty geometry.
pub fn decode(blob: &[u8]) -> Result<Option<Geometry>, String> {
    if blob.len() < 8 {
        return Err(format!("{} bytes: shorter than the 8-byte GeoPackage header", blob.len()));
    }
    if &blob[0..2] != b"GP" {
        return Err(format!(
            "starts with {:02x} {:02x}, not the GeoPackage magic 'GP'",
            blob[0], blob[1]
        ));
    }
    if blob[2] != 0 {
        return Err(format!("GeoPackage binary version {} (only 0 is defined)", blob[2]));
    }
    let flags = blob[3];
    let envelope = match (flags >> 1) & 0b111 {
        0 => 0,
        1 => 32,
        2 | 3 => 48,
        4 => 64,
        e => return Err(format!("envelope indicator {e} is not 0-4")),
    };
    if flags & 0b1_0000 != 0 {
        return Ok(None);
    }
    let start = 8 + envelope;
    if blob.len() < start {
        return Err(format!(
            "{} bytes: the header declares a {envelope}-byte envelope",
            blob.len()
        ));
    }
    let mut r = Reader { b: blob, pos: start, le: true };
    wkb(&mut r).map(Some)
}

/// Encodes a geometry as a little-endian GeoPackage blob (srs id 4326, with an xy envelope
/// when `envelope`) and ISO WKB, in the byte order `wkb_le`.
pub fn encode(g: &Geometry, envelope: bool, wkb_le: bool) -> Vec<u8> {
    let mut out = vec![b'G', b'P', 0, 1 | if envelope { 0b10 } else { 0 }];
    out.extend_from_slice(&4326i32.to_le_bytes());
    if envelope {
        let mut pts: Vec<[f64; 2]> = Vec::new();
        collect(g, &mut pts);
        let fold = |i: usize, f: fn(f64, f64) -> f64, s: f64| pts.iter().fold(s, |a, p| f(a, p[i]));
        for v in [
            fold(0, f64::min, f64::INFINITY),
            fold(0, f64::max, f64::NEG_INFINITY),
            fold(1, f64::min, f64::INFINITY),
            fold(1, f64::max, f64::NEG_INFINITY),
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    write_wkb(g, wkb_le, &mut out);
    out
}

fn collect(g: &Geometry, out: &mut Vec<[f64; 2]>) {
    match g {
        Geometry::Point(p) => out.push(*p),
        Geometry::LineString(l) => out.extend(l),
        Geometry::Polygon(rs) | Geometry::MultiLineString(rs) => {
            rs.iter().for_each(|r| out.extend(r))
        }
        Geometry::MultiPolygon(ps) => ps.iter().flatten().for_each(|r| out.extend(r)),
    }
}

fn write_wkb(g: &Geometry, le: bool, out: &mut Vec<u8>) {
    let u32b = |v: u32| if le { v.to_le_bytes() } else { v.to_be_bytes() };
    let f64b = |v: f64| if le { v.to_le_bytes() } else { v.to_be_bytes() };
    let line = |l: &[[f64; 2]], out: &mut Vec<u8>| {
        out.extend_from_slice(&u32b(l.len() as u32));
        for p in l {
            out.extend_from_slice(&f64b(p[0]));
            out.extend_from_slice(&f64b(p[1]));
        }
    };
    out.push(u8::from(le));
    match g {
        Geometry::Point(p) => {
            out.extend_from_slice(&u32b(1));
            out.extend_from_slice(&f64b(p[0]));
            out.extend_from_slice(&f64b(p[1]));
        }
        Geometry::LineString(l) => {
            out.extend_from_slice(&u32b(2));
            line(l, out);
        }
        Geometry::Polygon(rings) => {
            out.extend_from_slice(&u32b(3));
            out.extend_from_slice(&u32b(rings.len() as u32));
            rings.iter().for_each(|r| line(r, out));
        }
        Geometry::MultiLineString(ls) => {
            out.extend_from_slice(&u32b(5));
            out.extend_from_slice(&u32b(ls.len() as u32));
            ls.iter().for_each(|l| write_wkb(&Geometry::LineString(l.clone()), le, out));
        }
        Geometry::MultiPolygon(ps) => {
            out.extend_from_slice(&u32b(6));
            out.extend_from_slice(&u32b(ps.len() as u32));
            ps.iter().for_each(|p| write_wkb(&Geometry::Polygon(p.clone()), le, out));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn both_byte_orders_and_envelopes_round_trip() {
        let g = Geometry::Polygon(vec![
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0]],
            vec![[0.2, 0.2], [0.4, 0.2], [0.4, 0.4], [0.2, 0.2]],
        ]);
        for env in [false, true] {
            for le in [false, true] {
                assert_eq!(decode(&encode(&g, env, le)), Ok(Some(g.clone())));
            }
        }
    }

    #[test]
    fn a_hand_written_blob_decodes() {
        // GP, v0, flags 0x01 (LE header, no envelope), srs 4326, then big-endian WKB POINT(1 2).
        let mut b = vec![0x47, 0x50, 0, 1, 0xe6, 0x10, 0, 0, 0, 0, 0, 0, 1];
        b.extend_from_slice(&1.0f64.to_be_bytes());
        b.extend_from_slice(&2.0f64.to_be_bytes());
        assert_eq!(decode(&b), Ok(Some(Geometry::Point([1.0, 2.0]))));
        b[3] |= 0b1_0000;
        assert_eq!(decode(&b), Ok(None), "the empty flag");
    }

    #[test]
    fn bad_blobs_are_errors() {
        let good = encode(&Geometry::LineString(vec![[0.0, 0.0], [1.0, 1.0]]), true, true);
        assert!(decode(&good[..good.len() - 3]).unwrap_err().contains("truncated"));
        assert!(decode(b"not a geometry").unwrap_err().contains("magic"));
        let mut t = good.clone();
        t[8 + 32 + 1] = 99; // the WKB type
        assert!(decode(&t).unwrap_err().contains("unsupported WKB geometry type 99"));
        let mut c = good.clone();
        c[8 + 32 + 5..8 + 32 + 9].copy_from_slice(&u32::MAX.to_le_bytes()); // the point count
        assert!(decode(&c).unwrap_err().contains("count"));
        let mut o = good;
        o[8 + 32] = 7;
        assert!(decode(&o).unwrap_err().contains("byte-order"));
    }

    proptest! {
        /// Any byte string decodes to a geometry or an error, never a panic.
        #[test]
        fn arbitrary_bytes_never_panic(mut b in proptest::collection::vec(any::<u8>(), 0..200)) {
            let _ = decode(&b);
            if b.len() >= 4 {
                b[0] = b'G';
                b[1] = b'P';
                b[2] = 0;
                let _ = decode(&b);
            }
        }

        /// Line strings of any length survive encode + decode bit for bit.
        #[test]
        fn line_strings_round_trip(
            pts in proptest::collection::vec((-180.0f64..180.0, -90.0f64..90.0), 0..50),
            env in any::<bool>(),
            le in any::<bool>(),
        ) {
            let g = Geometry::LineString(pts.iter().map(|&(x, y)| [x, y]).collect());
            prop_assert_eq!(decode(&encode(&g, env, le)), Ok(Some(g)));
        }
    }
}
