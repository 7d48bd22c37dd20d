//! Flux's default initialisation, drawn from a seeded stream of our own: Glorot-uniform
//! weights U(±√(6 / (fan_in + fan_out))) and zero biases.
//!
//! libtorch's generator is process-wide, so two stages training side by side would race on
//! it; weights drawn here depend only on the seed.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use tch::Tensor;
use tch::nn;

/// `n` Glorot-uniform weights U(±√(6 / fans)), `fans` = fan_in + fan_out.
fn uniform(fans: i64, n: i64, rng: &mut ChaCha8Rng) -> Vec<f32> {
    #[expect(clippy::cast_precision_loss, reason = "layer sizes are small")]
    let a = (6.0 / fans as f64).sqrt();
    #[expect(clippy::cast_possible_truncation, reason = "weights are f32")]
    (0..n).map(|_| rng.random_range(-a..a) as f32).collect()
}

/// A dense layer `fan_in → fan_out` under `vs/name`, initialised from `rng`.
pub(super) fn linear(
    vs: &nn::Path<'_>,
    name: &str,
    fan_in: i64,
    fan_out: i64,
    rng: &mut ChaCha8Rng,
) -> nn::Linear {
    let layer = nn::linear(
        vs / name,
        fan_in,
        fan_out,
        nn::LinearConfig {
            ws_init: nn::Init::Const(0.0),
            bs_init: Some(nn::Init::Const(0.0)),
            bias: true,
        },
    );
    let w = uniform(fan_in + fan_out, fan_in * fan_out, rng);
    tch::no_grad(|| {
        let mut ws = layer.ws.shallow_clone();
        ws.copy_(&Tensor::from_slice(&w).reshape([fan_out, fan_in]));
    });
    layer
}

/// A `k × k` convolution `c_in → c_out` with the given stride and padding `k / 2` under
/// `vs/name`: Glorot-uniform weights (fan_in = c_in·k², fan_out = c_out·k²) drawn from `rng`,
/// zero biases.
pub(super) fn conv2d(
    vs: &nn::Path<'_>,
    name: &str,
    (c_in, c_out, k): (i64, i64, i64),
    stride: i64,
    rng: &mut ChaCha8Rng,
) -> nn::Conv2D {
    let layer = nn::conv2d(
        vs / name,
        c_in,
        c_out,
        k,
        nn::ConvConfig {
            stride,
            padding: k / 2,
            ws_init: nn::Init::Const(0.0),
            bs_init: nn::Init::Const(0.0),
            ..Default::default()
        },
    );
    let w = uniform((c_in + c_out) * k * k, c_out * c_in * k * k, rng);
    tch::no_grad(|| {
        let mut ws = layer.ws.shallow_clone();
        ws.copy_(&Tensor::from_slice(&w).reshape([c_out, c_in, k, k]));
    });
    layer
}
