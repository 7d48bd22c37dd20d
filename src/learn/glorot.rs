//! Flux's default initialisation, drawn from a seeded stream of our own: Glorot-uniform
//! weights U(±√(6 / (fan_in + fan_out))) and zero biases.
//!
//! libtorch's generator is process-wide, so two stages training side by side would race on
//! it; weights drawn here depend only on the seed.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use tch::Tensor;
use tch::nn;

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
    #[expect(clippy::cast_precision_loss, reason = "layer sizes are small")]
    let a = (6.0 / (fan_in + fan_out) as f64).sqrt();
    #[expect(clippy::cast_possible_truncation, reason = "weights are f32")]
    let w: Vec<f32> = (0..fan_in * fan_out)
        .map(|_| rng.random_range(-a..a) as f32)
        .collect();
    tch::no_grad(|| {
        let mut ws = layer.ws.shallow_clone();
        ws.copy_(&Tensor::from_slice(&w).reshape([fan_out, fan_in]));
    });
    layer
}
