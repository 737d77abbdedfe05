//! Families in dense multi-lane traffic: a moving pack around the ego
//! (`near_multiple_vehicles`) and a standing jam that moves off (`stationary_in_traffic`).

use super::road::{RoadScene, chain, n_forward, road_scene};
use super::vehicle_bodies;
use super::{FamilyParams, MIN_T0, Setup, attempt, brisk, crawl_until_released, ego_distance};
use crate::SynthError;
use crate::maps::road::{Curvy, RoadOpts, RoadSpec};
use crate::rng::Rng;
use crate::world::expert::ExpertStyle;
use crate::world::spawn::{TrafficSpec, try_add};
use crate::world::vehicles::Kind;
use crate::world::{EGO, World};
use soe_scenario::{LaneId, Scenario, ScenarioType};

/// A lane away from both kerbs where there is one, so that the pack surrounds the ego.
fn inner_lanes(rng: &mut Rng, _: &RoadSpec, n: usize) -> usize {
    1 + rng.index(n.saturating_sub(2).max(1))
}

/// Dense platoons: little initial spacing, tight headways, few long vehicles, no cyclists.
fn dense_traffic(p: &FamilyParams, long_share: f64) -> impl Fn(&mut Rng, &mut TrafficSpec) + '_ {
    move |rng: &mut Rng, t: &mut TrafficSpec| {
        t.initial_extra_gap = Some(rng.range(0.5, 2.0) / p.shift.density_scale);
        t.tight = Some(((0.55, 0.95), (1.5, 2.5)));
        t.long_share = long_share;
        t.cyclist_share = 0.0;
    }
}

/// A dense pack around the ego: vehicles at `spacing` along every forward lane within two
/// lanes of the ego, moving with it at about `v_pack` (dense traffic flows slower than the
/// limit).
fn place_pack(
    sc: &mut RoadScene,
    rng: &mut Rng,
    ego_lane: usize,
    spacing: f64,
    v: f64,
    v_pack: f64,
) -> Result<(), String> {
    // Make room: the pack replaces the random same-direction traffic around the ego.
    let ego = sc.world.ego.state.pose;
    sc.world.vehicles.retain(|veh| {
        let p = veh.path.pose_at(veh.s);
        p.point().distance(ego.point()) > 48.0
            || soe_scenario::angle_diff(p.heading, ego.heading).abs() > 0.6
    });
    let smap = &sc.world.net.smap;
    let n = n_forward(smap);
    let lanes: Vec<Vec<LaneId>> = (0..n).map(|j| chain(smap, j)).collect();
    for (j, lane) in lanes.iter().enumerate() {
        if j.abs_diff(ego_lane) > 2 {
            continue;
        }
        let route = super::segs(&sc.world.net, lane)?;
        for k in -3i32..=3 {
            if j == ego_lane && k == 0 {
                continue;
            }
            let kind = if rng.chance(0.15) { Kind::Van } else { Kind::Car };
            let dims = kind.dims(rng);
            let mut driver = kind.driver(rng);
            driver.headway = rng.range(0.55, 0.9);
            driver.s0 = rng.range(1.5, 2.5);
            // Slow until released after t0, then up to the limit (the jam clears).
            let v_crawl = v_pack * rng.range(0.99, 1.03);
            let ahead_of_ego = j == ego_lane && k > 0;
            let s = if ahead_of_ego {
                // The ego's lane ahead keeps the gaps of soe-sim's reactive IDM agents (1 m +
                // 1.5 s): tighter leads brake to open them in CLS-R, and the non-reacting log
                // ego runs into them (log replay scored 0 here when the pack was 0.55-0.9 s).
                driver.headway = rng.range(1.6, 1.9);
                driver.s0 = rng.range(2.0, 3.0);
                let pitch = 1.0 + 1.6 * v + 5.5 + rng.range(0.5, 2.0);
                sc.s_ego + EGO.rear_axle_to_center() + 3.0 + f64::from(k) * pitch
            } else {
                // Beside and behind the ego, dense; in its lane just outside the follower's gap.
                let own = 1.6 * f64::from(k.signum()) + f64::from(k) * 0.12 * spacing;
                let jitter = if j == ego_lane { own } else { rng.range(-1.5, 1.5) };
                sc.s_ego + EGO.rear_axle_to_center() + f64::from(k) * spacing + jitter
            };
            let a_lead = rng.range(1.8, 2.3);
            if let Some(i) = try_add(&mut sc.world, kind, dims, route.clone(), s, v, driver, 0.8) {
                let veh = &mut sc.world.vehicles[i];
                veh.script = crawl_until_released(v_crawl);
                if ahead_of_ego {
                    veh.driver.a_max = a_lead;
                }
            }
        }
    }
    Ok(())
}

/// Vehicles (not cyclists) faster than `v_min` whose box is within `d` m of the ego.
pub fn vehicles_near(w: &World, d: f64, v_min: f64) -> usize {
    vehicle_bodies(w).iter().filter(|b| b.speed() > v_min && ego_distance(w, b) < d).count()
}

/// `near_multiple_vehicles`: faster than 6 m/s with more than 6 moving vehicles within 8 m.
pub fn near_multiple_vehicles(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::NearMultipleVehicles, rng, p, |rng, p| {
        let style = ExpertStyle::draw(rng);
        let mut o = RoadOpts::plain((4, 4), (13.9, 16.7));
        o.bwd = (2, 3);
        o.curvy = if rng.chance(0.5) { Curvy::Straight } else { Curvy::Gentle };
        let mut style = brisk(style, rng);
        style.headway = rng.range(1.0, 1.4);
        style.min_gap = rng.range(2.8, 3.4);
        let packed = dense_traffic(p, 0.02);
        let mut sc = road_scene(
            rng,
            p,
            &o,
            "synth_dense",
            inner_lanes,
            style,
            30.0,
            12.0,
            (0.45, 0.7),
            &packed,
        )?;
        let ego_lane = lane_of_ego(&sc)?;
        let v_pack = rng.range(6.9, 8.5);
        sc.world.ego.state.vx = v_pack;
        let spacing = rng.range(10.0, 11.5);
        place_pack(&mut sc, rng, ego_lane, spacing, v_pack, v_pack)?;
        let release = rng.range(0.5, 3.0);
        Ok(Setup::new(sc.world, near_many_ok, MIN_T0, 400).releasing(release))
    })
}

/// The family's t0 test of `near_multiple_vehicles`.
pub fn near_many_ok(w: &World) -> bool {
    w.ego.state.vx > 6.3 && vehicles_near(w, 7.7, 0.7) >= 7
}

/// The stationary family's t0 test: standing with more than 6 vehicles within 8 m.
pub fn stationary_ok(w: &World) -> bool {
    // Of any speed: the jam stands.
    w.ego.state.vx.abs() < 0.1 && vehicles_near(w, 7.7, f64::NEG_INFINITY) >= 7
}

/// `stationary_in_traffic`: standing in a jam on a multi-lane road, packed in on every side;
/// the jam moves off 1-4 s into the window (its leads and the expert pull away briskly).
pub fn stationary_in_traffic(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::StationaryInTraffic, rng, p, |rng, p| {
        let mut o = RoadOpts::plain((3, 4), (11.1, 13.9));
        o.bwd = (2, 3);
        o.curvy = if rng.chance(0.5) { Curvy::Straight } else { Curvy::Gentle };
        let mut style = brisk(ExpertStyle::draw(rng), rng);
        style.min_gap = rng.range(2.8, 3.4);
        let jammed = dense_traffic(p, 0.03);
        let mut sc = road_scene(
            rng,
            p,
            &o,
            "synth_jam",
            inner_lanes,
            style,
            0.0,
            12.0,
            (0.45, 0.7),
            &jammed,
        )?;
        let ego_lane = lane_of_ego(&sc)?;
        sc.world.ego.state.vx = 0.0;
        let spacing = rng.range(7.0, 8.0);
        place_pack(&mut sc, rng, ego_lane, spacing, 0.0, 0.0)?;
        let release = rng.range(0.5, 3.0);
        Ok(Setup::new(sc.world, stationary_ok, MIN_T0, 120).releasing(release))
    })
}

/// The forward lane index the ego starts in.
fn lane_of_ego(sc: &RoadScene) -> Result<usize, String> {
    let here = sc.world.ego.expert.current_seg().ok_or("ego off its path")?;
    let id = sc.world.net.index.segments[here].id;
    (0..n_forward(&sc.world.net.smap))
        .find(|&j| chain(&sc.world.net.smap, j).first() == Some(&id))
        .ok_or_else(|| "ego lane not found".to_string())
}
