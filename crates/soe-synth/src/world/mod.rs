//! The world stepper: traffic, pedestrians and the expert ego advance together at 10 Hz.
//!
//! Each step every participant decides from the same snapshot (Jacobi order, so the order of
//! the agents never matters), then all move. Every step is checked: no two bodies may
//! overlap, the ego must stay on the drivable area. A run that breaks a check is rejected
//! and the family tries a fresh draw.

pub mod bodies;
pub mod expert;
pub mod net;
pub mod path;
pub mod peds;
pub mod signals;
pub mod spawn;
pub mod vehicles;

use crate::rng::Rng;
use bodies::{Body, Who, travel_time};
use expert::Expert;
use net::{Conflict, Net};
use path::Path;
use peds::{PedState, Pedestrian};
use soe_scenario::geometry::Point;
use soe_scenario::{AgentType, EgoState, LaneId, Layer, LightStatus, SegIdx, VehicleParameters};
use soe_sim::controller::TwoStageController;
use spawn::TrafficSpec;
use vehicles::Vehicle;

/// Simulation step, s.
pub const DT: f64 = 0.1;
/// Simulation step, us.
pub const DT_US: i64 = 100_000;

/// A driver on the road as others see it: its path and where it is on it.
#[derive(Debug, Clone, Copy)]
pub struct Mover<'a> {
    /// Who.
    pub who: Who,
    /// Its path.
    pub path: &'a Path,
    /// Front arc length.
    pub s_front: f64,
    /// Rear arc length.
    pub s_rear: f64,
    /// Speed.
    pub v: f64,
    /// Its crosswalk crossings (crosswalk, entry s, exit s).
    pub crossings: &'a [(usize, f64, f64)],
}

/// The snapshot every decision of one step is taken from.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// The network.
    pub net: &'a Net,
    /// World time, s.
    pub t: f64,
    /// Every body.
    pub bodies: &'a [Body],
    /// Every driver.
    pub movers: &'a [Mover<'a>],
    /// Pedestrians.
    pub peds: &'a [Pedestrian],
    /// Vehicles.
    pub vehicles: &'a [Vehicle],
}

/// Whether no driver on a conflicting connector will reach its conflict region within
/// `my_clear + margin` seconds (nor is in it now). Drivers held at a red light count from
/// their green onset.
pub fn conflict_clear(
    view: &View<'_>,
    me: Who,
    conflicts: &[Conflict],
    my_clear: f64,
    margin: f64,
) -> bool {
    for cf in conflicts {
        for m in view.movers.iter().filter(|m| m.who != me) {
            let Some(k) = m
                .path
                .segs
                .iter()
                .position(|&(s0, seg)| seg == cf.other && s0 + cf.o_out + 1.0 > m.s_rear)
            else {
                continue;
            };
            let c0 = m.path.segs[k].0;
            if m.s_rear > c0 + cf.o_out {
                continue;
            }
            if m.s_front >= c0 + cf.o_in {
                return false;
            }
            let d = c0 + cf.o_in - m.s_front;
            if d > 150.0 {
                continue;
            }
            let held = view.net.light(cf.other, view.t) == Some(LightStatus::Red) && m.s_front < c0;
            let t_m = if held {
                view.net.plan.until_green(view.net.group[cf.other].unwrap_or(0), view.t)
                    + travel_time(d, 0.0, 2.0, 14.0)
            } else {
                travel_time(d, m.v, 1.5, m.v.max(12.0))
            };
            if t_m < my_clear + margin {
                return false;
            }
        }
    }
    true
}

/// The entry (arc length on `seg`) of the first conflict region of `seg` that a driver
/// already inside the junction on a conflicting connector still has to clear: it is in the
/// region, moving through the junction, or waiting there without having to yield to `seg`
/// (a vehicle left behind by the previous phase, or held by a pedestrian). Regions the
/// asking driver (front at `front_rel` past the start of `seg`) is already in are skipped.
pub fn junction_block(view: &View<'_>, me: Who, seg: SegIdx, front_rel: f64) -> Option<f64> {
    let mut first: Option<f64> = None;
    for cf in &view.net.conflicts[seg] {
        // Conflicts this driver yields to are its yield rule's business (it may wait inside).
        if cf.yields || front_rel > cf.s_in - 0.5 || first.is_some_and(|f| f <= cf.s_in) {
            continue;
        }
        let they_yield = view.net.yields_to(cf.other, seg);
        let blocked = view.movers.iter().filter(|m| m.who != me).any(|m| {
            m.path.segs.iter().any(|&(o0, sg)| {
                // Inside: clearly past the stop line, or crossing it while moving.
                let inside = m.s_front > o0 + 1.0 || (m.s_front > o0 - 0.3 && m.v > 1.0);
                if sg != cf.other || !inside || m.s_rear > o0 + cf.o_out {
                    return false;
                }
                let in_region = m.s_front >= o0 + cf.o_in - 0.5;
                in_region || m.v > 1.0 || !they_yield
            })
        });
        if blocked {
            first = Some(cf.s_in);
        }
    }
    first
}

/// Whether a pedestrian on crosswalk `cw` is in, or walking towards, the stretch `[a, b]`
/// of a path whose vehicle has half width `half_w`.
pub fn ped_blocks(view: &View<'_>, cw: usize, path: &Path, a: f64, b: f64, half_w: f64) -> bool {
    view.peds.iter().filter(|p| p.on_crosswalk(cw)).any(|p| {
        let pos = p.pose().point();
        let pp = path.project(pos, a - 3.0, b + 3.0);
        if pp.s < a - 2.5 || pp.s > b + 2.5 {
            return false;
        }
        let n = path.pose_at(pp.s).direction().perp();
        let towards = p.velocity().dot(n) * pp.lat.signum() < 0.0;
        pp.lat.abs() < half_w + 1.8 || towards
    })
}

/// One recorded step.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Step index.
    pub step: usize,
    /// The ego.
    pub ego: EgoState,
    /// Every other body.
    pub bodies: Vec<Body>,
    /// Light statuses of the signalised connectors.
    pub lights: Vec<(LaneId, LightStatus)>,
}

/// The ego: expert, state and the controller executing the expert's plans.
#[derive(Debug)]
pub struct Ego {
    /// The driver.
    pub expert: Expert,
    /// Current state (rear axle).
    pub state: EgoState,
    /// nuPlan's two-stage controller.
    pub controller: TwoStageController,
}

/// The world.
#[derive(Debug)]
pub struct World {
    /// The network.
    pub net: Net,
    /// Current step.
    pub step: usize,
    /// Vehicles and cyclists.
    pub vehicles: Vec<Vehicle>,
    /// Pedestrians.
    pub peds: Vec<Pedestrian>,
    /// The ego.
    pub ego: Ego,
    /// Traffic generation settings.
    pub traffic: TrafficSpec,
    /// Recorded frames, one per step so far (the current one last).
    pub frames: Vec<Frame>,
    pub(crate) rng: Rng,
    pub(crate) next_id: u32,
    pub(crate) spawn_due: Vec<f64>,
    pub(crate) ped_due: Vec<f64>,
    lights: Vec<(SegIdx, LaneId)>,
}

/// The ego's vehicle (nuPlan's Pacifica).
pub const EGO: VehicleParameters = VehicleParameters::pacifica();

impl World {
    /// A world on `net` with the ego in `state` driven by `expert`; no traffic yet (see
    /// [`spawn`]).
    pub fn new(net: Net, expert: Expert, state: EgoState, traffic: TrafficSpec, rng: Rng) -> Self {
        let lights = net
            .index
            .segments
            .iter()
            .enumerate()
            .filter(|(_, s)| s.has_traffic_light)
            .map(|(i, s)| (i, s.id))
            .collect();
        let n_entries = traffic.inflow.len();
        let n_cw = traffic.ped_rates.len();
        Self {
            net,
            step: 0,
            vehicles: Vec::new(),
            peds: Vec::new(),
            ego: Ego { expert, state, controller: TwoStageController::nuplan() },
            traffic,
            frames: Vec::new(),
            rng,
            next_id: 1,
            spawn_due: vec![0.0; n_entries],
            ped_due: vec![0.0; n_cw],
            lights,
        }
    }

    /// World time, s.
    pub fn t(&self) -> f64 {
        self.step as f64 * DT
    }

    /// A fresh track id.
    pub fn new_id(&mut self) -> u32 {
        let id = self.next_id;
        self.next_id += 1;
        id
    }

    /// Every body now: the ego first, then vehicles, then pedestrians.
    pub fn bodies(&self) -> Vec<Body> {
        let e = &self.ego.state;
        let c = EGO.center_pose(e.pose);
        let mut out = vec![Body::new(
            0,
            Who::Ego,
            AgentType::Vehicle,
            c,
            EGO.length,
            EGO.width,
            EGO.height,
            e.pose.direction() * e.vx,
        )];
        for (i, v) in self.vehicles.iter().enumerate().filter(|(_, v)| v.alive) {
            let pose = v.path.pose_at(v.s);
            out.push(Body::new(
                v.id,
                Who::Vehicle(i),
                v.kind.agent_type(),
                pose,
                v.length,
                v.width,
                v.height,
                pose.direction() * v.v,
            ));
        }
        for (i, p) in self.peds.iter().enumerate().filter(|(_, p)| p.alive) {
            out.push(Body::new(
                p.id,
                Who::Ped(i),
                AgentType::Pedestrian,
                p.pose(),
                p.size,
                p.size,
                p.height,
                p.velocity(),
            ));
        }
        out
    }

    /// Light statuses now.
    pub fn light_states(&self) -> Vec<(LaneId, LightStatus)> {
        let t = self.t();
        self.lights
            .iter()
            .map(|&(seg, id)| (id, self.net.light(seg, t).unwrap_or(LightStatus::Unknown)))
            .collect()
    }

    /// Records the current state as a frame.
    pub fn record(&mut self) {
        let mut bodies = self.bodies();
        bodies.remove(0);
        let frame =
            Frame { step: self.step, ego: self.ego.state, bodies, lights: self.light_states() };
        self.frames.push(frame);
    }

    /// Advances one step and checks the new state.
    pub fn step(&mut self) -> Result<(), String> {
        let t = self.t();
        let bodies = self.bodies();
        let ego_s = self.ego.expert.s_rear_axle;
        let ego_v = self.ego.state.vx;
        let (ego_dec, veh_decs, ped_go) = {
            let mut movers: Vec<Mover<'_>> = vec![Mover {
                who: Who::Ego,
                path: &self.ego.expert.path,
                s_front: ego_s + EGO.front_length,
                s_rear: ego_s - EGO.rear_length,
                v: ego_v,
                crossings: &self.ego.expert.crossings,
            }];
            movers.extend(self.vehicles.iter().enumerate().filter(|(_, v)| v.alive).map(
                |(i, v)| Mover {
                    who: Who::Vehicle(i),
                    path: &v.path,
                    s_front: v.front(),
                    s_rear: v.s - v.length / 2.0,
                    v: v.v,
                    crossings: &v.crossings,
                },
            ));
            let view = View {
                net: &self.net,
                t,
                bodies: &bodies,
                movers: &movers,
                peds: &self.peds,
                vehicles: &self.vehicles,
            };
            let ego_dec = self.ego.expert.decide(&view, &self.ego.state);
            let mut leads = Vec::new();
            let veh: Vec<_> = self
                .vehicles
                .iter()
                .enumerate()
                .map(|(i, v)| v.decide(i, &view, &mut leads))
                .collect();
            let peds: Vec<(bool, bool)> = self
                .peds
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let go = p.state == PedState::Waiting && p.may_cross(&view);
                    (go, p.held_by(&self.peds, i, DT))
                })
                .collect();
            (ego_dec, veh, peds)
        };
        let next_us = self.ego.state.timestamp_us + DT_US;
        let mut next = self
            .ego
            .controller
            .step(&self.ego.state, &ego_dec.trajectory, next_us)
            .map_err(|e| format!("controller: {e}"))?;
        // The log carries the physical lateral acceleration v * omega (the bicycle model
        // stores 0, as nuPlan's does).
        next.ay = next.vx * next.angular_velocity;
        self.ego.expert.apply(ego_dec, &next, &self.net);
        self.ego.state = next;
        for (v, d) in self.vehicles.iter_mut().zip(veh_decs) {
            v.apply(d, DT);
        }
        for (p, (go, held)) in self.peds.iter_mut().zip(ped_go) {
            p.advance(go, held, DT);
        }
        self.vehicles.retain(|v| v.alive);
        self.peds.retain(|p| p.alive);
        self.step += 1;
        spawn::spawn_step(self);
        self.check()?;
        self.record();
        Ok(())
    }

    /// Whether no two bodies overlap now (pedestrians included): a t0 requirement.
    pub fn no_overlap(&self) -> bool {
        let bodies = self.bodies();
        (0..bodies.len()).all(|i| (i + 1..bodies.len()).all(|j| !bodies[i].overlaps(&bodies[j])))
    }

    fn describe(&self, b: &Body) -> String {
        let lane = |seg: Option<SegIdx>| seg.map_or(0, |s| self.net.index.segments[s].id);
        let extra = match b.who {
            Who::Ego => {
                let e = &self.ego.expert;
                format!("lane {} s {:.1}", lane(e.current_seg()), e.s_rear_axle)
            }
            Who::Vehicle(i) => {
                let v = &self.vehicles[i];
                let seg = v.path.seg_at(v.s);
                let sg = seg.map(|s| &self.net.index.segments[s]);
                format!(
                    "lane {} {:?} group {:?} light {:?} s {:.1}/{:.1} a {:.2} kind {:?}",
                    lane(seg),
                    sg.map(|s| s.turn_type),
                    seg.and_then(|s| self.net.group[s]),
                    seg.and_then(|s| self.net.light(s, self.t())),
                    v.s,
                    v.path.length(),
                    v.a,
                    v.kind
                )
            }
            Who::Ped(i) => format!("{:?}", self.peds[i].state),
        };
        format!(
            "{:?} {} at ({:.1}, {:.1}) h {:.2} v {:.2} [{extra}]",
            b.agent_type,
            b.id,
            b.pose.x,
            b.pose.y,
            b.pose.heading,
            b.speed()
        )
    }

    /// The checks every state must pass: no overlap between any two bodies (parked cars
    /// included), the ego's corners on the drivable area (0.3 m tolerance, as nuPlan).
    pub fn check(&self) -> Result<(), String> {
        let bodies = self.bodies();
        for i in 0..bodies.len() {
            for j in i + 1..bodies.len() {
                let peds =
                    [&bodies[i], &bodies[j]].iter().all(|b| b.agent_type == AgentType::Pedestrian);
                if !peds && bodies[i].overlaps(&bodies[j]) {
                    return Err(format!(
                        "overlap at step {} of {} and {}",
                        self.step,
                        self.describe(&bodies[i]),
                        self.describe(&bodies[j])
                    ));
                }
            }
        }
        for (ci, c) in EGO.footprint(self.ego.state.pose).into_iter().enumerate() {
            if !on_drivable(&self.net, c) {
                if crate::trace_enabled() {
                    let idx = &self.net.index;
                    let d = |l: Layer| idx.distance_to_layer(l, c, 10.0);
                    eprintln!(
                        "corner {ci} at ({:.2}, {:.2}): lane {:?} connector {:?} area {:?} seg {:?}",
                        c.x,
                        c.y,
                        d(Layer::Lane),
                        d(Layer::LaneConnector),
                        d(Layer::DrivableArea),
                        self.ego
                            .expert
                            .current_seg()
                            .map(|s| (idx.segments[s].id, idx.segments[s].turn_type))
                    );
                }
                let e = &self.ego.expert;
                let off = e.path.project(
                    self.ego.state.pose.point(),
                    e.s_rear_axle - 2.0,
                    e.s_rear_axle + 2.0,
                );
                return Err(format!(
                    "ego corner off the drivable area at step {} (v {:.2}, {:.2} m off its path at s {:.1})",
                    self.step, self.ego.state.vx, off.lat, off.s
                ));
            }
        }
        Ok(())
    }
}

/// nuPlan's drivable-area rule for one corner: inside a lane, connector or drivable polygon,
/// or within 0.3 m of one.
pub fn on_drivable(net: &Net, c: Point) -> bool {
    let idx = &net.index;
    idx.is_drivable(c)
        || [Layer::Lane, Layer::LaneConnector, Layer::DrivableArea]
            .iter()
            .any(|&l| idx.distance_to_layer(l, c, 0.3).is_some_and(|d| d < 0.3))
}
