//! Training data: (scenario, log index) items over expert logs, turned into batches on the fly
//! (features are cheap next to a training step), with the augmentation drawn from a seed of
//! (run seed, epoch, item), so batches do not depend on thread count or on resuming.

use crate::batch::{raster_batch, vector_batch};
use crate::plantf::PlanTfInput;
use burn::prelude::*;
use burn::tensor::TensorData;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use soe_features::sample::{SampleRng, move_ego_to, perturb_vehicle, recovery_target};
use soe_features::scene::LogObservations;
use soe_features::{RasterConfig, SampleConfig, VectorConfig, build_raster_for, build_vector_for};
use soe_scenario::geometry::angle_diff;
use soe_scenario::{EgoState, MapIndex, Scenario};

/// One sample: a log index of a scenario, from the logged ego or from a state a learned planner
/// reached there in closed loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleItem {
    /// Index into [`LogData::scenarios`].
    pub scenario: usize,
    /// Log index of "now" (the scene's time and the start of the expert's future).
    pub log_index: usize,
    /// Index into the data's visited states (closed-loop data aggregation), whose ego state
    /// the features start from in place of the log's and whose target the sample learns;
    /// `None`: the log's state, perturbed as [`SampleConfig`] says.
    pub visited: Option<usize>,
}

/// A state a learned planner drove into, for closed-loop data aggregation (DAgger): labelled
/// with a teacher's plan from it (`target`), or else with the expert's recovery from it onto
/// the log's path at `log_index`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VisitedState {
    /// Scenario id.
    pub scenario_id: String,
    /// The log index of the scene around it: with `target`, the simulated time; without, the
    /// nearest logged pose, whose expert future labels it.
    pub log_index: usize,
    /// The simulated ego state.
    pub ego: EgoState,
    /// The teacher's plan from `ego`: (x, y, heading) in the frame of `ego` every 0.1 s, as
    /// many steps as the samples' future (the layout of the log's targets).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<Vec<f32>>,
}

/// A visited state as a sample: where the features start and what they learn.
#[derive(Debug, Clone)]
struct VisitedSample {
    ego: EgoState,
    target: VisitedTarget,
}

#[derive(Debug, Clone)]
enum VisitedTarget {
    /// The log's recovery over this many steps.
    Recovery(usize),
    /// A teacher's plan, in the layout of `recovery_target`.
    Teacher(Vec<f32>),
}

/// Expert logs prepared for sampling.
#[derive(Debug)]
pub struct LogData {
    /// The scenarios.
    pub scenarios: Vec<Scenario>,
    maps: Vec<MapIndex>,
    obs: Vec<LogObservations>,
    /// Every sample.
    pub items: Vec<SampleItem>,
    /// The visited states that `items` point at.
    visited: Vec<VisitedSample>,
    future_steps: usize,
}

/// How many more times the item at log index `k` of `s` is repeated: curves and braking
/// oversampled (`SampleConfig::curve_repeats`, `brake_repeats`).
fn extra_copies(s: &Scenario, k: usize, cfg: &SampleConfig) -> usize {
    let Some(future) = s.ego.get(k..=k + cfg.future_steps) else {
        return 0;
    };
    let curve = cfg.curve_repeats > 0 && {
        let (a, b) = (future[0].pose.heading, future[cfg.future_steps].pose.heading);
        angle_diff(b, a).abs() > cfg.curve_min_heading
    };
    let brake = cfg.brake_repeats > 0 && {
        let slowest = future.iter().map(|e| e.vx).fold(f64::INFINITY, f64::min);
        slowest < soe_features::sample::STOPPED_MPS && future[0].vx - slowest > cfg.brake_min_drop
    };
    let of = |on: bool, n: usize| if on { n } else { 0 };
    of(curve, cfg.curve_repeats).max(of(brake, cfg.brake_repeats))
}

impl LogData {
    /// Every `stride`-th log index with `history` samples before and `future` after; items on
    /// a curve (`curve_min_heading`) or braking (`brake_min_drop`) repeated `curve_repeats` or
    /// `brake_repeats` more times, right after the original, so that an epoch's order stays a
    /// function of the settings alone.
    pub fn new(scenarios: Vec<Scenario>, cfg: &SampleConfig) -> Self {
        let maps: Vec<MapIndex> = scenarios.par_iter().map(|s| MapIndex::new(&s.map)).collect();
        let obs: Vec<LogObservations> = scenarios.par_iter().map(LogObservations::new).collect();
        let mut items = Vec::new();
        for (i, s) in scenarios.iter().enumerate() {
            let mut k = cfg.history.min(s.t0_index);
            while k + cfg.future_steps < s.ego.len() {
                let item = SampleItem { scenario: i, log_index: k, visited: None };
                items.push(item);
                items.extend(std::iter::repeat_n(item, extra_copies(s, k, cfg)));
                k += cfg.stride.max(1);
            }
        }
        Self { scenarios, maps, obs, items, visited: Vec::new(), future_steps: cfg.future_steps }
    }

    /// Appends visited states as samples (after the log's, in the order given): a state with
    /// a teacher's `target` learns it; one without returns to the expert's path over
    /// `recovery_steps`. Errors name the state that names a scenario not in the data, a log
    /// index outside it (or, without a target, one without a full expert future), or a target
    /// of the wrong length or not finite.
    pub fn add_visited(
        &mut self,
        states: &[VisitedState],
        recovery_steps: usize,
    ) -> Result<(), crate::ModelError> {
        let by_id: std::collections::HashMap<&str, usize> =
            self.scenarios.iter().enumerate().map(|(i, s)| (s.id.as_str(), i)).collect();
        let bad = |n: usize, v: &VisitedState, why: String| {
            crate::ModelError::Config(format!("visited state {n} of {}: {why}", v.scenario_id))
        };
        let (mut items, mut samples) = (Vec::with_capacity(states.len()), Vec::new());
        for (n, v) in states.iter().enumerate() {
            let Some(&i) = by_id.get(v.scenario_id.as_str()) else {
                return Err(bad(n, v, "the scenario is not in the training data".into()));
            };
            let len = self.scenarios[i].ego.len();
            let target = match &v.target {
                Some(t) => {
                    if v.log_index >= len {
                        return Err(bad(
                            n,
                            v,
                            format!("log index {} is past the log", v.log_index),
                        ));
                    }
                    if t.len() != 3 * self.future_steps || t.iter().any(|x| !x.is_finite()) {
                        return Err(bad(
                            n,
                            v,
                            format!(
                                "the target has {} values, not {} finite ones",
                                t.len(),
                                3 * self.future_steps
                            ),
                        ));
                    }
                    VisitedTarget::Teacher(t.clone())
                }
                None => {
                    if v.log_index + self.future_steps >= len {
                        return Err(bad(
                            n,
                            v,
                            format!(
                                "log index {} has no {}-step expert future",
                                v.log_index, self.future_steps
                            ),
                        ));
                    }
                    VisitedTarget::Recovery(recovery_steps)
                }
            };
            items.push(SampleItem {
                scenario: i,
                log_index: v.log_index,
                visited: Some(self.visited.len() + samples.len()),
            });
            samples.push(VisitedSample { ego: v.ego, target });
        }
        self.items.extend(items);
        self.visited.extend(samples);
        Ok(())
    }
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.items.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}

/// Mixes seeds (SplitMix64 step) for per-item generators.
pub fn mix(a: u64, b: u64) -> u64 {
    let mut r = SampleRng::new(a ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    r.next_u64()
}

/// A training or validation batch of either model.
// One batch lives per training step, moved once into the loss, so the variants' size
// difference (four tensor handles against PlanTf's boxed input) costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Batch {
    /// RasterCnn inputs and `[B, steps, 3]` targets.
    Raster {
        /// `[B, C, H, W]`.
        raster: Tensor<4>,
        /// `[B, 2]`: the ego's speed and acceleration.
        ego: Tensor<2>,
        /// `[B, 2]`: 1 where the head sees `ego`, 0 where state dropout hides it; `None`
        /// when nothing is hidden. The kinematic decoder integrates from the true speed
        /// either way, as PlanTf's does.
        ego_shown: Option<Tensor<2>>,
        /// `[B, steps, 3]`.
        target: Tensor<3>,
    },
    /// PlanTf inputs and targets.
    PlanTf {
        /// Inputs.
        input: Box<PlanTfInput>,
        /// `[B, steps, 4]`.
        target: Tensor<3>,
        /// `[B, A-1, steps, 2]`.
        agent_target: Tensor<4>,
        /// `[B, A-1, steps, 1]`.
        agent_mask: Tensor<4>,
    },
}

/// What to build for a batch.
#[derive(Debug, Clone, Copy)]
pub enum FeatureKind<'a> {
    /// Raster features; targets every `stride` log steps (0.5 s for 16 steps over 8 s); the
    /// probability of hiding the ego's speed and acceleration from the head.
    Raster(&'a RasterConfig, usize, f64),
    /// Vector features; `steps` targets at 0.1 s; state dropout probability.
    Vector(&'a VectorConfig, usize, f64),
}

/// Builds the batch of `items` (indices into `data.items`). `augment` enables the state
/// perturbation and the state dropout, seeded by `(seed, epoch, item)`.
#[allow(clippy::too_many_arguments)]
pub fn make_batch(
    data: &LogData,
    items: &[usize],
    kind: FeatureKind<'_>,
    sample: &SampleConfig,
    seed: u64,
    epoch: usize,
    augment: bool,
    device: &Device,
) -> Batch {
    let horizon = sample.future_steps;
    let built: Vec<_> = items
        .par_iter()
        .map(|&it| {
            let item = data.items[it];
            let (si, k) = (item.scenario, item.log_index);
            let s = &data.scenarios[si];
            let mut rng = SampleRng::new(mix(mix(seed, epoch as u64), it as u64));
            let mut scene = data.obs[si].scene(s, &data.maps[si], k, sample.history);
            // Training samples are the recorded expert's, measured with its vehicle.
            let recorded_ego = s.ego_vehicle_parameters();
            let visited = item.visited.and_then(|i| data.visited.get(i));
            debug_assert_eq!(item.visited.is_some(), visited.is_some(), "item {it}");
            match visited {
                // A visited state is already off the log: it is not perturbed again.
                Some(v) => move_ego_to(&mut scene, v.ego),
                None if augment && rng.unit() < sample.perturb_probability => {
                    perturb_vehicle(&mut scene, &recorded_ego, &sample.perturb_bounds, &mut rng);
                }
                None => {}
            }
            let now = scene.ego.last().copied().unwrap_or_default();
            let recovery = |steps| {
                recovery_target(s, k, &now, horizon, steps)
                    .unwrap_or_else(|_| vec![0.0; horizon * 3])
            };
            let full = match visited.map(|v| &v.target) {
                // `add_visited` checked the length against the data's future, which the
                // callers build from the same settings; a mismatch learns zeros, not a panic.
                Some(VisitedTarget::Teacher(t)) if t.len() == horizon * 3 => t.clone(),
                Some(VisitedTarget::Teacher(_)) => vec![0.0; horizon * 3],
                Some(VisitedTarget::Recovery(steps)) => recovery(*steps),
                None => recovery(sample.recovery_steps),
            };
            match kind {
                FeatureKind::Raster(cfg, stride, dropout) => {
                    let r = build_raster_for(&scene, &recorded_ego, cfg).ok();
                    // Hidden ego state reads as zeros to the head, so it learns a plan from
                    // the scene; the decoder still integrates from the true speed.
                    let hidden = augment && dropout > 0.0 && rng.unit() < dropout;
                    let ego = [now.vx as f32, now.ax as f32];
                    let t: Vec<f32> = (0..horizon / stride.max(1))
                        .flat_map(|j| {
                            full[3 * ((j + 1) * stride - 1)..3 * ((j + 1) * stride)].to_vec()
                        })
                        .collect();
                    (r, None, ego, t, vec![hidden], Vec::new(), Vec::new())
                }
                FeatureKind::Vector(cfg, steps, dropout) => {
                    let v = build_vector_for(&scene, &recorded_ego, cfg).ok();
                    let t: Vec<f32> = (0..steps)
                        .flat_map(|j| {
                            let (x, y, h) = (full[3 * j], full[3 * j + 1], full[3 * j + 2]);
                            [x, y, h.cos(), h.sin()]
                        })
                        .collect();
                    let hidden: Vec<bool> =
                        (0..6).map(|c| augment && c >= 3 && rng.unit() < dropout).collect();
                    let (at, am) =
                        v.as_ref().map(|f| agent_targets(s, k, &now, f, steps)).unwrap_or_default();
                    (None, v, [0.0, 0.0], t, hidden, at, am)
                }
            }
        })
        .collect();
    let b = built.len();
    match kind {
        FeatureKind::Raster(cfg, stride, _) => {
            let blank = soe_features::RasterFeatures {
                data: vec![0.0; cfg.len()],
                channels: cfg.channels(),
                size: cfg.size_px,
            };
            let items: Vec<_> =
                built.iter().map(|x| (x.0.as_ref().unwrap_or(&blank), x.2)).collect();
            let (raster, ego) = raster_batch(&items, device);
            let steps = horizon / stride.max(1);
            let target = built.iter().flat_map(|x| x.3.iter().copied()).collect::<Vec<f32>>();
            let ego_shown = built.iter().any(|x| x.4.contains(&true)).then(|| {
                let shown: Vec<f32> = built
                    .iter()
                    .flat_map(|x| if x.4.contains(&true) { [0.0; 2] } else { [1.0; 2] })
                    .collect();
                Tensor::from_data(TensorData::new(shown, [b, 2]), device)
            });
            Batch::Raster {
                raster,
                ego,
                ego_shown,
                target: Tensor::from_data(TensorData::new(target, [b, steps, 3]), device),
            }
        }
        FeatureKind::Vector(cfg, steps, _) => {
            let blank = build_blank(cfg);
            let refs: Vec<_> = built.iter().map(|x| x.1.as_ref().unwrap_or(&blank)).collect();
            let hidden: Vec<bool> = built
                .iter()
                .flat_map(|x| if x.4.is_empty() { vec![false; 6] } else { x.4.clone() })
                .collect();
            let input = vector_batch(&refs, hidden, device);
            let n = cfg.max_agents;
            let target = built.iter().flat_map(|x| x.3.iter().copied()).collect::<Vec<f32>>();
            let at = built
                .iter()
                .flat_map(|x| if x.5.is_empty() { vec![0.0; n * steps * 2] } else { x.5.clone() })
                .collect::<Vec<f32>>();
            let am = built
                .iter()
                .flat_map(|x| if x.6.is_empty() { vec![0.0; n * steps] } else { x.6.clone() })
                .collect::<Vec<f32>>();
            Batch::PlanTf {
                input: Box::new(input),
                target: Tensor::from_data(TensorData::new(target, [b, steps, 4]), device),
                agent_target: Tensor::from_data(TensorData::new(at, [b, n, steps, 2]), device),
                agent_mask: Tensor::from_data(TensorData::new(am, [b, n, steps, 1]), device),
            }
        }
    }
}

fn build_blank(cfg: &VectorConfig) -> soe_features::VectorFeatures {
    let a = 1 + cfg.max_agents;
    let (m, p) = (cfg.max_polylines, cfg.polyline_points);
    soe_features::VectorFeatures {
        agent_history: vec![0.0; a * cfg.history_steps * soe_features::vector::AGENT_CHANNELS],
        agent_valid: (0..a).map(|i| i == 0).collect(),
        agent_type: vec![0; a],
        agent_pos: vec![0.0; a * 4],
        agent_ids: vec![u32::MAX; cfg.max_agents],
        ego_state: vec![0.0; 6],
        map_points: vec![0.0; m * p * soe_features::vector::MAP_CHANNELS],
        map_point_valid: vec![false; m * p],
        map_valid: vec![false; m],
        map_type: vec![0; m],
        map_on_route: vec![0; m],
        map_light: vec![3; m],
        map_speed: vec![0.0; m],
        map_has_speed: vec![false; m],
        map_pos: vec![0.0; m * 4],
    }
}

/// Other agents' future displacement from their position now, in the ego frame, with masks.
fn agent_targets(
    s: &Scenario,
    k: usize,
    now: &soe_scenario::EgoState,
    f: &soe_features::VectorFeatures,
    steps: usize,
) -> (Vec<f32>, Vec<f32>) {
    let frame = soe_features::EgoFrame::new(now.pose);
    let n = f.agent_ids.len();
    let mut t = vec![0.0f32; n * steps * 2];
    let mut m = vec![0.0f32; n * steps];
    for (row, id) in f.agent_ids.iter().enumerate() {
        let Some(track) = s.agents.iter().find(|a| a.id == *id) else { continue };
        let Some(cur) = track.states.get(k).copied().flatten() else { continue };
        let c = frame.point(soe_scenario::Point::new(cur.x, cur.y));
        for j in 0..steps {
            if let Some(Some(st)) = track.states.get(k + 1 + j) {
                let p = frame.point(soe_scenario::Point::new(st.x, st.y)) - c;
                t[(row * steps + j) * 2] = p.x as f32;
                t[(row * steps + j) * 2 + 1] = p.y as f32;
                m[row * steps + j] = 1.0;
            }
        }
    }
    (t, m)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use soe_scenario::builder;

    #[test]
    fn curve_items_are_repeated_and_straight_ones_are_not() {
        let scen = || {
            vec![builder::straight_road_scenario(), builder::curved_road_scenario(30.0, 9.0, 25.0)]
        };
        let base = SampleConfig { stride: 5, ..SampleConfig::default() };
        let plain = LogData::new(scen(), &base);
        let curved = SampleConfig { curve_repeats: 2, curve_min_heading: 0.5, ..base };
        let more = LogData::new(scen(), &curved);
        let count = |d: &LogData, i: usize| d.items.iter().filter(|x| x.scenario == i).count();
        assert_eq!(count(&more, 0), count(&plain, 0), "the straight road has no curve items");
        let (p, m) = (count(&plain, 1), count(&more, 1));
        assert!(m > p && (m - p) % 2 == 0, "{p} -> {m}");
        // Off, the settings serialise as before: the training folder's key does not move.
        let text = serde_json::to_string(&base).unwrap();
        assert!(!text.contains("curve"), "{text}");
    }

    #[test]
    fn braking_items_are_repeated_and_steady_ones_are_not() {
        let scen = || vec![builder::straight_road_scenario(), builder::red_light_scenario(40.0)];
        let base = SampleConfig { stride: 5, ..SampleConfig::default() };
        let plain = LogData::new(scen(), &base);
        let braking = SampleConfig { brake_repeats: 3, brake_min_drop: 2.0, ..base };
        let more = LogData::new(scen(), &braking);
        let count = |d: &LogData, i: usize| d.items.iter().filter(|x| x.scenario == i).count();
        assert_eq!(count(&more, 0), count(&plain, 0), "the steady 8 m/s expert never brakes");
        let (p, m) = (count(&plain, 1), count(&more, 1));
        assert!(m > p && (m - p) % 3 == 0, "{p} -> {m}");
        // Copies follow their original.
        let first = more.items.iter().position(|x| x.scenario == 1).unwrap();
        let runs = more.items[first..].windows(2).filter(|w| w[0] == w[1]).count();
        assert_eq!(runs, m - p);
        let text = serde_json::to_string(&base).unwrap();
        assert!(!text.contains("brake"), "{text}");
    }

    #[test]
    fn raster_state_dropout_masks_the_head_and_keeps_the_true_ego() {
        let data = LogData::new(vec![builder::straight_road_scenario()], &SampleConfig::default());
        let raster = soe_features::RasterConfig::default();
        let dev = crate::cpu_device();
        let items: Vec<usize> = (0..4.min(data.len())).collect();
        let batch = |dropout: f64, augment: bool| {
            let kind = FeatureKind::Raster(&raster, 5, dropout);
            let cfg = SampleConfig { perturb_probability: 0.0, ..SampleConfig::default() };
            match make_batch(&data, &items, kind, &cfg, 0, 1, augment, &dev) {
                Batch::Raster { ego, ego_shown, .. } => (
                    ego.into_data().try_into_vec::<f32>().unwrap(),
                    ego_shown.map(|m| m.into_data().try_into_vec::<f32>().unwrap()),
                ),
                Batch::PlanTf { .. } => panic!("a raster batch"),
            }
        };
        let (ego, shown) = batch(0.0, true);
        assert!(shown.is_none());
        assert!(ego.iter().step_by(2).all(|&v| v > 1.0), "the expert drives: {ego:?}");
        let (hidden_ego, hidden) = batch(1.0, true);
        assert_eq!(hidden_ego, ego, "the decoder's speed stays the true one");
        assert_eq!(hidden, Some(vec![0.0; 2 * items.len()]));
        assert!(batch(1.0, false).1.is_none(), "nothing is hidden outside training");
    }

    /// The raster target (every 0.5 s) of item `item`.
    fn raster_target(data: &LogData, item: usize, cfg: &SampleConfig) -> Vec<f32> {
        let raster = soe_features::RasterConfig::default();
        let kind = FeatureKind::Raster(&raster, 5, 0.0);
        let dev = crate::cpu_device();
        let Batch::Raster { target, .. } = make_batch(data, &[item], kind, cfg, 0, 1, true, &dev)
        else {
            panic!("a raster batch")
        };
        target.into_data().try_into_vec::<f32>().unwrap()
    }

    #[test]
    fn visited_states_are_samples_whose_target_leaves_from_them() {
        let s = builder::straight_road_scenario();
        let cfg = SampleConfig { perturb_probability: 0.0, ..SampleConfig::default() };
        let mut data = LogData::new(vec![s.clone()], &cfg);
        let logged = data.len();
        let k = 40;
        let mut ego = s.ego[k];
        let g = ego.pose.transform_point(soe_scenario::Point::new(0.0, -2.0));
        ego.pose = soe_scenario::Pose::new(g.x, g.y, ego.pose.heading);
        let v = VisitedState { scenario_id: s.id.clone(), log_index: k, ego, target: None };
        data.add_visited(std::slice::from_ref(&v), 20).unwrap();
        assert_eq!(data.len(), logged + 1);
        let t = raster_target(&data, logged, &cfg);
        // 2 m right of the log: the target (every 0.5 s) heads left, back onto the lane by 2 s.
        assert!(t[1] > 0.05 && t[1] < 2.0, "first lateral {}", t[1]);
        assert!((t[3 * 3 + 1] - 2.0).abs() < 1e-3, "at 2 s: {}", t[3 * 3 + 1]);
        // A state of an unknown scenario, or without a full future, is an error naming it.
        let bad = VisitedState { scenario_id: "nope".into(), ..v.clone() };
        let e = data.add_visited(&[bad], 20).unwrap_err().to_string();
        assert!(e.contains("nope"), "{e}");
        let late = VisitedState { log_index: s.ego.len() - 10, ..v };
        assert!(data.add_visited(&[late], 20).is_err());
    }

    #[test]
    fn a_teacher_labelled_state_learns_the_teachers_plan() {
        let s = builder::straight_road_scenario();
        let cfg = SampleConfig { perturb_probability: 0.0, ..SampleConfig::default() };
        let mut data = LogData::new(vec![s.clone()], &cfg);
        let logged = data.len();
        // A plan the log would never give: 1 m per step ahead, drifting 0.01 m left per step.
        let plan: Vec<f32> = (1..=cfg.future_steps)
            .flat_map(|i| [i as f32, 0.01 * i as f32, 0.001 * i as f32])
            .collect();
        // Past the log's last full future, where the log's recovery has nothing to say.
        let k = s.ego.len() - 5;
        let v = VisitedState {
            scenario_id: s.id.clone(),
            log_index: k,
            ego: s.ego[k],
            target: Some(plan.clone()),
        };
        data.add_visited(std::slice::from_ref(&v), 20).unwrap();
        let t = raster_target(&data, logged, &cfg);
        let want: Vec<f32> = (1..=cfg.future_steps / 5)
            .flat_map(|j| {
                let i = 5 * j - 1;
                plan[3 * i..3 * i + 3].to_vec()
            })
            .collect();
        assert_eq!(t, want, "every 5th step of the plan");
        // A target of the wrong length, or not finite, is an error naming the state.
        let short = VisitedState { target: Some(plan[..30].to_vec()), ..v.clone() };
        let e = data.add_visited(&[short], 20).unwrap_err().to_string();
        assert!(e.contains(&s.id) && e.contains("30 values"), "{e}");
        let mut nan = plan.clone();
        nan[7] = f32::NAN;
        assert!(data.add_visited(&[VisitedState { target: Some(nan), ..v.clone() }], 20).is_err());
        let past = VisitedState { log_index: s.ego.len(), ..v };
        assert!(data.add_visited(&[past], 20).is_err());
    }
}
