//! `no_ego_at_fault_collisions` (`no_ego_at_fault_collisions.py`, `collision_utils.py`).
//!
//! The ego footprint and every tracked box are oriented boxes (soe_scenario::shapes); a pair
//! is tested only when the centre distance is below the devkit's over-approximating radius.
//! A track collides at most once (it is excluded afterwards, also from TTC). The collision
//! type is decided at the first contact; whether it is at fault depends on the type and, for
//! lateral contacts, on whether the ego was inside one lane or connected lanes (`in_lane`,
//! from the corner routes), the only map fact this metric needs.

use crate::config::CollisionConfig;
use crate::stats::{StatType, Statistic};
use serde::{Deserialize, Serialize};
use soe_scenario::shapes::ConvexShape;
use soe_scenario::{AgentType, EgoState, ObservedAgent, Point, Pose, VehicleParameters};

/// The collision types of interest (`CollisionType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum CollisionType {
    /// The ego was (almost) stopped: never at fault.
    StoppedEgo,
    /// The other party was a static object or (almost) stopped: always at fault.
    StoppedTrack,
    /// Both moving, the ego's front bumper hit: always at fault.
    ActiveFront,
    /// Both moving, the track came from behind: never at fault.
    ActiveRear,
    /// Both moving, a side contact: at fault when the ego was not inside its lane(s).
    ActiveLateral,
}

/// The devkit's collision groups.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollisionGroup {
    /// Pedestrians and bicycles.
    Vru,
    /// Vehicles.
    Vehicle,
    /// Traffic cones, barriers, construction-zone signs, generic objects.
    Object,
}

impl CollisionGroup {
    /// The group of an agent type.
    pub fn of(t: AgentType) -> Self {
        match t {
            AgentType::Pedestrian | AgentType::Bicycle => Self::Vru,
            AgentType::Vehicle => Self::Vehicle,
            AgentType::TrafficCone
            | AgentType::Barrier
            | AgentType::CzoneSign
            | AgentType::GenericObject => Self::Object,
        }
    }
}

/// One collision (first contact with a track).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CollisionRecord {
    /// Sample index in the history.
    pub sample: usize,
    /// Time stamp, microseconds.
    pub timestamp_us: i64,
    /// The other party.
    pub track_id: u32,
    /// Its type.
    pub agent_type: AgentType,
    /// Collision type.
    pub collision_type: CollisionType,
    /// Ego delta-v, m/s (the devkit's "collision energy").
    pub energy: f64,
    /// Whether it counts against the ego.
    pub at_fault: bool,
}

/// The metric's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CollisionResult {
    /// Every collision, in history order.
    pub collisions: Vec<CollisionRecord>,
    /// At-fault collisions, all groups.
    pub n_at_fault: usize,
    /// At-fault collisions with VRUs.
    pub n_vru: usize,
    /// At-fault collisions with vehicles.
    pub n_vehicle: usize,
    /// At-fault collisions with objects.
    pub n_object: usize,
    /// Per sample: an at-fault collision happened there (TTC is 0 then).
    pub at_fault_at: Vec<bool>,
    /// The score: 1 without at-fault collisions, else the product of the group scores.
    pub score: f64,
}

impl CollisionResult {
    /// Energies of the at-fault collisions of one group.
    pub fn energies(&self, g: CollisionGroup) -> Vec<f64> {
        self.collisions
            .iter()
            .filter(|c| c.at_fault && CollisionGroup::of(c.agent_type) == g)
            .map(|c| c.energy)
            .collect()
    }

    /// The devkit's statistics: BOOLEAN, COUNT all / VRU / vehicle / object, then MAX, MIN,
    /// MEAN energy for each group that has at-fault collisions.
    pub fn statistics(&self) -> Vec<Statistic> {
        let mut s = vec![
            Statistic::boolean(self.n_at_fault == 0),
            Statistic::count(self.n_at_fault),
            Statistic::count(self.n_vru),
            Statistic::count(self.n_vehicle),
            Statistic::count(self.n_object),
        ];
        for g in [CollisionGroup::Vru, CollisionGroup::Vehicle, CollisionGroup::Object] {
            let e = self.energies(g);
            if !e.is_empty() {
                s.push(Statistic::new(StatType::Max, e.iter().copied().fold(f64::NAN, f64::max)));
                s.push(Statistic::new(StatType::Min, e.iter().copied().fold(f64::NAN, f64::min)));
                s.push(Statistic::new(StatType::Mean, crate::stats::mean(&e)));
            }
        }
        s
    }
}

/// The track's speed as the devkit sees it: |v| for agents, 0 for static objects.
pub fn track_speed(a: &ObservedAgent) -> f64 {
    if a.agent_type.is_agent() { a.speed() } else { 0.0 }
}

/// `get_agent_relative_angle`: the angle between the ego heading and the direction from the
/// ego reference point to the agent centre (NaN when they coincide, as in numpy).
pub fn relative_angle(ego: Pose, agent: Point) -> f64 {
    let (vx, vy) = (agent.x - ego.x, agent.y - ego.y);
    let n = vx.hypot(vy);
    let (c, s) = (ego.heading.cos(), ego.heading.sin());
    (c * (vx / n) + s * (vy / n)).acos()
}

/// The devkit's over-approximating circle test (`collision_by_radius_check`): centre distance
/// below the mean of the two diagonals. Far pairs are rejected first without `hypot` (the
/// diagonal is at most `w + l`), which leaves every decision unchanged.
pub fn radius_check(c1: Point, l1: f64, w1: f64, c2: Point, l2: f64, w2: f64) -> bool {
    let (dx, dy) = (c1.x - c2.x, c1.y - c2.y);
    let ub = (l1 + w1 + l2 + w2) / 2.0;
    if dx * dx + dy * dy > ub * ub * (1.0 + 1e-9) {
        return false;
    }
    dx.hypot(dy) < (w1.hypot(l1) + w2.hypot(l2)) / 2.0
}

/// Which side of an angle threshold a track lies, decided from the cosine of the relative
/// angle (cheap) and, within 1e-9 of the threshold's cosine or for a coincident point, from the
/// exact `acos` the devkit uses.
#[derive(Debug, Clone, Copy)]
pub struct RelativeDirection {
    ego: Pose,
    agent: Point,
    cos: Option<f64>,
}

impl RelativeDirection {
    /// The direction from the ego reference pose to `agent`; `dir` is the ego's unit heading.
    pub fn new(ego: Pose, dir: Point, agent: Point) -> Self {
        let (vx, vy) = (agent.x - ego.x, agent.y - ego.y);
        let n2 = vx * vx + vy * vy;
        let cos = (n2 > 0.0 && n2.is_finite()).then(|| (dir.x * vx + dir.y * vy) / n2.sqrt());
        Self { ego, agent, cos }
    }

    fn side(&self, deg: f64) -> Option<bool> {
        let c = self.cos?;
        let t = deg.to_radians().cos();
        if c > t + 1e-9 {
            Some(true)
        } else if c < t - 1e-9 {
            Some(false)
        } else {
            None
        }
    }

    /// `relative_angle < deg` (`is_agent_ahead`).
    pub fn below(&self, deg: f64) -> bool {
        self.side(deg).unwrap_or_else(|| relative_angle(self.ego, self.agent) < deg.to_radians())
    }

    /// `relative_angle > deg` (`is_agent_behind`).
    pub fn above(&self, deg: f64) -> bool {
        match self.side(deg) {
            Some(b) => !b,
            None => relative_angle(self.ego, self.agent) > deg.to_radians(),
        }
    }
}

/// `ego_delta_v_collision` with the devkit's masses.
pub fn collision_energy(ego: &EgoState, a: &ObservedAgent, cfg: &CollisionConfig) -> f64 {
    let ratio = cfg.agent_mass / (cfg.agent_mass + cfg.ego_mass);
    let (se, so) = (ego.speed(), track_speed(a));
    let sum = se.powi(2) + so.powi(2);
    let cos_term = 2.0 * se * so * (ego.pose.heading - a.pose.heading).cos();
    ratio * (sum - cos_term).sqrt()
}

fn collision_type(
    ego: &EgoState,
    vehicle: &VehicleParameters,
    a: &ObservedAgent,
    a_box: &ConvexShape,
    cfg: &CollisionConfig,
) -> CollisionType {
    if ego.speed() <= cfg.stopped_speed {
        return CollisionType::StoppedEgo;
    }
    if !a.agent_type.is_agent() || a.speed() <= cfg.stopped_speed {
        return CollisionType::StoppedTrack;
    }
    if relative_angle(ego.pose, a.pose.point()) > cfg.behind_angle_deg.to_radians() {
        return CollisionType::ActiveRear;
    }
    let k = vehicle.footprint(ego.pose);
    if a_box.intersects_segment(k[0], k[3]) {
        return CollisionType::ActiveFront;
    }
    CollisionType::ActiveLateral
}

/// `no_ego_at_fault_collisions` over a history: ego states (rear axle) of `vehicle` (the
/// SimLog's), the observed agents per sample and the in-lane flag per sample.
pub fn no_ego_at_fault_collisions<A: AsRef<[ObservedAgent]>>(
    ego: &[EgoState],
    vehicle: &VehicleParameters,
    agents: &[A],
    in_lane: &[bool],
    cfg: &CollisionConfig,
) -> CollisionResult {
    let mut collided: Vec<u32> = Vec::new();
    let mut collisions = Vec::new();
    let mut at_fault_at = vec![false; ego.len()];
    let (el, ew) = (vehicle.length, vehicle.width);
    for (i, (e, obs)) in ego.iter().zip(agents).enumerate() {
        let centre = vehicle.center_pose(e.pose);
        let mut ego_box: Option<ConvexShape> = None;
        for a in obs.as_ref() {
            if collided.contains(&a.track_id)
                || !radius_check(centre.point(), el, ew, a.pose.point(), a.length, a.width)
            {
                continue;
            }
            let eb = match &ego_box {
                Some(b) => b,
                None => match ConvexShape::oriented_box(centre, el, ew) {
                    Some(b) => ego_box.insert(b),
                    None => continue,
                },
            };
            let Some(ab) = ConvexShape::oriented_box(a.pose, a.length, a.width) else {
                continue;
            };
            if !eb.intersects(&ab) {
                continue;
            }
            collided.push(a.track_id);
            let ct = collision_type(e, vehicle, a, &ab, cfg);
            let lane_ok = in_lane.get(i).copied().unwrap_or(false);
            let at_fault = matches!(ct, CollisionType::ActiveFront | CollisionType::StoppedTrack)
                || (ct == CollisionType::ActiveLateral && !lane_ok);
            if at_fault {
                at_fault_at[i] = true;
            }
            collisions.push(CollisionRecord {
                sample: i,
                timestamp_us: e.timestamp_us,
                track_id: a.track_id,
                agent_type: a.agent_type,
                collision_type: ct,
                energy: collision_energy(e, a, cfg),
                at_fault,
            });
        }
    }
    let count = |g: CollisionGroup| {
        collisions.iter().filter(|c| c.at_fault && CollisionGroup::of(c.agent_type) == g).count()
    };
    let (n_vru, n_vehicle, n_object) =
        (count(CollisionGroup::Vru), count(CollisionGroup::Vehicle), count(CollisionGroup::Object));
    let n_at_fault = collisions.iter().filter(|c| c.at_fault).count();
    let group = |n: usize, thr: u32| (1.0 - n as f64 / (thr as f64 + 1.0)).max(0.0);
    let score = if n_at_fault == 0 {
        1.0
    } else {
        group(n_vru, cfg.max_violation_vru)
            * group(n_vehicle, cfg.max_violation_vehicle)
            * group(n_object, cfg.max_violation_object)
    };
    CollisionResult { collisions, n_at_fault, n_vru, n_vehicle, n_object, at_fault_at, score }
}
