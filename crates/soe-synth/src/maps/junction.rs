//! Signalised four-way and T junctions centred at the origin: straight arms with approach
//! and exit lanes, stop lines at the approach ends, crosswalks between the stop lines and the
//! junction core, lane connectors for every allowed movement (left, straight, right; turns
//! are clothoid-arc-clothoid curves) grouped into roadblock connectors, and two signal
//! groups (the two roads of a four-way, main road and side road of a T).
//!
//! Right-hand traffic. An arm points outwards at `angle`; its approach lanes (towards the
//! centre) lie on the left of that direction, its exit lanes on the right.

use super::geom::{DenseLine, turn_curve_with_lead_in};
use super::{ArmMeta, CrosswalkMeta, LaneGeom, Layout, MapBuilder, Movement, SynthMap, ring};
use super::{lane_width, speed_limit};
use crate::SynthError;
use crate::config::Shift;
use crate::rng::Rng;
use soe_scenario::geometry::{Point, Pose, angle_diff};
use soe_scenario::{IntersectionType, LaneId, ObjectId, StopLineType, TurnType};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// One arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSpec {
    /// Direction from the centre outwards, rad.
    pub angle: f64,
    /// Approach lanes.
    pub n_in: usize,
    /// Exit lanes.
    pub n_out: usize,
    /// Speed limit of the arm, m/s.
    pub limit: f64,
    /// Length of the approach lanes, m.
    pub length_in: f64,
    /// Length of the exit lanes, m.
    pub length_out: f64,
    /// Whether a crosswalk crosses the arm.
    pub crosswalk: bool,
}

/// What to build.
#[derive(Debug, Clone, PartialEq)]
pub struct JunctionSpec {
    /// Map name.
    pub name: String,
    /// Three (T) or four arms, any order.
    pub arms: Vec<ArmSpec>,
    /// Lane width, m.
    pub lane_width: f64,
    /// Crosswalk width, m.
    pub crosswalk_width: f64,
    /// Speed limit of left-turn connectors, m/s.
    pub left_limit: f64,
    /// Speed limit of right-turn connectors, m/s.
    pub right_limit: f64,
}

fn dir(angle: f64) -> Point {
    Point::new(angle.cos(), angle.sin())
}

/// Which movements each approach lane of an arm with `n` lanes allows, left to right.
fn lane_movements(n: usize, i: usize) -> Vec<TurnType> {
    use TurnType::*;
    match (n, i) {
        (1, _) => vec![Left, Straight, Right],
        (2, 0) => vec![Left, Straight],
        (2, _) => vec![Straight, Right],
        (_, 0) => vec![Left],
        (_, k) if k + 1 == n => vec![Straight, Right],
        _ => vec![Straight],
    }
}

fn hull(mut pts: Vec<Point>) -> Vec<Point> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup_by(|a, b| a.distance(*b) < 1e-9);
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: Point, a: Point, b: Point| (a - o).perp_dot(b - o);
    let mut lower: Vec<Point> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<Point> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

fn straight_geom(p0: Point, p1: Point, w: f64) -> LaneGeom {
    let d = (p1 - p0).normalize_or_zero();
    let nl = d.perp() * (w / 2.0);
    LaneGeom { center: vec![p0, p1], left: vec![p0 + nl, p1 + nl], right: vec![p0 - nl, p1 - nl] }
}

fn line_geom(line: &DenseLine, w: f64) -> LaneGeom {
    let sv = line.sample_s(0.0, line.length(), 0.03, 5.0);
    LaneGeom {
        center: line.offset_polyline(&sv, 0.0),
        left: line.offset_polyline(&sv, w / 2.0),
        right: line.offset_polyline(&sv, -w / 2.0),
    }
}

/// The ranges a random junction is drawn from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JunctionOpts {
    /// Four arms (else a T).
    pub four_way: bool,
    /// Lanes per direction of an arm (inclusive range).
    pub lanes: (usize, usize),
    /// Lanes of the first road (arms 0 and 2 of a four-way, the main road of a T), if fixed.
    pub ego_lanes: Option<usize>,
    /// Chance of a crosswalk on each arm.
    pub crosswalk_p: f64,
}

/// A random junction spec from the ranges of `o`, shifted by `shift`: a random rotation,
/// the second road skewed by up to 0.15 rad, approach lengths 180-230 m.
pub fn random_junction_spec(
    rng: &mut Rng,
    shift: &Shift,
    o: &JunctionOpts,
    name: &str,
) -> JunctionSpec {
    let theta = rng.range(0.0, 2.0 * PI);
    let skew = rng.range(-0.15, 0.15);
    let mut lanes = || rng.int(o.lanes.0 as i64, o.lanes.1 as i64) as usize;
    let (n1, n2) = (o.ego_lanes.unwrap_or_else(&mut lanes), lanes());
    let l1 = speed_limit(rng, shift, 11.1, 16.7);
    let l2 = speed_limit(rng, shift, 8.3, 13.9);
    let arm = |angle: f64, n: usize, lim: f64, rng: &mut Rng| ArmSpec {
        angle,
        n_in: n,
        n_out: n,
        limit: lim,
        length_in: rng.range(180.0, 230.0),
        length_out: rng.range(200.0, 250.0),
        crosswalk: rng.chance(o.crosswalk_p),
    };
    let arms = if o.four_way {
        vec![
            arm(theta, n1, l1, rng),
            arm(theta + PI / 2.0 + skew, n2, l2, rng),
            arm(theta + PI, n1, l1, rng),
            arm(theta + 1.5 * PI + skew, n2, l2, rng),
        ]
    } else {
        vec![
            arm(theta, n1, l1, rng),
            arm(theta + PI, n1, l1, rng),
            arm(theta + 1.5 * PI + skew, n2, l2, rng),
        ]
    };
    JunctionSpec {
        name: name.to_string(),
        arms,
        lane_width: lane_width(rng, shift),
        crosswalk_width: rng.range(3.0, 4.5),
        left_limit: 8.33,
        right_limit: 6.94,
    }
}

/// Builds the junction.
pub fn build_junction(spec: &JunctionSpec) -> Result<SynthMap, SynthError> {
    let mut arms = spec.arms.clone();
    arms.sort_by(|a, b| a.angle.rem_euclid(2.0 * PI).total_cmp(&b.angle.rem_euclid(2.0 * PI)));
    let na = arms.len();
    if !(3..=4).contains(&na) || arms.iter().any(|a| a.n_in == 0 || a.n_out == 0) {
        return Err(SynthError::Map(format!("{}: a junction needs 3 or 4 arms", spec.name)));
    }
    let w = spec.lane_width;
    let cw = spec.crosswalk_width;
    let widest = arms.iter().map(|a| a.n_in.max(a.n_out)).max().unwrap_or(1) as f64 * w;
    let core = widest + 1.5;
    let any_cw = arms.iter().any(|a| a.crosswalk);
    // Stop lines sit beyond the crosswalks plus a kerb-radius allowance, so that right turns
    // from the kerb lane get a realistic 10-15 m radius.
    let h = core + if any_cw { cw + 1.0 } else { 0.5 } + 5.0;
    // Signal groups: opposite arms of a four-way share one; a T's side road has its own.
    let group: Vec<u32> = if na == 4 {
        (0..na).map(|a| (a % 2) as u32).collect()
    } else {
        let side = (0..na)
            .max_by(|&i, &j| {
                let gap = |k: usize| {
                    let others: Vec<usize> = (0..na).filter(|&o| o != k).collect();
                    angle_diff(arms[others[0]].angle, arms[others[1]].angle).abs()
                };
                gap(i).total_cmp(&gap(j))
            })
            .unwrap_or(0);
        (0..na).map(|a| u32::from(a == side)).collect()
    };
    let mut b = MapBuilder::new(&spec.name);
    let mut metas = Vec::with_capacity(na);
    let mut stop_of: BTreeMap<LaneId, ObjectId> = BTreeMap::new();
    let mut crosswalks = Vec::new();
    let mut sidewalks = Vec::new();
    let mut hull_pts = Vec::new();
    for (ai, arm) in arms.iter().enumerate() {
        let (u, n) = (dir(arm.angle), dir(arm.angle).perp());
        let at = |t: f64, d: f64| u * t + n * d;
        // A straight from t0 to t1 (distances from the centre) with vertices at most
        // `MAX_SPACING` apart, at lateral offset d.
        let line = |t0: f64, t1: f64, d: f64| {
            let k = ((t1 - t0).abs() / super::road::MAX_SPACING).ceil().max(1.0) as usize;
            (0..=k).map(|i| at(t0 + (t1 - t0) * i as f64 / k as f64, d)).collect::<Vec<_>>()
        };
        let rb_in = b.roadblock(false);
        let mut approach = Vec::new();
        for i in 0..arm.n_in {
            let (d, dl, dr) = (w * (i as f64 + 0.5), w * i as f64, w * (i + 1) as f64);
            let (far, near) = (h + arm.length_in, h);
            let g = LaneGeom {
                center: line(far, near, d),
                left: line(far, near, dl),
                right: line(far, near, dr),
            };
            let id = b.lane(rb_in, g, Some(arm.limit))?;
            let sl = b.stop_line(
                StopLineType::TrafficLight,
                vec![at(h, dl), at(h + 0.5, dl), at(h + 0.5, dr), at(h, dr)],
            );
            stop_of.insert(id, sl);
            approach.push(id);
        }
        for i in 1..approach.len() {
            b.neighbours(approach[i - 1], approach[i])?;
        }
        let rb_out = b.roadblock(false);
        let mut exit = Vec::new();
        for j in 0..arm.n_out {
            let (d, dl, dr) = (-w * (j as f64 + 0.5), -w * j as f64, -w * (j + 1) as f64);
            let (near, far) = (h, h + arm.length_out);
            let g = LaneGeom {
                center: line(near, far, d),
                left: line(near, far, dl),
                right: line(near, far, dr),
            };
            exit.push(b.lane(rb_out, g, Some(arm.limit))?);
        }
        for j in 1..exit.len() {
            b.neighbours(exit[j - 1], exit[j])?;
        }
        let (wl, wr) = (w * arm.n_in as f64, w * arm.n_out as f64);
        b.drivable(ring(&line(h, h + arm.length_in, 0.0), &line(h, h + arm.length_in, wl)));
        b.drivable(ring(&line(h, h + arm.length_out, -wr), &line(h, h + arm.length_out, 0.0)));
        hull_pts.extend([at(h, wl), at(h, -wr)]);
        if arm.crosswalk {
            let (t0, t1) = (core + 0.5, core + 0.5 + cw);
            let poly =
                vec![at(t0, -wr - 1.5), at(t1, -wr - 1.5), at(t1, wl + 1.5), at(t0, wl + 1.5)];
            let id = b.crosswalk(poly.clone());
            let tm = 0.5 * (t0 + t1);
            crosswalks.push(CrosswalkMeta {
                id,
                polygon: poly,
                a: at(tm, wl + 2.5),
                b: at(tm, -wr - 2.5),
                walk_group: Some(1 - group[ai]),
                outward: Some(u),
            });
        }
        let len = arm.length_in.max(arm.length_out);
        sidewalks.push(vec![at(h + len, wl + 2.5), at(core + 0.5, wl + 2.5)]);
        sidewalks.push(vec![at(core + 0.5, -wr - 2.5), at(h + len, -wr - 2.5)]);
        metas.push(ArmMeta {
            angle: arm.angle,
            approach,
            exit,
            group: group[ai],
            limit: arm.limit,
        });
    }
    let kind = if na == 4 { "four-way" } else { "T" };
    let box_poly = hull(hull_pts);
    let inter = b.intersection(IntersectionType::TrafficLight, box_poly.clone());
    b.drivable(box_poly);
    let mut movements = Vec::new();
    let mut rbc: BTreeMap<(usize, usize), u32> = BTreeMap::new();
    for (ai, arm) in arms.iter().enumerate() {
        let target_arm = |turn: TurnType| {
            let target = match turn {
                TurnType::Left => arm.angle - PI / 2.0,
                TurnType::Right => arm.angle + PI / 2.0,
                _ => arm.angle + PI,
            };
            (0..na)
                .filter(|&k| k != ai)
                .map(|k| (k, angle_diff(arms[k].angle, target).abs()))
                .filter(|(_, d)| *d < 0.6)
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .map(|(k, _)| k)
        };
        for i in 0..arm.n_in {
            let mut turns: Vec<(TurnType, usize)> = lane_movements(arm.n_in, i)
                .into_iter()
                .filter_map(|t| target_arm(t).map(|k| (t, k)))
                .collect();
            if turns.is_empty() {
                // A T's lane whose usual movements lead nowhere takes the first that exists.
                turns = [TurnType::Straight, TurnType::Left, TurnType::Right]
                    .into_iter()
                    .filter_map(|t| target_arm(t).map(|k| (t, k)))
                    .take(1)
                    .collect();
            }
            for (turn, bi) in turns {
                let n_out = arms[bi].n_out;
                let j = match turn {
                    TurnType::Left => 0,
                    TurnType::Right => n_out - 1,
                    _ => i.min(n_out - 1),
                };
                let (ua, na_) = (dir(arm.angle), dir(arm.angle).perp());
                let (ub, nb) = (dir(arms[bi].angle), dir(arms[bi].angle).perp());
                let p0 = ua * h + na_ * (w * (i as f64 + 0.5));
                let p1 = ub * h - nb * (w * (j as f64 + 0.5));
                let g = if turn == TurnType::Straight {
                    if (p1 - p0).normalize_or_zero().dot(-ua) < 0.999 {
                        return Err(SynthError::Map(format!(
                            "{}: straight movement from arm {ai} is not aligned",
                            spec.name
                        )));
                    }
                    straight_geom(p0, p1, w)
                } else {
                    let line = turn_curve_with_lead_in(
                        Pose::new(p0.x, p0.y, arm.angle + PI),
                        Pose::new(p1.x, p1.y, arms[bi].angle),
                        0.8,
                        2.5,
                    )
                    .ok_or_else(|| {
                        SynthError::Map(format!("{}: no turn curve from arm {ai}", spec.name))
                    })?;
                    line_geom(&line, w)
                };
                let limit = match turn {
                    TurnType::Left => spec.left_limit,
                    TurnType::Right => spec.right_limit,
                    _ => arm.limit.min(arms[bi].limit),
                };
                let rb = match rbc.get(&(ai, bi)) {
                    Some(&r) => r,
                    None => {
                        let r = b.roadblock(true);
                        rbc.insert((ai, bi), r);
                        r
                    }
                };
                let from = metas[ai].approach[i];
                let to = metas[bi].exit[j];
                let stop = stop_of.get(&from).copied().into_iter().collect();
                let c =
                    b.connector(rb, g, Some(limit), turn, Some(group[ai]), stop, Some(inter))?;
                b.link(from, c)?;
                b.link(c, to)?;
                movements.push(Movement {
                    from_arm: ai,
                    to_arm: bi,
                    turn,
                    from_lane: from,
                    connector: c,
                    to_lane: to,
                });
            }
        }
    }
    let entries = metas.iter().flat_map(|m| m.approach.iter().copied()).collect();
    let name = format!("{} ({kind})", spec.name);
    let mut map = b.finish();
    map.name = name;
    Ok(SynthMap {
        map,
        layout: Layout::Junction { arms: metas, movements },
        entries,
        crosswalks,
        sidewalks,
        bays: vec![],
        yields: vec![],
    })
}

/// The polygon of a whole arm road between two distances from the centre (for tests).
pub fn arm_ring(angle: f64, t0: f64, t1: f64, d_left: f64, d_right: f64) -> Vec<Point> {
    let (u, n) = (dir(angle), dir(angle).perp());
    ring(&[u * t0 + n * d_left, u * t1 + n * d_left], &[u * t0 - n * d_right, u * t1 - n * d_right])
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn arm(angle: f64, n: usize) -> ArmSpec {
        ArmSpec {
            angle,
            n_in: n,
            n_out: n,
            limit: 13.9,
            length_in: 150.0,
            length_out: 150.0,
            crosswalk: true,
        }
    }

    #[test]
    fn four_way_and_t_are_valid() {
        for arms in [
            vec![arm(0.0, 2), arm(PI / 2.0 + 0.1, 1), arm(PI, 2), arm(1.5 * PI + 0.1, 1)],
            vec![arm(0.0, 1), arm(PI, 1), arm(1.5 * PI, 1)],
            vec![arm(0.0, 3), arm(PI / 2.0, 3), arm(PI, 3), arm(1.5 * PI, 3)],
        ] {
            let spec = JunctionSpec {
                name: "j".into(),
                arms,
                lane_width: 3.5,
                crosswalk_width: 4.0,
                left_limit: 8.3,
                right_limit: 6.9,
            };
            let m = build_junction(&spec).unwrap();
            assert!(soe_scenario::validate_map(&m.map).is_empty());
            let problems = crate::maps::check::check_lane_graph(&m.map);
            assert!(problems.is_empty(), "{problems:?}");
            let Layout::Junction { movements, arms } = &m.layout else { panic!() };
            // Every approach lane has at least one movement.
            for a in arms {
                for l in &a.approach {
                    assert!(movements.iter().any(|mv| mv.from_lane == *l), "lane {l}");
                }
            }
            assert!(movements.iter().any(|mv| mv.turn == TurnType::Left));
            assert!(movements.iter().any(|mv| mv.turn == TurnType::Right));
        }
    }
}
