//! Paired comparison of two systems on the same trials (the same encounters and noise): the
//! discordant pairs — trials the second system saved (the first failed, it did not) and lost
//! (the reverse) — and the exact two-sided sign test of "saved and lost are equally likely".

/// Discordant pairs over a set of common trials.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Discordant {
    /// Trials both systems flew.
    pub common: usize,
    /// Failed under the first, not under the second.
    pub saved: usize,
    /// Failed under the second, not under the first.
    pub lost: usize,
}

impl Discordant {
    /// Counts over `common` trials given each system's failure flag per trial.
    pub fn of(first: &[bool], second: &[bool]) -> Discordant {
        assert_eq!(first.len(), second.len(), "paired trials");
        let mut d = Discordant {
            common: first.len(),
            ..Discordant::default()
        };
        for (&a, &b) in first.iter().zip(second) {
            d.saved += usize::from(a && !b);
            d.lost += usize::from(b && !a);
        }
        d
    }

    /// Pools another set of pairs in.
    pub fn add(&mut self, o: Discordant) {
        self.common += o.common;
        self.saved += o.saved;
        self.lost += o.lost;
    }

    /// The two-sided sign-test p-value of the discordant pairs.
    pub fn p_value(&self) -> f64 {
        sign_test(self.saved, self.lost)
    }
}

/// The exact two-sided sign test: 2·P(X ≤ min(a, b)) for X ~ Binomial(a + b, ½), at most 1
/// (1 when there are no discordant pairs).
pub fn sign_test(a: usize, b: usize) -> f64 {
    let n = a + b;
    if n == 0 {
        return 1.0;
    }
    let k = a.min(b);
    // ln C(n, j) − n ln 2, accumulated term by term.
    #[expect(clippy::cast_precision_loss, reason = "counts far below 2^52")]
    let (nf, ln2) = (n as f64, std::f64::consts::LN_2);
    let mut log_term = -nf * ln2;
    let mut tail = log_term.exp();
    for j in 1..=k {
        #[expect(clippy::cast_precision_loss, reason = "counts far below 2^52")]
        let jf = j as f64;
        log_term += (nf - jf + 1.0).ln() - jf.ln();
        tail += log_term.exp();
    }
    (2.0 * tail).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_test_matches_hand_values() {
        // n = 10, k = 1: 2·(1 + 10)/1024.
        assert!((sign_test(1, 9) - 22.0 / 1024.0).abs() < 1e-15);
        assert!((sign_test(9, 1) - sign_test(1, 9)).abs() < 1e-15);
        assert_eq!(sign_test(5, 5), 1.0);
        assert_eq!(sign_test(0, 0), 1.0);
        // n = 6, k = 0: 2/64.
        assert!((sign_test(0, 6) - 2.0 / 64.0).abs() < 1e-15);
        // 49 saved against 1 lost: p ≈ 9·10⁻¹⁴ (50 + 1 over 2^49, doubled).
        let p = sign_test(49, 1);
        assert!((p - 51.0 * 2.0 / 2f64.powi(50)).abs() < 1e-20, "{p}");
        // Large n stays finite and in [0, 1].
        let big = sign_test(5200, 4800);
        assert!(big > 0.0 && big < 1e-4, "{big}");
    }

    #[test]
    fn discordant_pairs_count_saved_and_lost() {
        let first = [true, true, false, false, true];
        let second = [false, true, true, false, false];
        let d = Discordant::of(&first, &second);
        assert_eq!(
            d,
            Discordant {
                common: 5,
                saved: 2,
                lost: 1
            }
        );
        let mut twice = d;
        twice.add(d);
        assert_eq!((twice.saved, twice.lost, twice.common), (4, 2, 10));
        assert!((d.p_value() - 1.0).abs() < 1e-15);
    }
}
