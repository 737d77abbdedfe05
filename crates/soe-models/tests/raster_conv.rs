//! `raster_conv`'s 1x1 convolution and GroupNorm, and the whole RasterCnn built on them,
//! against Burn's `Conv2d` / `GroupNorm` modules: same outputs and gradients up to rounding.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use burn::nn::conv::Conv2dConfig;
use burn::nn::{GroupNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::Distribution;
use soe_models::RasterCnnConfig;
use soe_models::raster_conv::{conv1x1, group_norm};

/// Max |a - b| relative to max |b|.
fn rel_diff<const D: usize>(a: Tensor<D>, b: Tensor<D>) -> f32 {
    let scale = b.clone().abs().max().into_scalar::<f32>().max(1e-12);
    (a - b).abs().max().into_scalar::<f32>() / scale
}

#[test]
fn conv1x1_matches_conv2d_forward_and_gradients() {
    let dev = soe_models::cpu_device().autodiff();
    dev.seed(11);
    for (ci, co, s, hw) in [(16, 32, 2, 13), (8, 8, 1, 6), (4, 12, 2, 8)] {
        let conv = Conv2dConfig::new([ci, co], [1, 1])
            .with_stride([s, s])
            .with_padding(PaddingConfig2d::Explicit(0, 0, 0, 0))
            .with_bias(false)
            .init(&dev);
        let x = Tensor::<4>::random([3, ci, hw, hw], Distribution::Normal(0.0, 1.0), &dev)
            .require_grad();
        let t = Tensor::<4>::random(
            [3, co, hw.div_ceil(s), hw.div_ceil(s)],
            Distribution::Default,
            &dev,
        );
        let a = conv1x1(x.clone(), conv.weight.val(), s);
        let b = conv.forward(x.clone());
        assert!(rel_diff(a.clone(), b.clone()) < 1e-5);
        let ga = (a * t.clone()).sum().backward();
        let gb = (b * t).sum().backward();
        let w = conv.weight.val();
        assert!(rel_diff(x.grad(&ga).unwrap(), x.grad(&gb).unwrap()) < 1e-5);
        assert!(rel_diff(w.grad(&ga).unwrap(), w.grad(&gb).unwrap()) < 1e-5);
    }
}

#[test]
fn group_norm_matches_burn_forward_and_gradients() {
    let dev = soe_models::cpu_device().autodiff();
    dev.seed(12);
    for (g, c, hw) in [(8, 16, 9), (8, 96, 3), (4, 4, 5)] {
        let gn = GroupNormConfig::new(g, c).init(&dev);
        let x = (Tensor::<4>::random([2, c, hw, hw], Distribution::Normal(0.5, 2.0), &dev))
            .require_grad();
        let t = Tensor::<4>::random([2, c, hw, hw], Distribution::Default, &dev);
        let a = group_norm(x.clone(), &gn);
        let b = gn.forward(x.clone());
        assert!(rel_diff(a.clone(), b.clone()) < 1e-4);
        let ga = (a * t.clone()).sum().backward();
        let gb = (b * t).sum().backward();
        assert!(rel_diff(x.grad(&ga).unwrap(), x.grad(&gb).unwrap()) < 1e-4);
        let (gamma, beta) = (gn.gamma.as_ref().unwrap().val(), gn.beta.as_ref().unwrap().val());
        assert!(rel_diff(gamma.grad(&ga).unwrap(), gamma.grad(&gb).unwrap()) < 1e-4);
        assert!(rel_diff(beta.grad(&ga).unwrap(), beta.grad(&gb).unwrap()) < 1e-4);
    }
}

#[test]
fn raster_cnn_matches_the_module_forward_and_gradients() {
    let dev = soe_models::cpu_device().autodiff();
    dev.seed(13);
    let cfg = RasterCnnConfig {
        in_channels: 7,
        widths: [16, 32, 64, 96],
        head_hidden: 32,
        future_steps: 4,
        pool_side: 1,
        ego_dropout: 0.0,
        decoder: Default::default(),
    };
    let model = cfg.init(&dev);
    let x =
        Tensor::<4>::random([2, 7, 40, 40], Distribution::Normal(0.0, 1.0), &dev).require_grad();
    let e = Tensor::<2>::random([2, 2], Distribution::Normal(0.0, 1.0), &dev);
    let a = model.forward(x.clone(), e.clone());
    let b = model.forward_reference(x.clone(), e);
    assert!(rel_diff(a.clone(), b.clone()) < 1e-4, "forward {}", rel_diff(a.clone(), b.clone()));
    let ga = a.sum().backward();
    let gb = b.sum().backward();
    // The input gradient runs through every layer's backward.
    let d = rel_diff(x.grad(&ga).unwrap(), x.grad(&gb).unwrap());
    assert!(d < 1e-4, "input gradient {d}");
}
