//! RasterCnn: a small residual CNN over soe-features' raster, regressing future rear-axle
//! poses (nuPlan's raster model, planners.md section 2, sized for a CPU; the ego's speed and
//! acceleration join the head because a single raster frame carries no motion of the ego;
//! GroupNorm replaces BatchNorm).

use crate::kinematic::{self, Decoder};
use crate::raster_conv;
use crate::raster_infer::{Block, ConvLayer, Trunk};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{AdaptiveAvgPool2d, AdaptiveAvgPool2dConfig};
use burn::nn::{GroupNorm, GroupNormConfig, Linear, LinearConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::TensorData;
use burn::tensor::activation::relu;
use serde::{Deserialize, Serialize};

/// RasterCnn sizes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RasterCnnConfig {
    /// Raster channels.
    pub in_channels: usize,
    /// Channel widths of the stem and the three down-sampling stages.
    pub widths: [usize; 4],
    /// Hidden width of the head.
    pub head_hidden: usize,
    /// Output poses.
    pub future_steps: usize,
    /// Side of the pooled feature map the head reads (1: one global average, as nuPlan's
    /// ResNet). A small net's last map is a few cells wide; pooling it to one cell leaves the
    /// head to guess where the lane lies relative to the ego, while `s x s` cells keep it.
    #[serde(default = "one")]
    pub pool_side: usize,
    /// Probability of hiding the ego speed and acceleration (as zeros) from the head in
    /// training, PlanTF's state dropout for the raster: a model that always sees its speed
    /// learns to keep it (standing still behind a queue that moves off). A kinematic decoder
    /// still integrates from the true speed, as PlanTf's does.
    #[serde(default)]
    pub ego_dropout: f64,
    /// How the head's outputs become poses (`poses`, nuPlan's, unless set).
    #[serde(default, skip_serializing_if = "Decoder::is_poses")]
    pub decoder: Decoder,
}

fn one() -> usize {
    1
}

impl Default for RasterCnnConfig {
    fn default() -> Self {
        Self {
            in_channels: 7,
            widths: [16, 32, 64, 96],
            head_hidden: 256,
            future_steps: 16,
            pool_side: 1,
            ego_dropout: 0.0,
            decoder: Decoder::Poses,
        }
    }
}

/// Conv + GroupNorm. GroupNorm rather than ResNet's BatchNorm: no running statistics (so
/// training and closed-loop inference at batch 1 behave alike, and checkpoints carry only
/// parameters with deterministic ids).
#[derive(Module, Debug)]
pub struct ConvBn {
    conv: Conv2d,
    bn: GroupNorm,
}

fn groups(c: usize) -> usize {
    (1..=8).rev().find(|g| c % g == 0).unwrap_or(1)
}

impl ConvBn {
    fn new(c_in: usize, c_out: usize, stride: usize, k: usize, device: &Device) -> Self {
        let pad = k / 2;
        Self {
            conv: Conv2dConfig::new([c_in, c_out], [k, k])
                .with_stride([stride, stride])
                .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
                .with_bias(false)
                .init(device),
            bn: GroupNormConfig::new(groups(c_out), c_out).init(device),
        }
    }
    /// `reference`: Burn's `Conv2d` and `GroupNorm` forwards, for the parity tests.
    fn forward(&self, x: Tensor<4>, reference: bool) -> Tensor<4> {
        if reference {
            return self.bn.forward(self.conv.forward(x));
        }
        let y = if self.conv.kernel_size == [1, 1] {
            raster_conv::conv1x1(x, self.conv.weight.val(), self.conv.stride[0])
        } else {
            self.conv.forward(x)
        };
        raster_conv::group_norm(y, &self.bn)
    }

    /// The parameters as plain buffers for `raster_infer`; `None` if they are not f32.
    fn layer(&self) -> Option<ConvLayer> {
        let vals = |t: Tensor<1>| t.into_data().try_into_vec::<f32>().ok();
        let c_out = self.bn.num_channels;
        let weight = self.conv.weight.val();
        let [_, c_in, k, _] = weight.dims();
        Some(ConvLayer {
            weight: weight.into_data().try_into_vec::<f32>().ok()?,
            c_in,
            c_out,
            k,
            stride: self.conv.stride[0],
            groups: self.bn.num_groups,
            epsilon: self.bn.epsilon as f32,
            gamma: match &self.bn.gamma {
                Some(g) => vals(g.val())?,
                None => vec![1.0; c_out],
            },
            beta: match &self.bn.beta {
                Some(b) => vals(b.val())?,
                None => vec![0.0; c_out],
            },
        })
    }
}

/// A basic residual block (two 3x3 convs), down-sampling with a 1x1 shortcut when needed.
#[derive(Module, Debug)]
pub struct ResBlock {
    a: ConvBn,
    b: ConvBn,
    shortcut: Option<ConvBn>,
}

impl ResBlock {
    fn new(c_in: usize, c_out: usize, stride: usize, device: &Device) -> Self {
        let shortcut =
            (stride != 1 || c_in != c_out).then(|| ConvBn::new(c_in, c_out, stride, 1, device));
        Self {
            a: ConvBn::new(c_in, c_out, stride, 3, device),
            b: ConvBn::new(c_out, c_out, 1, 3, device),
            shortcut,
        }
    }
    fn forward(&self, x: Tensor<4>, reference: bool) -> Tensor<4> {
        let y = self.b.forward(relu(self.a.forward(x.clone(), reference)), reference);
        let s = match &self.shortcut {
            Some(c) => c.forward(x, reference),
            None => x,
        };
        relu(y + s)
    }
}

/// The network.
#[derive(Module, Debug)]
pub struct RasterCnn {
    stem: ConvBn,
    blocks: Vec<ResBlock>,
    pool: AdaptiveAvgPool2d,
    fc1: Linear,
    fc2: Linear,
    future_steps: usize,
    /// Seconds per output step when the head emits controls for the kinematic decoder;
    /// `None` when it emits poses.
    kinematic_step_s: Option<f64>,
    /// Whether the second kinematic control is a curvature ([`Decoder::Curvature`]).
    curvature_steering: bool,
}

/// Ego scalars fed to the head: speed, acceleration.
pub const RASTER_EGO_FEATURES: usize = 2;

impl RasterCnnConfig {
    /// Builds the network (parameters are created lazily on `device`).
    pub fn init(&self, device: &Device) -> RasterCnn {
        let w = self.widths;
        let blocks = vec![
            ResBlock::new(w[0], w[0], 1, device),
            ResBlock::new(w[0], w[1], 2, device),
            ResBlock::new(w[1], w[2], 2, device),
            ResBlock::new(w[2], w[3], 2, device),
        ];
        RasterCnn {
            stem: ConvBn::new(self.in_channels, w[0], 2, 3, device),
            blocks,
            pool: AdaptiveAvgPool2dConfig::new([self.pool_side.max(1); 2]).init(),
            fc1: LinearConfig::new(
                w[3] * self.pool_side.max(1).pow(2) + RASTER_EGO_FEATURES,
                self.head_hidden,
            )
            .init(device),
            fc2: LinearConfig::new(self.head_hidden, self.decoder.outputs(self.future_steps, 3))
                .init(device),
            future_steps: self.future_steps,
            kinematic_step_s: self.decoder.kinematic_step(),
            curvature_steering: matches!(self.decoder, Decoder::Curvature { .. }),
        }
    }
}

impl RasterCnn {
    /// `raster [B, C, H, W]`, `ego [B, 2]` -> poses `[B, steps, 3]` (x, y, heading).
    pub fn forward(&self, raster: Tensor<4>, ego: Tensor<2>) -> Tensor<3> {
        self.forward_impl(raster, ego, None, false)
    }

    /// `forward` in training, where state dropout hides the ego from the head in the rows
    /// whose `ego_shown [B, 2]` is 0 (`Batch::Raster`); the kinematic decoder still
    /// integrates from `ego`'s speed.
    pub fn forward_shown(
        &self,
        raster: Tensor<4>,
        ego: Tensor<2>,
        ego_shown: Option<Tensor<2>>,
    ) -> Tensor<3> {
        self.forward_impl(raster, ego, ego_shown, false)
    }

    /// `forward` through Burn's `Conv2d` and `GroupNorm` modules only (the formulation before
    /// `raster_conv`), kept so that tests can check that both compute the same function.
    #[doc(hidden)]
    pub fn forward_reference(&self, raster: Tensor<4>, ego: Tensor<2>) -> Tensor<3> {
        self.forward_impl(raster, ego, None, true)
    }

    /// Inference: `forward`'s function with the convolutional trunk run on plain buffers
    /// (`raster_infer`: faster on the CPU, same result for any thread count). Records no
    /// autodiff graph, so it is for the plain device; falls back to `forward` if the
    /// parameters or the raster are not f32.
    pub fn infer(&self, raster: Tensor<4>, ego: Tensor<2>) -> Tensor<3> {
        match self.trunk() {
            Some(t) => self.infer_with(&t, raster, ego),
            None => self.forward(raster, ego),
        }
    }

    /// The trunk's parameters copied out once, for callers that run `infer_with` repeatedly.
    pub(crate) fn trunk(&self) -> Option<Trunk> {
        let blocks = self.blocks.iter().map(|b| {
            Some(Block {
                a: b.a.layer()?,
                b: b.b.layer()?,
                shortcut: match &b.shortcut {
                    Some(s) => Some(s.layer()?),
                    None => None,
                },
            })
        });
        Some(Trunk {
            stem: self.stem.layer()?,
            blocks: blocks.collect::<Option<_>>()?,
            pool_side: self.pool.output_size[0],
        })
    }

    /// `infer` with a trunk from `trunk()` of this model.
    pub(crate) fn infer_with(&self, trunk: &Trunk, raster: Tensor<4>, ego: Tensor<2>) -> Tensor<3> {
        let [batch, c, h, w] = raster.dims();
        if c != trunk.stem.c_in {
            return self.forward(raster, ego);
        }
        let device = raster.device();
        let data = match raster.clone().into_data().try_into_vec::<f32>() {
            Ok(v) => v,
            Err(_) => return self.forward(raster, ego),
        };
        let feats = trunk.run(&data, batch, h, w);
        let shape = [batch, trunk.out_features()];
        self.head(Tensor::from_data(TensorData::new(feats, shape), &device), ego, None)
    }

    fn forward_impl(
        &self,
        raster: Tensor<4>,
        ego: Tensor<2>,
        ego_shown: Option<Tensor<2>>,
        reference: bool,
    ) -> Tensor<3> {
        let mut x = relu(self.stem.forward(raster, reference));
        for b in &self.blocks {
            x = b.forward(x, reference);
        }
        let [batch, c, _, _] = x.dims();
        let side = self.pool.output_size[0];
        self.head(self.pool.forward(x).reshape([batch, c * side * side]), ego, ego_shown)
    }

    /// Pooled features `[B, C * side^2]` and ego `[B, 2]` -> poses.
    fn head(&self, x: Tensor<2>, ego: Tensor<2>, ego_shown: Option<Tensor<2>>) -> Tensor<3> {
        let [batch, _] = x.dims();
        let speed = ego.clone().narrow(1, 0, 1);
        let seen = match ego_shown {
            Some(shown) => ego * shown,
            None => ego,
        };
        let h = relu(self.fc1.forward(Tensor::cat(vec![x, seen], 1)));
        let out = self.fc2.forward(h);
        if let Some(step_s) = self.kinematic_step_s {
            let controls = out.reshape([batch, self.future_steps, 2]);
            return kinematic::integrate(
                controls,
                speed,
                step_s,
                kinematic::Steering::from_curvature_flag(self.curvature_steering),
            );
        }
        out.reshape([batch, self.future_steps, 3])
    }
}
