//! Training samples cut from expert logs: the scene at a log index, the expert's next 8 s as
//! the target, and PlanTF's state-perturbation augmentation (perturb the current ego state
//! within bounds, reject if the perturbed box collides, re-centre: a recovery target).

use crate::FeatureError;
use crate::frame::EgoFrame;
use crate::scene::{LogObservations, SceneView};
use serde::{Deserialize, Serialize};
use soe_scenario::shapes::ConvexShape;
use soe_scenario::{EgoState, MapIndex, Scenario, VehicleParameters};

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
pub struct SampleRng(u64);

impl SampleRng {
    /// From a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// Next u64.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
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

/// `target_from`, with the first `recovery_steps` poses blended from `now` into the expert's
/// path (a smoothstep of the offset between `now` and the logged pose at `k`): the target of a
/// perturbed sample then leads back to the expert without a jump. Unperturbed samples (`now`
/// on the log) are unchanged.
pub fn recovery_target(
    scenario: &Scenario,
    k: usize,
    now: &EgoState,
    steps: usize,
    recovery_steps: usize,
) -> Result<Vec<f32>, FeatureError> {
    let mut out = target_from(scenario, k, now, steps)?;
    let logged = EgoFrame::new(now.pose).pose(scenario.ego[k].pose);
    let offset = [-logged.x, -logged.y, -logged.heading];
    if recovery_steps == 0 || offset.iter().all(|d| d.abs() < 1e-12) {
        return Ok(out);
    }
    for j in 0..recovery_steps.min(steps) {
        let t = (j + 1) as f64 / recovery_steps as f64;
        let keep = 1.0 - t * t * (3.0 - 2.0 * t);
        for (c, d) in offset.iter().enumerate() {
            out[3 * j + c] += (keep * d) as f32;
        }
        out[3 * j + 2] = soe_scenario::wrap_angle(f64::from(out[3 * j + 2])) as f32;
    }
    Ok(out)
}

/// Perturbs the current ego state of `scene` in place; returns false (and leaves it) when the
/// perturbed box would overlap an agent now (PlanTF checks the nearest 10 agents).
pub fn perturb(scene: &mut SceneView<'_>, bounds: &[f64; 5], rng: &mut SampleRng) -> bool {
    let Some(cur) = scene.ego.last().copied() else { return false };
    let frame = EgoFrame::new(cur.pose);
    let local = soe_scenario::Point::new(rng.sym(bounds[0]), rng.sym(bounds[1]));
    let g = cur.pose.transform_point(local);
    let mut e = cur;
    e.pose = soe_scenario::Pose::new(
        g.x,
        g.y,
        soe_scenario::wrap_angle(cur.pose.heading + rng.sym(bounds[2])),
    );
    e.vx = (cur.vx + rng.sym(bounds[3])).max(0.0);
    e.ax = cur.ax + rng.sym(bounds[4]);
    let veh = VehicleParameters::pacifica();
    let Some(ego_box) = ConvexShape::hull(&veh.footprint(e.pose)) else { return false };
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
    if let Some(last) = scene.ego.last_mut() {
        *last = e;
    }
    true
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
    let mut k = cfg.history.min(scenario.t0_index);
    while k + cfg.future_steps < n {
        let mut scene = obs.scene(scenario, map, k, cfg.history);
        let perturbed =
            rng.unit() < cfg.perturb_probability && perturb(&mut scene, &cfg.perturb_bounds, rng);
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
