//! Families set on roads: following, stopping, crawling and fast driving, long vehicles,
//! lane changes, pickup/drop-off areas, zebra crossings, curves (dense traffic: `pack.rs`).

use super::{
    FamilyParams, MIN_T0, Setup, attempt, brisk, crawl_until_released, dense, ego_distance,
    ego_lead, ego_world,
};
use crate::SynthError;
use crate::maps::road::{Curvy, RoadOpts, RoadSpec, build_road, random_road_spec};
use crate::maps::{Layout, SynthMap, is_pudo_roadblock};
use crate::rng::Rng;
use crate::world::expert::{ExpertStyle, LaneChangeRequest};
use crate::world::signals::SignalPlan;
use crate::world::spawn::{TrafficSpec, try_add};
use crate::world::vehicles::{Kind, Script};
use crate::world::{EGO, World};
use soe_scenario::{LaneId, Scenario, ScenarioType};

/// The forward lane chain with index `i` across all sections.
pub(super) fn chain(smap: &SynthMap, i: usize) -> Vec<LaneId> {
    match &smap.layout {
        Layout::Road { forward, .. } => {
            forward.iter().filter_map(|sec| sec.get(i).copied()).collect()
        }
        Layout::Junction { .. } => vec![],
    }
}

pub(super) fn n_forward(smap: &SynthMap) -> usize {
    match &smap.layout {
        Layout::Road { forward, .. } => forward.first().map_or(0, |s| s.len()),
        Layout::Junction { .. } => 0,
    }
}

fn base_traffic(rng: &mut Rng, p: &FamilyParams, smap: &SynthMap, rate: (f64, f64)) -> TrafficSpec {
    let mut t = TrafficSpec::empty();
    let idx = soe_scenario::MapIndex::new(&smap.map);
    for &e in &smap.entries {
        if let Some(seg) = idx.seg_idx(e) {
            t.inflow.push((seg, dense(p, rng.range(rate.0, rate.1))));
        }
    }
    t.initial_extra_gap = Some(rng.range(15.0, 45.0) / p.shift.density_scale);
    t.cyclist_share = 0.04 * p.shift.pedestrian_scale;
    t.long_share = rng.range(0.03, 0.09);
    t.strollers = (rng.range(2.0, 8.0) * p.shift.pedestrian_scale) as usize;
    for k in 0..smap.crosswalks.len() {
        t.ped_rates.push((k, rng.range(0.02, 0.08) * p.shift.pedestrian_scale));
    }
    t.bay_fill = rng.range(0.3, 0.8);
    t
}

/// Keeps the ego's lane free of initial traffic over `[s0, s1]` of its chain.
fn keep_clear(t: &mut TrafficSpec, smap: &SynthMap, lanes: &[LaneId], s0: f64, s1: f64) {
    let idx = soe_scenario::MapIndex::new(&smap.map);
    let mut start = 0.0;
    for &l in lanes {
        let Some(seg) = idx.seg_idx(l) else { continue };
        let len = idx.segments[seg].length();
        if start + len > s0 && start < s1 {
            t.keep_clear.push((seg, s0 - start, s1 - start));
        }
        start += len;
    }
}

pub(super) struct RoadScene {
    pub(super) world: World,
    lanes: Vec<LaneId>,
    pub(super) s_ego: f64,
    /// The road's forward speed limits `(from arc length, m/s)`.
    limits: Vec<(f64, f64)>,
}

#[allow(clippy::too_many_arguments)]
pub(super) fn road_scene(
    rng: &mut Rng,
    p: &FamilyParams,
    o: &RoadOpts,
    name: &str,
    lane: impl Fn(&mut Rng, &RoadSpec, usize) -> usize,
    style: ExpertStyle,
    v0: f64,
    clear_ahead: f64,
    rate: (f64, f64),
    tweak: &dyn Fn(&mut Rng, &mut TrafficSpec),
) -> Result<RoadScene, String> {
    let spec = random_road_spec(rng, &p.shift, o, name);
    let smap = build_road(&spec).map_err(|e| e.to_string())?;
    let i = lane(rng, &spec, n_forward(&smap));
    let lanes = chain(&smap, i);
    let s_ego = rng.range(35.0, 70.0);
    let mut traffic = base_traffic(rng, p, &smap, rate);
    keep_clear(&mut traffic, &smap, &lanes, s_ego - 25.0, s_ego + clear_ahead);
    tweak(rng, &mut traffic);
    let v = v0.min(spec.limit_at(0.0) * style.speed_factor);
    let plan = SignalPlan { cycle: 60.0, offset: 0.0, groups: vec![] };
    let world = ego_world(smap, plan, &lanes, s_ego, v, style, traffic, rng)?;
    Ok(RoadScene { world, lanes, s_ego, limits: spec.limits })
}

/// Places a vehicle in the ego's lane `ahead` metres in front of the ego's rear axle.
fn place_lead(
    sc: &mut RoadScene,
    rng: &mut Rng,
    kind: Kind,
    ahead: f64,
    v: f64,
    v_cap: f64,
    script: Script,
) -> Result<usize, String> {
    let w = &mut sc.world;
    let route = super::segs(&w.net, &sc.lanes)?;
    let dims = kind.dims(rng);
    let mut driver = kind.driver(rng);
    driver.v_cap = v_cap;
    let s = sc.s_ego + EGO.front_length + ahead + dims.0 / 2.0;
    let i = try_add(w, kind, dims, route, s, v, driver, 1.0).ok_or("lead does not fit")?;
    w.vehicles[i].script = script;
    Ok(i)
}

fn none(_: &mut Rng, _: &mut TrafficSpec) {}

fn any_lane(rng: &mut Rng, _: &RoadSpec, n: usize) -> usize {
    rng.index(n)
}

/// The lane on the inside of the road's first curve (0 for a left curve).
fn inner_lane(_: &mut Rng, spec: &RoadSpec, n: usize) -> usize {
    let left = spec.pieces.iter().find(|p| p.k1 != 0.0).is_none_or(|p| p.k1 > 0.0);
    if left { 0 } else { n - 1 }
}

/// `following_lane_with_lead`: > 3.5 m/s behind a moving lead (> 3.5 m/s) closer than 7.5 m.
pub fn following_lane_with_lead(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::FollowingLaneWithLead, rng, p, |rng, p| {
        let mut style = brisk(ExpertStyle::draw(rng), rng);
        style.headway = rng.range(0.6, 0.85);
        style.min_gap = rng.range(2.6, 3.2);
        let o = RoadOpts::plain((1, 3), (8.3, 13.9));
        let mut sc = road_scene(
            rng,
            p,
            &o,
            "synth_follow",
            any_lane,
            style,
            7.0,
            90.0,
            (0.08, 0.25),
            &none,
        )?;
        // A slow lead that speeds up to the limit a few seconds into the window.
        let cap = rng.range(4.6, 6.5);
        let ahead = rng.range(12.0, 25.0);
        let i = place_lead(&mut sc, rng, Kind::Car, ahead, cap, 40.0, crawl_until_released(cap))?;
        sc.world.vehicles[i].driver.a_max = rng.range(1.8, 2.3);
        let release = rng.range(0.5, 3.0);
        Ok(Setup::new(sc.world, following_ok, MIN_T0, 350).releasing(release))
    })
}

/// The family's t0 test of `following_lane_with_lead`.
pub fn following_ok(w: &World) -> bool {
    w.ego.state.vx > 3.8 && ego_lead(w, 0.8).is_some_and(|(gap, b)| gap < 7.2 && b.speed() > 3.8)
}

/// `behind_long_vehicle`: 3-10 m behind a vehicle longer than 8 m in the same lane.
pub fn behind_long_vehicle(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::BehindLongVehicle, rng, p, |rng, p| {
        let mut style = brisk(ExpertStyle::draw(rng), rng);
        style.headway = rng.range(0.7, 1.0);
        style.min_gap = rng.range(2.8, 3.4);
        let o = RoadOpts::plain((1, 3), (11.1, 16.7));
        let mut sc =
            road_scene(rng, p, &o, "synth_truck", any_lane, style, 8.0, 90.0, (0.08, 0.25), &none)?;
        // A slow truck that picks up speed (an empty box truck: 1.1-1.5 m/s^2) in the window.
        let cap = rng.range(5.5, 8.5);
        let ahead = rng.range(15.0, 30.0);
        let i = place_lead(&mut sc, rng, Kind::Long, ahead, cap, 40.0, crawl_until_released(cap))?;
        sc.world.vehicles[i].driver.a_max = rng.range(1.1, 1.5);
        let release = rng.range(0.5, 3.0);
        Ok(Setup::new(sc.world, long_vehicle_ok, MIN_T0, 350).releasing(release))
    })
}

/// The family's t0 test of `behind_long_vehicle`.
pub fn long_vehicle_ok(w: &World) -> bool {
    ego_lead(w, 0.45).is_some_and(|(gap, b)| b.length > 8.0 && (3.3..9.6).contains(&gap))
}

/// `stopping_with_lead`: decelerating behind a lead that is closer than 6 m.
pub fn stopping_with_lead(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::StoppingWithLead, rng, p, |rng, p| {
        let mut style = brisk(ExpertStyle::draw(rng), rng);
        style.headway = rng.range(0.6, 0.85);
        style.min_gap = rng.range(2.8, 3.4);
        let o = RoadOpts::plain((1, 3), (8.3, 13.9));
        let mut sc =
            road_scene(rng, p, &o, "synth_stop", any_lane, style, 7.0, 90.0, (0.08, 0.25), &none)?;
        let cap = rng.range(5.0, 8.0);
        let halt = Script::Halt {
            from: rng.range(9.0, 14.0),
            decel: rng.range(2.2, 3.0),
            // Short enough that the lead pulls away again inside the window.
            dwell: rng.range(1.0, 3.0),
            since: None,
            done: false,
        };
        let ahead = rng.range(10.0, 20.0);
        let i = place_lead(&mut sc, rng, Kind::Car, ahead, cap, cap, halt)?;
        sc.world.vehicles[i].driver.a_max = rng.range(1.8, 2.3);
        Ok(Setup::new(sc.world, stopping_ok, MIN_T0, 350))
    })
}

/// The family's t0 test of `stopping_with_lead`.
pub fn stopping_ok(w: &World) -> bool {
    let e = &w.ego.state;
    e.vx > 0.3 && e.ax < -0.7 && ego_lead(w, 0.8).is_some_and(|(gap, _)| gap < 5.7)
}

/// `low_magnitude_speed`: 0.3-1.2 m/s with low acceleration, behind a crawling lead.
pub fn low_magnitude_speed(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::LowMagnitudeSpeed, rng, p, |rng, p| {
        let style = brisk(ExpertStyle::draw(rng), rng);
        let o = RoadOpts::plain((1, 3), (8.3, 13.9));
        let mut sc =
            road_scene(rng, p, &o, "synth_crawl", any_lane, style, 6.0, 90.0, (0.08, 0.25), &none)?;
        // The crawl ends a few seconds into the window and the lead pulls away.
        let crawl = crawl_until_released(rng.range(0.55, 1.0));
        let kind = if rng.chance(0.3) { Kind::Long } else { Kind::Car };
        let ahead = rng.range(25.0, 45.0);
        let i = place_lead(&mut sc, rng, kind, ahead, 0.8, 15.0, crawl)?;
        let a_lead = if kind == Kind::Long { rng.range(1.1, 1.5) } else { rng.range(1.8, 2.3) };
        sc.world.vehicles[i].driver.a_max = a_lead;
        let release = rng.range(0.5, 3.0);
        Ok(Setup::new(sc.world, low_speed_ok, MIN_T0, 300).releasing(release))
    })
}

/// The family's t0 test of `low_magnitude_speed`.
pub fn low_speed_ok(w: &World) -> bool {
    let e = &w.ego.state;
    e.vx > 0.4 && e.vx < 1.1 && e.ax.abs() < 0.5
}

/// `high_magnitude_speed`: faster than 9 m/s with low acceleration, 60-200 m before a zone
/// whose limit is at least 20 km/h lower (the expert slows ahead of it; a follower of the
/// current lane's limit enters it too fast and brakes hard inside it).
pub fn high_magnitude_speed(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::HighMagnitudeSpeed, rng, p, |rng, p| {
        let style = ExpertStyle::draw(rng);
        let mut o = RoadOpts::plain((1, 3), (13.9, 22.2));
        o.length = 950.0;
        o.merge = rng.chance(0.5);
        o.slow_zone = Some((240.0, 300.0));
        let sc = road_scene(
            rng,
            p,
            &o,
            "synth_fast",
            any_lane,
            style,
            30.0,
            120.0,
            (0.05, 0.18),
            &none,
        )?;
        let drop = sc.limits.get(1).map_or(f64::INFINITY, |l| l.0);
        let ok = move |w: &World| {
            let to_zone = drop - w.ego.expert.s_rear_axle;
            high_speed_ok(w) && (60.0..200.0).contains(&to_zone)
        };
        Ok(Setup::new(sc.world, ok, MIN_T0, 300))
    })
}

/// The family's t0 test of `high_magnitude_speed`.
pub fn high_speed_ok(w: &World) -> bool {
    w.ego.state.vx > 9.3 && w.ego.state.ax.abs() < 0.6
}

/// `high_lateral_acceleration`: 1.5-3 m/s^2 lateral acceleration in a curve (not a turn).
pub fn high_lateral_acceleration(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::HighLateralAcceleration, rng, p, |rng, p| {
        let mut style = ExpertStyle::draw(rng);
        style.a_lat = rng.range(1.9, 2.6);
        let r_lo = rng.range(45.0, 70.0);
        // A one-way road of two lanes, the ego in the lane on the inside of the first curve:
        // the outside neighbour is drivable (nuPlan starts a replay with zero steering
        // mid-curve, and the tracker drifts outwards before it catches up), and nuPlan's
        // straight-line TTC projection meets no oncoming traffic.
        let mut o = RoadOpts::plain((2, 2), (11.1, 22.2));
        o.bwd = (0, 0);
        o.curvy = Curvy::Sharp { r_lo, r_hi: r_lo + 30.0 };
        // A limit high enough that the curve, not the limit, sets the speed.
        let need = (2.7 * (r_lo + 30.0)).sqrt() / style.speed_factor + 0.5;
        o.limit = (need.min(22.2), 22.2);
        let sc = road_scene(
            rng,
            p,
            &o,
            "synth_curve",
            inner_lane,
            style,
            9.0,
            250.0,
            (0.03, 0.1),
            &none,
        )?;
        Ok(Setup::new(sc.world, lateral_ok, MIN_T0, 350))
    })
}

/// The family's t0 test of `high_lateral_acceleration`.
pub fn lateral_ok(w: &World) -> bool {
    let e = &w.ego.state;
    let on_lane = w.ego.expert.current_seg().is_some_and(|s| !w.net.index.segments[s].is_connector);
    // Steady over the last three steps, so any estimate of it (e.g. from headings) agrees.
    let n = w.frames.len();
    let steady = n >= 3 && w.frames[n - 3..].iter().all(|f| (1.7..2.8).contains(&f.ego.ay.abs()));
    on_lane && steady && (1.7..2.8).contains(&e.ay.abs()) && e.angular_velocity.abs() > 0.05
}

/// `changing_lane`: the start of a lane change to an adjacent lane.
pub fn changing_lane(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::ChangingLane, rng, p, |rng, p| {
        let style = ExpertStyle::draw(rng);
        let o = RoadOpts::plain((2, 4), (11.1, 16.7));
        let mut sc = road_scene(
            rng,
            p,
            &o,
            "synth_lane_change",
            any_lane,
            style,
            9.0,
            90.0,
            (0.06, 0.2),
            &none,
        )?;
        let here = sc.world.ego.expert.current_seg().ok_or("ego off its path")?;
        let seg = &sc.world.net.index.segments[here];
        let left = match (seg.left_neighbor, seg.right_neighbor) {
            (Some(_), Some(_)) => rng.chance(0.5),
            (Some(_), None) => true,
            _ => false,
        };
        if rng.chance(0.6) {
            let cap = rng.range(4.0, 7.0);
            let ahead = rng.range(20.0, 40.0);
            place_lead(&mut sc, rng, Kind::Car, ahead, cap, cap, Script::None)?;
        }
        sc.world.ego.expert.lane_change =
            Some(LaneChangeRequest { left, earliest_t: rng.range(4.0, 9.0) });
        Ok(Setup::new(sc.world, lane_change_ok, MIN_T0, 350))
    })
}

/// The family's t0 test of `changing_lane`.
pub fn lane_change_ok(w: &World) -> bool {
    w.ego.expert.lc_started.is_some_and(|t| w.t() - t < 0.15)
}

/// `traversing_pickup_dropoff`: driving, not stopped, through a pickup/drop-off area, 20-190 m
/// before a zone of a limit at least 20 km/h lower beyond it.
pub fn traversing_pickup_dropoff(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::TraversingPickupDropoff, rng, p, |rng, p| {
        let style = ExpertStyle::draw(rng);
        let mut o = RoadOpts::plain((1, 2), (16.7, 19.4));
        o.bay = Some(true);
        o.curvy = Curvy::Straight;
        // The bay ends by 380 m.
        o.slow_zone = Some((390.0, 430.0));
        let kerb = |_: &mut Rng, _: &RoadSpec, n: usize| n - 1;
        let busy = |rng: &mut Rng, t: &mut TrafficSpec| {
            t.bay_fill = rng.range(0.5, 0.9);
            t.strollers += 4;
        };
        let sc = road_scene(rng, p, &o, "synth_pudo", kerb, style, 7.0, 60.0, (0.06, 0.2), &busy)?;
        let drop = sc.limits.get(1).map_or(f64::INFINITY, |l| l.0);
        let ok = move |w: &World| {
            let to_zone = drop - w.ego.expert.s_rear_axle;
            pudo_ok(w) && (20.0..190.0).contains(&to_zone)
        };
        Ok(Setup::new(sc.world, ok, MIN_T0, 400))
    })
}

/// The family's t0 test of `traversing_pickup_dropoff`.
pub fn pudo_ok(w: &World) -> bool {
    let c = EGO.center_pose(w.ego.state.pose).point();
    let idx = &w.net.index;
    w.ego.state.vx > 0.5
        && idx
            .containing(soe_scenario::Layer::Lane, c)
            .iter()
            .any(|&i| is_pudo_roadblock(idx.segments[i].roadblock))
}

/// `waiting_for_pedestrian_to_cross`: approaching a crosswalk, not stopped, with a
/// pedestrian on it closer than 8 m.
pub fn waiting_for_pedestrian_to_cross(
    rng: &mut Rng,
    p: &FamilyParams,
) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::WaitingForPedestrianToCross, rng, p, |rng, p| {
        let style = ExpertStyle::draw(rng);
        let mut o = RoadOpts::plain((1, 2), (8.3, 11.1));
        o.crosswalk = true;
        o.curvy = Curvy::Straight;
        let kerb = |_: &mut Rng, _: &RoadSpec, n: usize| n - 1;
        let peds = |rng: &mut Rng, t: &mut TrafficSpec| {
            t.initial_extra_gap = Some(rng.range(80.0, 160.0) / p.shift.density_scale);
            t.ped_side = Some(rng.chance(0.4));
            for r in &mut t.ped_rates {
                r.1 = rng.range(0.15, 0.3) * p.shift.pedestrian_scale.max(0.5);
            }
        };
        let mut sc =
            road_scene(rng, p, &o, "synth_zebra", kerb, style, 8.0, 250.0, (0.02, 0.06), &peds)?;
        // One slow walker steps out as the ego comes up, at the last moment the ego can
        // still stop comfortably, so that it is in the ego's lane when the ego arrives.
        let from_a = rng.chance(0.8);
        crate::world::spawn::add_crossing_ped(&mut sc.world, 0, from_a, rng.range(1.0, 4.0));
        if let Some(ped) = sc.world.peds.last_mut() {
            ped.wait_for_ego = Some(rng.range(15.0, 28.0));
            ped.speed = rng.range(0.6, 0.95);
        }
        Ok(Setup::new(sc.world, ped_ok, MIN_T0, 400))
    })
}

/// The family's t0 test of `waiting_for_pedestrian_to_cross`.
pub fn ped_ok(w: &World) -> bool {
    let ex = &w.ego.expert;
    let front = ex.s_rear_axle + EGO.front_length;
    if w.ego.state.vx <= 0.4 {
        return false;
    }
    let bodies = w.bodies();
    ex.crossings.iter().any(|&(cw, a, _)| {
        front < a
            && a - front < 25.0
            && w.peds.iter().any(|p| {
                p.on_crosswalk(cw)
                    && bodies
                        .iter()
                        .find(|b| b.id == p.id)
                        .is_some_and(|b| ego_distance(w, b) < 7.5)
            })
    })
}
