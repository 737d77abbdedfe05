//! Multi-lane roads along a reference line of straights, clothoids and arcs: forward lanes
//! split into sections (speed-limit changes, a bay, a merge zone), oncoming lanes, an
//! optional on-ramp merging from the right, an optional zebra crosswalk.
//!
//! Right-hand traffic: the reference line is the road's centre line, forward lanes lie to its
//! right (negative offsets), oncoming lanes to its left. Lane `i` of a direction is the
//! `i`-th from the centre line; every boundary is the offset `k * width` of the reference at
//! shared arc lengths, so neighbours share boundaries exactly.

use super::geom::{DENSE_STEP, DenseLine, Piece, shifted_line, smooth5};
use super::{BayMeta, CrosswalkMeta, LaneGeom, Layout, MapBuilder, SynthMap, ring};
use super::{lane_width, speed_limit};
use crate::SynthError;
use crate::config::Shift;
use crate::rng::Rng;
use soe_scenario::geometry::{Point, Pose};
use soe_scenario::{IntersectionType, LaneId, StopLineType, TurnType};

/// A bay beside the rightmost forward lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaySpec {
    /// Start arc length, m.
    pub s0: f64,
    /// Length, m.
    pub length: f64,
    /// Width, m.
    pub width: f64,
    /// Pickup/drop-off area (else a parking bay).
    pub pudo: bool,
}

/// An on-ramp joining the rightmost forward lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MergeSpec {
    /// Arc length where the merge zone starts, m.
    pub s: f64,
    /// Length of the merge zone (the S-curve of the ramp connector), m.
    pub zone: f64,
    /// Length of the ramp lane before the zone, m.
    pub ramp: f64,
}

/// What to build.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadSpec {
    /// Map name.
    pub name: String,
    /// Reference line shape, starting at the origin heading +x.
    pub pieces: Vec<Piece>,
    /// Forward lanes.
    pub n_fwd: usize,
    /// Oncoming lanes (0 for a one-way road).
    pub n_bwd: usize,
    /// Lane width, m.
    pub lane_width: f64,
    /// Forward speed limits `(from arc length, limit m/s)`, ascending, the first at 0.
    pub limits: Vec<(f64, f64)>,
    /// Oncoming speed limit, m/s.
    pub oncoming_limit: f64,
    /// Optional bay.
    pub bay: Option<BaySpec>,
    /// Optional zebra crosswalk at this arc length.
    pub crosswalk: Option<f64>,
    /// Crosswalk width, m.
    pub crosswalk_width: f64,
    /// Optional merge.
    pub merge: Option<MergeSpec>,
}

impl RoadSpec {
    /// The forward speed limit at arc length `s`.
    pub fn limit_at(&self, s: f64) -> f64 {
        let mut v = self.limits.first().map_or(13.9, |l| l.1);
        for &(s0, l) in &self.limits {
            if s0 <= s + 1e-9 {
                v = l;
            }
        }
        v
    }
}

fn geom(line: &DenseLine, sv: &[f64], d_center: f64, d_left: f64, d_right: f64) -> LaneGeom {
    LaneGeom {
        center: line.offset_polyline(sv, d_center),
        left: line.offset_polyline(sv, d_left),
        right: line.offset_polyline(sv, d_right),
    }
}

fn rev(mut v: Vec<Point>) -> Vec<Point> {
    v.reverse();
    v
}

/// How the reference line bends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Curvy {
    /// One straight.
    Straight,
    /// Alternating gentle curves (radius 150-450 m) and straights.
    Gentle,
    /// Sharp curves (radius in the range, 1.1-1.7 rad each) between straights.
    Sharp {
        /// Smallest radius, m.
        r_lo: f64,
        /// Largest radius, m.
        r_hi: f64,
    },
}

/// The ranges a random road is drawn from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadOpts {
    /// Forward lanes (inclusive range).
    pub fwd: (usize, usize),
    /// Oncoming lanes (inclusive range).
    pub bwd: (usize, usize),
    /// Approximate length, m.
    pub length: f64,
    /// Bends.
    pub curvy: Curvy,
    /// Speed-limit range before the shift, m/s.
    pub limit: (f64, f64),
    /// A bay (`Some(true)`: pickup/drop-off).
    pub bay: Option<bool>,
    /// A zebra crosswalk.
    pub crosswalk: bool,
    /// An on-ramp merge.
    pub merge: bool,
    /// A lower-limit zone from a point drawn in this arc-length range to the end of the road,
    /// at least 20 km/h below the limit before it (replaces the random second limit).
    pub slow_zone: Option<(f64, f64)>,
}

impl RoadOpts {
    /// A road of `fwd` lanes with gentle curves, up to two oncoming lanes, no features.
    pub fn plain(fwd: (usize, usize), limit: (f64, f64)) -> Self {
        Self {
            fwd,
            bwd: (0, 2),
            length: 750.0,
            curvy: Curvy::Gentle,
            limit,
            bay: None,
            crosswalk: false,
            merge: false,
            slow_zone: None,
        }
    }
}

fn curve(k: f64, angle: f64, lc: f64) -> Vec<Piece> {
    let arc = (angle / k.abs() - lc).max(10.0);
    vec![Piece::clothoid(lc, 0.0, k), Piece::arc(arc, k), Piece::clothoid(lc, k, 0.0)]
}

/// A random road spec from the ranges of `o`, shifted by `shift`.
pub fn random_road_spec(rng: &mut Rng, shift: &Shift, o: &RoadOpts, name: &str) -> RoadSpec {
    let lead_in = rng.range(130.0, 190.0);
    let mut pieces = vec![Piece::straight(lead_in)];
    let mut len = lead_in;
    let mut sign = if rng.chance(0.5) { 1.0 } else { -1.0 };
    while len < o.length {
        match o.curvy {
            Curvy::Straight => {
                pieces.push(Piece::straight(o.length - len + 1.0));
                break;
            }
            Curvy::Gentle => {
                let r = rng.range(150.0, 450.0);
                let a = rng.range(0.12, 0.45);
                let c = curve(sign / r, a, 30.0);
                len += c.iter().map(|x| x.length).sum::<f64>();
                pieces.extend(c);
                let st = rng.range(50.0, 150.0);
                pieces.push(Piece::straight(st));
                len += st;
            }
            Curvy::Sharp { r_lo, r_hi } => {
                let r = rng.range(r_lo, r_hi);
                let a = rng.range(1.1, 1.7);
                let c = curve(sign / r, a, rng.range(25.0, 40.0));
                len += c.iter().map(|x| x.length).sum::<f64>();
                pieces.extend(c);
                let st = rng.range(60.0, 120.0);
                pieces.push(Piece::straight(st));
                len += st;
            }
        }
        sign = -sign;
    }
    let base = speed_limit(rng, shift, o.limit.0, o.limit.1);
    let mut limits = vec![(0.0, base)];
    if rng.chance(0.3) {
        let other = speed_limit(rng, shift, o.limit.0, o.limit.1);
        limits.push((rng.range(420.0, 520.0), other));
    }
    if let Some((lo, hi)) = o.slow_zone {
        let low = speed_limit(rng, shift, 8.3, base - shift.speed_limit_delta - 5.5);
        limits = vec![(0.0, base), (rng.range(lo, hi), low)];
    }
    let n_fwd = rng.int(o.fwd.0 as i64, o.fwd.1 as i64) as usize;
    let n_bwd = rng.int(o.bwd.0 as i64, o.bwd.1 as i64) as usize;
    let bay = o.bay.map(|pudo| BaySpec {
        s0: rng.range(210.0, 300.0),
        length: rng.range(50.0, 80.0),
        width: rng.range(2.6, 3.0),
        pudo,
    });
    let merge = o.merge.then(|| MergeSpec { s: rng.range(330.0, 400.0), zone: 50.0, ramp: 160.0 });
    let crosswalk = o.crosswalk.then(|| rng.range(170.0, 240.0));
    RoadSpec {
        name: name.to_string(),
        pieces,
        n_fwd,
        n_bwd,
        lane_width: lane_width(rng, shift),
        limits,
        oncoming_limit: base,
        bay,
        crosswalk,
        crosswalk_width: rng.range(3.0, 4.5),
        merge,
    }
}

/// Longest gap between polyline vertices on straights, m (renderers and rasterisers clip
/// better with vertices near the view).
pub const MAX_SPACING: f64 = 25.0;

/// Builds the road. Fails on an inconsistent spec (features overlapping, out of range).
pub fn build_road(spec: &RoadSpec) -> Result<SynthMap, SynthError> {
    let line = DenseLine::integrate(Pose::new(0.0, 0.0, 0.0), &spec.pieces, DENSE_STEP);
    let total = line.length();
    let w = spec.lane_width;
    let n = spec.n_fwd;
    if n == 0 || total < 50.0 || w < 2.5 {
        return Err(SynthError::Map(format!("road spec {} is degenerate", spec.name)));
    }
    let bound = |k: usize| -w * k as f64;
    let mut cuts = vec![0.0, total];
    cuts.extend(spec.limits.iter().map(|l| l.0).filter(|s| *s > 0.0 && *s < total));
    if let Some(b) = spec.bay {
        cuts.extend([b.s0, b.s0 + b.length]);
    }
    if let Some(m) = spec.merge {
        cuts.extend([m.s, m.s + m.zone]);
        if m.s - m.ramp < 0.0 {
            return Err(SynthError::Map("merge ramp starts before the road".into()));
        }
    }
    if cuts.iter().any(|c| *c < 0.0 || *c > total) {
        return Err(SynthError::Map(format!("{}: a feature lies off the road", spec.name)));
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup_by(|a, b| (*a - *b).abs() < 1.0);
    let mut b = MapBuilder::new(&spec.name);
    let mut forward: Vec<Vec<LaneId>> = Vec::new();
    let mut bays = Vec::new();
    let mut yields = Vec::new();
    let mut ramp_lane = None;
    let mut entries = Vec::new();
    for win in cuts.windows(2) {
        let (s0, s1) = (win[0], win[1]);
        let sv = line.sample_s(s0, s1, 0.04, MAX_SPACING);
        let limit = spec.limit_at(s0);
        let is_merge = spec.merge.is_some_and(|m| (m.s - s0).abs() < 1.0);
        let bay = spec.bay.filter(|bs| (bs.s0 - s0).abs() < 1.0);
        let rb = if is_merge {
            b.roadblock(true)
        } else if bay.is_some_and(|bs| bs.pudo) {
            b.pudo_roadblock()
        } else {
            b.roadblock(false)
        };
        let mut lanes = Vec::with_capacity(n);
        if let (true, Some(m)) = (is_merge, spec.merge) {
            // Ramp lane up to the zone, then the zone: straight main connectors and the
            // ramp's S-curve into the rightmost lane.
            let rrb = b.roadblock(false);
            let par = (m.ramp / 3.0).min(40.0);
            let rs0 = m.s - m.ramp;
            let steps = (m.ramp / 2.0).ceil().max(2.0) as usize;
            let d_of = |s: f64| {
                let u = (s - rs0) / (m.ramp - par);
                -w * (n as f64 + 0.5) - 22.0 * (1.0 - smooth5(u))
            };
            let mut g = LaneGeom { center: vec![], left: vec![], right: vec![] };
            for k in 0..=steps {
                let s = rs0 + m.ramp * k as f64 / steps as f64;
                let d = d_of(s);
                g.center.push(line.offset_at(s, d));
                g.left.push(line.offset_at(s, d + w / 2.0));
                g.right.push(line.offset_at(s, d - w / 2.0));
            }
            b.drivable(ring(&g.left, &g.right));
            let ramp = b.lane(rrb, g, Some(limit.min(16.7)))?;
            entries.push(ramp);
            ramp_lane = Some(ramp);
            let shift = |d0: f64, d1: f64| shifted_line(&line, s0, s1, d0, d1, 2.0).pts;
            let rg = LaneGeom {
                center: shift(-w * (n as f64 + 0.5), -w * (n as f64 - 0.5)),
                left: shift(bound(n), bound(n - 1)),
                right: shift(bound(n + 1), bound(n)),
            };
            let area = ring(&line.offset_polyline(&sv, 0.0), &rg.right);
            let inter = b.intersection(IntersectionType::LaneMerge, area.clone());
            b.drivable(area);
            for i in 0..n {
                let g = geom(&line, &sv, -w * (i as f64 + 0.5), bound(i), bound(i + 1));
                let id =
                    b.connector(rb, g, Some(limit), TurnType::Straight, None, vec![], Some(inter))?;
                lanes.push(id);
            }
            let rc =
                b.connector(rb, rg, Some(limit), TurnType::Straight, None, vec![], Some(inter))?;
            b.link(ramp, rc)?;
            yields.push((rc, lanes[n - 1]));
            // Linked to the downstream rightmost lane below (stored as pending).
            forward.push(lanes.clone());
            lanes.push(rc);
        } else {
            let mut outer = bound(n);
            for i in 0..n {
                let g = geom(&line, &sv, -w * (i as f64 + 0.5), bound(i), bound(i + 1));
                lanes.push(b.lane(rb, g, Some(limit))?);
            }
            for i in 1..n {
                b.neighbours(lanes[i - 1], lanes[i])?;
            }
            if let Some(bs) = bay {
                let (d0, d1) = (bound(n), bound(n) - bs.width);
                let g = geom(&line, &sv, (d0 + d1) / 2.0, d0, d1);
                let bay_lane = b.lane(rb, g, Some(2.8))?;
                b.neighbours(lanes[n - 1], bay_lane)?;
                bays.push(BayMeta { lane: bay_lane, curb_lane: lanes[n - 1], pudo: bs.pudo });
                outer = d1;
            }
            b.drivable(ring(&line.offset_polyline(&sv, 0.0), &line.offset_polyline(&sv, outer)));
            forward.push(lanes.clone());
        }
        // Link from the previous section.
        let k = forward.len() - 1;
        if k == 0 {
            entries.extend(forward[0].iter().copied());
        } else {
            for (&from, &to) in forward[k - 1].iter().zip(&forward[k]).take(n) {
                b.link(from, to)?;
            }
        }
        // A merge zone's ramp connector feeds the rightmost lane of the next section.
        if k >= 1 && lanes.len() == n {
            if let Some(&rc) = pending_ramp(&forward, &yields, k) {
                b.link(rc, forward[k][n - 1])?;
            }
        }
    }
    // Oncoming lanes: one roadblock over the whole road, driving towards -s.
    let mut oncoming = Vec::new();
    if spec.n_bwd > 0 {
        let rb = b.roadblock(false);
        let sv = line.sample_s(0.0, total, 0.04, MAX_SPACING);
        for j in 0..spec.n_bwd {
            let g = geom(&line, &sv, w * (j as f64 + 0.5), w * j as f64, w * (j + 1) as f64);
            let g = LaneGeom { center: rev(g.center), left: rev(g.left), right: rev(g.right) };
            oncoming.push(b.lane(rb, g, Some(spec.oncoming_limit))?);
        }
        for j in 1..spec.n_bwd {
            b.neighbours(oncoming[j - 1], oncoming[j])?;
        }
        b.drivable(ring(
            &line.offset_polyline(&sv, 0.0),
            &line.offset_polyline(&sv, w * spec.n_bwd as f64),
        ));
        entries.extend(oncoming.iter().copied());
    }
    let wf = w * n as f64;
    let wb = w * spec.n_bwd as f64;
    let mut crosswalks = Vec::new();
    if let Some(sc) = spec.crosswalk {
        let hw = spec.crosswalk_width / 2.0;
        let poly = vec![
            line.offset_at(sc - hw, -wf - 1.5),
            line.offset_at(sc + hw, -wf - 1.5),
            line.offset_at(sc + hw, wb + 1.5),
            line.offset_at(sc - hw, wb + 1.5),
        ];
        let id = b.crosswalk(poly.clone());
        let sl = |s: f64, d0: f64, d1: f64| {
            vec![
                line.offset_at(s, d0),
                line.offset_at(s + 0.5, d0),
                line.offset_at(s + 0.5, d1),
                line.offset_at(s, d1),
            ]
        };
        b.stop_line(StopLineType::PedCrossing, sl(sc - hw - 2.5, -wf, 0.0));
        if spec.n_bwd > 0 {
            b.stop_line(StopLineType::PedCrossing, sl(sc + hw + 2.0, 0.0, wb));
        }
        crosswalks.push(CrosswalkMeta {
            id,
            polygon: poly,
            a: line.offset_at(sc, -wf - 2.5),
            b: line.offset_at(sc, wb + 2.5),
            walk_group: None,
            outward: None,
        });
    }
    let bay_w = spec.bay.map_or(0.0, |b| b.width);
    let sv = line.sample_s(0.0, total, 0.04, MAX_SPACING);
    let sidewalks = vec![
        line.offset_polyline(&sv, -wf - bay_w - 2.5),
        rev(line.offset_polyline(&sv, wb + 2.5)),
    ];
    Ok(SynthMap {
        map: b.finish(),
        layout: Layout::Road { forward, oncoming, ramp: ramp_lane },
        entries,
        crosswalks,
        sidewalks,
        bays,
        yields,
    })
}

/// The ramp connector of the merge zone right before section `k`, if any.
fn pending_ramp<'a>(
    forward: &[Vec<LaneId>],
    yields: &'a [(LaneId, LaneId)],
    k: usize,
) -> Option<&'a LaneId> {
    let prev = forward.get(k - 1)?;
    yields.iter().find(|(_, main)| prev.contains(main)).map(|(rc, _)| rc)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn spec() -> RoadSpec {
        RoadSpec {
            name: "test_road".into(),
            pieces: vec![
                Piece::straight(200.0),
                Piece::clothoid(30.0, 0.0, 0.015),
                Piece::arc(80.0, 0.015),
                Piece::clothoid(30.0, 0.015, 0.0),
                Piece::straight(300.0),
            ],
            n_fwd: 2,
            n_bwd: 1,
            lane_width: 3.5,
            limits: vec![(0.0, 13.9), (400.0, 16.7)],
            oncoming_limit: 13.9,
            bay: Some(BaySpec { s0: 450.0, length: 60.0, width: 2.8, pudo: true }),
            crosswalk: Some(120.0),
            crosswalk_width: 4.0,
            merge: Some(MergeSpec { s: 300.0, zone: 50.0, ramp: 150.0 }),
        }
    }

    #[test]
    fn road_is_valid_and_consistent() {
        let m = build_road(&spec()).unwrap();
        assert!(soe_scenario::validate_map(&m.map).is_empty());
        let problems = crate::maps::check::check_lane_graph(&m.map);
        assert!(problems.is_empty(), "{problems:?}");
        assert_eq!(m.bays.len(), 1);
        assert!(m.map.roadblocks.iter().any(|r| crate::maps::is_pudo_roadblock(r.id)));
        assert_eq!(m.yields.len(), 1);
        // The ramp connector continues into the rightmost downstream lane.
        let (rc, _) = m.yields[0];
        let c = m.map.lane_connectors.iter().find(|c| c.id == rc).unwrap();
        assert_eq!(c.successors.len(), 1);
    }
}
