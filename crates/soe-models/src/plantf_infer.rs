//! PlanTf's closed-loop inference on plain `f32` buffers: `forward` followed by
//! `most_likely`, per sample, straight from `VectorFeatures`.
//!
//! Why: Burn's op-by-op forward spent most of a closed-loop step outside its GEMMs (allocation,
//! copies, masks over padding), and only the ego token's decoded plan is used. Three
//! shortcuts keep the function and drop work:
//! - padded agents, polylines and map points are left out. They are masked as attention keys
//!   (weight `exp(-1e4 - max)`, exactly 0 in f32) and zeroed before PointNet's max pools, so
//!   the only trace of a padded point is a 0 in its polyline's max, which is kept;
//! - the last encoder layer is run for the ego token's query only (the others' outputs feed
//!   only the agent-prediction head, which planning does not read);
//! - no agent-prediction head.
//!
//! Samples run in parallel on the current rayon pool, each wholly on one thread with ndarray's
//! `general_mat_mul` (single-threaded unless the `ndarray` feature turns on matrixmultiply's
//! threading, which does not change its result), so the result does not depend on the thread
//! count. Preconditions, checked: agent row 0 is the ego (as `build_vector` makes it), and
//! the attention masks zero a padded key's weight (Burn's `min_float` -1e4). Training keeps Burn's modules; `tests/plantf_infer.rs` bounds the difference.

use crate::plantf::{Head, PlanTf};
use burn::nn::activation::Activation;
use burn::nn::attention::MultiHeadAttention;
use burn::nn::{Embedding, LayerNorm, Linear};
use burn::prelude::*;
use ndarray::linalg::general_mat_mul;
use ndarray::{ArrayView2, ArrayViewMut2};
use rayon::prelude::*;
use soe_features::VectorFeatures;
use soe_features::vector::MAP_CHANNELS;

/// LayerNorm's epsilon. Burn keeps it private; PlanTf builds every LayerNorm with the default
/// (`LayerNormConfig` and `TransformerEncoderConfig::layer_norm_eps`, both 1e-5).
const LAYER_NORM_EPS: f32 = 1e-5;

fn floats<const D: usize>(t: Tensor<D>) -> Option<Vec<f32>> {
    t.into_data().try_into_vec::<f32>().ok()
}

/// A linear layer `y = x W + b`, `W` row-major `[d_in, d_out]` as Burn stores it.
#[derive(Debug, Clone)]
struct Dense {
    w: Vec<f32>,
    b: Option<Vec<f32>>,
    d_in: usize,
    d_out: usize,
}

impl Dense {
    fn of(l: &Linear) -> Option<Self> {
        let [d_in, d_out] = l.weight.dims();
        let b = match &l.bias {
            Some(b) => Some(floats(b.val())?),
            None => None,
        };
        Some(Self { w: floats(l.weight.val())?, b, d_in, d_out })
    }

    /// `x [rows, d_in]` -> `[rows, d_out]`.
    fn apply(&self, x: &[f32], rows: usize) -> Vec<f32> {
        let mut out = vec![0.0f32; rows * self.d_out];
        if let Some(b) = &self.b {
            out.chunks_exact_mut(self.d_out).for_each(|r| r.copy_from_slice(b));
        }
        let beta = if self.b.is_some() { 1.0 } else { 0.0 };
        // Shapes agree by construction (checked once per sample), so these cannot fail.
        if let (Ok(a), Ok(w), Ok(mut c)) = (
            ArrayView2::from_shape((rows, self.d_in), &x[..rows * self.d_in]),
            ArrayView2::from_shape((self.d_in, self.d_out), &self.w[..]),
            ArrayViewMut2::from_shape((rows, self.d_out), &mut out[..]),
        ) {
            general_mat_mul(1.0, &a, &w, beta, &mut c);
        }
        out
    }
}

/// LayerNorm's affine parameters.
#[derive(Debug, Clone)]
struct Norm {
    gamma: Vec<f32>,
    beta: Vec<f32>,
}

impl Norm {
    fn of(n: &LayerNorm) -> Option<Self> {
        let gamma = floats(n.gamma.val())?;
        let beta = match &n.beta {
            Some(b) => floats(b.val())?,
            None => vec![0.0; gamma.len()],
        };
        Some(Self { gamma, beta })
    }

    /// In place on every row of `x` (two-pass, biased variance, as Burn's), summing in eight
    /// f32 lanes so that the loops vectorise.
    fn apply(&self, x: &mut [f32]) {
        let d = self.gamma.len();
        let lanes = |row: &[f32], f: &dyn Fn(f32) -> f32| {
            let mut acc = [0.0f32; 8];
            let chunks = row.chunks_exact(8);
            let tail: f32 = chunks.remainder().iter().map(|&v| f(v)).sum();
            for c in chunks {
                acc.iter_mut().zip(c).for_each(|(a, &v)| *a += f(v));
            }
            acc.iter().sum::<f32>() + tail
        };
        for row in x.chunks_exact_mut(d) {
            let mean = lanes(row, &|v| v) / d as f32;
            let var = lanes(row, &|v| (v - mean) * (v - mean)) / d as f32;
            let inv = 1.0 / (var + LAYER_NORM_EPS).sqrt();
            for ((v, g), b) in row.iter_mut().zip(&self.gamma).zip(&self.beta) {
                *v = (*v - mean) * inv * g + b;
            }
        }
    }
}

/// `Head` (Linear, LayerNorm, ReLU, Linear) or `plantf::Mlp` (no LayerNorm).
#[derive(Debug, Clone)]
struct Mlp {
    a: Dense,
    norm: Option<Norm>,
    b: Dense,
}

impl Mlp {
    fn of(h: &Head) -> Option<Self> {
        Some(Self { a: Dense::of(&h.a)?, norm: Some(Norm::of(&h.norm)?), b: Dense::of(&h.b)? })
    }

    fn of_plain(m: &crate::plantf::Mlp) -> Option<Self> {
        Some(Self { a: Dense::of(&m.a)?, norm: None, b: Dense::of(&m.b)? })
    }

    fn apply(&self, x: &[f32], rows: usize) -> Vec<f32> {
        let mut h = self.a.apply(x, rows);
        if let Some(norm) = &self.norm {
            norm.apply(&mut h);
        }
        h.iter_mut().for_each(|v| *v = v.max(0.0));
        self.b.apply(&h, rows)
    }
}

/// Multi-head attention without masks (padding is left out of the keys instead).
#[derive(Debug, Clone)]
struct Attention {
    q: Dense,
    k: Dense,
    v: Dense,
    o: Dense,
    heads: usize,
    d_k: usize,
}

impl Attention {
    fn of(m: &MultiHeadAttention) -> Option<Self> {
        // Leaving padded keys out is exact only if masking zeroes their weight in f32.
        if m.quiet_softmax || m.min_float > -1e4 {
            return None;
        }
        Some(Self {
            q: Dense::of(&m.query)?,
            k: Dense::of(&m.key)?,
            v: Dense::of(&m.value)?,
            o: Dense::of(&m.output)?,
            heads: m.n_heads,
            d_k: m.d_k,
        })
    }

    /// Queries `xq [nq, d]` attending over `xkv [nk, d]` -> `[nq, d]`.
    fn apply(&self, xq: &[f32], nq: usize, xkv: &[f32], nk: usize) -> Vec<f32> {
        let (q, k, v) = (self.q.apply(xq, nq), self.k.apply(xkv, nk), self.v.apply(xkv, nk));
        let d = self.heads * self.d_k;
        let scale = (self.d_k as f32).sqrt();
        let mut ctx = vec![0.0f32; nq * d];
        let mut w = vec![0.0f32; nk];
        for h in 0..self.heads {
            let off = h * self.d_k;
            for i in 0..nq {
                let qi = &q[i * d + off..][..self.d_k];
                for (j, wj) in w.iter_mut().enumerate() {
                    let kj = &k[j * d + off..][..self.d_k];
                    *wj = qi.iter().zip(kj).map(|(a, b)| a * b).sum::<f32>() / scale;
                }
                let max = w.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                w.iter_mut().for_each(|x| *x = (*x - max).exp());
                let sum: f32 = w.iter().sum();
                let ci = &mut ctx[i * d + off..][..self.d_k];
                for (j, wj) in w.iter().enumerate() {
                    let p = wj / sum;
                    for (c, vv) in ci.iter_mut().zip(&v[j * d + off..][..self.d_k]) {
                        *c += p * vv;
                    }
                }
            }
        }
        self.o.apply(&ctx, nq)
    }
}

/// The feed-forward activation of the encoder layers.
#[derive(Debug, Clone, Copy)]
enum Act {
    Gelu,
    GeluTanh,
    Relu,
}

impl Act {
    fn of(a: &Activation) -> Option<Self> {
        match a {
            Activation::Gelu(g) if g.approximate => Some(Self::GeluTanh),
            Activation::Gelu(_) => Some(Self::Gelu),
            Activation::Relu(_) => Some(Self::Relu),
            _ => None,
        }
    }

    fn apply(self, x: &mut [f32]) {
        match self {
            Self::Gelu => {
                let s = std::f32::consts::SQRT_2;
                x.iter_mut().for_each(|v| *v = 0.5 * *v * (1.0 + libm::erff(*v / s)));
            }
            Self::GeluTanh => {
                let c = (std::f64::consts::FRAC_2_SQRT_PI * std::f64::consts::FRAC_1_SQRT_2) as f32;
                x.iter_mut().for_each(|v| {
                    *v = *v * ((c * (*v + 0.044715 * *v * *v * *v)).tanh() + 1.0) * 0.5;
                });
            }
            Self::Relu => x.iter_mut().for_each(|v| *v = v.max(0.0)),
        }
    }
}

/// A pre-norm encoder layer: `x + attn(norm_attn(x))`, then `x + ffn(norm_ffn(x))`.
#[derive(Debug, Clone)]
struct EncoderLayer {
    attn: Attention,
    norm_attn: Norm,
    norm_ffn: Norm,
    ff_in: Dense,
    ff_out: Dense,
    act: Act,
}

impl EncoderLayer {
    /// `x [n, d]` in place; only its first `nq` rows are updated (and valid) afterwards.
    fn apply(&self, x: &mut Vec<f32>, n: usize, nq: usize) {
        let d = self.norm_attn.gamma.len();
        let mut normed = x[..n * d].to_vec();
        self.norm_attn.apply(&mut normed);
        let a = self.attn.apply(&normed[..nq * d], nq, &normed, n);
        x.truncate(nq * d);
        x.iter_mut().zip(&a).for_each(|(v, r)| *v += r);
        let mut h = x.clone();
        self.norm_ffn.apply(&mut h);
        let mut f = self.ff_in.apply(&h, nq);
        self.act.apply(&mut f);
        let f = self.ff_out.apply(&f, nq);
        x.iter_mut().zip(&f).for_each(|(v, r)| *v += r);
    }
}

/// An embedding table `[n, d]`.
#[derive(Debug, Clone)]
struct Table {
    rows: Vec<f32>,
    d: usize,
}

impl Table {
    fn of(e: &Embedding) -> Option<Self> {
        let [_, d] = e.weight.dims();
        Some(Self { rows: floats(e.weight.val())?, d })
    }

    /// Row `i`; an index outside the table is an error naming `what`.
    fn row(&self, i: i64, what: &str) -> Result<&[f32], String> {
        usize::try_from(i)
            .ok()
            .and_then(|i| Some((i.checked_mul(self.d)?, i.checked_add(1)?.checked_mul(self.d)?)))
            .and_then(|(lo, hi)| self.rows.get(lo..hi))
            .ok_or_else(|| format!("{what} {i} outside its embedding table"))
    }
}

/// PlanTf's parameters copied out of the Burn module once, for closed-loop planning.
#[derive(Debug, Clone)]
pub struct PlanTfInference {
    history: Mlp,
    type_emb: Table,
    /// Per ego scalar, its `Linear(1, d)`.
    state_proj: Vec<Dense>,
    state_pos: Table,
    state_query: Table,
    state_attn: Attention,
    point_mlp: Mlp,
    /// `point_mlp2`'s first layer split by rows: per point (`f1` rows) and per polyline
    /// (the max-pooled rows, with the bias), as `PlanTf::point_mlp2_of`.
    point2_top: Dense,
    point2_pool: Dense,
    point2_norm: Norm,
    point2_out: Dense,
    map_type: Table,
    map_route: Table,
    map_light: Table,
    speed_mlp: Mlp,
    speed_unknown: Table,
    pos_mlp: Mlp,
    layers: Vec<EncoderLayer>,
    norm: Norm,
    mode_proj: Dense,
    loc_head: Mlp,
    pi_head: Mlp,
    dim: usize,
    modes: usize,
    steps: usize,
    /// Seconds per step of the kinematic decoder (`PlanTf::kinematic_step_s`).
    kinematic_step_s: Option<f64>,
    /// `PlanTf::curvature_steering`.
    curvature_steering: bool,
}

impl PlanTf {
    /// The parameters for [`PlanTfInference`]; `None` if they are not f32 or the encoder uses
    /// something it does not implement (quiet softmax, another activation).
    pub fn inference(&self) -> Option<PlanTfInference> {
        let d = self.dim;
        let lin2 = Dense::of(&self.point_mlp2.a)?;
        if lin2.d_in != 4 * d {
            return None;
        }
        let (out, (w_top, w_pool)) = (lin2.d_out, lin2.w.split_at(2 * d * lin2.d_out));
        let top = Dense { w: w_top.to_vec(), b: None, d_in: 2 * d, d_out: out };
        let pool = Dense { w: w_pool.to_vec(), b: lin2.b.clone(), d_in: 2 * d, d_out: out };
        let state_proj = self.state_proj.iter().map(Dense::of).collect::<Option<Vec<_>>>()?;
        let layers = self
            .encoder
            .layers
            .iter()
            .map(|l| {
                Some(EncoderLayer {
                    attn: Attention::of(&l.mha)?,
                    // Burn's pre-norm layer normalises with norm_2 before attention and
                    // norm_1 before the feed-forward network.
                    norm_attn: Norm::of(&l.norm_2)?,
                    norm_ffn: Norm::of(&l.norm_1)?,
                    ff_in: Dense::of(&l.pwff.linear_inner)?,
                    ff_out: Dense::of(&l.pwff.linear_outer)?,
                    act: Act::of(&l.pwff.activation)?,
                })
            })
            .collect::<Option<Vec<_>>>()?;
        if self.encoder.layers.iter().any(|l| !l.norm_first) {
            return None;
        }
        Some(PlanTfInference {
            history: Mlp::of(&self.history)?,
            type_emb: Table::of(&self.type_emb)?,
            state_proj,
            state_pos: Table::of(&self.state_pos)?,
            state_query: Table::of(&self.state_query)?,
            state_attn: Attention::of(&self.state_attn)?,
            point_mlp: Mlp::of(&self.point_mlp)?,
            point2_top: top,
            point2_pool: pool,
            point2_norm: Norm::of(&self.point_mlp2.norm)?,
            point2_out: Dense::of(&self.point_mlp2.b)?,
            map_type: Table::of(&self.map_type)?,
            map_route: Table::of(&self.map_route)?,
            map_light: Table::of(&self.map_light)?,
            speed_mlp: Mlp::of_plain(&self.speed_mlp)?,
            speed_unknown: Table::of(&self.speed_unknown)?,
            pos_mlp: Mlp::of_plain(&self.pos_mlp)?,
            layers,
            norm: Norm::of(&self.norm)?,
            mode_proj: Dense::of(&self.mode_proj)?,
            loc_head: Mlp::of(&self.loc_head)?,
            pi_head: Mlp::of(&self.pi_head)?,
            dim: d,
            modes: self.modes,
            steps: self.steps,
            kinematic_step_s: self.kinematic_step_s,
            curvature_steering: self.curvature_steering,
        })
    }
}

impl PlanTfInference {
    /// Output poses per plan.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The most likely mode's trajectory of every sample, `[B, steps, 4]` row-major (x, y,
    /// cos, sin): `most_likely(forward(vector_batch(items)))` with no state hidden. Features
    /// whose sizes do not fit the model are an error naming the field.
    pub fn most_likely(&self, items: &[&VectorFeatures]) -> Result<Vec<f32>, String> {
        let per = self.steps * 4;
        let mut out = vec![0.0f32; items.len() * per];
        let errors: Vec<String> = out
            .par_chunks_mut(per.max(1))
            .zip(items.par_iter())
            .filter_map(|(o, f)| self.sample(f, o).err())
            .collect();
        match errors.into_iter().next() {
            Some(e) => Err(e),
            None => Ok(out),
        }
    }

    fn check(&self, f: &VectorFeatures) -> Result<(usize, usize), String> {
        let a = f.agent_valid.len();
        let m = f.map_valid.len();
        let p = f.map_point_valid.len().checked_div(m).unwrap_or(0);
        let fits = [
            ("agent_history", f.agent_history.len(), a * self.history.a.d_in),
            ("agent_type", f.agent_type.len(), a),
            ("agent_pos", f.agent_pos.len(), a * 4),
            ("ego_state", f.ego_state.len(), self.state_proj.len()),
            ("map_points", f.map_points.len(), m * p * MAP_CHANNELS),
            ("map_point_valid", f.map_point_valid.len(), m * p),
            ("map_type", f.map_type.len(), m),
            ("map_on_route", f.map_on_route.len(), m),
            ("map_light", f.map_light.len(), m),
            ("map_speed", f.map_speed.len(), m),
            ("map_has_speed", f.map_has_speed.len(), m),
            ("map_pos", f.map_pos.len(), m * 4),
        ];
        for (name, got, want) in fits {
            if got != want {
                return Err(format!(
                    "vector features: {name} has {got} values, the model takes {want}"
                ));
            }
        }
        // Exactness needs the ego row as a key (it is never padding in `build_vector`) and
        // points to pool over.
        if a == 0 || !f.agent_valid[0] {
            return Err("vector features: agent row 0 is not a valid ego row".into());
        }
        if m > 0 && p == 0 {
            return Err("vector features: polylines without points".into());
        }
        Ok((m, p))
    }

    /// The ego token: the learned query attending over one token per ego scalar.
    fn ego_token(&self, ego_state: &[f32]) -> Result<Vec<f32>, String> {
        let d = self.dim;
        let mut tokens = Vec::with_capacity(6 * d);
        for (i, (lin, x)) in self.state_proj.iter().zip(ego_state).enumerate() {
            let pos = self.state_pos.row(i as i64, "ego scalar")?;
            let s = lin.apply(std::slice::from_ref(x), 1);
            tokens.extend(s.iter().zip(pos).map(|(s, p)| s + p));
        }
        let q = self.state_query.row(0, "state query")?;
        Ok(self.state_attn.apply(q, 1, &tokens, self.state_proj.len()))
    }

    /// One polyline token (before its attribute embeddings) per valid polyline: PointNet over
    /// its valid points, max-pooled, twice. A polyline with a padded point pools a 0 as well,
    /// as the masked batch does.
    fn polylines(&self, f: &VectorFeatures, rows: &[usize], p: usize) -> Vec<f32> {
        let d = self.dim;
        let w1 = self.point_mlp.b.d_out;
        // Valid points of every kept polyline, in order, and where each polyline's start.
        let mut pts = Vec::new();
        let mut spans = Vec::with_capacity(rows.len());
        for &i in rows {
            let start = pts.len() / MAP_CHANNELS;
            for j in 0..p {
                if f.map_point_valid[i * p + j] {
                    pts.extend_from_slice(
                        &f.map_points[(i * p + j) * MAP_CHANNELS..][..MAP_CHANNELS],
                    );
                }
            }
            let n = pts.len() / MAP_CHANNELS - start;
            spans.push((start, n, n < p));
        }
        let np = pts.len() / MAP_CHANNELS;
        let f1 = self.point_mlp.apply(&pts, np);
        let max_rows = |x: &[f32], width: usize, (s, n, padded): (usize, usize, bool)| {
            let init = if padded { 0.0 } else { f32::NEG_INFINITY };
            let mut m = vec![init; width];
            for r in x[s * width..(s + n) * width].chunks_exact(width) {
                m.iter_mut().zip(r).for_each(|(a, b)| *a = a.max(*b));
            }
            m
        };
        let pooled: Vec<f32> = spans.iter().flat_map(|&s| max_rows(&f1, w1, s)).collect();
        let per_poly = self.point2_pool.apply(&pooled, rows.len());
        let mut h = self.point2_top.apply(&f1, np);
        let w2 = self.point2_top.d_out;
        for (k, &(s, n, _)) in spans.iter().enumerate() {
            let add = &per_poly[k * w2..(k + 1) * w2];
            for r in h[s * w2..(s + n) * w2].chunks_exact_mut(w2) {
                r.iter_mut().zip(add).for_each(|(a, b)| *a += b);
            }
        }
        self.point2_norm.apply(&mut h);
        h.iter_mut().for_each(|v| *v = v.max(0.0));
        let f2 = self.point2_out.apply(&h, np);
        spans.iter().flat_map(|&s| max_rows(&f2, d, s)).collect()
    }

    fn sample(&self, f: &VectorFeatures, out: &mut [f32]) -> Result<(), String> {
        let (m, p) = self.check(f)?;
        let d = self.dim;
        let a = f.agent_valid.len();
        let hist_w = self.history.a.d_in;
        // Tokens: the ego, the other valid agents, the valid polylines.
        let agents: Vec<usize> = (1..a).filter(|&j| f.agent_valid[j]).collect();
        let polys: Vec<usize> = (0..m).filter(|&i| f.map_valid[i]).collect();
        let n = 1 + agents.len() + polys.len();
        let mut x = Vec::with_capacity(n * d);
        x.extend(self.ego_token(&f.ego_state)?);
        let hist: Vec<f32> = agents
            .iter()
            .flat_map(|&j| &f.agent_history[j * hist_w..(j + 1) * hist_w])
            .copied()
            .collect();
        let h = self.history.apply(&hist, agents.len());
        for (r, &j) in h.chunks_exact(d).zip(&agents) {
            let t = self.type_emb.row(f.agent_type[j], "agent type")?;
            x.extend(r.iter().zip(t).map(|(a, b)| a + b));
        }
        let poly = self.polylines(f, &polys, p);
        let speeds: Vec<f32> = polys.iter().map(|&i| f.map_speed[i]).collect();
        let speed = self.speed_mlp.apply(&speeds, polys.len());
        let unknown = self.speed_unknown.row(0, "speed")?;
        for (k, &i) in polys.iter().enumerate() {
            let ty = self.map_type.row(f.map_type[i], "map type")?;
            let route = self.map_route.row(f.map_on_route[i], "on-route flag")?;
            let light = self.map_light.row(f.map_light[i], "traffic light")?;
            let sp = if f.map_has_speed[i] { &speed[k * d..(k + 1) * d] } else { unknown };
            x.extend((0..d).map(|c| poly[k * d + c] + ty[c] + route[c] + light[c] + sp[c]));
        }
        let mut pos_in = Vec::with_capacity(n * 4);
        pos_in.extend_from_slice(&f.agent_pos[..4]);
        for &j in &agents {
            pos_in.extend_from_slice(&f.agent_pos[j * 4..(j + 1) * 4]);
        }
        for &i in &polys {
            pos_in.extend_from_slice(&f.map_pos[i * 4..(i + 1) * 4]);
        }
        let pos = self.pos_mlp.apply(&pos_in, n);
        x.iter_mut().zip(&pos).for_each(|(v, q)| *v += q);
        // Encoder; the last layer only for the ego token.
        for (l, layer) in self.layers.iter().enumerate() {
            let rows = x.len() / d;
            let nq = if l + 1 == self.layers.len() { 1 } else { rows };
            layer.apply(&mut x, rows, nq);
        }
        x.truncate(d);
        self.norm.apply(&mut x);
        // Decoder: one query per mode, the most likely one's trajectory.
        let modes = self.mode_proj.apply(&x, 1);
        let logits = self.pi_head.apply(&modes, self.modes);
        if logits.iter().any(|v| !v.is_finite()) {
            return Err("PlanTf: a mode logit is not finite".into());
        }
        let best = logits
            .iter()
            .enumerate()
            .fold(
                (0, f32::NEG_INFINITY),
                |(bi, bv), (i, &v)| if v > bv { (i, v) } else { (bi, bv) },
            )
            .0;
        let traj = self.loc_head.apply(&modes[best * d..(best + 1) * d], 1);
        if let Some(step_s) = self.kinematic_step_s {
            let poses = crate::kinematic::integrate_row(
                &traj,
                f.ego_state[3],
                step_s,
                crate::kinematic::Steering::from_curvature_flag(self.curvature_steering),
            );
            for (o, [x, y, h]) in out.chunks_exact_mut(4).zip(poses) {
                o.copy_from_slice(&[x, y, h.cos(), h.sin()]);
            }
            return Ok(());
        }
        out.copy_from_slice(&traj[..out.len()]);
        Ok(())
    }
}
