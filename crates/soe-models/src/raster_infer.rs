//! RasterCnn's convolutional trunk for inference on plain `f32` buffers: per sample, each
//! 3x3 convolution is an im2col into a reused scratch buffer and one single-threaded GEMM
//! (ndarray's safe `general_mat_mul` over `matrixmultiply`), with GroupNorm, ReLU, the
//! residual adds and the final average pool on the same buffers. Samples run in parallel on
//! the current rayon pool, each wholly on one thread, so the result does not depend on the
//! thread count. Flex's `conv2d` was 13-36 GFLOP/s at RasterCnn's 7-16 channel layers and
//! round trips between Burn tensors and buffers cost a copy each (docs/models.md), hence one
//! conversion in and one out for the whole trunk. Training keeps Burn's modules.

use ndarray::linalg::general_mat_mul;
use ndarray::{ArrayView2, ArrayViewMut2};
use rayon::prelude::*;

/// A convolution (square kernel, padding `k / 2`, no bias) followed by GroupNorm, with its
/// parameters copied out of the Burn module.
#[derive(Debug, Clone)]
pub(crate) struct ConvLayer {
    /// `[c_out, c_in * k * k]`, row-major (Burn's `[c_out, c_in, k, k]` as is).
    pub weight: Vec<f32>,
    pub c_in: usize,
    pub c_out: usize,
    pub k: usize,
    pub stride: usize,
    pub groups: usize,
    pub epsilon: f32,
    /// Per channel; ones / zeros when GroupNorm has no affine parameters.
    pub gamma: Vec<f32>,
    pub beta: Vec<f32>,
}

/// A residual block: `relu(gn(b(relu(gn(a(x))))) + shortcut(x))`.
#[derive(Debug, Clone)]
pub(crate) struct Block {
    pub a: ConvLayer,
    pub b: ConvLayer,
    pub shortcut: Option<ConvLayer>,
}

/// Stem and blocks, in order.
#[derive(Debug, Clone)]
pub(crate) struct Trunk {
    pub stem: ConvLayer,
    pub blocks: Vec<Block>,
    /// Side of the adaptive average pool at the end (1: global).
    pub pool_side: usize,
}

/// Per-thread buffers, grown on first use and reused across samples.
#[derive(Default)]
struct Scratch {
    cols: Vec<f32>,
    cur: Vec<f32>,
    t1: Vec<f32>,
    t2: Vec<f32>,
    t3: Vec<f32>,
}

impl Trunk {
    /// Channels of the last feature map.
    pub fn out_channels(&self) -> usize {
        self.blocks.last().map_or(self.stem.c_out, |b| b.b.c_out)
    }

    /// Pooled features per sample: channels x `pool_side`^2.
    pub fn out_features(&self) -> usize {
        self.out_channels() * self.pool_side * self.pool_side
    }

    /// `input`: NCHW `[batch, stem.c_in, h, w]`, contiguous. Returns the pooled features
    /// `[batch, out_features]` in `[C, side, side]` order per sample (Burn's
    /// `AdaptiveAvgPool2d` + reshape).
    pub fn run(&self, input: &[f32], batch: usize, h: usize, w: usize) -> Vec<f32> {
        let per = self.stem.c_in * h * w;
        let co = self.out_features();
        let mut out = vec![0.0f32; batch * co];
        if batch == 0 || per == 0 {
            return out;
        }
        out.par_chunks_mut(co)
            .zip(input.par_chunks(per))
            .for_each_init(Scratch::default, |s, (o, x)| self.sample(x, h, w, s, o));
        out
    }

    fn sample(&self, x: &[f32], h: usize, w: usize, s: &mut Scratch, out: &mut [f32]) {
        let (mut h, mut w) = conv(&self.stem, x, h, w, &mut s.cols, &mut s.cur);
        norm(&self.stem, &mut s.cur, h * w, true);
        for blk in &self.blocks {
            let (ha, wa) = conv(&blk.a, &s.cur, h, w, &mut s.cols, &mut s.t1);
            norm(&blk.a, &mut s.t1, ha * wa, true);
            conv(&blk.b, &s.t1, ha, wa, &mut s.cols, &mut s.t2);
            norm(&blk.b, &mut s.t2, ha * wa, false);
            let n = blk.b.c_out * ha * wa;
            let short: &[f32] = match &blk.shortcut {
                Some(sc) => {
                    conv(sc, &s.cur, h, w, &mut s.cols, &mut s.t3);
                    norm(sc, &mut s.t3, ha * wa, false);
                    &s.t3[..n]
                }
                None => &s.cur[..n],
            };
            for (y, r) in s.t2[..n].iter_mut().zip(short) {
                *y = (*y + r).max(0.0);
            }
            std::mem::swap(&mut s.cur, &mut s.t2);
            (h, w) = (ha, wa);
        }
        let hw = h * w;
        let side = self.pool_side;
        if side == 1 {
            for (o, ch) in out.iter_mut().zip(s.cur.chunks_exact(hw)) {
                *o = (lane_sum(ch, 0.0) / hw as f64) as f32;
            }
            return;
        }
        // Adaptive average pooling: cell i spans floor(i*n/side)..ceil((i+1)*n/side).
        let span = |i: usize, n: usize| (i * n / side, ((i + 1) * n).div_ceil(side));
        for (o, ch) in out.chunks_exact_mut(side * side).zip(s.cur.chunks_exact(hw)) {
            for (cy, row) in o.chunks_exact_mut(side).enumerate() {
                let (y0, y1) = span(cy, h);
                for (cx, cell) in row.iter_mut().enumerate() {
                    let (x0, x1) = span(cx, w);
                    let mut sum = 0.0f64;
                    for y in y0..y1 {
                        sum +=
                            ch[y * w + x0..y * w + x1].iter().map(|v| f64::from(*v)).sum::<f64>();
                    }
                    *cell = (sum / ((y1 - y0) * (x1 - x0)).max(1) as f64) as f32;
                }
            }
        }
    }
}

/// Output size of a convolution with padding `k / 2`.
fn out_size(n: usize, k: usize, stride: usize) -> usize {
    (n + 2 * (k / 2) - k) / stride + 1
}

/// `layer`'s convolution of `x` (`[c_in, h, w]`) into `out` (`[c_out, ho, wo]`, resized);
/// returns `(ho, wo)`. 1x1 at stride 1 multiplies `x` directly; otherwise `cols` holds the
/// `[c_in * k * k, ho * wo]` im2col matrix, rows in the weight's `(ci, ky, kx)` order.
fn conv(
    layer: &ConvLayer,
    x: &[f32],
    h: usize,
    w: usize,
    cols: &mut Vec<f32>,
    out: &mut Vec<f32>,
) -> (usize, usize) {
    let (k, s) = (layer.k, layer.stride);
    let (ho, wo) = (out_size(h, k, s), out_size(w, k, s));
    let (kk, n) = (layer.c_in * k * k, ho * wo);
    out.resize(layer.c_out * n, 0.0);
    let rhs: &[f32] = if k == 1 && s == 1 {
        &x[..kk * n]
    } else {
        cols.resize(kk * n, 0.0);
        im2col(x, layer.c_in, h, w, k, s, ho, wo, cols);
        &cols[..kk * n]
    };
    // Shapes agree by construction (sizes computed above), so these cannot fail.
    if let (Ok(a), Ok(b), Ok(mut c)) = (
        ArrayView2::from_shape((layer.c_out, kk), &layer.weight[..layer.c_out * kk]),
        ArrayView2::from_shape((kk, n), rhs),
        ArrayViewMut2::from_shape((layer.c_out, n), &mut out[..layer.c_out * n]),
    ) {
        general_mat_mul(1.0, &a, &b, 0.0, &mut c);
    }
    (ho, wo)
}

/// im2col with zero padding `k / 2`: `cols[(ci*k + ky)*k + kx][yo*wo + xo] =
/// x[ci][yo*s + ky - p][xo*s + kx - p]`, 0 outside the image. Each row segment is a
/// contiguous copy (stride 1) or a strided gather over the in-bounds range, zeros around it.
#[allow(clippy::too_many_arguments)]
fn im2col(
    x: &[f32],
    c_in: usize,
    h: usize,
    w: usize,
    k: usize,
    s: usize,
    ho: usize,
    wo: usize,
    cols: &mut [f32],
) {
    let p = k / 2;
    // In-bounds output range [lo, hi) for kernel offset `d` along a side of length `len`.
    let range = |d: usize, len: usize, outn: usize| {
        let lo = if d >= p { 0 } else { (p - d).div_ceil(s) };
        let hi = if len + p > d { ((len + p - 1 - d) / s + 1).min(outn) } else { 0 };
        (lo.min(hi), hi)
    };
    let mut rows = cols.chunks_exact_mut(ho * wo);
    for ci in 0..c_in {
        let plane = &x[ci * h * w..(ci + 1) * h * w];
        for ky in 0..k {
            let (ylo, yhi) = range(ky, h, ho);
            for kx in 0..k {
                let Some(row) = rows.next() else { return };
                let (xlo, xhi) = range(kx, w, wo);
                for (yo, seg) in row.chunks_exact_mut(wo).enumerate() {
                    if yo < ylo || yo >= yhi || xlo >= xhi {
                        seg.fill(0.0);
                        continue;
                    }
                    let src = &plane[(yo * s + ky - p) * w..][..w];
                    seg[..xlo].fill(0.0);
                    seg[xhi..].fill(0.0);
                    let x0 = xlo * s + kx - p;
                    if s == 1 {
                        seg[xlo..xhi].copy_from_slice(&src[x0..x0 + (xhi - xlo)]);
                    } else {
                        for (d, v) in seg[xlo..xhi].iter_mut().zip(src[x0..].iter().step_by(s)) {
                            *d = *v;
                        }
                    }
                }
            }
        }
    }
}

/// Sum of `xs - shift` in 16 f32 lanes (vectorisable), combined in f64; shift 0 gives the sum.
fn lane_sum(xs: &[f32], shift: f32) -> f64 {
    let mut acc = [0.0f32; 16];
    let chunks = xs.chunks_exact(16);
    let tail: f64 = chunks.remainder().iter().map(|&v| f64::from(v - shift)).sum();
    for c in chunks {
        for (a, &v) in acc.iter_mut().zip(c) {
            *a += v - shift;
        }
    }
    acc.iter().map(|&a| f64::from(a)).sum::<f64>() + tail
}

/// Sum of squares of `xs - mean`, as `lane_sum`.
fn lane_sq(xs: &[f32], mean: f32) -> f64 {
    let mut acc = [0.0f32; 16];
    let chunks = xs.chunks_exact(16);
    let tail: f64 = chunks.remainder().iter().map(|&v| f64::from((v - mean) * (v - mean))).sum();
    for c in chunks {
        for (a, &v) in acc.iter_mut().zip(c) {
            let d = v - mean;
            *a += d * d;
        }
    }
    acc.iter().map(|&a| f64::from(a)).sum::<f64>() + tail
}

/// GroupNorm (two-pass, biased variance, as Burn's) in place on `y` (`[c_out, hw]`), then
/// ReLU when `relu`.
fn norm(layer: &ConvLayer, y: &mut [f32], hw: usize, relu: bool) {
    let cg = layer.c_out / layer.groups.max(1);
    if cg == 0 || hw == 0 {
        return;
    }
    let params = layer.gamma.chunks(cg).zip(layer.beta.chunks(cg));
    for (grp, (gs, bs)) in y[..layer.c_out * hw].chunks_exact_mut(cg * hw).zip(params) {
        let n = (cg * hw) as f64;
        let mean = (lane_sum(grp, 0.0) / n) as f32;
        let var = lane_sq(grp, mean) / n;
        let inv = (1.0 / (var + f64::from(layer.epsilon)).sqrt()) as f32;
        for (ch, (g, b)) in grp.chunks_exact_mut(hw).zip(gs.iter().zip(bs)) {
            let scale = inv * g;
            let shift = b - mean * scale;
            if relu {
                ch.iter_mut().for_each(|v| *v = (*v * scale + shift).max(0.0));
            } else {
                ch.iter_mut().for_each(|v| *v = *v * scale + shift);
            }
        }
    }
}
