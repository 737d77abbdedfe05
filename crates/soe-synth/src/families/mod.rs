//! The scenario families, one per nuPlan challenge type. Each draws a map, traffic and an
//! expert style, runs the world until its defining situation holds (that step becomes t0),
//! runs on for the 15 s window, and checks the expert's log; a draw that fails any of that
//! is replaced by a fresh one, up to [`FamilyParams::max_attempts`] times.
//!
//! The `*_ok` condition functions are the families' own t0 tests; `tests/conditions.rs`
//! re-checks the same situations independently on the finished scenarios.

mod junction;
mod pack;
mod road;

pub use junction::*;
pub use pack::*;
pub use road::*;

use crate::SynthError;
use crate::config::Shift;
use crate::maps::SynthMap;
use crate::record::{check_expert, check_replay, to_scenario};
use crate::rng::Rng;
use crate::world::bodies::Body;
use crate::world::expert::{Expert, ExpertStyle};
use crate::world::net::Net;
use crate::world::signals::SignalPlan;
use crate::world::spawn::{TrafficSpec, populate};
use crate::world::vehicles::Script;
use crate::world::{EGO, World};
use soe_scenario::shapes::ConvexShape;
use soe_scenario::{AgentType, EgoState, LaneId, Scenario, ScenarioType, SegIdx};

/// What a family is generated with besides its random stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FamilyParams {
    /// Distribution shift (none for the training distribution).
    pub shift: Shift,
    /// Fresh draws before giving up.
    pub max_attempts: u32,
}

impl Default for FamilyParams {
    fn default() -> Self {
        Self { shift: Shift::none(), max_attempts: 40 }
    }
}

/// A world ready to run, with the family's t0 test.
pub(crate) struct Setup {
    pub world: World,
    pub condition: Box<dyn Fn(&World) -> bool>,
    /// Earliest t0 (enough warm-up and history), world steps.
    pub min_t0: usize,
    /// Latest t0 before the draw is given up, world steps.
    pub max_t0: usize,
    /// Seconds after t0 at which every [`Script::Crawl`] still open-ended (`until` infinite)
    /// ends: a slow lead or pack that speeds up inside the window, at a time fixed
    /// relative to t0 rather than to the world clock.
    pub release_after: Option<f64>,
}

impl Setup {
    /// A setup without a t0 hook.
    pub fn new(
        world: World,
        condition: impl Fn(&World) -> bool + 'static,
        min_t0: usize,
        max_t0: usize,
    ) -> Self {
        Self { world, condition: Box::new(condition), min_t0, max_t0, release_after: None }
    }

    /// Ends the open-ended crawls `secs` after t0.
    pub fn releasing(mut self, secs: f64) -> Self {
        self.release_after = Some(secs);
        self
    }
}

/// An open-ended crawl at `v` m/s, to be ended by [`Setup::releasing`].
pub(crate) fn crawl_until_released(v: f64) -> Script {
    Script::Crawl { v, until: f64::INFINITY }
}

/// Ends the open-ended crawls at world time `t`.
fn release_crawls(w: &mut World, t: f64) {
    for veh in &mut w.vehicles {
        if let Script::Crawl { until, .. } = &mut veh.script {
            if until.is_infinite() {
                *until = t;
            }
        }
    }
}

/// A driver who pulls away briskly (1.4-2.1 m/s^2, under nuPlan's 2.4 m/s^2 comfort bound):
/// people leave queues, lights and slow leads faster than IDM's 1 m/s^2, which is where a
/// rule-based follower loses progress.
pub(crate) fn brisk(mut style: ExpertStyle, rng: &mut Rng) -> ExpertStyle {
    style.a_max = rng.range(1.6, 2.2);
    style
}

/// Earliest t0: 3 s of warm-up, then the 2.1 s of history.
pub(crate) const MIN_T0: usize = 30 + soe_scenario::builder::HISTORY_STEPS;

fn run(mut setup: Setup, ty: ScenarioType) -> Result<Scenario, String> {
    let w = &mut setup.world;
    w.check()?;
    w.record();
    let mut t0 = None;
    let trace = crate::trace_enabled();
    loop {
        if trace && w.step % 10 == 0 {
            eprintln!("{}", trace_line(w));
            for p in w.peds.iter().filter(|p| p.wait_for_ego.is_some()) {
                eprintln!(
                    "  scripted ped {} {:?} s {:.1} {:?} go {}",
                    p.id, p.state, p.s, p.cross, p.speed
                );
            }
        }
        match t0 {
            Some(t) if w.step + 1 >= t + soe_scenario::builder::SCENARIO_ITERATIONS => break,
            Some(_) => {}
            None if w.step >= setup.min_t0 && (setup.condition)(w) && w.no_overlap() => {
                t0 = Some(w.step);
                if let Some(d) = setup.release_after {
                    release_crawls(w, w.t() + d);
                }
            }
            None if w.step >= setup.max_t0 => {
                return Err(format!("situation not reached by step {}", w.step));
            }
            None => {}
        }
        w.step()?;
    }
    let t0 = t0.ok_or("no t0")?;
    let route = w.ego.expert.full_route();
    let s = to_scenario(w, t0, ty.name(), ty, &route)?;
    check_expert(&s, &w.net.index)?;
    let map = soe_scenario::MapIndex::new(&s.map);
    check_replay(&s, &map)?;
    if let Some(e) = soe_scenario::validate_scenario(&s).first() {
        return Err(format!("invalid scenario: {e}"));
    }
    Ok(s)
}

/// One line of state for `SOE_SYNTH_TRACE=1` (development aid).
fn trace_line(w: &World) -> String {
    let e = &w.ego.state;
    let lane = w.ego.expert.current_seg().map_or(0, |s| w.net.index.segments[s].id);
    let lead =
        ego_lead(w, 1.0).map_or("-".to_string(), |(g, b)| format!("{g:.1}@{:.1}", b.speed()));
    let near = vehicle_bodies(w).iter().filter(|b| ego_distance(w, b) < 8.0).count();
    format!(
        "step {:3} v {:5.2} ax {:5.2} ay {:5.2} lane {:3} s {:6.1} lead {lead} near8 {near} veh {} peds {} [{}]",
        w.step,
        e.vx,
        e.ax,
        e.ay,
        lane,
        w.ego.expert.s_rear_axle,
        w.vehicles.len(),
        w.peds.len(),
        w.ego.expert.why
    )
}

/// Runs a family's setup function with bounded fresh draws.
pub(crate) fn attempt(
    ty: ScenarioType,
    rng: &mut Rng,
    p: &FamilyParams,
    setup: impl Fn(&mut Rng, &FamilyParams) -> Result<Setup, String>,
) -> Result<Scenario, SynthError> {
    let mut last = String::from("no attempt");
    for k in 0..p.max_attempts {
        let mut r = rng.fork(&format!("attempt-{k}"));
        match setup(&mut r, p).and_then(|s| run(s, ty)) {
            Ok(s) => return Ok(s),
            Err(e) => last = e,
        }
    }
    Err(SynthError::Exhausted { family: ty.name(), attempts: p.max_attempts, last })
}

/// Generates one scenario of `ty` (a challenge type) from `rng`.
pub fn generate_family(
    ty: ScenarioType,
    rng: &mut Rng,
    p: &FamilyParams,
) -> Result<Scenario, SynthError> {
    match ty {
        ScenarioType::StartingStraightTrafficLightIntersectionTraversal => {
            starting_straight_traffic_light_intersection_traversal(rng, p)
        }
        ScenarioType::HighLateralAcceleration => high_lateral_acceleration(rng, p),
        ScenarioType::ChangingLane => changing_lane(rng, p),
        ScenarioType::HighMagnitudeSpeed => high_magnitude_speed(rng, p),
        ScenarioType::LowMagnitudeSpeed => low_magnitude_speed(rng, p),
        ScenarioType::StartingLeftTurn => starting_left_turn(rng, p),
        ScenarioType::StartingRightTurn => starting_right_turn(rng, p),
        ScenarioType::StoppingWithLead => stopping_with_lead(rng, p),
        ScenarioType::FollowingLaneWithLead => following_lane_with_lead(rng, p),
        ScenarioType::NearMultipleVehicles => near_multiple_vehicles(rng, p),
        ScenarioType::TraversingPickupDropoff => traversing_pickup_dropoff(rng, p),
        ScenarioType::BehindLongVehicle => behind_long_vehicle(rng, p),
        ScenarioType::WaitingForPedestrianToCross => waiting_for_pedestrian_to_cross(rng, p),
        ScenarioType::StationaryInTraffic => stationary_in_traffic(rng, p),
        ScenarioType::Other => Err(SynthError::Config("`other` is not a family".into())),
    }
}

/// Segment indices of lane ids.
pub(crate) fn segs(net: &Net, ids: &[LaneId]) -> Result<Vec<SegIdx>, String> {
    ids.iter().map(|&id| net.seg(id).ok_or_else(|| format!("lane {id} missing"))).collect()
}

/// The ego at rear-axle arc length `s` of its route at speed `v`, with the steady-state
/// steering of the path's curvature there.
#[allow(clippy::too_many_arguments)]
pub(crate) fn ego_world(
    smap: SynthMap,
    plan: SignalPlan,
    route_ids: &[LaneId],
    s: f64,
    v: f64,
    style: ExpertStyle,
    traffic: TrafficSpec,
    rng: &mut Rng,
) -> Result<World, String> {
    let net = Net::new(smap, plan);
    let route = segs(&net, route_ids)?;
    let expert = Expert::new(&net, &route, style, s);
    let pose = expert.path.pose_at(s);
    let ahead = expert.path.pose_at(s + 2.0);
    let kappa = crate::maps::geom::DenseLine::from_points(vec![
        expert.path.pose_at(s - 2.0).point(),
        pose.point(),
        ahead.point(),
    ])
    .kappa_at(2.0);
    let state = EgoState {
        timestamp_us: 0,
        pose,
        vx: v,
        steering_angle: (EGO.wheel_base * kappa).atan(),
        angular_velocity: v * kappa,
        ay: v * v * kappa,
        ..EgoState::default()
    };
    let mut w = World::new(net, expert, state, traffic, rng.fork("world"));
    populate(&mut w);
    Ok(w)
}

/// Scales a base rate by the shift's density.
pub(crate) fn dense(p: &FamilyParams, base: f64) -> f64 {
    base * p.shift.density_scale
}

/// Boxes of the world's vehicles (not cyclists) and their speeds, excluding the ego.
pub(crate) fn vehicle_bodies(w: &World) -> Vec<Body> {
    w.bodies().into_iter().skip(1).filter(|b| b.agent_type == AgentType::Vehicle).collect()
}

/// Polygon distance between the ego footprint and a body.
pub(crate) fn ego_distance(w: &World, b: &Body) -> f64 {
    let ego = ConvexShape::hull(&EGO.footprint(w.ego.state.pose));
    let other = ConvexShape::hull(&b.corners);
    match (ego, other) {
        (Some(a), Some(c)) => a.distance(&c),
        _ => f64::INFINITY,
    }
}

/// The nearest body ahead in the ego's lane (lateral offset of its centre below `lat` m
/// from the ego's path), as (gap from the front bumper, body).
pub(crate) fn ego_lead(w: &World, lat: f64) -> Option<(f64, Body)> {
    let ex = &w.ego.expert;
    let s = ex.s_rear_axle;
    let front = s + EGO.front_length;
    w.bodies()
        .into_iter()
        .skip(1)
        .filter(|b| b.agent_type == AgentType::Vehicle)
        .filter_map(|b| {
            let p = ex.path.project(b.pose.point(), s, s + 60.0);
            if p.lat.abs() > lat || p.s <= front {
                return None;
            }
            let gap = b
                .corners
                .iter()
                .map(|c| ex.path.project(*c, s, s + 70.0).s)
                .fold(f64::INFINITY, f64::min)
                - front;
            Some((gap, b))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
}
