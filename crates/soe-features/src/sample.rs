//! Training samples cut from expert logs: the scene at a log index, the expert's next 8 s as
//! the target, and PlanTF's state-perturbation augmentation (perturb the current ego state
//! within bounds, reject if the perturbed box collides, re-centre: a recovery target).

use crate::FeatureError;
use crate::frame::EgoFrame;
use crate::scene::{LogObservations, SceneView};
use serde::{Deserialize, Serialize};
use soe_scenario::hash::SplitMix64;
use soe_scenario::shapes::ConvexShape;
use soe_scenario::{EgoState, MapIndex, Point, Scenario, VehicleParameters};

/// Which samples to cut and how to augment them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleConfig {
    /// Future steps of 0.1 s in the target (PlanTF: 80).
    pub future_steps: usize,
    /// History samples before now (PlanTF: 20).
    pub history: usize,
    /// Take every `stride`-th log index.
    pub stride: usize,
    /// Probability of perturbing a sample (PlanTF: 0.5).
    pub perturb_probability: f64,
    /// Half-widths of the uniform perturbation of x, y (m), heading (rad), speed (m/s) and
    /// acceleration (m/s^2) (PlanTF: 1.0, 0.75, 0.35, 1.0, 0.5).
    pub perturb_bounds: [f64; 5],
    /// Steps over which a perturbed sample's target blends from the perturbed pose into the
    /// expert's path (0: PlanTF's re-centred target, which jumps back within the first step;
    /// Diffusion Planner's smoothed recovery target is worth 5.4 CLS there).
    #[serde(default)]
    pub recovery_steps: usize,
    /// Extra copies of every item whose expert turns more than [`Self::curve_min_heading`]
    /// over the target's horizon: sustained curves at speed are one family of fourteen, and a
    /// model trained on the plain mix plans straight through them (docs/models.md, 4b). 0: off
    /// (left out of the serialised settings, so that the training folder's key is unchanged).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub curve_repeats: usize,
    /// Heading change over the horizon (rad) from which an item counts as a curve.
    #[serde(default, skip_serializing_if = "crate::is_zero_f64")]
    pub curve_min_heading: f64,
    /// Extra copies of every item whose expert comes to a stop (below [`STOPPED_MPS`]) within
    /// the target's horizon, slowing by more than [`Self::brake_min_drop`] from its current
    /// speed: stopping behind a lead or for a pedestrian is a few samples per scenario, and the
    /// default models drive into stopped leads even on their training scenarios
    /// (docs/models.md, 4j). An item that is also a curve gets the larger of the two counts. 0:
    /// off (left out of the key).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub brake_repeats: usize,
    /// Speed drop (m/s) to the stop from which an item counts as braking.
    #[serde(default, skip_serializing_if = "crate::is_zero_f64")]
    pub brake_min_drop: f64,
}

/// Speed (m/s) below which the expert counts as stopped for [`SampleConfig::brake_repeats`].
pub const STOPPED_MPS: f64 = 1.0;

fn is_zero(v: &usize) -> bool {
    *v == 0
}

impl Default for SampleConfig {
    fn default() -> Self {
        Self {
            future_steps: 80,
            history: 20,
            stride: 5,
            perturb_probability: 0.5,
            perturb_bounds: [1.0, 0.75, 0.35, 1.0, 0.5],
            recovery_steps: 0,
            curve_repeats: 0,
            curve_min_heading: 0.0,
            brake_repeats: 0,
            brake_min_drop: 0.0,
        }
    }
}

/// One sample's target: the expert's future rear-axle poses in the (possibly perturbed) ego
/// frame, `[future_steps, 3]` (x, y, heading).
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingSample {
    /// Scenario id.
    pub scenario_id: String,
    /// Log index of "now".
    pub log_index: usize,
    /// The current ego state the features are built from (perturbed or not).
    pub ego: EgoState,
    /// `[future_steps, 3]` target.
    pub target: Vec<f32>,
    /// Whether the sample was perturbed.
    pub perturbed: bool,
}

/// A tiny deterministic generator (SplitMix64) so that augmentation depends only on the seed.
#[derive(Debug, Clone)]
pub struct SampleRng(SplitMix64);

impl SampleRng {
    /// From a seed.
    pub fn new(seed: u64) -> Self {
        Self(SplitMix64::new(seed))
    }
    /// Next u64.
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        self.0.unit()
    }
    /// Uniform in [-h, h].
    pub fn sym(&mut self, h: f64) -> f64 {
        (2.0 * self.unit() - 1.0) * h
    }
}

/// The expert target at log index `k` relative to `now` (the ego pose features use).
pub fn target_from(
    scenario: &Scenario,
    k: usize,
    now: &EgoState,
    steps: usize,
) -> Result<Vec<f32>, FeatureError> {
    if k + steps >= scenario.ego.len() {
        return Err(FeatureError::OutOfRange { index: k, need: steps, len: scenario.ego.len() });
    }
    let frame = EgoFrame::new(now.pose);
    let mut out = Vec::with_capacity(steps * 3);
    for e in &scenario.ego[k + 1..=k + steps] {
        let p = frame.pose(e.pose);
        out.extend_from_slice(&[p.x as f32, p.y as f32, p.heading as f32]);
    }
    Ok(out)
}

/// `target_from`, with the first `recovery_steps` poses replaced by a path from `now` back
/// onto the expert's: the offset between them (position and velocity, in the frame of `now`)
/// shrinks along a cubic Hermite curve to zero at the end of the window, so the target leaves
/// with the ego's own heading and speed and joins the expert's path tangentially. Its headings
/// are the path's tangents (the expert's heading turned by the angle between the two paths),
/// because the tracker steers by a plan's headings: positions that return to the lane under
/// headings parallel to it, or a plan that starts off the ego's heading, teach plans that the
/// LQR drives parallel to the lane or around it (docs/models.md, Why the experts fail).
/// Unperturbed samples (`now` on the log) are unchanged; 0 gives PlanTF's re-centred target.
pub fn recovery_target(
    scenario: &Scenario,
    k: usize,
    now: &EgoState,
    steps: usize,
    recovery_steps: usize,
) -> Result<Vec<f32>, FeatureError> {
    let out = target_from(scenario, k, now, steps)?;
    Ok(blend_recovery(out, scenario.ego[k].pose, scenario.ego[k].vx, now, steps, recovery_steps))
}

/// Time step of the logs and targets, s.
const DT: f64 = 0.1;

/// The cubic Hermite weights (h00, h10 * horizon) at path index `i` (time `i * DT`; index 0 is
/// now) of a return over `horizon` seconds: an offset times h00 plus its rate times h10 goes
/// from the offset, at that rate, to zero at the end, and stays zero after it.
fn hermite_weights(i: usize, horizon: f64) -> (f64, f64) {
    let t = (i as f64 * DT / horizon).min(1.0);
    (2.0 * t * t * t - 3.0 * t * t + 1.0, (t * t * t - 2.0 * t * t + t) * horizon)
}

/// Arc length of the logged ego path at every log index, from 0 at the first.
pub fn arc_lengths(scenario: &Scenario) -> Vec<f64> {
    let mut total = 0.0;
    let mut prev: Option<Point> = None;
    scenario
        .ego
        .iter()
        .map(|e| {
            let p = e.pose.point();
            if let Some(q) = prev {
                total += (p - q).length();
            }
            prev = Some(p);
            total
        })
        .collect()
}

/// [`recovery_target`]'s return onto the path `out` (its `steps` poses after `start`, in the
/// frame of `now`), which leaves `start` (world frame) at `log_v` along its heading.
fn blend_recovery(
    mut out: Vec<f32>,
    start: soe_scenario::Pose,
    log_v: f64,
    now: &EgoState,
    steps: usize,
    recovery_steps: usize,
) -> Vec<f32> {
    let logged = EgoFrame::new(now.pose).pose(start);
    // Offset of `now` from the log (position, then velocity), in the frame of `now`.
    let e0 = Point::new(-logged.x, -logged.y);
    let de0 = Point::new(now.vx - log_v * logged.heading.cos(), -log_v * logged.heading.sin());
    let untouched =
        [e0.x, e0.y, de0.x, de0.y].iter().all(|d| d.abs() < 1e-9) && logged.heading.abs() < 1e-9;
    if recovery_steps == 0 || untouched {
        return out;
    }
    let window = recovery_steps.min(steps);
    let horizon = recovery_steps as f64 * DT;
    // h00 also blends the heading offset where the speed is too low to have a tangent.
    let weights = |i: usize| hermite_weights(i, horizon);
    let log_xy = |i: usize| -> Point {
        if i == 0 {
            Point::new(logged.x, logged.y)
        } else {
            Point::new(f64::from(out[3 * (i - 1)]), f64::from(out[3 * (i - 1) + 1]))
        }
    };
    let path_xy = |i: usize| -> Point {
        let (h00, h10) = weights(i);
        log_xy(i) + (e0 * h00 + de0 * h10)
    };
    let poses: Vec<[f64; 3]> = (1..=window)
        .map(|i| {
            let p = path_xy(i);
            let log_h = f64::from(out[3 * (i - 1) + 2]);
            // Central differences, one-sided at the end of the log.
            let (a, b) = (i - 1, (i + 1).min(steps));
            let (du, dp) = (log_xy(b) - log_xy(a), path_xy(b) - path_xy(a));
            // Below about 0.5 m/s a tangent is noise: blend the heading offset instead.
            let min_len = 0.05 * (b - a) as f64;
            let h = if du.x.hypot(du.y) > min_len && dp.x.hypot(dp.y) > min_len {
                log_h + soe_scenario::angle_diff(dp.y.atan2(dp.x), du.y.atan2(du.x))
            } else {
                log_h - weights(i).0 * logged.heading
            };
            [p.x, p.y, soe_scenario::wrap_angle(h)]
        })
        .collect();
    for (j, p) in poses.iter().enumerate() {
        for (c, v) in p.iter().enumerate() {
            out[3 * j + c] = *v as f32;
        }
    }
    out
}

/// The target of a state that is ahead of where the logged expert was at the same time
/// (log index `t`; `k` is the logged pose nearest the state, later than `t`): the expert's path
/// from `k`, paced by the expert's clock rather than its speed at `k`. The state's lead over the
/// expert along the path (position and speed) shrinks to zero along a cubic Hermite curve over
/// `recovery_steps`, as [`recovery_target`]'s lateral offset does, and where that would drive
/// backwards the target stands until the expert catches up. So a state that has closed on a
/// stopped lead faster than the expert did learns to brake and wait there, where the expert's
/// own future from `k` (the lead already pulling away in the log) would learn to drive on
/// (docs/models.md, 4n). The lateral return is [`recovery_target`]'s. `arc` is the
/// scenario's [`arc_lengths`], computed once by a caller that labels many states of it.
pub fn paced_recovery_target(
    scenario: &Scenario,
    arc: &[f64],
    k: usize,
    t: usize,
    now: &EgoState,
    steps: usize,
    recovery_steps: usize,
) -> Result<Vec<f32>, FeatureError> {
    let log = &scenario.ego;
    // An `arc` of another log counts as out of range rather than indexing past either.
    let n = log.len().min(arc.len());
    if arc.len() != log.len() || k.max(t) + steps >= n {
        return Err(FeatureError::OutOfRange { index: k.max(t), need: steps, len: n });
    }
    let lead = arc[k] - arc[t];
    let lead_v = now.vx - log[t].vx;
    let horizon = recovery_steps.max(1) as f64 * DT;
    let mut s = arc[k];
    let mut poses = Vec::with_capacity(steps);
    for i in 1..=steps {
        let (h00, h10) = hermite_weights(i, horizon);
        // Never backwards: the path's arc length only grows.
        s = f64::max(s, arc[t + i] + lead * h00 + lead_v * h10);
        poses.push(pose_at_arc(scenario, arc, s));
    }
    let frame = EgoFrame::new(now.pose);
    let out = poses
        .iter()
        .flat_map(|p| {
            let p = frame.pose(*p);
            [p.x as f32, p.y as f32, p.heading as f32]
        })
        .collect();
    Ok(blend_recovery(out, log[k].pose, now.vx, now, steps, recovery_steps))
}

/// The logged path's pose at arc length `s` (`arc`: the arc length at every log index),
/// interpolated between the two logged poses around it; the last pose past the end.
fn pose_at_arc(scenario: &Scenario, arc: &[f64], s: f64) -> soe_scenario::Pose {
    let log = &scenario.ego;
    let j = arc.partition_point(|&a| a < s);
    if j == 0 {
        return log[0].pose;
    }
    let Some(b) = log.get(j) else { return log[log.len() - 1].pose };
    let a = &log[j - 1];
    let len = arc[j] - arc[j - 1];
    let f = if len > 1e-9 { (s - arc[j - 1]) / len } else { 0.0 };
    let p = a.pose.point() + (b.pose.point() - a.pose.point()) * f;
    let h = a.pose.heading + soe_scenario::angle_diff(b.pose.heading, a.pose.heading) * f;
    soe_scenario::Pose::new(p.x, p.y, soe_scenario::wrap_angle(h))
}

/// [`perturb_vehicle`] for a scene cut from a scenario log, whose ego is the vehicle the log
/// was recorded with (`Scenario::ego_vehicle_parameters`: the Pacifica).
pub fn perturb(scene: &mut SceneView<'_>, bounds: &[f64; 5], rng: &mut SampleRng) -> bool {
    let recorded_ego = VehicleParameters::pacifica();
    perturb_vehicle(scene, &recorded_ego, bounds, rng)
}

/// Perturbs the current ego state of `scene`, a `vehicle`, in place; returns false (and leaves
/// it) when the perturbed box would overlap an agent now (PlanTF checks the nearest 10 agents).
pub fn perturb_vehicle(
    scene: &mut SceneView<'_>,
    vehicle: &VehicleParameters,
    bounds: &[f64; 5],
    rng: &mut SampleRng,
) -> bool {
    let Some(cur) = scene.ego.last().copied() else { return false };
    let frame = EgoFrame::new(cur.pose);
    let local = Point::new(rng.sym(bounds[0]), rng.sym(bounds[1]));
    let g = cur.pose.transform_point(local);
    let mut e = cur;
    e.pose = soe_scenario::Pose::new(
        g.x,
        g.y,
        soe_scenario::wrap_angle(cur.pose.heading + rng.sym(bounds[2])),
    );
    e.vx = (cur.vx + rng.sym(bounds[3])).max(0.0);
    e.ax = cur.ax + rng.sym(bounds[4]);
    let Some(ego_box) = ConvexShape::hull(&vehicle.footprint(e.pose)) else { return false };
    let mut near: Vec<_> = scene.current_agents().iter().collect();
    near.sort_by(|a, b| {
        frame.point(a.pose.point()).length().total_cmp(&frame.point(b.pose.point()).length())
    });
    let collides = near
        .iter()
        .take(10)
        .filter_map(|a| ConvexShape::oriented_box(a.pose, a.length, a.width))
        .any(|b| b.intersects(&ego_box));
    if collides {
        return false;
    }
    move_ego_to(scene, e);
    true
}

/// Makes `now` the scene's current ego state and moves the earlier ego states with it, by
/// the rigid motion that takes the old current pose to the new one. The history then has the
/// shape it had: a yaw rate estimated from the last two headings (PlanTF's steering input) is
/// the log's, not the heading offset over 0.1 s (0.35 rad of perturbation read as 3.5 rad/s),
/// which no state of a closed-loop drive, whose history is its own, ever shows.
pub fn move_ego_to(scene: &mut SceneView<'_>, now: EgoState) {
    let Some(old) = scene.ego.last().map(|e| e.pose) else { return };
    let (from, to) = (EgoFrame::new(old), EgoFrame::new(now.pose));
    for e in scene.ego.iter_mut() {
        e.pose = to.to_global(from.pose(e.pose));
    }
    if let Some(last) = scene.ego.last_mut() {
        *last = EgoState { timestamp_us: last.timestamp_us, ..now };
    }
}

/// Cuts samples from one scenario's log: scenes (via `build`) and targets, every `stride`-th
/// log index with a full future, perturbed with probability `perturb_probability`.
pub fn samples_from_scenario<F, T>(
    scenario: &Scenario,
    map: &MapIndex,
    cfg: &SampleConfig,
    rng: &mut SampleRng,
    mut build: F,
) -> Result<Vec<(T, TrainingSample)>, FeatureError>
where
    F: FnMut(&SceneView<'_>) -> Result<T, FeatureError>,
{
    let obs = LogObservations::new(scenario);
    let n = scenario.ego.len();
    let mut out = Vec::new();
    // The log's ego is the vehicle it was recorded with, whatever the features draw.
    let recorded_ego = scenario.ego_vehicle_parameters();
    let mut k = cfg.history.min(scenario.t0_index);
    while k + cfg.future_steps < n {
        let mut scene = obs.scene(scenario, map, k, cfg.history);
        let perturbed = rng.unit() < cfg.perturb_probability
            && perturb_vehicle(&mut scene, &recorded_ego, &cfg.perturb_bounds, rng);
        let now = *scene.current().ok_or(FeatureError::NoEgo)?;
        let target = recovery_target(scenario, k, &now, cfg.future_steps, cfg.recovery_steps)?;
        let features = build(&scene)?;
        out.push((
            features,
            TrainingSample {
                scenario_id: scenario.id.clone(),
                log_index: k,
                ego: now,
                target,
                perturbed,
            },
        ));
        k += cfg.stride.max(1);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use soe_scenario::builder;

    #[test]
    fn targets_are_the_expert_future_in_the_ego_frame() {
        let s = builder::straight_road_scenario();
        let map = MapIndex::new(&s.map);
        let cfg = SampleConfig { perturb_probability: 0.0, ..SampleConfig::default() };
        let samples =
            samples_from_scenario(&s, &map, &cfg, &mut SampleRng::new(1), |_| Ok(())).unwrap();
        // Log of 171 samples, history 20, future 80: k = 20, 25, ..., 90.
        assert_eq!(samples.len(), 15);
        let t = &samples[0].1.target;
        // 8 m/s straight ahead: step j is 0.8 (j + 1) m ahead, no lateral offset or heading.
        for j in 0..80 {
            assert!(
                (t[3 * j] - 0.8 * (j as f32 + 1.0)).abs() < 1e-4
                    && t[3 * j + 1].abs() < 1e-5
                    && t[3 * j + 2].abs() < 1e-6
            );
        }
    }

    #[test]
    fn a_perturbed_state_keeps_the_logs_steering_estimate() {
        // On the straight road the log steers 0; a heading offset of the current state alone
        // read as a yaw rate over 0.1 s would give atan(3.5 rad/s * 3.089 m / 8 m/s) = 0.93.
        let s = builder::straight_road_scenario();
        let map = MapIndex::new(&s.map);
        let obs = LogObservations::new(&s);
        let cfg = crate::VectorConfig::default();
        let plain = crate::build_vector(&obs.scene(&s, &map, 40, 20), &cfg).unwrap();
        let mut scene = obs.scene(&s, &map, 40, 20);
        let before = scene.ego.clone();
        let mut rng = SampleRng::new(3);
        let moved = (0..20).any(|_| perturb(&mut scene, &[0.0, 0.0, 0.35, 0.0, 0.0], &mut rng));
        assert!(moved);
        let now = scene.ego[scene.ego.len() - 1].pose;
        let dh = soe_scenario::angle_diff(now.heading, before[before.len() - 1].pose.heading);
        assert!(dh.abs() > 1e-3, "{dh}");
        let perturbed = crate::build_vector(&scene, &cfg).unwrap();
        assert!(plain.ego_state[5].abs() < 1e-6);
        assert!((perturbed.ego_state[5] - plain.ego_state[5]).abs() < 1e-5, "{perturbed:?}");
        // The history moved rigidly: the same step between the last two poses, now turned.
        let n = scene.ego.len();
        let step = |e: &[EgoState]| e[n - 1].pose.point().distance(e[n - 2].pose.point());
        assert!((step(&scene.ego) - step(&before)).abs() < 1e-9);
        let prev = EgoFrame::new(now).pose(scene.ego[n - 2].pose);
        let prev0 = EgoFrame::new(before[n - 1].pose).pose(before[n - 2].pose);
        assert!((prev.x - prev0.x).abs() < 1e-9 && (prev.heading - prev0.heading).abs() < 1e-9);
    }

    /// The straight road's log re-timed: 8 m/s to index 40, braking at 2 m/s^2 to a stop at
    /// index 80, standing to index 100, then pulling away at 2 m/s^2.
    fn stop_and_go_log() -> Scenario {
        let mut s = builder::straight_road_scenario();
        let start = s.ego[0].pose;
        let (mut x, mut v) = (0.0, 8.0);
        for (i, e) in s.ego.iter_mut().enumerate() {
            let a = match i {
                0..40 => 0.0,
                40..80 => -2.0,
                80..100 => 0.0,
                _ => 2.0,
            };
            let p = start.transform_point(Point::new(x, 0.0));
            e.pose = soe_scenario::Pose::new(p.x, p.y, start.heading);
            (e.vx, e.ax) = (v, a);
            x += v * DT + 0.5 * a * DT * DT;
            v = (v + a * DT).max(0.0);
        }
        s
    }

    #[test]
    fn a_paced_target_brakes_and_waits_for_the_experts_clock() {
        let s = stop_and_go_log();
        // At index 60 the expert brakes through 4 m/s, 4 m short of its stop; the state is on
        // the logged pose 3 m further on (index 70, 1 s later), at the expert's 2 m/s there.
        let t = 60;
        let arc = |i: usize| s.ego[i].pose.point().distance(s.ego[0].pose.point());
        let k = (t..s.ego.len()).find(|&i| arc(i) >= arc(t) + 3.0 - 1e-9).unwrap();
        assert_eq!(k, 70);
        let now = s.ego[k];
        let paced = paced_recovery_target(&s, &arc_lengths(&s), k, t, &now, 80, 20).unwrap();
        let plain = recovery_target(&s, k, &now, 80, 20).unwrap();
        let x = |p: &[f32], j: usize| f64::from(p[3 * j]);
        // It leaves at the state's speed and never goes backwards; from the end of its window
        // on it is nowhere behind the expert at the same time, and at the end level with it.
        assert!((x(&paced, 0) - 0.2).abs() < 0.05, "first step {}", x(&paced, 0));
        for j in 1..80 {
            assert!(x(&paced, j) >= x(&paced, j - 1) - 1e-6, "step {j} goes backwards");
        }
        let ghost = |j: usize| arc(t + j + 1) - arc(k);
        for j in 19..80 {
            assert!(x(&paced, j) >= ghost(j) - 1e-3, "step {j}: {} behind", x(&paced, j));
        }
        assert!((x(&paced, 79) - ghost(79)).abs() < 1e-3);
        // It stands at the stop (within 5 cm of the expert's) until the expert's clock says
        // go (index 100, 4 s after t), where the pose's own future goes 1 s earlier.
        let stop = arc(80) - arc(k);
        for j in 19..39 {
            assert!(
                (x(&paced, j) - stop).abs() < 0.05,
                "step {j}: {} against {stop}",
                x(&paced, j)
            );
        }
        assert!(x(&plain, 38) > stop + 0.7, "the pose's future {}", x(&plain, 38));
        // Laterally it is the plain recovery's path: 1 m off, back on the lane by 2 s.
        let mut off = now;
        let g = off.pose.transform_point(Point::new(0.0, -1.0));
        off.pose = soe_scenario::Pose::new(g.x, g.y, off.pose.heading);
        let paced = paced_recovery_target(&s, &arc_lengths(&s), k, t, &off, 80, 20).unwrap();
        assert!((f64::from(paced[3 * 19 + 1]) - 1.0).abs() < 1e-3, "{}", paced[3 * 19 + 1]);
        // Out of the log's range is an error, not a panic.
        assert!(
            paced_recovery_target(&s, &arc_lengths(&s), s.ego.len() - 10, t, &now, 80, 20).is_err()
        );
        // So are the arc lengths of a shorter log.
        let short = arc_lengths(&s)[..s.ego.len() - 1].to_vec();
        assert!(paced_recovery_target(&s, &short, k, t, &now, 80, 20).is_err());
    }

    #[test]
    fn recovery_target_headings_follow_its_path_back_to_the_lane() {
        let s = builder::straight_road_scenario();
        let k = 40;
        // 1 m to the right of the log (8 m/s straight ahead), heading along the road.
        let mut now = s.ego[k];
        let g = now.pose.transform_point(Point::new(0.0, -1.0));
        now.pose = soe_scenario::Pose::new(g.x, g.y, now.pose.heading);
        let t = recovery_target(&s, k, &now, 80, 20).unwrap();
        let pose =
            |j: usize| (f64::from(t[3 * j]), f64::from(t[3 * j + 1]), f64::from(t[3 * j + 2]));
        // Back on the lane (y = 1 in this frame) by the end of the window, parallel to it.
        assert!((pose(19).1 - 1.0).abs() < 1e-4 && pose(19).2.abs() < 1e-2, "{:?}", pose(19));
        // Turned towards the lane on the way, and each heading is its path's tangent.
        assert!(pose(9).2 > 0.05, "heading {} at 1 s", pose(9).2);
        for j in 1..19 {
            let (a, b) = (pose(j - 1), pose(j + 1));
            let tangent = (b.1 - a.1).atan2(b.0 - a.0);
            assert!((pose(j).2 - tangent).abs() < 2e-3, "step {j}: {} vs {tangent}", pose(j).2);
        }
        // Unperturbed: the plain target.
        assert_eq!(
            recovery_target(&s, k, &s.ego[k], 80, 20).unwrap(),
            target_from(&s, k, &s.ego[k], 80).unwrap()
        );
    }

    #[test]
    fn perturbation_is_seeded_bounded_and_gives_a_recovery_target() {
        let s = builder::straight_road_scenario();
        let map = MapIndex::new(&s.map);
        let cfg = SampleConfig { perturb_probability: 1.0, ..SampleConfig::default() };
        let a = samples_from_scenario(&s, &map, &cfg, &mut SampleRng::new(7), |_| Ok(())).unwrap();
        let b = samples_from_scenario(&s, &map, &cfg, &mut SampleRng::new(7), |_| Ok(())).unwrap();
        assert_eq!(
            a.iter().map(|x| &x.1).collect::<Vec<_>>(),
            b.iter().map(|x| &x.1).collect::<Vec<_>>()
        );
        let moved: Vec<_> = a.iter().filter(|x| x.1.perturbed).collect();
        assert!(
            moved.len() > a.len() / 2,
            "most samples perturbed ({} of {})",
            moved.len(),
            a.len()
        );
        for (_, smp) in &moved {
            let log = s.ego[smp.log_index];
            let local = EgoFrame::new(log.pose).pose(smp.ego.pose);
            assert!(
                local.x.abs() <= 1.0 + 1e-9
                    && local.y.abs() <= 0.75 + 1e-9
                    && local.heading.abs() <= 0.35 + 1e-9
            );
            // The target leads back to the expert: its last point is the expert's, re-centred.
            let last = s.ego[smp.log_index + 80].pose;
            let want = EgoFrame::new(smp.ego.pose).pose(last);
            assert!(
                (smp.target[237] - want.x as f32).abs() < 1e-3
                    && (smp.target[238] - want.y as f32).abs() < 1e-3
            );
        }
    }
}
