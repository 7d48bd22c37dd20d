//! CVaR of a categorical distribution over cost atoms (§1.5, `cvar_categorical`).
//!
//! - α = 0: the expectation.
//! - α > 0: the mean of the worst (1 − α) of the mass. Atoms are taken worst first; the
//!   first atom at which the cumulative mass exceeds 1 − α (strictly) is included whole, so
//!   the value is at least the exact CVaR.
//! - α < 0: the mean of the best (1 + α) of the mass, best first, by the same rule.
//!
//! So α → −1 gives the best case, 0 the mean, α → 1 the worst case.
//!
//! **The fallback quirk.** In the authors' code, when no cumulative sum exceeds the
//! threshold (possible only when rounding leaves the total mass just below 1 − α or 1 + α,
//! e.g. α within 1e-16 of 0 from below), the first atom alone is used, which is NaN when
//! its weight is 0. We guard it: the whole distribution is used, i.e. the tail is taken to
//! be all the mass, which is the continuous limit of both rules (the expectation).

/// CVaR_α of weights `w` over increasing `atoms`.
///
/// # Panics
/// If the lengths differ or α is outside [−1, 1].
pub fn cvar(atoms: &[f64], w: &[f64], alpha: f64) -> f64 {
    assert_eq!(atoms.len(), w.len(), "one weight per atom");
    assert!(
        (-1.0..=1.0).contains(&alpha),
        "α must be in [−1, 1], got {alpha}"
    );
    if alpha == 0.0 {
        return expectation(atoms, w);
    }
    let threshold = if alpha > 0.0 {
        1.0 - alpha
    } else {
        1.0 + alpha
    };
    let tail = |order: &mut dyn Iterator<Item = usize>| {
        let mut mass = 0.0;
        let mut total = 0.0;
        for i in order {
            mass += w[i];
            total += w[i] * atoms[i];
            if mass > threshold {
                return Some(total / mass);
            }
        }
        None
    };
    let n = atoms.len();
    let value = if alpha > 0.0 {
        tail(&mut (0..n).rev())
    } else {
        tail(&mut (0..n))
    };
    value.unwrap_or_else(|| {
        let mass: f64 = w.iter().sum();
        expectation(atoms, w) / mass
    })
}

/// Σ w_k x_k.
pub fn expectation(atoms: &[f64], w: &[f64]) -> f64 {
    atoms.iter().zip(w).map(|(x, p)| x * p).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const X: [f64; 4] = [0.0, 1.0, 2.0, 3.0];

    #[test]
    fn hand_computed_cases() {
        let w = [0.1, 0.2, 0.3, 0.4];
        assert!((cvar(&X, &w, 0.0) - 2.0).abs() < 1e-12);
        // Worst 50 %: 3 (0.4) then 2 (0.3): cumulative 0.7 > 0.5 → (1.2 + 0.6)/0.7.
        assert!((cvar(&X, &w, 0.5) - 1.8 / 0.7).abs() < 1e-12);
        // Worst 60 %: cumulative 0.4 is not > 0.4 … 0.7 > 0.4 → same atoms.
        assert!((cvar(&X, &w, 0.6) - 1.8 / 0.7).abs() < 1e-12);
        // α = 1: the worst atom with mass.
        assert!((cvar(&X, &w, 1.0) - 3.0).abs() < 1e-12);
        // Best 50 %: 0 (0.1), 1 (0.2), 2 (0.3): 0.6 > 0.5 → 0.8/0.6.
        assert!((cvar(&X, &w, -0.5) - 0.8 / 0.6).abs() < 1e-12);
        assert!((cvar(&X, &w, -1.0) - 0.0).abs() < 1e-12);
        // The worst atom has no mass: skipped.
        assert!((cvar(&X, &[0.5, 0.5, 0.0, 0.0], 1.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_fallback_is_guarded() {
        // Mass sums to just below 1: for α → 0⁻ no cumulative sum exceeds 1 + α.
        let w = [0.25, 0.25, 0.25, 0.25 - 1e-15];
        let v = cvar(&X, &w, -1e-17);
        assert!(v.is_finite());
        assert!((v - cvar(&X, &w, 0.0)).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn cvar_is_at_least_the_mean_and_monotone_in_alpha(
            raw in proptest::collection::vec(0.0f64..1.0, 4),
            a in -1.0f64..1.0, b in -1.0f64..1.0,
        ) {
            let total: f64 = raw.iter().sum();
            prop_assume!(total > 1e-3);
            let w: Vec<f64> = raw.iter().map(|x| x / total).collect();
            let mean = cvar(&X, &w, 0.0);
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            prop_assert!(cvar(&X, &w, lo) <= cvar(&X, &w, hi) + 1e-12);
            if hi > 0.0 {
                prop_assert!(cvar(&X, &w, hi) >= mean - 1e-12);
            }
            if lo < 0.0 {
                prop_assert!(cvar(&X, &w, lo) <= mean + 1e-12);
            }
        }
    }
}
