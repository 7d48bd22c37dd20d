//! What the networks' training loops share: batches over a data set (in order, or shuffled
//! per epoch from a seed of our own, never libtorch's process-wide generator), and
//! learning-rate schedules.

use std::ops::Range;

use rand::SeedableRng as _;
use rand::seq::SliceRandom as _;
use rand_chacha::ChaCha8Rng;

/// Consecutive batches of `size` over `0..n`; the last may be partial.
pub fn batches(n: usize, size: usize) -> impl Iterator<Item = Range<usize>> {
    let size = size.max(1);
    (0..n.div_ceil(size)).map(move |k| k * size..((k + 1) * size).min(n))
}

/// The order of `0..n` in epoch `epoch`: a permutation drawn from stream `epoch` of `seed`.
pub fn epoch_order(n: usize, seed: u64, epoch: usize) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(epoch as u64);
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut rng);
    order
}

/// The one-cycle schedule: the rate rises linearly from `max/25` to `max` over the first
/// 30 % of the steps, then falls along a cosine to `max/10⁴`.
pub fn one_cycle(max: f64, total_steps: usize, step: usize) -> f64 {
    let total = total_steps.max(1) as f64;
    let t = step as f64 / total;
    let (start, end) = (max / 25.0, max / 1e4);
    if t < 0.3 {
        start + (max - start) * t / 0.3
    } else {
        let u = ((t - 0.3) / 0.7).min(1.0);
        end + (max - end) * 0.5 * (1.0 + (std::f64::consts::PI * u).cos())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batches_cover_the_data_once() {
        let b: Vec<_> = batches(10, 4).collect();
        assert_eq!(b, [0..4, 4..8, 8..10]);
        assert_eq!(batches(0, 4).count(), 0);
        let o = epoch_order(100, 7, 2);
        let mut sorted = o.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..100).collect::<Vec<_>>());
        assert_eq!(o, epoch_order(100, 7, 2));
        assert_ne!(o, epoch_order(100, 7, 3));
    }

    #[test]
    fn one_cycle_rises_then_falls() {
        let lr: Vec<f64> = (0..=100).map(|s| one_cycle(2e-3, 100, s)).collect();
        assert!((lr[0] - 2e-3 / 25.0).abs() < 1e-12);
        assert!((lr[30] - 2e-3).abs() < 1e-12);
        assert!(lr[100] < 1e-6);
        assert!(lr[..30].windows(2).all(|w| w[0] < w[1]));
        assert!(lr[30..].windows(2).all(|w| w[0] >= w[1]));
    }
}
