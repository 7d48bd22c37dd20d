//! Rejection sampling by risk weight (§2.14, §3.9): draw proposals until `n` are accepted,
//! accepting each when u < scale·w(x) + baseline for u ~ U(0, 1). The baseline keeps some
//! mass everywhere; the pendulum uses scale 1 and baseline 0.05, the DAA 1/15 and 0.01.

use rand::Rng;

/// Accepted samples, and how many proposals it took.
#[derive(Clone, Debug)]
pub struct Accepted<T> {
    /// The accepted proposals, in order.
    pub samples: Vec<T>,
    /// Proposals drawn.
    pub proposals: usize,
}

/// Draws from `propose` until `n` are accepted.
///
/// # Panics
/// If the acceptance probability is not positive somewhere (`baseline` ≤ 0 and zero
/// weights would loop forever), so `baseline` must be > 0.
pub fn rejection_sample<T, R: Rng>(
    rng: &mut R,
    n: usize,
    scale: f64,
    baseline: f64,
    mut propose: impl FnMut(&mut R) -> T,
    weight: impl Fn(&T) -> f64,
) -> Accepted<T> {
    assert!(
        baseline > 0.0,
        "a positive baseline keeps the sampler from stalling"
    );
    let mut samples = Vec::with_capacity(n);
    let mut proposals = 0;
    while samples.len() < n {
        let x = propose(rng);
        proposals += 1;
        let u: f64 = rng.random();
        if u < scale * weight(&x) + baseline {
            samples.push(x);
        }
    }
    Accepted { samples, proposals }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng as _;

    #[test]
    fn acceptance_follows_the_weight() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // Weight 0.9 on the right half, 0 on the left: accepted mass ≈ (0.95 : 0.05).
        let a = rejection_sample(
            &mut rng,
            20_000,
            1.0,
            0.05,
            |r| r.random::<f64>(),
            |x| {
                if *x > 0.5 { 0.9 } else { 0.0 }
            },
        );
        let right = a.samples.iter().filter(|x| **x > 0.5).count();
        #[expect(clippy::cast_precision_loss, reason = "counts are small")]
        let frac = right as f64 / a.samples.len() as f64;
        assert!((frac - 0.95).abs() < 0.01, "{frac}");
        assert!(a.proposals > a.samples.len());
    }
}
