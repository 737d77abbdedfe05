//! Traffic vehicles and cyclists: IDM along their route's centreline (box centre on the
//! path), with per-driver variation, and simple rules: stop for red (and for yellow when it
//! can), yield at permissive turns and merges, do not enter a junction whose exit is blocked,
//! give way to pedestrians on crosswalks, and optional scripted stops or crawling.

use super::bodies::{Lead, Who, find_leads, idm_accel, idm_desired_gap, travel_time};
use super::net::Net;
use super::path::{Envelope, Path};
use super::{View, conflict_clear, junction_block, ped_blocks};
use crate::rng::Rng;
use soe_scenario::{AgentType, LightStatus, SegIdx, TurnType};

/// A driver's temperament.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Driver {
    /// Desired speed as a fraction of the limit.
    pub v_factor: f64,
    /// Absolute speed cap (cyclists), m/s.
    pub v_cap: f64,
    /// Time headway, s.
    pub headway: f64,
    /// Standstill gap, m.
    pub s0: f64,
    /// Maximum acceleration, m/s^2.
    pub a_max: f64,
    /// Comfortable deceleration, m/s^2.
    pub b_comf: f64,
    /// Hardest braking, m/s^2.
    pub b_max: f64,
    /// Lateral acceleration accepted in curves, m/s^2.
    pub a_lat: f64,
    /// Reaction lag of the acceleration, s.
    pub tau: f64,
    /// Gap accepted at yields, s.
    pub gap: f64,
}

/// What a vehicle is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Passenger car.
    Car,
    /// Van.
    Van,
    /// Truck or bus (longer than 8 m).
    Long,
    /// Bicycle.
    Cyclist,
}

impl Kind {
    /// Box length, width, height.
    pub fn dims(self, rng: &mut Rng) -> (f64, f64, f64) {
        match self {
            Kind::Car => (rng.range(4.2, 5.0), rng.range(1.75, 1.95), rng.range(1.4, 1.7)),
            Kind::Van => (rng.range(5.3, 6.4), rng.range(1.95, 2.1), rng.range(2.0, 2.5)),
            Kind::Long => (rng.range(9.0, 13.5), rng.range(2.45, 2.55), rng.range(3.0, 3.8)),
            Kind::Cyclist => (1.8, 0.65, 1.7),
        }
    }

    /// The recorded type.
    pub fn agent_type(self) -> AgentType {
        if self == Kind::Cyclist { AgentType::Bicycle } else { AgentType::Vehicle }
    }

    /// A random driver for this kind.
    pub fn driver(self, rng: &mut Rng) -> Driver {
        let mut d = Driver {
            v_factor: rng.normal_clamped(0.97, 0.06, 0.85, 1.08),
            v_cap: 40.0,
            headway: rng.range(1.0, 2.0),
            s0: rng.range(1.8, 3.5),
            a_max: rng.range(0.9, 2.0),
            b_comf: rng.range(1.6, 2.8),
            b_max: 6.5,
            a_lat: rng.range(1.8, 3.0),
            tau: rng.range(0.1, 0.5),
            gap: rng.range(1.5, 3.0),
        };
        match self {
            Kind::Long => {
                d.v_factor = rng.range(0.78, 0.95);
                d.a_max = rng.range(0.6, 1.0);
                d.a_lat = rng.range(1.2, 2.0);
                d.b_max = 5.0;
                d.gap += 1.0;
            }
            Kind::Cyclist => {
                d.v_cap = rng.range(3.5, 6.0);
                d.a_max = rng.range(0.6, 1.0);
                d.s0 = 1.5;
                d.b_max = 4.0;
            }
            _ => {}
        }
        d
    }
}

/// A scripted behaviour on top of the driving rules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Script {
    /// None.
    None,
    /// Stop with the front at arc length `at`, wait `dwell` seconds, drive on.
    Stop {
        /// Front position to stop at.
        at: f64,
        /// Seconds to stand.
        dwell: f64,
        /// Time the vehicle came to rest there.
        since: Option<f64>,
        /// Done.
        done: bool,
    },
    /// From world time `from` brake at `decel` to a standstill, wait `dwell` s, drive on
    /// (a driver stopping abruptly, e.g. to turn into a driveway or drop someone off).
    Halt {
        /// Start of the braking, s.
        from: f64,
        /// Deceleration, m/s^2.
        decel: f64,
        /// Seconds to stand.
        dwell: f64,
        /// Time it came to rest.
        since: Option<f64>,
        /// Done.
        done: bool,
    },
    /// Drive at most `v` m/s until world time `until`.
    Crawl {
        /// Speed cap.
        v: f64,
        /// End time, s.
        until: f64,
    },
}

/// A vehicle or cyclist.
#[derive(Debug, Clone)]
pub struct Vehicle {
    /// Track id.
    pub id: u32,
    /// Kind.
    pub kind: Kind,
    /// Box length.
    pub length: f64,
    /// Box width.
    pub width: f64,
    /// Box height.
    pub height: f64,
    /// Route segments.
    pub route: Vec<SegIdx>,
    /// Path of the box centre.
    pub path: Path,
    /// Speed envelope.
    pub env: Envelope,
    /// Crosswalk crossings on the path: (crosswalk, entry s, exit s).
    pub crossings: Vec<(usize, f64, f64)>,
    /// Box-centre arc length.
    pub s: f64,
    /// Speed.
    pub v: f64,
    /// Acceleration.
    pub a: f64,
    /// Temperament.
    pub driver: Driver,
    /// Parked (never moves).
    pub parked: bool,
    /// Still on the map.
    pub alive: bool,
    /// Connectors whose light was passed (or run on yellow): no more light checks.
    pub committed: Vec<SegIdx>,
    /// Connectors whose yield decision is taken.
    pub yielded: Vec<SegIdx>,
    /// Scripted behaviour.
    pub script: Script,
}

/// The outcome of one vehicle's decision.
#[derive(Debug, Clone, Default)]
pub struct VehicleDecision {
    /// Commanded acceleration.
    pub accel: f64,
    /// Connectors whose light no longer matters.
    pub commit: Vec<SegIdx>,
    /// Connectors whose yield is decided.
    pub yielded: Vec<SegIdx>,
    /// New script state.
    pub script: Option<Script>,
    /// A scripted halt overrides the reaction lag (the braking is the script's).
    pub halt: bool,
}

/// Path-level crosswalk crossings of a route path.
pub fn path_crossings(net: &Net, path: &Path) -> Vec<(usize, f64, f64)> {
    let mut out = Vec::new();
    for &(s0, seg) in &path.segs {
        for c in &net.crossings[seg] {
            out.push((c.crosswalk, s0 + c.s_in, s0 + c.s_out));
        }
    }
    out
}

impl Vehicle {
    /// A vehicle on `route` with its box centre at arc length `s`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        net: &Net,
        id: u32,
        kind: Kind,
        dims: (f64, f64, f64),
        route: Vec<SegIdx>,
        s: f64,
        v: f64,
        driver: Driver,
    ) -> Self {
        let lateral = if kind == Kind::Cyclist {
            route.first().map_or(0.0, |&r| -(lane_width(net, r) / 2.0 - 0.75).max(0.0))
        } else {
            0.0
        };
        let path = Path::along(&net.index, &route, lateral);
        let env = Envelope::new(
            &path,
            |seg| (net.limit(seg) * driver.v_factor).min(driver.v_cap),
            driver.a_lat,
            driver.b_comf * 0.6,
        );
        let crossings = path_crossings(net, &path);
        Self {
            id,
            kind,
            length: dims.0,
            width: dims.1,
            height: dims.2,
            route,
            path,
            env,
            crossings,
            s,
            v,
            a: 0.0,
            driver,
            parked: false,
            alive: true,
            committed: Vec::new(),
            yielded: Vec::new(),
            script: Script::None,
        }
    }

    /// Front arc length.
    pub fn front(&self) -> f64 {
        self.s + self.length / 2.0
    }

    /// Decides the acceleration from the current view (does not mutate).
    pub fn decide(&self, me: usize, view: &View<'_>, leads: &mut Vec<Lead>) -> VehicleDecision {
        let mut out = VehicleDecision::default();
        if self.parked || !self.alive {
            return out;
        }
        let net = view.net;
        let d = &self.driver;
        let (v, front) = (self.v, self.front());
        let look = (25.0 + v * 4.0).min(120.0);
        let mut v0 = self.env.at(front);
        if let Script::Crawl { v: vc, until } = self.script {
            if view.t < until {
                v0 = v0.min(vc);
            }
        }
        let center = self.path.pose_at(self.s).point();
        let half = self.width / 2.0 + 0.3;
        find_leads(
            &self.path,
            center,
            self.s,
            front,
            half,
            look,
            view.bodies,
            Who::Vehicle(me),
            leads,
        );
        let mut inter: f64 = 0.0;
        for l in leads.iter() {
            let s_star = idm_desired_gap(v, l.speed, d.s0, d.headway, d.a_max, d.b_comf);
            inter = inter.max((s_star / l.gap.max(0.1)).powi(2));
        }
        let mut stops: Vec<f64> = Vec::new();
        let first = self.path.stretch_at(self.s - self.length / 2.0);
        for k in first..self.path.segs.len() {
            let (c0, c1) = self.path.stretch_range(k);
            if c0 > front + look {
                break;
            }
            let seg = self.path.segs[k].1;
            let dist = c0 - front;
            let mut stop_here = false;
            let mut wait_at = c0 - 0.5;
            if !self.committed.contains(&seg) {
                if let Some(status) = net.light(seg, view.t) {
                    if dist < -0.3 && (status != LightStatus::Red || dist < -3.0) {
                        out.commit.push(seg);
                    } else if dist < -0.3 {
                        // Crept over the line at red: hold here.
                        stop_here = true;
                        wait_at = front - 0.3;
                    } else {
                        match status {
                            LightStatus::Red => stop_here = true,
                            LightStatus::Yellow if dist > v * v / (2.0 * 2.5) + 0.5 * v => {
                                stop_here = true
                            }
                            LightStatus::Yellow => out.commit.push(seg),
                            _ => {}
                        }
                    }
                }
            }
            // Entry only into a junction no conflicting driver is still clearing.
            if !stop_here
                && net.in_junction[seg]
                && dist > 0.0
                && junction_block(view, Who::Vehicle(me), seg, front - c0).is_some()
            {
                stop_here = true;
            }
            // Yield at permissive turns and merges; decided for good only once the vehicle
            // could no longer stop before the conflict.
            let yielding: Vec<_> =
                net.conflicts[seg].iter().filter(|c| c.yields).copied().collect();
            if !stop_here && !yielding.is_empty() && !self.yielded.contains(&seg) {
                let s_in = yielding.iter().map(|c| c.s_in).fold(f64::INFINITY, f64::min);
                let wait = c0 + (s_in - 1.5).max(-0.5);
                if front > c0 + s_in + 0.3 {
                    out.yielded.push(seg);
                } else {
                    let s_out = yielding.iter().map(|c| c.s_out).fold(0.0, f64::max);
                    let t_clear =
                        travel_time(c0 + s_out + self.length - front, v, d.a_max.min(1.5), 8.0);
                    if !conflict_clear(view, Who::Vehicle(me), &yielding, t_clear, d.gap) {
                        stop_here = true;
                        wait_at = wait.max(front - 0.3);
                    } else if v > 2.0 && wait - front < v * v / (2.0 * d.b_comf) {
                        out.yielded.push(seg);
                    }
                }
            }
            // Do not enter a junction whose exit is blocked.
            if !stop_here && net.in_junction[seg] && dist > 0.0 {
                let blocked = leads
                    .iter()
                    .any(|l| l.speed < 1.5 && l.s > c1 - 2.0 && l.s < c1 + self.length + 1.5);
                if blocked {
                    stop_here = true;
                    wait_at = c0 - 0.5;
                }
            }
            if stop_here {
                stops.push(wait_at);
                break;
            }
            // Only the next connector matters; later ones are decided on the way.
            if net.index.segments[seg].is_connector {
                break;
            }
        }
        for &(cw, a, b) in &self.crossings {
            if b < self.s - self.length / 2.0 || a - front > look {
                continue;
            }
            if front < a - 0.3 && ped_blocks(view, cw, &self.path, a, b, self.width / 2.0) {
                stops.push(a - 1.0);
            }
        }
        if let Script::Stop { at, dwell, since, done } = self.script {
            if !done {
                if front < at + 0.5 {
                    stops.push(at);
                }
                let resting = v < 0.05 && front > at - 2.0;
                let since = match (since, resting) {
                    (None, true) => Some(view.t),
                    (s, _) => s,
                };
                let done = since.is_some_and(|t| view.t - t >= dwell);
                out.script = Some(Script::Stop { at, dwell, since, done });
            }
        }
        let mut forced: Option<f64> = None;
        if let Script::Halt { from, decel, dwell, since, done } = self.script {
            if !done && view.t >= from {
                if v > 0.0 {
                    forced = Some(-decel);
                }
                let since = match (since, v <= 0.0) {
                    (None, true) => Some(view.t),
                    (s, _) => s,
                };
                let done = since.is_some_and(|t| view.t - t >= dwell);
                if !done && v <= 0.0 {
                    forced = Some(0.0);
                }
                out.script = Some(Script::Halt { from, decel, dwell, since, done });
            }
        }
        for s in stops {
            let gap = (s + d.s0 - front).max(0.05);
            let s_star = idm_desired_gap(v, 0.0, d.s0, 0.6, d.a_max, d.b_comf);
            inter = inter.max((s_star / gap).powi(2));
        }
        out.accel = idm_accel(v, v0, d.a_max, inter).clamp(-d.b_max, d.a_max);
        if let Some(f) = forced {
            out.accel = out.accel.min(f);
            out.halt = true;
        }
        out
    }

    /// Applies a decision: lagged acceleration, then the kinematics over `dt`.
    pub fn apply(&mut self, dec: VehicleDecision, dt: f64) {
        self.committed.extend(dec.commit);
        self.yielded.extend(dec.yielded);
        if let Some(s) = dec.script {
            self.script = s;
        }
        if self.parked || !self.alive {
            return;
        }
        let cmd = dec.accel;
        self.a = if dec.halt || (cmd < -2.5 && cmd < self.a) {
            cmd
        } else {
            self.a + (cmd - self.a) * dt / (self.driver.tau + dt)
        };
        let v1 = (self.v + self.a * dt).max(0.0);
        self.s += 0.5 * (self.v + v1) * dt;
        if v1 == 0.0 {
            self.a = self.a.max(0.0);
        }
        self.v = v1;
        if self.s > self.path.length() - self.length / 2.0 {
            self.alive = false;
        }
    }
}

/// The width of a segment's lane at its start.
pub fn lane_width(net: &Net, seg: SegIdx) -> f64 {
    let s = &net.index.segments[seg];
    let n = s.polygon.len();
    if n < 4 {
        return 3.5;
    }
    // Left boundary first vertex and right boundary first vertex (the polygon's last).
    s.polygon[0].distance(s.polygon[n - 1])
}

/// Turn preferences of a random route: weights of straight, left, right.
pub type TurnWeights = [f64; 3];

/// A random route from `start` following successors (by turn weights at junctions) until
/// the map ends.
pub fn random_route(net: &Net, start: SegIdx, rng: &mut Rng, weights: TurnWeights) -> Vec<SegIdx> {
    let mut route = vec![start];
    while route.len() < 16 {
        let Some(&last) = route.last() else { break };
        let succ = &net.index.segments[last].successors;
        if succ.is_empty() {
            break;
        }
        let w: Vec<f64> = succ
            .iter()
            .map(|&s| match net.index.segments[s].turn_type {
                _ if !net.index.segments[s].is_connector => 1.0,
                TurnType::Straight => weights[0],
                TurnType::Left => weights[1],
                TurnType::Right => weights[2],
                _ => 0.1,
            })
            .collect();
        route.push(succ[rng.weighted(&w)]);
    }
    route
}
