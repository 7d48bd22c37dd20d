//! Paired comparison of two systems on the same trials (the same encounters and noise): the
//! discordant pairs — trials the second system saved (the first failed, it did not) and lost
//! (the reverse) — and the exact two-sided sign test of "saved and lost are equally likely".
//!
//! When several pairs of systems fly the **same** trials (three trained models per design,
//! each against its baseline, on one set of encounters), their discordant pairs are not
//! independent: an encounter one design handles better tends to count once per model.
//! [`EncounterSignFlip`] is the pooled test that respects this: the encounter is the unit,
//! its statistic the sum over model pairs of (baseline failed − design failed), and the
//! null distribution flips the sign of each encounter's sum (exact, by convolution).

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

/// The pooled, encounter-stratified sign-flip test of several paired comparisons flown on
/// the same encounters.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EncounterSignFlip {
    /// Per encounter: Σ over pairs of (first failed) − (second failed).
    sums: std::collections::BTreeMap<usize, i64>,
    /// Pairs pooled in.
    pub pairs: usize,
}

impl EncounterSignFlip {
    /// Adds one pair's failure flags per encounter (`first` the reference, `second` the
    /// design), both over the encounters numbered `encounters`.
    pub fn add(&mut self, encounters: &[usize], first: &[bool], second: &[bool]) {
        assert!(encounters.len() == first.len() && first.len() == second.len());
        for ((&e, &a), &b) in encounters.iter().zip(first).zip(second) {
            *self.sums.entry(e).or_default() += i64::from(a) - i64::from(b);
        }
        self.pairs += 1;
    }

    /// Encounters with a non-zero sum (the ones the test rests on).
    pub fn informative(&self) -> usize {
        self.sums.values().filter(|&&d| d != 0).count()
    }

    /// Σ over encounters of the sums: saved − lost, pooled.
    pub fn statistic(&self) -> i64 {
        self.sums.values().sum()
    }

    /// The exact two-sided p-value P(|T| ≥ |t|) of T = Σ ±|d_e| with independent fair signs
    /// (1 with no informative encounter; below ≈ 10⁻³⁰⁰ it reads 0).
    pub fn p_value(&self) -> f64 {
        let ds: Vec<usize> = self
            .sums
            .values()
            .filter(|&&d| d != 0)
            .map(|d| d.unsigned_abs() as usize)
            .collect();
        let total: usize = ds.iter().sum();
        // dist[k] = P(Σ ±d = k − total)
        let mut dist = vec![0.0f64; 2 * total + 1];
        dist[total] = 1.0;
        let mut reach = 0;
        for &d in &ds {
            let mut next = vec![0.0f64; dist.len()];
            for k in total - reach..=total + reach {
                let p = dist[k];
                if p > 0.0 {
                    next[k - d] += 0.5 * p;
                    next[k + d] += 0.5 * p;
                }
            }
            dist = next;
            reach += d;
        }
        let t = self.statistic().unsigned_abs() as usize;
        let p: f64 = dist
            .iter()
            .enumerate()
            .filter(|&(k, _)| k.abs_diff(total) >= t)
            .map(|(_, p)| p)
            .sum();
        p.min(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_encounter_sign_flip_counts_a_shared_encounter_once() {
        // One pair: the test is the exact sign test of its discordant pairs.
        let mut one = EncounterSignFlip::default();
        let e: Vec<usize> = (0..10).collect();
        let first = [true; 10];
        let mut second = [true; 10];
        second[..9].fill(false);
        one.add(&e, &first, &second);
        let d = Discordant::of(&first, &second);
        assert!(
            (one.p_value() - d.p_value()).abs() < 1e-15,
            "{}",
            one.p_value()
        );
        assert_eq!(one.statistic(), 9);
        // The same pair three times over the same encounters: pooled discordant pairs treat
        // 27 saved against none as independent; the encounter test sees 9 encounters saved
        // 3 times each, which is the single pair's evidence.
        let mut three = EncounterSignFlip::default();
        for _ in 0..3 {
            three.add(&e, &first, &second);
        }
        let mut pooled = Discordant::default();
        for _ in 0..3 {
            pooled.add(d);
        }
        assert!((three.p_value() - one.p_value()).abs() < 1e-15);
        assert!(pooled.p_value() < one.p_value() / 1000.0);
        assert_eq!((three.informative(), three.pairs), (9, 3));
        // Nothing discordant: p = 1.
        let mut none = EncounterSignFlip::default();
        none.add(&e, &first, &first);
        assert_eq!(none.p_value(), 1.0);
        // p is a probability, and symmetric in which system is first.
        let mut flipped = EncounterSignFlip::default();
        flipped.add(&e, &second, &first);
        assert!((flipped.p_value() - one.p_value()).abs() < 1e-15);
    }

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
