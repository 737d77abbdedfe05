//! Families set at signalised junctions: starting to go straight, left across oncoming
//! traffic, or right.

use super::{FamilyParams, MIN_T0, Setup, attempt, brisk, dense, ego_world, vehicle_bodies};
use crate::SynthError;
use crate::maps::junction::{JunctionOpts, build_junction, random_junction_spec};
use crate::maps::{Layout, Movement, SynthMap};
use crate::rng::Rng;
use crate::world::expert::ExpertStyle;
use crate::world::signals::SignalPlan;
use crate::world::spawn::TrafficSpec;
use crate::world::{EGO, World};
use soe_scenario::geometry::angle_diff;
use soe_scenario::{MapIndex, Scenario, ScenarioType, TurnType};
use std::f64::consts::PI;

fn movements(smap: &SynthMap) -> Vec<Movement> {
    match &smap.layout {
        Layout::Junction { movements, .. } => movements.clone(),
        Layout::Road { .. } => vec![],
    }
}

struct Scene {
    world: World,
}

#[allow(clippy::too_many_arguments)]
fn scene(
    rng: &mut Rng,
    p: &FamilyParams,
    o: &JunctionOpts,
    name: &str,
    pick: &dyn Fn(&SynthMap, &Movement) -> bool,
    dist: (f64, f64),
    green_at: f64,
    style: ExpertStyle,
    tweak: &dyn Fn(&mut Rng, &SynthMap, &Movement, &mut TrafficSpec),
) -> Result<Scene, String> {
    let spec = random_junction_spec(rng, &p.shift, o, name);
    let smap = build_junction(&spec).map_err(|e| e.to_string())?;
    let cands: Vec<Movement> = movements(&smap).into_iter().filter(|m| pick(&smap, m)).collect();
    let mv = *rng.choose(&cands).ok_or("no movement of that kind")?;
    let Layout::Junction { arms, .. } = &smap.layout else { return Err("not a junction".into()) };
    let group = arms[mv.from_arm].group;
    let idx = MapIndex::new(&smap.map);
    let lane_len = idx.segment(mv.from_lane).map_or(0.0, |s| s.length());
    let d = rng.range(dist.0, dist.1);
    let s_ego = (lane_len - d).max(10.0);
    let mut plan = SignalPlan::two_phase(
        rng.range(16.0, 26.0),
        rng.range(14.0, 24.0),
        rng.range(3.0, 4.0),
        rng.range(1.5, 2.5),
        0.0,
    );
    plan.offset = plan.offset_for_green_at(group, green_at);
    let mut t = TrafficSpec::empty();
    for &e in &smap.entries {
        if let Some(seg) = idx.seg_idx(e) {
            t.inflow.push((seg, dense(p, rng.range(0.06, 0.2))));
        }
    }
    t.initial_extra_gap = Some(rng.range(20.0, 50.0) / p.shift.density_scale);
    t.cyclist_share = 0.03 * p.shift.pedestrian_scale;
    t.long_share = rng.range(0.02, 0.07);
    t.strollers = (rng.range(2.0, 8.0) * p.shift.pedestrian_scale) as usize;
    for k in 0..smap.crosswalks.len() {
        t.ped_rates.push((k, rng.range(0.02, 0.07) * p.shift.pedestrian_scale));
    }
    if let Some(seg) = idx.seg_idx(mv.from_lane) {
        t.keep_clear.push((seg, s_ego - 25.0, s_ego + 15.0));
    }
    tweak(rng, &smap, &mv, &mut t);
    let limit = idx.segment(mv.from_lane).and_then(|s| s.speed_limit).unwrap_or(11.0);
    let v0 = limit * rng.range(0.6, 0.85);
    let world =
        ego_world(smap, plan, &[mv.from_lane, mv.connector, mv.to_lane], s_ego, v0, style, t, rng)?;
    Ok(Scene { world })
}

/// The ego's front relative to the start of its connector of the given turn, if on route.
pub fn into_connector(w: &World, turn: TurnType) -> Option<f64> {
    let ex = &w.ego.expert;
    let front = ex.s_rear_axle + EGO.front_length;
    ex.path.segs.iter().find_map(|&(s0, seg)| {
        let sg = &w.net.index.segments[seg];
        (sg.is_connector && sg.turn_type == turn).then_some(front - s0)
    })
}

fn entering_ok(w: &World, turn: TurnType, v_min: f64) -> bool {
    w.ego.state.vx > v_min && into_connector(w, turn).is_some_and(|d| (0.2..2.0).contains(&d))
}

/// The straight family's t0 test: the front has just crossed the stop line of a
/// signalised straight connector, moving.
pub fn straight_ok(w: &World) -> bool {
    entering_ok(w, TurnType::Straight, 1.0) && straight_connector_lit(w)
}

/// The ego's straight connector shows green or yellow now (what the log records at t0).
fn straight_connector_lit(w: &World) -> bool {
    let ex = &w.ego.expert;
    ex.path.segs.iter().any(|&(_, seg)| {
        let sg = &w.net.index.segments[seg];
        sg.is_connector
            && sg.turn_type == TurnType::Straight
            && matches!(
                w.net.light(seg, w.t()),
                Some(soe_scenario::LightStatus::Green | soe_scenario::LightStatus::Yellow)
            )
    })
}

/// Oncoming vehicles: moving, heading against the ego's, within `d` m of the centre of the
/// recorded sensor range (so that the log shows them).
pub fn oncoming(w: &World, d: f64) -> usize {
    let e = &w.ego.state;
    let sensor = crate::record::sensor_centre(e.pose);
    vehicle_bodies(w)
        .iter()
        .filter(|b| {
            b.speed() > 1.0
                && angle_diff(b.pose.heading, e.pose.heading + PI).abs() < 0.5
                && b.pose.point().distance(sensor) < d
                && b.pose.point().distance(e.pose.point()) < 85.0
        })
        .count()
}

/// The left family's t0 test: starting the left turn, moving, with oncoming traffic.
pub fn left_ok(w: &World) -> bool {
    // Within the recorded sensor range (with a margin), so the log shows them.
    entering_ok(w, TurnType::Left, 0.5) && oncoming(w, crate::record::SENSOR_RANGE - 4.0) > 0
}

/// The right family's t0 test: starting the right turn, moving.
pub fn right_ok(w: &World) -> bool {
    entering_ok(w, TurnType::Right, 0.5)
}

/// `starting_straight_traffic_light_intersection_traversal`.
pub fn starting_straight_traffic_light_intersection_traversal(
    rng: &mut Rng,
    p: &FamilyParams,
) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::StartingStraightTrafficLightIntersectionTraversal, rng, p, |rng, p| {
        let o = JunctionOpts {
            four_way: rng.chance(0.7),
            lanes: (1, 3),
            ego_lanes: None,
            crosswalk_p: 0.6,
        };
        // Mostly from a stop at the line as the light turns green, or rolling up to it.
        let style = brisk(ExpertStyle::draw(rng), rng);
        let green_at = rng.range(6.0, 16.0);
        let pick = |_: &SynthMap, m: &Movement| m.turn == TurnType::Straight;
        let sc = scene(
            rng,
            p,
            &o,
            "synth_junction",
            &pick,
            (60.0, 130.0),
            green_at,
            style,
            &|_, _, _, _| {},
        )?;
        Ok(Setup::new(sc.world, straight_ok, MIN_T0, 400))
    })
}

/// `starting_left_turn`: starting a left turn across oncoming traffic.
pub fn starting_left_turn(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    attempt(ScenarioType::StartingLeftTurn, rng, p, |rng, p| {
        let o = JunctionOpts {
            four_way: rng.chance(0.75),
            lanes: (1, 2),
            ego_lanes: None,
            crosswalk_p: 0.5,
        };
        let style = ExpertStyle::draw(rng);
        let green_at = rng.range(-6.0, 8.0);
        // A left turn with an opposite arm (so there is oncoming traffic).
        let pick = |smap: &SynthMap, m: &Movement| {
            let Layout::Junction { arms, .. } = &smap.layout else { return false };
            let a = arms[m.from_arm].angle;
            m.turn == TurnType::Left && arms.iter().any(|b| angle_diff(b.angle, a + PI).abs() < 0.2)
        };
        let oncoming_traffic =
            |rng: &mut Rng, smap: &SynthMap, mv: &Movement, t: &mut TrafficSpec| {
                let Layout::Junction { arms, .. } = &smap.layout else { return };
                let idx = MapIndex::new(&smap.map);
                let a = arms[mv.from_arm].angle;
                for arm in arms.iter().filter(|b| angle_diff(b.angle, a + PI).abs() < 0.2) {
                    for l in &arm.approach {
                        if let Some(seg) = idx.seg_idx(*l) {
                            t.straight_entries.push(seg);
                            for f in t.inflow.iter_mut().filter(|f| f.0 == seg) {
                                f.1 = dense(p, rng.range(0.18, 0.32));
                            }
                        }
                    }
                }
            };
        let sc = scene(
            rng,
            p,
            &o,
            "synth_left",
            &pick,
            (50.0, 110.0),
            green_at,
            style,
            &oncoming_traffic,
        )?;
        Ok(Setup::new(sc.world, left_ok, MIN_T0, 400))
    })
}

/// `starting_right_turn`.
pub fn starting_right_turn(rng: &mut Rng, p: &FamilyParams) -> Result<Scenario, SynthError> {
    // Tight right turns into the kerb lane replay worst (the tracker's lightly damped lateral
    // mode), so more draws fail the replay gate: this family gets three times the budget.
    let budget = FamilyParams { max_attempts: p.max_attempts.saturating_mul(3), ..*p };
    attempt(ScenarioType::StartingRightTurn, rng, &budget, |rng, p| {
        let o = JunctionOpts {
            four_way: rng.chance(0.6),
            lanes: (1, 2),
            ego_lanes: None,
            crosswalk_p: 0.8,
        };
        let style = ExpertStyle::draw(rng);
        let green_at = rng.range(-4.0, 16.0);
        let pick = |_: &SynthMap, m: &Movement| m.turn == TurnType::Right;
        let sc = scene(
            rng,
            p,
            &o,
            "synth_right",
            &pick,
            (50.0, 110.0),
            green_at,
            style,
            &|_, _, _, _| {},
        )?;
        Ok(Setup::new(sc.world, right_ok, MIN_T0, 400))
    })
}
