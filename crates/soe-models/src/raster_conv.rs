//! RasterCnn's faster formulations of two of its layers on Flex: the strided 1x1 shortcut
//! convolution as a view plus a matmul, and GroupNorm with fewer passes. Each computes the
//! same function as `Conv2d` / `GroupNorm` (up to float rounding) from the same parameters,
//! so checkpoints are unchanged; the 3x3 convolutions stay on Flex's `conv2d`, which was
//! faster than every tensor-op im2col tried (docs/models.md, `examples/conv_profile.rs`).

use burn::nn::GroupNorm;
use burn::prelude::*;
use burn::tensor::Slice;

/// A 1x1 `Conv2d` (no bias, no padding) on NCHW `x`: a strided view, then one batched matmul
/// with the `[C_out, C_in]` weight. Flex's conv only has a 1x1 fast path for stride 1, and
/// at stride 2 took 3-4x longer through its general im2col path.
pub fn conv1x1(x: Tensor<4>, weight: Tensor<4>, stride: usize) -> Tensor<4> {
    let [b, c, h, w] = x.dims();
    let [co, ci, _, _] = weight.dims();
    debug_assert_eq!(c, ci, "conv1x1: channel mismatch");
    let (ho, wo) = ((h - 1) / stride + 1, (w - 1) / stride + 1);
    let x = if stride > 1 {
        let st = stride as isize;
        x.slice([
            Slice::from(..),
            Slice::from(..),
            Slice::new(0, Some(h as isize), st),
            Slice::new(0, Some(w as isize), st),
        ])
    } else {
        x
    };
    weight.reshape([1, co, ci]).matmul(x.reshape([b, ci, ho * wo])).reshape([b, co, ho, wo])
}

/// `GroupNorm` on NCHW `x` with `gn`'s groups, epsilon and affine parameters, two-pass like
/// Burn's, but with its reductions along the contiguous pixel axis (per sample and channel,
/// then summed per group on the small `[B, C]` result) and the affine folded into one
/// per-channel scale: fewer passes over the activation than `GroupNorm::forward`.
pub fn group_norm(x: Tensor<4>, gn: &GroupNorm) -> Tensor<4> {
    let [b, c, h, w] = x.dims();
    let g = gn.num_groups;
    let cg = c / g;
    let n = (h * w * cg) as f64;
    let per_group = |t: Tensor<3>| t.sum_dim(2).reshape([b, g, cg]).sum_dim(2).div_scalar(n);
    let per_channel = |t: Tensor<3>| t.expand([b, g, cg]).reshape([b, c, 1]);
    let xr = x.reshape([b, c, h * w]);
    let mean = per_group(xr.clone());
    let xc = xr - per_channel(mean);
    let var = per_group(xc.clone().square());
    let mut scale = per_channel(var.add_scalar(gn.epsilon).sqrt().recip());
    if let Some(gamma) = &gn.gamma {
        scale = scale * gamma.val().reshape([1, c, 1]);
    }
    let mut y = xc * scale;
    if let Some(beta) = &gn.beta {
        y = y + beta.val().reshape([1, c, 1]);
    }
    y.reshape([b, c, h, w])
}
