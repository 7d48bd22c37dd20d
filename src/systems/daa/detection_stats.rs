//! How a perception system detected the intruder in closed loop, by range: of the frames it
//! was asked about, how many it detected, and how detection at one step depends on the step
//! before (misses that come in runs, as a camera's do, against i.i.d. misses). Counts, not
//! rates, so the blocks and trials of a design add up exactly.

use serde::{Deserialize, Serialize};

use crate::systems::daa::closed_loop::Outcome;

/// Counts in one range bin. "After detected/missed" counts the frames whose previous step
/// was also perceived, by what perception said there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RangeBin {
    /// Frames perceived.
    pub frames: u64,
    /// Of those, detected.
    pub detected: u64,
    /// Frames whose previous step was perceived and detected.
    pub after_detected: u64,
    /// Of those, detected.
    pub detected_after_detected: u64,
    /// Frames whose previous step was perceived and missed.
    pub after_missed: u64,
    /// Of those, detected.
    pub detected_after_missed: u64,
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        #[expect(clippy::cast_precision_loss, reason = "frame counts")]
        let r = a as f64 / b as f64;
        r
    }
}

impl RangeBin {
    /// Detected / perceived (NaN without frames).
    pub fn rate(&self) -> f64 {
        ratio(self.detected, self.frames)
    }

    /// P(detected at t | detected at t − 1).
    pub fn after_detection(&self) -> f64 {
        ratio(self.detected_after_detected, self.after_detected)
    }

    /// P(detected at t | missed at t − 1).
    pub fn after_miss(&self) -> f64 {
        ratio(self.detected_after_missed, self.after_missed)
    }

    fn add(&mut self, o: &RangeBin) {
        self.frames += o.frames;
        self.detected += o.detected;
        self.after_detected += o.after_detected;
        self.detected_after_detected += o.detected_after_detected;
        self.after_missed += o.after_missed;
        self.detected_after_missed += o.detected_after_missed;
    }
}

/// Counts per range bin: bin `i` holds ranges in [i·width, (i + 1)·width).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DetectionStats {
    /// Bin width, m.
    pub bin_width: f64,
    /// The bins, from range 0.
    pub bins: Vec<RangeBin>,
}

/// The distance between the aircraft at step `t` of `o`, m.
pub fn range_at(o: &Outcome, t: usize) -> f64 {
    let (a, b) = (&o.own[t], &o.intruder[t]);
    ((a.xy - b.xy).norm_squared() + (a.z - b.z).powi(2)).sqrt()
}

impl DetectionStats {
    /// No frames yet.
    pub fn new(bin_width: f64) -> Self {
        DetectionStats {
            bin_width,
            bins: Vec::new(),
        }
    }

    /// Counts every perceived frame of `outcomes`.
    pub fn of(outcomes: &[Outcome], bin_width: f64) -> Self {
        let mut s = DetectionStats::new(bin_width);
        for o in outcomes {
            for t in 0..o.perceived.len() {
                if !o.perceived[t] {
                    continue;
                }
                #[expect(
                    clippy::cast_possible_truncation,
                    clippy::cast_sign_loss,
                    reason = "a non-negative range over a positive width"
                )]
                let i = (range_at(o, t) / bin_width).floor() as usize;
                if s.bins.len() <= i {
                    s.bins.resize(i + 1, RangeBin::default());
                }
                let d = o.detected[t];
                let b = &mut s.bins[i];
                b.frames += 1;
                b.detected += u64::from(d);
                if t > 0 && o.perceived[t - 1] {
                    if o.detected[t - 1] {
                        b.after_detected += 1;
                        b.detected_after_detected += u64::from(d);
                    } else {
                        b.after_missed += 1;
                        b.detected_after_missed += u64::from(d);
                    }
                }
            }
        }
        s
    }

    /// Adds `other`'s counts (same bin width).
    pub fn add(&mut self, other: &DetectionStats) -> anyhow::Result<()> {
        anyhow::ensure!(
            (self.bin_width - other.bin_width).abs() < 1e-9,
            "detection statistics binned at {} m and {} m cannot be added",
            self.bin_width,
            other.bin_width
        );
        if self.bins.len() < other.bins.len() {
            self.bins.resize(other.bins.len(), RangeBin::default());
        }
        for (a, b) in self.bins.iter_mut().zip(&other.bins) {
            a.add(b);
        }
        Ok(())
    }

    /// The counts of every bin that lies within [lo, hi) m.
    pub fn within(&self, lo: f64, hi: f64) -> RangeBin {
        let mut sum = RangeBin::default();
        for (i, b) in self.bins.iter().enumerate() {
            #[expect(clippy::cast_precision_loss, reason = "bin indices are small")]
            let start = i as f64 * self.bin_width;
            if start >= lo && start + self.bin_width <= hi + 1e-9 {
                sum.add(b);
            }
        }
        sum
    }
}

/// The median range at which each encounter was first detected (NaN if none ever was).
pub fn median_first_detection(outcomes: &[Outcome]) -> f64 {
    median(first_detections(outcomes))
}

/// The range of each encounter's first detection (encounters never detected left out).
pub fn first_detections(outcomes: &[Outcome]) -> Vec<f64> {
    outcomes
        .iter()
        .filter_map(|o| o.detected.iter().position(|&d| d).map(|t| range_at(o, t)))
        .collect()
}

/// The median of `values` (NaN when empty).
pub fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector2;

    use super::*;
    use crate::systems::daa::encounter::Aircraft;

    /// An outcome whose intruder is `ranges[t]` m east of the ownship at step t.
    fn outcome(ranges: &[f64], perceived: &[bool], detected: &[bool]) -> Outcome {
        let at = |x: f64| Aircraft {
            xy: Vector2::new(x, 0.0),
            z: 0.0,
            dz: 0.0,
            speed: 0.0,
            heading: 0.0,
        };
        Outcome {
            nmac: false,
            actions: vec![0.0; ranges.len()],
            perceived: perceived.to_vec(),
            detected: detected.to_vec(),
            own: ranges.iter().map(|_| at(0.0)).collect(),
            intruder: ranges.iter().map(|&r| at(r)).collect(),
        }
    }

    #[test]
    fn counts_runs_of_detections_by_range() {
        let o = outcome(
            &[950.0, 850.0, 750.0, 650.0, 550.0],
            &[true, true, true, false, true],
            &[true, true, false, false, true],
        );
        let s = DetectionStats::of(std::slice::from_ref(&o), 100.0);
        assert_eq!(s.bins.len(), 10);
        assert_eq!(s.bins[9].frames, 1);
        assert_eq!(s.bins[9].after_detected + s.bins[9].after_missed, 0);
        assert_eq!(
            s.bins[8],
            RangeBin {
                frames: 1,
                detected: 1,
                after_detected: 1,
                detected_after_detected: 1,
                ..RangeBin::default()
            }
        );
        assert_eq!(s.bins[7].after_detected, 1);
        assert_eq!(s.bins[7].detected_after_detected, 0);
        // Step 3 was not perceived, so step 4 has no predecessor.
        assert_eq!(s.bins[6].frames, 0);
        assert_eq!(s.bins[5].after_detected + s.bins[5].after_missed, 0);
        let all = s.within(0.0, 1000.0);
        assert_eq!((all.frames, all.detected), (4, 3));
        assert!((all.rate() - 0.75).abs() < 1e-12);
        assert!((all.after_detection() - 0.5).abs() < 1e-12);
        assert!(all.after_miss().is_nan());
        // Bins only count where they lie wholly inside.
        assert_eq!(s.within(800.0, 1000.0).frames, 2);
        let mut twice = s.clone();
        twice.add(&s).unwrap();
        assert_eq!(twice.within(0.0, 1e9).frames, 8);
        assert!(twice.add(&DetectionStats::new(50.0)).is_err());
        assert!((median_first_detection(&[o]) - 950.0).abs() < 1e-9);
    }
}
