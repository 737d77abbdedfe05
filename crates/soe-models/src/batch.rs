//! Turning feature structs into batch tensors (built from plain data, never from random ops,
//! so batches are identical whatever thread built them).

use crate::plantf::PlanTfInput;
use burn::prelude::*;
use burn::tensor::TensorData;
use soe_features::VectorFeatures;
use soe_features::raster::RasterFeatures;
use soe_features::vector::{AGENT_CHANNELS, MAP_CHANNELS};

fn f32s<const D: usize>(v: Vec<f32>, shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(v, shape), device)
}

fn ints<const D: usize>(v: Vec<i64>, shape: [usize; D], device: &Device) -> Tensor<D, Int> {
    Tensor::from_data(TensorData::new(v, shape), device)
}

fn bools<const D: usize>(v: Vec<bool>, shape: [usize; D], device: &Device) -> Tensor<D, Bool> {
    Tensor::from_data(TensorData::new(v, shape), device)
}

/// Raster batch: `[B, C, H, W]` and the ego scalars `[B, 2]` (speed, acceleration).
pub fn raster_batch(
    items: &[(&RasterFeatures, [f32; 2])],
    device: &Device,
) -> (Tensor<4>, Tensor<2>) {
    let b = items.len();
    let (c, s) = items.first().map_or((0, 0), |(r, _)| (r.channels, r.size));
    let mut data = Vec::with_capacity(b * c * s * s);
    let mut ego = Vec::with_capacity(b * 2);
    for (r, e) in items {
        data.extend_from_slice(&r.data);
        ego.extend_from_slice(e);
    }
    (f32s(data, [b, c, s, s], device), f32s(ego, [b, 2], device))
}

/// Vector batch. `hidden` marks ego scalars hidden by state dropout, `[B, 6]` row-major.
pub fn vector_batch(items: &[&VectorFeatures], hidden: Vec<bool>, device: &Device) -> PlanTfInput {
    let b = items.len();
    let first = items[0];
    let a = first.agent_valid.len();
    let t = first.agent_history.len() / (a * AGENT_CHANNELS);
    let m = first.map_valid.len();
    let p = first.map_point_valid.len().checked_div(m).unwrap_or(0);
    let cat_f = |get: &dyn Fn(&VectorFeatures) -> &[f32]| {
        items.iter().flat_map(|f| get(f).iter().copied()).collect::<Vec<f32>>()
    };
    let cat_i = |get: &dyn Fn(&VectorFeatures) -> &[i64]| {
        items.iter().flat_map(|f| get(f).iter().copied()).collect::<Vec<i64>>()
    };
    let cat_b = |get: &dyn Fn(&VectorFeatures) -> &[bool]| {
        items.iter().flat_map(|f| get(f).iter().copied()).collect::<Vec<bool>>()
    };
    let not = |v: Vec<bool>| v.into_iter().map(|x| !x).collect::<Vec<bool>>();
    PlanTfInput {
        agent_history: f32s(cat_f(&|f| &f.agent_history), [b, a, t, AGENT_CHANNELS], device),
        agent_pad: bools(not(cat_b(&|f| &f.agent_valid)), [b, a], device),
        agent_type: ints(cat_i(&|f| &f.agent_type), [b, a], device),
        agent_pos: f32s(cat_f(&|f| &f.agent_pos), [b, a, 4], device),
        ego_state: f32s(cat_f(&|f| &f.ego_state), [b, 6], device),
        ego_state_hidden: bools(hidden, [b, 6], device),
        map_points: f32s(cat_f(&|f| &f.map_points), [b, m, p, MAP_CHANNELS], device),
        map_point_valid: bools(cat_b(&|f| &f.map_point_valid), [b, m, p], device),
        map_pad: bools(not(cat_b(&|f| &f.map_valid)), [b, m], device),
        map_type: ints(cat_i(&|f| &f.map_type), [b, m], device),
        map_on_route: ints(cat_i(&|f| &f.map_on_route), [b, m], device),
        map_light: ints(cat_i(&|f| &f.map_light), [b, m], device),
        map_speed: f32s(cat_f(&|f| &f.map_speed), [b, m, 1], device),
        map_has_speed: f32s(
            items
                .iter()
                .flat_map(|f| f.map_has_speed.iter().map(|h| f32::from(u8::from(*h))))
                .collect(),
            [b, m, 1],
            device,
        ),
        map_pos: f32s(cat_f(&|f| &f.map_pos), [b, m, 4], device),
    }
}
