//! The closed-loop learned planner: loads a checkpoint, builds features for every scenario of
//! the lockstep batch, runs one forward pass on the plain (non-autodiff) device (RasterCnn's
//! `infer`, its buffer-based trunk; PlanTf's `PlanTfInference`, the whole network on plain
//! buffers), takes the most likely mode and returns global trajectories.

use crate::batch::{raster_batch, vector_batch};
use crate::checkpoint::{load_module, read_meta};
use crate::meta::{PlannerKind, TrainConfig};
use crate::plantf::PlanTfOutput;
use crate::raster_infer::Trunk;
use crate::{ModelError, PlanTf, PlanTfInference, RasterCnn};
use burn::prelude::*;
use rayon::prelude::*;
use soe_features::{EgoFrame, SceneView, build_raster_for, build_vector_for};
use soe_scenario::{Pose, Trajectory, TrajectoryPoint, VehicleParameters};
use soe_sim::{Planner, PlannerError, PlannerInput};
use std::path::Path;

/// The most likely mode's trajectory `[B, steps, 4]` (x, y, cos, sin).
pub fn most_likely(out: &PlanTfOutput) -> Tensor<3> {
    let [b, _, steps, c] = out.trajectories.dims();
    let best =
        out.logits.clone().argmax(1).reshape([b, 1, 1, 1]).repeat_dim(2, steps).repeat_dim(3, c);
    out.trajectories.clone().gather(1, best).reshape([b, steps, c])
}

#[derive(Debug)]
#[allow(clippy::large_enum_variant)] // one per planner
enum Net {
    /// With its conv trunk copied out once at load (`None`: not f32, run `forward`), so that
    /// no closed-loop step copies the weights again.
    Raster(RasterCnn, Option<Trunk>),
    /// With its parameters copied out once for `PlanTfInference` (`None`: run `forward`).
    PlanTf(PlanTf, Option<PlanTfInference>),
}

/// A trained model as a `Planner`.
#[derive(Debug)]
pub struct LearnedPlanner {
    name: String,
    cfg: TrainConfig,
    net: Net,
    device: Device,
}

impl LearnedPlanner {
    /// Loads the checkpoint folder `dir` (`meta.json` + `model.bpk`). A missing, truncated or
    /// mismatched file is an error naming it.
    pub fn load(dir: &Path, name: impl Into<String>) -> Result<Self, ModelError> {
        let meta = read_meta(dir)?;
        let cfg = meta.config;
        let device = crate::cpu_device();
        let file = dir.join("model.bpk");
        let net = match cfg.planner {
            PlannerKind::Raster => {
                let m: RasterCnn = load_module(|| cfg.raster_cnn.init(&device), &file)?;
                let trunk = m.trunk();
                Net::Raster(m, trunk)
            }
            PlannerKind::Plantf => {
                let m: PlanTf = load_module(|| cfg.plantf.init(&device), &file)?;
                let inference = m.inference();
                Net::PlanTf(m, inference)
            }
        };
        Ok(Self { name: name.into(), cfg, net, device })
    }

    /// The configuration it was trained with.
    pub fn config(&self) -> &TrainConfig {
        &self.cfg
    }

    /// Plans the given scenes, each with the ego vehicle it is driven with (the features draw
    /// and measure that ego), returning ego-frame poses `(x, y, heading)` and their spacing in
    /// log steps.
    pub fn plan_scenes(
        &self,
        scenes: &[SceneView<'_>],
        vehicles: &[VehicleParameters],
    ) -> Result<(Vec<Vec<Pose>>, usize), PlannerError> {
        if vehicles.len() != scenes.len() {
            return Err(PlannerError::new(format!(
                "{} scenes but {} vehicles",
                scenes.len(),
                vehicles.len()
            )));
        }
        let fail = |e: soe_features::FeatureError| PlannerError::new(format!("features: {e}"));
        let (flat, steps, stride) = match &self.net {
            Net::Raster(m, trunk) => {
                let rs: Vec<_> = scenes
                    .par_iter()
                    .zip(vehicles)
                    .map(|(s, v)| build_raster_for(s, v, &self.cfg.raster))
                    .collect::<Result<_, _>>()
                    .map_err(fail)?;
                let items: Vec<_> = rs
                    .iter()
                    .zip(scenes)
                    .map(|(r, s)| (r, s.current().map_or([0.0; 2], |e| [e.vx as f32, e.ax as f32])))
                    .collect();
                let (x, e) = raster_batch(&items, &self.device);
                let out = match trunk {
                    Some(t) => m.infer_with(t, x, e),
                    None => m.forward(x, e),
                };
                let [_, steps, _] = out.dims();
                (
                    out.into_data()
                        .try_into_vec::<f32>()
                        .map_err(|e| PlannerError::new(format!("{e:?}")))?,
                    steps,
                    self.cfg.raster_stride(),
                )
            }
            Net::PlanTf(m, inference) => {
                let vs: Vec<_> = scenes
                    .par_iter()
                    .zip(vehicles)
                    .map(|(s, v)| build_vector_for(s, v, &self.cfg.vector))
                    .collect::<Result<_, _>>()
                    .map_err(fail)?;
                let refs: Vec<_> = vs.iter().collect();
                let (v, steps) = match inference {
                    Some(inf) => (inf.most_likely(&refs).map_err(PlannerError::new)?, inf.steps()),
                    None => {
                        let out = m.forward(vector_batch(
                            &refs,
                            vec![false; 6 * refs.len()],
                            &self.device,
                        ));
                        let best = most_likely(&out);
                        let [_, steps, _] = best.dims();
                        let v = best
                            .into_data()
                            .try_into_vec::<f32>()
                            .map_err(|e| PlannerError::new(format!("{e:?}")))?;
                        (v, steps)
                    }
                };
                // (x, y, cos, sin) -> (x, y, heading)
                let mut flat = Vec::with_capacity(v.len() / 4 * 3);
                for q in v.chunks_exact(4) {
                    flat.extend_from_slice(&[q[0], q[1], q[3].atan2(q[2])]);
                }
                (flat, steps, 1)
            }
        };
        let poses = flat
            .chunks_exact(steps * 3)
            .map(|c| {
                c.chunks_exact(3)
                    .map(|p| Pose::new(p[0] as f64, p[1] as f64, p[2] as f64))
                    .collect()
            })
            .collect();
        Ok((poses, stride))
    }
}

impl Planner for LearnedPlanner {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn plan(&mut self, inputs: &[PlannerInput<'_>]) -> Vec<Result<Trajectory, PlannerError>> {
        if inputs.is_empty() {
            return Vec::new();
        }
        let scenes: Vec<SceneView<'_>> = inputs
            .iter()
            .map(|inp| SceneView {
                ego: inp.history.samples().map(|s| s.ego).collect(),
                agents: inp.history.samples().map(|s| s.agents.as_slice()).collect(),
                map: inp.map,
                route: inp.scenario.route.roadblocks.iter().copied().collect(),
                lights: inp.traffic_lights,
            })
            .collect();
        let vehicles: Vec<VehicleParameters> = inputs.iter().map(|inp| *inp.vehicle).collect();
        let (poses, stride) = match self.plan_scenes(&scenes, &vehicles) {
            Ok(p) => p,
            Err(e) => return inputs.iter().map(|_| Err(e.clone())).collect(),
        };
        inputs
            .iter()
            .zip(poses)
            .map(|(inp, local)| {
                let ego =
                    inp.history.current_ego().ok_or_else(|| PlannerError::new("empty history"))?;
                let frame = EgoFrame::new(ego.pose);
                let mut points =
                    vec![TrajectoryPoint { timestamp_us: inp.timestamp_us, pose: ego.pose }];
                for (j, p) in local.iter().enumerate() {
                    if !p.is_finite() {
                        return Err(PlannerError::new(format!("model output {j} is not finite")));
                    }
                    points.push(TrajectoryPoint {
                        timestamp_us: inp.timestamp_us + ((j + 1) * stride) as i64 * 100_000,
                        pose: frame.to_global(*p),
                    });
                }
                Ok(Trajectory { points })
            })
            .collect()
    }
}
