//! Per-layer timings of RasterCnn's ops on Flex (development tool, docs/models.md): Flex's
//! `Conv2d` against tensor-op im2col convolutions (NHWC, NCHW `cols`, space-to-depth for
//! stride 2), and Burn's `GroupNorm` against `raster_conv::group_norm` and an NHWC one, at the
//! bench shapes, inference (b=64) and forward+backward (b=32), in a 2-thread pool.
//! `cargo run --release -p soe-models --example conv_profile [model|infer|train]` (`model`:
//! the whole network, `forward` against `infer`).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use burn::nn::GroupNorm;
use burn::nn::conv::Conv2dConfig;
use burn::nn::{GroupNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::Distribution;
use burn::tensor::Slice;
use soe_models::raster_conv::group_norm;

/// `n` indices from `start` in steps of `stride`: one kernel tap's rows or columns.
fn strided(start: usize, stride: usize, n: usize) -> Slice {
    Slice::new(start as isize, Some((start + stride * (n - 1) + 1) as isize), stride as isize)
}

/// Median ms of `iters` calls after one warm-up call.
fn ms(iters: usize, f: impl FnMut()) -> f64 {
    soe_models::perf::timed(1, iters, f).0
}

fn main() {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    pool.install(run);
}

fn run() {
    let only: Option<String> = std::env::args().nth(1);
    // (c_in, c_out, k, stride, input size)
    let shapes = [
        (7, 16, 3, 2, 96),
        (16, 16, 3, 1, 48),
        (16, 32, 3, 2, 48),
        (16, 32, 1, 2, 48),
        (32, 32, 3, 1, 24),
        (32, 64, 3, 2, 24),
        (64, 64, 3, 1, 12),
        (64, 96, 3, 2, 12),
        (96, 96, 3, 1, 6),
    ];
    if only.as_deref().is_none_or(|o| o == "model") {
        whole_model();
    }
    for (mode, b) in [("infer", 64usize), ("train", 32)] {
        if only.as_deref().is_some_and(|o| o != mode) {
            continue;
        }
        let plain = soe_models::cpu_device();
        let dev = if mode == "train" { plain.autodiff() } else { plain.clone() };
        for &(ci, co, k, s, hw) in &shapes {
            let p = k / 2;
            let conv = Conv2dConfig::new([ci, co], [k, k])
                .with_stride([s, s])
                .with_padding(PaddingConfig2d::Explicit(p, p, p, p))
                .with_bias(false)
                .init(&dev);
            let x = Tensor::<4>::random([b, ci, hw, hw], Distribution::Normal(0.0, 1.0), &dev);
            let xl = x.clone().permute([0, 2, 3, 1]).reshape([b, hw, hw, ci]);
            let (flex, nhwc, cols) = if mode == "infer" {
                (
                    ms(5, || drop(conv.forward(x.clone()).into_data())),
                    ms(5, || drop(conv2d_nhwc(xl.clone(), conv.weight.val(), s).into_data())),
                    ms(5, || drop(conv2d_cols(x.clone(), conv.weight.val(), s).into_data())),
                )
            } else {
                let xr = x.clone().require_grad();
                let xlr = xl.clone().require_grad();
                (
                    ms(5, || drop(conv.forward(xr.clone()).sum().backward())),
                    ms(5, || drop(conv2d_nhwc(xlr.clone(), conv.weight.val(), s).sum().backward())),
                    ms(5, || drop(conv2d_cols(xr.clone(), conv.weight.val(), s).sum().backward())),
                )
            };
            if k == 3 && s == 2 {
                let t = if mode == "infer" {
                    ms(5, || drop(conv3x3s2_s2d(x.clone(), conv.weight.val()).into_data()))
                } else {
                    let xr = x.clone().require_grad();
                    ms(5, || drop(conv3x3s2_s2d(xr.clone(), conv.weight.val()).sum().backward()))
                };
                println!("  s2d {t:.2} ms");
            }
            let gflop = (2 * b * co * ci * k * k * (hw / s) * (hw / s)) as f64 * 1e-9;
            println!(
                "{mode} b={b} conv {ci}->{co} k{k} s{s} {hw}px: flex {flex:.2} ms ({:.1} GFLOP/s), nhwc {nhwc:.2} ms, cols {cols:.2} ms",
                gflop * if mode == "train" { 3.0 } else { 1.0 } / flex * 1e3
            );
        }
        for &(c, hw) in &[(16usize, 48usize), (32, 24), (96, 6)] {
            let gn = GroupNormConfig::new(8, c).init(&dev);
            let x = Tensor::<4>::random([b, c, hw, hw], Distribution::Normal(0.0, 1.0), &dev);
            let xl = x.clone().permute([0, 2, 3, 1]).reshape([b, hw, hw, c]);
            let (a, n, nc, r) = if mode == "infer" {
                (
                    ms(5, || drop(gn.forward(x.clone()).into_data())),
                    ms(5, || drop(group_norm_nhwc(xl.clone(), &gn).into_data())),
                    ms(5, || drop(group_norm(x.clone(), &gn).into_data())),
                    ms(5, || drop(burn::tensor::activation::relu(x.clone()).into_data())),
                )
            } else {
                let xr = x.clone().require_grad();
                let xlr = xl.clone().require_grad();
                (
                    ms(5, || drop(gn.forward(xr.clone()).sum().backward())),
                    ms(5, || drop(group_norm_nhwc(xlr.clone(), &gn).sum().backward())),
                    ms(5, || drop(group_norm(xr.clone(), &gn).sum().backward())),
                    ms(5, || drop(burn::tensor::activation::relu(xr.clone()).sum().backward())),
                )
            };
            println!(
                "{mode} b={b} groupnorm {c}x{hw}px: burn {a:.2} ms, nhwc {n:.2} ms, nchw {nc:.2} ms; relu {r:.2} ms"
            );
        }
    }
}

// Alternatives that were measured and not adopted (docs/models.md).

/// `x [B, H, W, C_in]`, `weight [C_out, C_in, k, k]` (Conv2d's layout) -> `[B, H', W', C_out]`,
/// zero padding `k / 2` on each side, the given stride.
/// Whole RasterCnn at b=1 and b=64: `forward` (Flex's conv) against `infer` (the buffer
/// trunk), and the raster's `into_data` copy that `infer` starts with.
fn whole_model() {
    let dev = soe_models::cpu_device();
    let model = soe_models::RasterCnnConfig::default().init(&dev);
    for b in [1usize, 64] {
        let x = Tensor::<4>::random([b, 7, 96, 96], Distribution::Uniform(0.0, 1.0), &dev);
        let e = Tensor::<2>::random([b, 2], Distribution::Normal(0.0, 1.0), &dev);
        let f = ms(9, || drop(model.forward(x.clone(), e.clone()).into_data()));
        let i = ms(9, || drop(model.infer(x.clone(), e.clone()).into_data()));
        let c = ms(9, || drop(x.clone().into_data()));
        println!("model b={b}: forward {f:.2} ms, infer {i:.2} ms, raster into_data {c:.2} ms");
    }
}

fn conv2d_nhwc(x: Tensor<4>, weight: Tensor<4>, stride: usize) -> Tensor<4> {
    let [b, h, w, c] = x.dims();
    let [co, ci, kh, kw] = weight.dims();
    debug_assert_eq!(c, ci, "conv2d_nhwc: channel mismatch");
    let (ph, pw) = (kh / 2, kw / 2);
    let ho = (h + 2 * ph - kh) / stride + 1;
    let wo = (w + 2 * pw - kw) / stride + 1;
    // Rows ordered (kh, kw, c_in), matching the im2col columns below.
    let wm = weight.permute([2, 3, 1, 0]).reshape([kh * kw * ci, co]);
    let xp = if ph + pw > 0 {
        Tensor::zeros([b, h + 2 * ph, w + 2 * pw, c], &x.device())
            .slice_assign(s![.., ph..ph + h, pw..pw + w, ..], x)
    } else {
        x
    };
    let tap = |i: usize, j: usize| {
        let (rows, cols) = (strided(i, stride, ho), strided(j, stride, wo));
        xp.clone().slice([Slice::from(..), rows, cols, Slice::from(..)])
    };
    let cols = if kh * kw == 1 {
        tap(0, 0)
    } else {
        Tensor::cat(
            (0..kh).flat_map(|i| (0..kw).map(move |j| (i, j))).map(|(i, j)| tap(i, j)).collect(),
            3,
        )
    };
    cols.reshape([b * ho * wo, kh * kw * ci]).matmul(wm).reshape([b, ho, wo, co])
}

/// `GroupNorm` on `x [B, H, W, C]` with `gn`'s groups, epsilon and affine parameters. The
/// per-channel sums come from one reduction over the pixels, the per-group statistics from
/// those sums (variance as E[x²] - E[x]², clamped at 0), and the output is one multiply-add
/// per element.
fn group_norm_nhwc(x: Tensor<4>, gn: &GroupNorm) -> Tensor<4> {
    let [b, h, w, c] = x.dims();
    let g = gn.num_groups;
    let cg = c / g;
    let n = (h * w * cg) as f64;
    let xr = x.reshape([b, h * w, c]);
    let s1 = xr.clone().sum_dim(1).reshape([b, g, cg]).sum_dim(2);
    let s2 = xr.clone().square().sum_dim(1).reshape([b, g, cg]).sum_dim(2);
    let mean = s1.div_scalar(n);
    let var = (s2.div_scalar(n) - mean.clone().square()).clamp_min(0.0);
    let inv = var.add_scalar(gn.epsilon).sqrt().recip();
    let per_channel = |t: Tensor<3>| t.expand([b, g, cg]).reshape([b, 1, c]);
    let mut scale = per_channel(inv);
    if let Some(gamma) = &gn.gamma {
        scale = scale * gamma.val().reshape([1, 1, c]);
    }
    let mut shift = per_channel(mean).neg() * scale.clone();
    if let Some(beta) = &gn.beta {
        shift = shift + beta.val().reshape([1, 1, c]);
    }
    (xr * scale + shift).reshape([b, h, w, c])
}

/// `Conv2d` (no bias, zero padding `k / 2`) on NCHW `x` as im2col: k·k strided views of the
/// padded input concatenated along the channels, then one batched matmul with the weight.
fn conv2d_cols(x: Tensor<4>, weight: Tensor<4>, stride: usize) -> Tensor<4> {
    let [b, c, h, w] = x.dims();
    let [co, ci, kh, kw] = weight.dims();
    debug_assert_eq!(c, ci, "conv2d_cols: channel mismatch");
    let (ph, pw) = (kh / 2, kw / 2);
    let ho = (h + 2 * ph - kh) / stride + 1;
    let wo = (w + 2 * pw - kw) / stride + 1;
    let wm = weight.permute([0, 2, 3, 1]).reshape([1, co, kh * kw * ci]);
    let xp = if ph + pw > 0 {
        Tensor::zeros([b, c, h + 2 * ph, w + 2 * pw], &x.device())
            .slice_assign(s![.., .., ph..ph + h, pw..pw + w], x)
    } else {
        x
    };
    let tap = |i: usize, j: usize| {
        let (rows, cols) = (strided(i, stride, ho), strided(j, stride, wo));
        xp.clone().slice([Slice::from(..), Slice::from(..), rows, cols])
    };
    let cols = if kh * kw == 1 {
        tap(0, 0)
    } else {
        Tensor::cat(
            (0..kh).flat_map(|i| (0..kw).map(move |j| (i, j))).map(|(i, j)| tap(i, j)).collect(),
            1,
        )
    };
    wm.matmul(cols.reshape([b, kh * kw * ci, ho * wo])).reshape([b, co, ho, wo])
}

/// A 3x3 stride-2 `Conv2d` (padding 1, no bias) on NCHW `x` with even `H`, `W`, as a 2x2
/// stride-1 convolution over the space-to-depth of the padded input (4·C_in channels), with
/// the weight zero-padded to 4x4 and rearranged to match.
fn conv3x3s2_s2d(x: Tensor<4>, weight: Tensor<4>) -> Tensor<4> {
    let [b, c, h, w] = x.dims();
    let [co, ci, _, _] = weight.dims();
    let (hp, wp) = ((h + 2) / 2, (w + 2) / 2);
    let xp = Tensor::zeros([b, c, h + 2, w + 2], &x.device())
        .slice_assign(s![.., .., 1..h + 1, 1..w + 1], x);
    let xs =
        xp.reshape([b, c, hp, 2, wp, 2]).permute([0, 1, 3, 5, 2, 4]).reshape([b, 4 * c, hp, wp]);
    let w4 = Tensor::zeros([co, ci, 4, 4], &weight.device())
        .slice_assign(s![.., .., 0..3, 0..3], weight);
    let w4 =
        w4.reshape([co, ci, 2, 2, 2, 2]).permute([0, 1, 3, 5, 2, 4]).reshape([co, 4 * ci, 2, 2]);
    burn::tensor::module::conv2d(
        xs,
        w4,
        None,
        burn::tensor::ops::ConvOptions::new([1, 1], [0, 0], [1, 1], 1),
    )
}
