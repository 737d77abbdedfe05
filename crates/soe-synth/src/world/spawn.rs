//! Traffic generation: initial vehicles along the lanes, parked cars in bays, strolling
//! pedestrians, and during the run Poisson inflows at the map entries and pedestrians
//! arriving at crosswalks.

use super::World;
use super::bodies::{Body, Who, find_leads};
use super::peds::Pedestrian;
use super::vehicles::{Kind, TurnWeights, Vehicle, random_route};
use soe_scenario::geometry::Point;
use soe_scenario::{LightStatus, SegIdx};

/// How much traffic, of what kind.
#[derive(Debug, Clone, PartialEq)]
pub struct TrafficSpec {
    /// Entry segments and their inflow, vehicles per second.
    pub inflow: Vec<(SegIdx, f64)>,
    /// Mean extra spacing of the initial vehicles beyond their equilibrium gap, m (`None`:
    /// no initial vehicles).
    pub initial_extra_gap: Option<f64>,
    /// Turn preferences (straight, left, right).
    pub turn_weights: TurnWeights,
    /// Entries whose traffic goes straight.
    pub straight_entries: Vec<SegIdx>,
    /// Share of vans.
    pub van_share: f64,
    /// Share of long vehicles.
    pub long_share: f64,
    /// Share of cyclists on kerb-side entries.
    pub cyclist_share: f64,
    /// Crosswalks (index into the map's crosswalk list) and pedestrians per second.
    pub ped_rates: Vec<(usize, f64)>,
    /// Side pedestrians start from at each crosswalk: `Some(true)` = the `a` side.
    pub ped_side: Option<bool>,
    /// Pedestrians strolling along sidewalks at the start.
    pub strollers: usize,
    /// Fraction of bay slots holding a parked car.
    pub bay_fill: f64,
    /// Stretches kept free of initial vehicles: (segment, from s, to s).
    pub keep_clear: Vec<(SegIdx, f64, f64)>,
    /// Overrides the drivers' time headway and standstill gap ranges (dense platoons).
    pub tight: Option<((f64, f64), (f64, f64))>,
}

impl TrafficSpec {
    /// No traffic at all.
    pub fn empty() -> Self {
        Self {
            inflow: vec![],
            initial_extra_gap: None,
            turn_weights: [0.6, 0.2, 0.2],
            straight_entries: vec![],
            van_share: 0.1,
            long_share: 0.06,
            cyclist_share: 0.04,
            ped_rates: vec![],
            ped_side: None,
            strollers: 0,
            bay_fill: 0.0,
            keep_clear: vec![],
            tight: None,
        }
    }
}

fn draw_kind(w: &mut World, kerb: bool) -> Kind {
    let t = &w.traffic;
    let weights = [
        1.0 - t.van_share - t.long_share,
        t.van_share,
        t.long_share,
        if kerb { t.cyclist_share } else { 0.0 },
    ];
    [Kind::Car, Kind::Van, Kind::Long, Kind::Cyclist][w.rng.weighted(&weights)]
}

fn driver_for(w: &mut World, kind: Kind) -> super::vehicles::Driver {
    let mut d = kind.driver(&mut w.rng);
    if let Some(((h0, h1), (g0, g1))) = w.traffic.tight {
        if kind != Kind::Cyclist {
            d.headway = w.rng.range(h0, h1);
            d.s0 = w.rng.range(g0, g1);
        }
    }
    d
}

fn route_for(w: &mut World, start: SegIdx, kind: Kind) -> Vec<SegIdx> {
    let weights = if matches!(kind, Kind::Long | Kind::Cyclist)
        || w.traffic.straight_entries.contains(&start)
    {
        [1.0, 0.0, 0.0]
    } else {
        w.traffic.turn_weights
    };
    random_route(&w.net, start, &mut w.rng, weights)
}

fn is_kerb(w: &World, seg: SegIdx) -> bool {
    let s = &w.net.index.segments[seg];
    s.right_neighbor.is_none_or(|n| w.net.smap.bays.iter().any(|b| w.net.seg(b.lane) == Some(n)))
}

/// Whether `cand`, grown by `margin` on every side, touches no body.
fn clear_of(bodies: &[Body], cand: &Body, margin: f64) -> bool {
    let grown = Body::new(
        cand.id,
        cand.who,
        cand.agent_type,
        cand.pose,
        cand.length + 2.0 * margin,
        cand.width + 2.0 * margin,
        cand.height,
        cand.vel,
    );
    bodies.iter().all(|b| !b.overlaps(&grown))
}

/// Adds a vehicle if it does not come within `margin` of any body; returns its index.
#[allow(clippy::too_many_arguments)]
pub fn try_add(
    w: &mut World,
    kind: Kind,
    dims: (f64, f64, f64),
    route: Vec<SegIdx>,
    s: f64,
    v: f64,
    driver: super::vehicles::Driver,
    margin: f64,
) -> Option<usize> {
    let id = w.next_id;
    let veh = Vehicle::new(&w.net, id, kind, dims, route, s, v, driver);
    let pose = veh.path.pose_at(s);
    let cand =
        Body::new(id, Who::Ego, kind.agent_type(), pose, dims.0, dims.1, dims.2, Point::ZERO);
    if !clear_of(&w.bodies(), &cand, margin) {
        return None;
    }
    w.next_id += 1;
    w.vehicles.push(veh);
    Some(w.vehicles.len() - 1)
}

/// Initial traffic: vehicles spread along every lane (bays excepted), parked cars in bays,
/// strollers on sidewalks.
pub fn populate(w: &mut World) {
    let bays: Vec<SegIdx> = w.net.smap.bays.iter().filter_map(|b| w.net.seg(b.lane)).collect();
    if let Some(extra) = w.traffic.initial_extra_gap {
        let lanes: Vec<SegIdx> = (0..w.net.index.segments.len())
            .filter(|&i| !w.net.index.segments[i].is_connector && !bays.contains(&i))
            .collect();
        for seg in lanes {
            let len = w.net.index.segments[seg].length();
            let red_ahead = w.net.index.segments[seg].successors.iter().any(|&c| {
                matches!(w.net.light(c, 0.0), Some(LightStatus::Red | LightStatus::Yellow))
            });
            let mut front_limit = len - 2.0 - w.rng.range(0.0, 12.0);
            let mut ahead_v: Option<f64> = None;
            loop {
                let kind = draw_kind(w, is_kerb(w, seg));
                let dims = kind.dims(&mut w.rng);
                let driver = driver_for(w, kind);
                let s = front_limit - dims.0 / 2.0;
                if s < dims.0 / 2.0 + 2.0 {
                    break;
                }
                let mut v = (w.net.limit(seg) * driver.v_factor).min(driver.v_cap);
                if red_ahead {
                    v = v.min((2.0 * 1.5 * (len - s - dims.0 / 2.0 - 3.0).max(0.0)).sqrt());
                }
                if let Some(va) = ahead_v {
                    v = v.min(va + 1.0);
                }
                let gap = driver.s0 + v * driver.headway + w.rng.exponential(extra);
                let kept = w.traffic.keep_clear.iter().any(|&(ks, a, b)| {
                    ks == seg && s + dims.0 / 2.0 + 3.0 > a && s - dims.0 / 2.0 - 3.0 < b
                });
                if !kept {
                    let route = route_for(w, seg, kind);
                    if try_add(w, kind, dims, route, s, v, driver, 1.5).is_some() {
                        ahead_v = Some(v);
                    }
                }
                front_limit = s - dims.0 / 2.0 - gap;
            }
        }
    }
    for seg in bays {
        let len = w.net.index.segments[seg].length();
        let mut s = w.rng.range(1.0, 4.0);
        while s + 5.0 < len {
            let dims = (w.rng.range(4.2, 5.2), w.rng.range(1.75, 1.95), 1.6);
            if w.rng.chance(w.traffic.bay_fill) {
                let d = Kind::Car.driver(&mut w.rng);
                if let Some(i) =
                    try_add(w, Kind::Car, dims, vec![seg], s + dims.0 / 2.0, 0.0, d, 0.3)
                {
                    w.vehicles[i].parked = true;
                }
            }
            s += dims.0 + w.rng.range(1.0, 3.5);
        }
    }
    for _ in 0..w.traffic.strollers {
        let n = w.net.smap.sidewalks.len();
        if n == 0 {
            break;
        }
        let line = w.net.smap.sidewalks[w.rng.index(n)].clone();
        let cum = soe_scenario::geometry::cumulative_lengths(&line);
        let total = cum.last().copied().unwrap_or(0.0);
        if total < 30.0 {
            continue;
        }
        let s0 = w.rng.range(0.0, total - 25.0);
        let s1 = (s0 + w.rng.range(20.0, 80.0)).min(total);
        let pts: Vec<Point> = (0..=8)
            .map(|k| {
                let s = s0 + (s1 - s0) * k as f64 / 8.0;
                soe_scenario::geometry::interpolate_polyline(&line, &cum, s).point()
            })
            .collect();
        let id = w.new_id();
        let speed = w.rng.range(0.9, 1.6);
        let size = w.rng.range(0.55, 0.8);
        w.peds.push(Pedestrian::new(id, pts, speed, None, size));
    }
}

/// A pedestrian arriving at crosswalk `cw` from side `a` (or `b`).
pub fn add_crossing_ped(w: &mut World, cw: usize, from_a: bool, approach: f64) {
    let meta = &w.net.smap.crosswalks[cw];
    let (a, b) = if from_a { (meta.a, meta.b) } else { (meta.b, meta.a) };
    let (out_a, out_b) = match meta.outward {
        Some(u) => (u, u),
        None => {
            let along = (b - a).normalize_or_zero().perp();
            let sa = if w.rng.chance(0.5) { 1.0 } else { -1.0 };
            let sb = if w.rng.chance(0.5) { 1.0 } else { -1.0 };
            (along * sa, along * sb)
        }
    };
    // Walkers keep to their right within the crosswalk (no head-on meetings), each on its
    // own line.
    let across = (meta.b - meta.a).normalize_or_zero().perp();
    let side = if from_a { -1.0 } else { 1.0 };
    let lane = across * (side * w.rng.range(0.4, 1.2));
    let (a, b) = (a + lane, b + lane);
    let start = a + out_a * approach;
    let end = b + out_b * w.rng.range(5.0, 15.0);
    let id = w.new_id();
    let speed = w.rng.normal_clamped(1.3, 0.2, 0.9, 1.8);
    let size = w.rng.range(0.55, 0.8);
    w.peds.push(Pedestrian::new(id, vec![start, a, b, end], speed, Some(cw), size));
}

/// Inflows and pedestrian arrivals for the step just begun.
pub fn spawn_step(w: &mut World) {
    let t = w.t();
    for k in 0..w.traffic.inflow.len() {
        let (seg, rate) = w.traffic.inflow[k];
        if rate <= 0.0 || t < w.spawn_due[k] {
            continue;
        }
        let kind = draw_kind(w, is_kerb(w, seg));
        let dims = kind.dims(&mut w.rng);
        let driver = driver_for(w, kind);
        let route = route_for(w, seg, kind);
        let s = dims.0 / 2.0 + 0.2;
        let mut v = (w.net.limit(seg) * driver.v_factor).min(driver.v_cap);
        // Enter no faster than the traffic ahead allows.
        let probe = Vehicle::new(&w.net, 0, kind, dims, route.clone(), s, v, driver);
        let bodies = w.bodies();
        let mut leads = Vec::new();
        let center = probe.path.pose_at(s).point();
        find_leads(
            &probe.path,
            center,
            s,
            probe.front(),
            dims.1 / 2.0 + 0.3,
            80.0,
            &bodies,
            Who::Ego,
            &mut leads,
        );
        let mut ok = true;
        for l in &leads {
            let room = l.gap - driver.s0;
            if room < 4.0 + 0.5 * v {
                ok = false;
            }
            v = v.min(l.speed + room / (2.0 * driver.headway)).min(room / driver.headway);
        }
        // Also nothing may be just behind the entry (the ego coming up, say).
        let entry = w.net.index.segments[seg].pose_at(0.0);
        let behind = bodies.iter().any(|b| {
            let d = entry.inverse_transform_point(b.pose.point());
            d.x > -12.0 && d.x < 4.0 + dims.0 && d.y.abs() < 2.5
        });
        if ok && !behind && try_add(w, kind, dims, route, s, v.max(0.0), driver, 1.0).is_some() {
            let gap_s = w.rng.exponential(1.0 / rate);
            w.spawn_due[k] = t + gap_s.max(1.5);
            continue;
        }
        w.spawn_due[k] = t + 0.5;
    }
    for k in 0..w.traffic.ped_rates.len() {
        let (cw, rate) = w.traffic.ped_rates[k];
        if rate <= 0.0 || t < w.ped_due[k] {
            continue;
        }
        let from_a = w.traffic.ped_side.unwrap_or_else(|| w.rng.chance(0.5));
        let approach = w.rng.range(3.0, 12.0);
        add_crossing_ped(w, cw, from_a, approach);
        w.ped_due[k] = t + w.rng.exponential(1.0 / rate).max(2.0);
    }
}
