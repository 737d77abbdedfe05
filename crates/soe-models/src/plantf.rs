//! PlanTf: a PlanTF-like transformer planner (planners.md section 1), sized for a CPU.
//!
//! As in PlanTF: agent-history tokens from per-step differences, a state-dropout ego encoder
//! (a learned query attending over one token per ego scalar, speed/acceleration/steering hidden
//! at random in training), PointNet-like polyline tokens with type / on-route / light /
//! speed-limit embeddings, a positional MLP, pre-norm transformer encoder layers, a
//! multi-modal trajectory decoder trained winner-takes-all with mode classification, and an
//! agent-prediction head. Simplified ("-like"): the neighbourhood-attention history encoder is
//! an MLP over the flattened differences, and LayerNorm replaces the map encoder's BatchNorm.

use crate::kinematic::{self, Decoder};
use burn::nn::attention::{MhaInput, MultiHeadAttention, MultiHeadAttentionConfig};
use burn::nn::transformer::{
    TransformerEncoder, TransformerEncoderConfig, TransformerEncoderInput,
};
use burn::nn::{Embedding, EmbeddingConfig, LayerNorm, LayerNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;
use serde::{Deserialize, Serialize};
use soe_features::vector::{AGENT_CHANNELS, AGENT_TYPES, MAP_CHANNELS};

/// PlanTf sizes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanTfConfig {
    /// Token width.
    pub dim: usize,
    /// Encoder layers.
    pub layers: usize,
    /// Attention heads.
    pub heads: usize,
    /// Trajectory modes.
    pub modes: usize,
    /// Output poses at 0.1 s.
    pub future_steps: usize,
    /// History step pairs per agent.
    pub history_steps: usize,
    /// Points per polyline.
    pub polyline_points: usize,
    /// Probability of hiding each of speed, acceleration, steering in training (PlanTF: 0.75).
    pub state_dropout: f64,
    /// How the mode head's outputs become poses (`poses`, PlanTF's, unless set). The
    /// kinematic decoder integrates from the ego's speed even where state dropout hides it
    /// from the encoder: the network still has to plan from the scene.
    #[serde(default, skip_serializing_if = "Decoder::is_poses")]
    pub decoder: Decoder,
}

impl Default for PlanTfConfig {
    fn default() -> Self {
        Self {
            dim: 64,
            layers: 2,
            heads: 4,
            modes: 6,
            future_steps: 80,
            history_steps: 20,
            polyline_points: 20,
            state_dropout: 0.75,
            decoder: Decoder::Poses,
        }
    }
}

/// Linear, LayerNorm, ReLU, Linear.
#[derive(Module, Debug)]
pub struct Head {
    pub(crate) a: Linear,
    pub(crate) norm: LayerNorm,
    pub(crate) b: Linear,
}

impl Head {
    fn new(d_in: usize, hidden: usize, d_out: usize, device: &Device) -> Self {
        Self {
            a: LinearConfig::new(d_in, hidden).init(device),
            norm: LayerNormConfig::new(hidden).init(device),
            b: LinearConfig::new(hidden, d_out).init(device),
        }
    }
    fn forward<const D: usize>(&self, x: Tensor<D>) -> Tensor<D> {
        self.b.forward(relu(self.norm.forward(self.a.forward(x))))
    }
}

/// Version of PlanTf's layers, part of a training run's key: a checkpoint of another
/// version is another network (2: the positional and speed-limit MLPs without LayerNorm).
pub const PLANTF_VERSION: u32 = 2;

/// Linear, ReLU, Linear: PlanTF's positional and speed-limit MLPs. No LayerNorm between
/// them: normalising `W·(x, y, cos, sin) + b` over its features keeps a position's direction
/// and loses most of its distance (an agent 10 m and 40 m ahead embed alike), and a position
/// reaches the model through this MLP only (the histories are per-step differences).
#[derive(Module, Debug)]
pub struct Mlp {
    pub(crate) a: Linear,
    pub(crate) b: Linear,
}

impl Mlp {
    fn new(d_in: usize, hidden: usize, d_out: usize, device: &Device) -> Self {
        Self {
            a: LinearConfig::new(d_in, hidden).init(device),
            b: LinearConfig::new(hidden, d_out).init(device),
        }
    }
    fn forward<const D: usize>(&self, x: Tensor<D>) -> Tensor<D> {
        self.b.forward(relu(self.a.forward(x)))
    }
}

/// A batch of vector features as tensors (see `soe_features::VectorFeatures` for the layout).
#[derive(Debug, Clone)]
pub struct PlanTfInput {
    /// `[B, A, T, 9]`.
    pub agent_history: Tensor<4>,
    /// `[B, A]` true = padding.
    pub agent_pad: Tensor<2, Bool>,
    /// `[B, A]`.
    pub agent_type: Tensor<2, Int>,
    /// `[B, A, 4]`.
    pub agent_pos: Tensor<3>,
    /// `[B, 6]`.
    pub ego_state: Tensor<2>,
    /// `[B, 6]` true = hide this ego scalar (state dropout; all false at inference).
    pub ego_state_hidden: Tensor<2, Bool>,
    /// `[B, M, P, 6]`.
    pub map_points: Tensor<4>,
    /// `[B, M, P]` true = valid point.
    pub map_point_valid: Tensor<3, Bool>,
    /// `[B, M]` true = padding.
    pub map_pad: Tensor<2, Bool>,
    /// `[B, M]`.
    pub map_type: Tensor<2, Int>,
    /// `[B, M]`.
    pub map_on_route: Tensor<2, Int>,
    /// `[B, M]`.
    pub map_light: Tensor<2, Int>,
    /// `[B, M, 1]`.
    pub map_speed: Tensor<3>,
    /// `[B, M, 1]` 1.0 where a limit exists.
    pub map_has_speed: Tensor<3>,
    /// `[B, M, 4]`.
    pub map_pos: Tensor<3>,
}

/// PlanTf's outputs.
#[derive(Debug, Clone)]
pub struct PlanTfOutput {
    /// `[B, K, steps, 4]`: x, y, cos, sin.
    pub trajectories: Tensor<4>,
    /// `[B, K]` mode logits.
    pub logits: Tensor<2>,
    /// `[B, A-1, steps, 2]` other agents' future displacement.
    pub predictions: Tensor<4>,
}

/// The network.
#[derive(Module, Debug)]
pub struct PlanTf {
    pub(crate) history: Head,
    pub(crate) type_emb: Embedding,
    pub(crate) state_proj: Vec<Linear>,
    pub(crate) state_pos: Embedding,
    pub(crate) state_query: Embedding,
    pub(crate) state_attn: MultiHeadAttention,
    pub(crate) point_mlp: Head,
    pub(crate) point_mlp2: Head,
    pub(crate) map_type: Embedding,
    pub(crate) map_route: Embedding,
    pub(crate) map_light: Embedding,
    pub(crate) speed_mlp: Mlp,
    pub(crate) speed_unknown: Embedding,
    pub(crate) pos_mlp: Mlp,
    pub(crate) encoder: TransformerEncoder,
    pub(crate) norm: LayerNorm,
    pub(crate) mode_proj: Linear,
    pub(crate) loc_head: Head,
    pub(crate) pi_head: Head,
    pub(crate) pred_head: Head,
    pub(crate) dim: usize,
    pub(crate) modes: usize,
    pub(crate) steps: usize,
    /// Seconds per step when the mode head emits controls for the kinematic decoder; `None`
    /// when it emits poses.
    pub(crate) kinematic_step_s: Option<f64>,
    /// Whether the second kinematic control is a curvature ([`Decoder::Curvature`]).
    pub(crate) curvature_steering: bool,
}

impl PlanTfConfig {
    /// Builds the network.
    pub fn init(&self, device: &Device) -> PlanTf {
        let d = self.dim;
        PlanTf {
            history: Head::new(self.history_steps * AGENT_CHANNELS, 2 * d, d, device),
            type_emb: EmbeddingConfig::new(AGENT_TYPES, d).init(device),
            state_proj: (0..6).map(|_| LinearConfig::new(1, d).init(device)).collect(),
            state_pos: EmbeddingConfig::new(6, d).init(device),
            state_query: EmbeddingConfig::new(1, d).init(device),
            state_attn: MultiHeadAttentionConfig::new(d, self.heads.clamp(1, 4))
                .with_dropout(0.0)
                .init(device),
            point_mlp: Head::new(MAP_CHANNELS, d, 2 * d, device),
            point_mlp2: Head::new(4 * d, 2 * d, d, device),
            map_type: EmbeddingConfig::new(3, d).init(device),
            map_route: EmbeddingConfig::new(2, d).init(device),
            map_light: EmbeddingConfig::new(4, d).init(device),
            speed_mlp: Mlp::new(1, d, d, device),
            speed_unknown: EmbeddingConfig::new(1, d).init(device),
            pos_mlp: Mlp::new(4, d, d, device),
            encoder: TransformerEncoderConfig::new(d, 4 * d, self.heads, self.layers)
                .with_dropout(0.0)
                .with_norm_first(true)
                .init(device),
            norm: LayerNormConfig::new(d).init(device),
            mode_proj: LinearConfig::new(d, self.modes * d).init(device),
            loc_head: Head::new(d, 2 * d, self.decoder.outputs(self.future_steps, 4), device),
            pi_head: Head::new(d, 2 * d, 1, device),
            pred_head: Head::new(d, 2 * d, self.future_steps * 2, device),
            dim: d,
            modes: self.modes,
            steps: self.future_steps,
            kinematic_step_s: self.decoder.kinematic_step(),
            curvature_steering: matches!(self.decoder, Decoder::Curvature { .. }),
        }
    }
}

impl PlanTf {
    /// PointNet's second stage, `point_mlp2(cat(f1, max_p f1))` for `f1 [b, m, p, 2d]`, with
    /// its first linear layer split by rows of the weight: `f1 · W_top` per point plus
    /// `max_p f1 · W_bottom + bias` once per polyline, broadcast over the points. The same
    /// function (up to float rounding) with no `[b·m·p, 4d]` concatenation and half the
    /// multiply-adds of that layer; the checkpoint layout is unchanged.
    fn point_mlp2_of(&self, f1: Tensor<4>, [b, m, p]: [usize; 3], d: usize) -> Tensor<4> {
        use burn::tensor::module::linear;
        let lin = &self.point_mlp2.a;
        let w = lin.weight.val();
        let (w_top, w_bottom) = (w.clone().narrow(0, 0, 2 * d), w.narrow(0, 2 * d, 2 * d));
        let pooled = f1.clone().max_dim(2).reshape([b * m, 2 * d]);
        let per_poly = linear(pooled, w_bottom, lin.bias.as_ref().map(|x| x.val()));
        let per_point = linear(f1.reshape([b * m * p, 2 * d]), w_top, None);
        let h = per_point.reshape([b * m, p, 2 * d]) + per_poly.reshape([b * m, 1, 2 * d]);
        let h = relu(self.point_mlp2.norm.forward(h));
        self.point_mlp2.b.forward(h).reshape([b, m, p, d])
    }

    /// The mode head's output `[B, modes, steps * (4 or 2)]` as `[B, modes, steps, 4]` (x, y,
    /// cos, sin): as it is, or integrated from `speed [B, 1]` by the kinematic decoder.
    fn trajectories(&self, out: Tensor<3>, speed: Tensor<2>) -> Tensor<4> {
        let [b, k, _] = out.dims();
        let steps = self.steps;
        let Some(step_s) = self.kinematic_step_s else {
            return out.reshape([b, k, steps, 4]);
        };
        let speed = speed.repeat_dim(1, k).reshape([b * k, 1]);
        let controls = out.reshape([b * k, steps, 2]);
        kinematic::with_cos_sin(kinematic::integrate(
            controls,
            speed,
            step_s,
            kinematic::Steering::from_curvature_flag(self.curvature_steering),
        ))
        .reshape([b, k, steps, 4])
    }

    /// One forward pass.
    pub fn forward(&self, x: PlanTfInput) -> PlanTfOutput {
        let device = x.agent_history.device();
        let d = self.dim;
        let [b, a, t, c] = x.agent_history.dims();
        let speed_now = x.ego_state.clone().narrow(1, 3, 1);
        // Agents: history MLP + type embedding.
        let hist = self.history.forward(x.agent_history.reshape([b, a, t * c]));
        let mut agents = hist + self.type_emb.forward(x.agent_type);
        // Ego token: state-dropout encoder.
        let tokens: Vec<Tensor<3>> = (0..6)
            .map(|i| {
                self.state_proj[i].forward(x.ego_state.clone().narrow(1, i, 1)).reshape([b, 1, d])
            })
            .collect();
        let idx = Tensor::<1, Int>::arange(0..6, &device).reshape([1, 6]).repeat_dim(0, b);
        let state_tokens = Tensor::cat(tokens, 1) + self.state_pos.forward(idx);
        let q = self.state_query.forward(Tensor::<2, Int>::zeros([b, 1], &device));
        let ego = self
            .state_attn
            .forward(
                MhaInput::new(q, state_tokens.clone(), state_tokens).mask_pad(x.ego_state_hidden),
            )
            .context;
        agents = Tensor::cat(vec![ego, agents.narrow(1, 1, a - 1)], 1);
        // Map: PointNet over points, max-pooled, twice; attribute embeddings.
        let [_, m, p, mc] = x.map_points.dims();
        // The padding mask stays [B, M, P, 1]: mask_fill broadcasts it over the channels
        // (repeating it to [B, M, P, 2d] cost a seventh of a closed-loop step).
        let pad_point = x.map_point_valid.reshape([b, m, p, 1]).bool_not();
        let f1 =
            self.point_mlp.forward(x.map_points.reshape([b * m * p, mc])).reshape([b, m, p, 2 * d]);
        let f1 = f1.mask_fill(pad_point.clone(), 0.0);
        let f2 = self.point_mlp2_of(f1, [b, m, p], d);
        let poly = f2.mask_fill(pad_point, 0.0).max_dim(2).reshape([b, m, d]);
        let speed = self.speed_mlp.forward(x.map_speed) * x.map_has_speed.clone()
            + self.speed_unknown.forward(Tensor::<2, Int>::zeros([b, m], &device))
                * (x.map_has_speed.neg() + 1.0);
        let map = poly
            + self.map_type.forward(x.map_type)
            + self.map_route.forward(x.map_on_route)
            + self.map_light.forward(x.map_light)
            + speed;
        // Fusion.
        let pos = self.pos_mlp.forward(Tensor::cat(vec![x.agent_pos, x.map_pos], 1));
        let tokens = Tensor::cat(vec![agents, map], 1) + pos;
        let pad = Tensor::cat(vec![x.agent_pad, x.map_pad], 1);
        let enc = self
            .norm
            .forward(self.encoder.forward(TransformerEncoderInput::new(tokens).mask_pad(pad)));
        // Decoder on the ego token.
        let ego_tok = enc.clone().narrow(1, 0, 1).reshape([b, d]);
        let modes = self.mode_proj.forward(ego_tok).reshape([b, self.modes, d]);
        let trajectories = self.trajectories(self.loc_head.forward(modes.clone()), speed_now);
        let logits = self.pi_head.forward(modes).reshape([b, self.modes]);
        let predictions =
            self.pred_head.forward(enc.narrow(1, 1, a - 1)).reshape([b, a - 1, self.steps, 2]);
        PlanTfOutput { trajectories, logits, predictions }
    }
}
