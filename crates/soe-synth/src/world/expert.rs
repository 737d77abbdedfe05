//! The expert: a privileged rule-based driver. It knows the signal plan ahead of time, the
//! routes of the other drivers and whether they will go first, and plans an 8 s trajectory
//! every step (IDM along its route with preview of curves, limits, lights, yields and
//! crosswalks, jerk-limited), which nuPlan's two-stage controller then executes, so the
//! recorded log has exactly the dynamics the simulator's controller produces.
//!
//! Its style (desired speed, gaps, comfort limits, lane-change timing) is drawn per scenario,
//! which is what makes demonstrations differ like human drivers do.

use crate::rng::Rng;
use crate::world::bodies::{Lead, Who, find_leads, idm_accel, idm_desired_gap, travel_time};
use crate::world::net::Net;
use crate::world::path::{Envelope, Path};
use crate::world::vehicles::path_crossings;
use crate::world::{DT, DT_US, EGO, View, conflict_clear, junction_block, ped_blocks};
use soe_scenario::geometry::Point;
use soe_scenario::{EgoState, LightStatus, SegIdx, Trajectory, TrajectoryPoint};

/// Planned steps (8 s at 0.1 s).
pub const PLAN_STEPS: usize = 80;

/// A driving style, drawn per scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpertStyle {
    /// Fraction of the speed limit aimed at (< 1: the expert never speeds).
    pub speed_factor: f64,
    /// Time headway, s.
    pub headway: f64,
    /// Standstill gap, m.
    pub min_gap: f64,
    /// Preferred acceleration, m/s^2.
    pub a_max: f64,
    /// Comfortable deceleration, m/s^2.
    pub b_comf: f64,
    /// Lateral acceleration accepted in curves, m/s^2.
    pub a_lat: f64,
    /// Jerk limit of the plan, m/s^3.
    pub jerk: f64,
    /// Front bumper to stop line when stopping, m.
    pub stop_margin: f64,
    /// Duration of a lane change, s.
    pub lc_duration: f64,
    /// Hesitation before a lane change once the gap is there, s.
    pub lc_delay: f64,
    /// Gap accepted when yielding, s.
    pub yield_gap: f64,
    /// Extra distance kept before a crosswalk in use, m.
    pub ped_margin: f64,
}

impl ExpertStyle {
    /// A random human-like style.
    pub fn draw(rng: &mut Rng) -> Self {
        Self {
            speed_factor: rng.range(0.88, 0.985),
            headway: rng.range(1.0, 1.8),
            min_gap: rng.range(3.0, 4.0),
            a_max: rng.range(0.9, 1.7),
            b_comf: rng.range(1.6, 2.4),
            a_lat: rng.range(1.6, 2.5),
            jerk: rng.range(1.6, 2.8),
            stop_margin: rng.range(0.8, 2.2),
            lc_duration: rng.range(3.8, 6.0),
            lc_delay: rng.range(0.0, 2.5),
            yield_gap: rng.range(3.0, 4.2),
            ped_margin: rng.range(0.5, 2.0),
        }
    }
}

/// A lane change the scenario asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneChangeRequest {
    /// Towards the left neighbour (else the right).
    pub left: bool,
    /// Not before this world time, s.
    pub earliest_t: f64,
}

/// The expert.
#[derive(Debug, Clone)]
pub struct Expert {
    /// Style.
    pub style: ExpertStyle,
    /// Route path (rear-axle reference).
    pub path: Path,
    /// Speed envelope on it.
    pub env: Envelope,
    /// Crosswalk crossings on it.
    pub crossings: Vec<(usize, f64, f64)>,
    /// Rear-axle arc length on the path.
    pub s_rear_axle: f64,
    /// Connectors whose light no longer matters.
    pub committed: Vec<SegIdx>,
    /// Connectors whose yield is decided.
    pub yielded: Vec<SegIdx>,
    /// A pending lane change.
    pub lane_change: Option<LaneChangeRequest>,
    /// Time the gap for the pending lane change opened.
    pub lc_ready_since: Option<f64>,
    /// World time the lane change started.
    pub lc_started: Option<f64>,
    /// Segments driven before the current path began.
    pub driven: Vec<SegIdx>,
    /// The last step's stop reasons (traces).
    pub why: String,
}

/// One step's decision.
#[derive(Debug, Clone)]
pub struct ExpertDecision {
    /// The plan handed to the controller.
    pub trajectory: Trajectory,
    /// Lights passed.
    pub commit: Vec<SegIdx>,
    /// Yields decided.
    pub yielded: Vec<SegIdx>,
    /// A new path (a lane change began this step).
    pub new_path: Option<Path>,
    /// Lane-change readiness.
    pub lc_ready_since: Option<f64>,
    /// World time.
    pub t: f64,
    /// Why the plan stops, if it does (for traces).
    pub why: Vec<&'static str>,
}

fn lc_trace(t: f64, why: &str) {
    if crate::trace_enabled() && (t * 10.0).round() as i64 % 10 == 0 {
        eprintln!("lane change at {t:.1}: {why}");
    }
}

/// Half width of the expert's corridor: the ego's half width and a margin, m.
const HALF_CORRIDOR: f64 = 1.1485 + 0.35;

impl Expert {
    /// An expert driving `route` with its rear axle at arc length `s` of the route path.
    pub fn new(net: &Net, route: &[SegIdx], style: ExpertStyle, s: f64) -> Self {
        let path = Path::along(&net.index, route, 0.0);
        let mut e = Self {
            style,
            env: Envelope::default(),
            crossings: Vec::new(),
            path,
            s_rear_axle: s,
            committed: vec![],
            yielded: vec![],
            lane_change: None,
            lc_ready_since: None,
            lc_started: None,
            driven: vec![],
            why: String::new(),
        };
        e.refresh(net);
        e
    }

    fn refresh(&mut self, net: &Net) {
        let f = self.style.speed_factor;
        self.env = Envelope::new(
            &self.path,
            |seg| net.limit(seg) * f,
            self.style.a_lat,
            0.55 * self.style.b_comf,
        );
        self.crossings = path_crossings(net, &self.path);
    }

    /// The segment under the rear axle.
    pub fn current_seg(&self) -> Option<SegIdx> {
        self.path.seg_at(self.s_rear_axle)
    }

    /// The lanes driven and still to drive.
    pub fn full_route(&self) -> Vec<SegIdx> {
        let mut r = self.driven.clone();
        for &(_, s) in &self.path.segs {
            if r.last() != Some(&s) {
                r.push(s);
            }
        }
        r
    }

    fn lane_change_path(&self, view: &View<'_>, s: f64, v: f64, center: Point) -> Option<Path> {
        let req = self.lane_change?;
        let net = view.net;
        if view.t < req.earliest_t {
            return None;
        }
        let cur = self.path.seg_at(s)?;
        let seg = &net.index.segments[cur];
        let target = if req.left { seg.left_neighbor } else { seg.right_neighbor }?;
        // The target lane and its continuation along the same road.
        let mut chain = vec![target];
        while chain.len() < 12 {
            let Some(&last) = chain.last() else { break };
            let Some(&n) = net.index.segments[last].successors.first() else { break };
            chain.push(n);
        }
        let tpath = Path::along(&net.index, &chain, 0.0);
        let here = tpath.project(self.path.pose_at(s).point(), 0.0, tpath.length());
        let span = (v * self.style.lc_duration).clamp(22.0, 90.0);
        if tpath.length() - here.s < span + 30.0 {
            lc_trace(view.t, "target lane too short");
            return None;
        }
        // Gaps in the target lane (privileged: exact positions and speeds).
        for b in view.bodies.iter().filter(|b| b.who != Who::Ego) {
            let p = tpath.project(b.pose.point(), (here.s - 80.0).max(0.0), here.s + span + 80.0);
            if p.lat.abs() > 2.2 {
                continue;
            }
            let rel = p.s - here.s; // box centre relative to the ego's rear axle
            let v_b = b.speed();
            if rel > 0.0 {
                let gap = rel - b.length / 2.0 - EGO.front_length;
                let need = self.style.min_gap + v * 0.7 + (v - v_b).max(0.0) * 3.0;
                if gap < need.max(6.0) {
                    lc_trace(view.t, &format!("front gap {gap:.1} < {need:.1}"));
                    return None;
                }
            } else {
                let gap = -rel - b.length / 2.0 - EGO.rear_length;
                // Room for the follower to react (0.5 s) and close the speed difference at
                // a moderate 2.5 m/s^2 (privileged: its speed is known exactly).
                let dv = (v_b - v).max(0.0);
                let need = 4.0 + v_b * 0.5 + dv * dv / (2.0 * 2.5);
                if gap < need {
                    lc_trace(view.t, &format!("rear gap {gap:.1} < {need:.1} (v {v_b:.1})"));
                    return None;
                }
            }
        }
        let _ = center;
        // Blend from the current path onto the target lane with a quintic lateral shift.
        let offset = -here.lat; // target centreline relative to the current point
        let n = (span / 1.0).ceil() as usize;
        let mut pts = Vec::with_capacity(n + 64);
        for i in 0..=n {
            let u = i as f64 / n as f64;
            let p = self.path.pose_at(s + u * span);
            let k = crate::maps::geom::smooth5(u);
            pts.push(p.point() + p.direction().perp() * (offset * k));
        }
        let end = tpath.project(pts[n], here.s, here.s + span + 20.0).s;
        let mut segs = vec![(0.0, cur), (span / 2.0, target)];
        for (i, &(s0, sg)) in tpath.segs.iter().enumerate() {
            let (_, s1) = tpath.stretch_range(i);
            if s1 > end + 1.0 && s0 > here.s {
                segs.push((span + (s0 - end), sg));
            }
        }
        for (p, c) in tpath.pts.iter().zip(&tpath.cum) {
            if *c > end + 0.5 {
                pts.push(*p);
            }
        }
        segs.dedup_by(|a, b| a.1 == b.1);
        Some(Path::new(pts, segs))
    }

    /// Decides this step's plan (does not mutate; see [`Expert::apply`]).
    pub fn decide(&self, view: &View<'_>, ego: &EgoState) -> ExpertDecision {
        let net = view.net;
        let st = &self.style;
        let s_hint = self.s_rear_axle;
        let mut s = self.path.project(ego.pose.point(), s_hint - 3.0, s_hint + 6.0).s;
        let v = ego.vx.max(0.0);
        let center = EGO.center_pose(ego.pose).point();
        let mut lc_ready = self.lc_ready_since;
        let mut new_path = None;
        if self.lane_change.is_some() && self.lc_started.is_none() {
            match self.lane_change_path(view, s, v, center) {
                Some(p) => {
                    let since = *lc_ready.get_or_insert(view.t);
                    if view.t - since >= st.lc_delay {
                        new_path = Some(p);
                    }
                }
                None => lc_ready = None,
            }
        }
        let mut env_new = None;
        if let Some(p) = &new_path {
            s = 0.0;
            let f = st.speed_factor;
            env_new = Some(Envelope::new(p, |seg| net.limit(seg) * f, st.a_lat, 0.55 * st.b_comf));
        }
        let path = new_path.as_ref().unwrap_or(&self.path);
        let env = env_new.as_ref().unwrap_or(&self.env);
        let crossings_new;
        let crossings = match &new_path {
            Some(p) => {
                crossings_new = path_crossings(net, p);
                &crossings_new
            }
            None => &self.crossings,
        };
        let front = s + EGO.front_length;
        let look = (40.0 + v * 6.0).min(150.0);
        let mut leads: Vec<Lead> = Vec::new();
        find_leads(
            path,
            center,
            s + EGO.rear_axle_to_center(),
            front,
            HALF_CORRIDOR,
            look,
            view.bodies,
            Who::Ego,
            &mut leads,
        );
        let mut stops: Vec<f64> = Vec::new();
        let mut commit = Vec::new();
        let mut yielded = Vec::new();
        let mut why: Vec<&'static str> = Vec::new();
        let first = path.stretch_at(s - EGO.rear_length);
        for k in first..path.segs.len() {
            let (c0, c1) = path.stretch_range(k);
            if c0 > front + look {
                break;
            }
            let seg = path.segs[k].1;
            let dist = c0 - front;
            let mut stop_at: Option<f64> = None;
            if !self.committed.contains(&seg) {
                if let (Some(status), Some(g)) = (net.light(seg, view.t), net.group[seg]) {
                    let line = c0 - 0.5 - st.stop_margin;
                    let need_b = v * v / (2.0 * (line - front).max(0.5));
                    let t_arr = travel_time(dist, v, st.a_max, v.max(8.0));
                    let can_stop = need_b <= st.b_comf * 1.4;
                    if dist < -0.3 {
                        commit.push(seg);
                    } else {
                        let go = match status {
                            LightStatus::Red => false,
                            LightStatus::Yellow => !can_stop && need_b > 3.2,
                            _ => t_arr + 1.0 < net.plan.until_red(g, view.t) || !can_stop,
                        };
                        if !go {
                            why.push("light");
                            stop_at = Some(line);
                        } else if dist < v * v / (2.0 * st.b_comf) + 2.0 {
                            commit.push(seg);
                        }
                    }
                }
            }
            if stop_at.is_none()
                && net.in_junction[seg]
                && dist > 0.0
                && junction_block(view, Who::Ego, seg, front - c0).is_some()
            {
                why.push("junction busy");
                stop_at = Some(c0 - 0.5 - st.stop_margin);
            }
            let yielding: Vec<_> =
                net.conflicts[seg].iter().filter(|c| c.yields).copied().collect();
            if stop_at.is_none() && !yielding.is_empty() && !self.yielded.contains(&seg) {
                let s_in = yielding.iter().map(|c| c.s_in).fold(f64::INFINITY, f64::min);
                let wait_at = c0 + (s_in - 1.5).max(-0.5 - st.stop_margin);
                if front > c0 + s_in + 0.3 {
                    yielded.push(seg);
                } else {
                    let s_out = yielding.iter().map(|c| c.s_out).fold(0.0, f64::max);
                    let t_clear =
                        travel_time(c0 + s_out + EGO.length - front, v, st.a_max.min(1.5), 8.0);
                    if !conflict_clear(view, Who::Ego, &yielding, t_clear, st.yield_gap) {
                        why.push("yield");
                        stop_at = Some(wait_at.max(front - 0.3));
                    } else if v > 2.0 && wait_at - front < v * v / (2.0 * st.b_comf) {
                        yielded.push(seg);
                    }
                }
            }
            // Defensive: drivers already in a conflicting connector that will be there first.
            if stop_at.is_none() {
                for cf in net.conflicts[seg].iter().filter(|c| !c.yields) {
                    let entry = c0 + cf.s_in;
                    if front > entry - 0.5 {
                        continue;
                    }
                    let my_in = travel_time(entry - front, v, st.a_max, v.max(8.0));
                    let my_out =
                        travel_time(c0 + cf.s_out + EGO.length - front, v, st.a_max, v.max(8.0));
                    let threat = view.movers.iter().filter(|m| m.who != Who::Ego).any(|m| {
                        let Some(&(o0, _)) = m
                            .path
                            .segs
                            .iter()
                            .find(|&&(o0, sg)| sg == cf.other && o0 + cf.o_out > m.s_rear)
                        else {
                            return false;
                        };
                        if m.s_front < o0 - 1.0 || m.s_rear > o0 + cf.o_out {
                            return false;
                        }
                        // Privileged: a driver standing at its stop line (a red light) or at
                        // its yield line for this very conflict waits; fearing it would
                        // deadlock both. Once it moves the timing test below applies.
                        let they_yield = net.yields_to(cf.other, seg);
                        let waiting =
                            m.s_front < o0 + 0.5 || (they_yield && m.s_front < o0 + cf.o_in - 0.3);
                        if m.v < 0.5 && waiting {
                            return false;
                        }
                        let len = m.s_front - m.s_rear;
                        let m_in = travel_time(o0 + cf.o_in - m.s_front, m.v, 1.5, m.v.max(10.0));
                        let m_out = m_in + (cf.o_out - cf.o_in + len) / m.v.max(1.5);
                        my_in < m_out + 1.0 && m_in < my_out + 1.0
                    });
                    if threat {
                        why.push("threat");
                        stop_at = Some(entry - 2.0);
                        break;
                    }
                }
            }
            if stop_at.is_none() && net.in_junction[seg] && dist > 0.0 {
                let blocked = leads
                    .iter()
                    .any(|l| l.speed < 2.0 && l.s > c1 - 3.0 && l.s < c1 + EGO.length + 2.0);
                if blocked {
                    why.push("exit blocked");
                    stop_at = Some(c0 - 0.5 - st.stop_margin);
                }
            }
            if let Some(x) = stop_at {
                stops.push(x);
                break;
            }
            if net.index.segments[seg].is_connector {
                break;
            }
        }
        for &(cw, a, b) in crossings {
            if b < s - EGO.rear_length || a - front > look {
                continue;
            }
            if front < a - 0.3 && ped_blocks(view, cw, path, a, b, EGO.width / 2.0) {
                why.push("pedestrian");
                stops.push(a - 1.0 - st.ped_margin);
            }
        }
        if path.length() - front < look {
            stops.push(path.length() - 3.0);
        }
        // Privileged: the leads' current accelerations, to predict their braking.
        let lead_acc: Vec<f64> = leads
            .iter()
            .map(|l| match l.who {
                Who::Vehicle(i) => view.vehicles.get(i).map_or(0.0, |v| v.a.min(0.0)),
                _ => 0.0,
            })
            .collect();
        let trajectory = self.unroll(path, env, ego, s, &leads, &lead_acc, &stops);
        ExpertDecision {
            trajectory,
            commit,
            yielded,
            new_path,
            lc_ready_since: lc_ready,
            t: view.t,
            why,
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn unroll(
        &self,
        path: &Path,
        env: &Envelope,
        ego: &EgoState,
        s: f64,
        leads: &[Lead],
        lead_acc: &[f64],
        stops: &[f64],
    ) -> Trajectory {
        let st = &self.style;
        let front0 = s + EGO.front_length;
        let (mut sf, mut v, mut a) = (front0, ego.vx.max(0.0), ego.ax);
        // Plan from halfway between the ego and its path, fading back onto the path within
        // about 1.5 s: the LQR always sees part of the error (no drift) but never all of it
        // at once (an instant correction makes the lightly damped tracker overshoot).
        let p0 = path.pose_at(s);
        let offset = 0.5 * p0.inverse_transform_point(ego.pose.point()).y;
        let fade = (v * 1.5).max(8.0);
        let place = |sr: f64| {
            let p = path.pose_at(sr);
            let k = 1.0 - crate::maps::geom::smooth5((sr - s) / fade);
            let q = p.point() + p.direction().perp() * (offset * k);
            soe_scenario::Pose::new(q.x, q.y, p.heading)
        };
        let mut points = Vec::with_capacity(PLAN_STEPS + 1);
        points.push(TrajectoryPoint { timestamp_us: ego.timestamp_us, pose: place(s) });
        for k in 1..=PLAN_STEPS {
            let t = (k - 1) as f64 * DT;
            let v0 = env.at(sf);
            let mut inter: f64 = 0.0;
            for (l, &al) in leads.iter().zip(lead_acc) {
                // The lead's predicted travel and speed (braking to a stop at most).
                let t_stop = if al < 0.0 { l.speed / -al } else { f64::INFINITY };
                let tt = t.min(t_stop);
                let travel = l.speed * tt + 0.5 * al * tt * tt;
                let vl = (l.speed + al * tt).max(0.0);
                let gap = l.gap + travel - (sf - front0);
                let s_star = idm_desired_gap(v, vl, st.min_gap, st.headway, st.a_max, st.b_comf);
                inter = inter.max((s_star / gap.max(0.1)).powi(2));
                // Keep two seconds to collision at the closing speed (nuPlan scores one).
                let closing = v - vl;
                if closing > 0.0 {
                    let ttc_gap = 2.0 * closing + st.min_gap * 0.5;
                    inter = inter.max((ttc_gap / gap.max(0.1)).powi(2));
                }
            }
            for &x in stops {
                let gap = x + 0.5 - sf;
                let s_star = idm_desired_gap(v, 0.0, 0.5, 0.4, st.a_max, st.b_comf);
                inter = inter.max((s_star / gap.max(0.05)).powi(2));
            }
            let want = idm_accel(v, v0, st.a_max, inter).clamp(-4.0, st.a_max);
            let (up, down) = (st.jerk * DT, (1.5 * st.jerk).min(3.5) * DT);
            a += (want - a).clamp(-down, up);
            if v <= 0.0 && a < 0.0 {
                a = 0.0;
            }
            let v1 = (v + a * DT).max(0.0);
            sf += 0.5 * (v + v1) * DT;
            v = v1;
            points.push(TrajectoryPoint {
                timestamp_us: ego.timestamp_us + k as i64 * DT_US,
                pose: place(sf - EGO.front_length),
            });
        }
        Trajectory { points }
    }

    /// Applies a decision after the controller moved the ego to `next`.
    pub fn apply(&mut self, dec: ExpertDecision, next: &EgoState, net: &Net) {
        self.why = dec.why.join(",");
        self.committed.extend(dec.commit);
        self.yielded.extend(dec.yielded);
        self.lc_ready_since = dec.lc_ready_since;
        if let Some(p) = dec.new_path {
            let cur = self.current_seg();
            for &(s0, sg) in &self.path.segs {
                if s0 <= self.s_rear_axle && Some(sg) != cur && self.driven.last() != Some(&sg) {
                    self.driven.push(sg);
                }
            }
            self.path = p;
            self.s_rear_axle = 0.0;
            self.lc_started = Some(dec.t);
            self.lane_change = None;
            self.refresh(net);
        }
        let s = self.s_rear_axle;
        self.s_rear_axle = self.path.project(next.pose.point(), s - 2.0, s + 6.0).s;
    }
}
