//! What `daa.report` is written from: a trained model's trial, a design (its trials
//! aggregated), a reference run, a pairing with the baseline; the paper's and the spec's values.

use crate::report::bars::Bar;
use crate::report::paired::{Discordant, EncounterSignFlip};
use crate::stages::daa::artifacts::{Design as DesignKey, LoopSummary, ModelRef, Scores};
use crate::stages::daa::simulate::Reference;
use crate::systems::daa::detection_stats::{DetectionStats, RangeBin};
use crate::systems::daa::step_risk::RiskCdf;

/// One trained model: its scores and its closed loop.
pub(crate) struct Trial {
    pub(crate) model: ModelRef,
    pub(crate) scores: Option<(String, Scores)>,
    /// The closed loop, its blocks pooled, and the instances that flew them.
    pub(crate) closed_loop: Option<(Vec<String>, LoopSummary)>,
    /// The encounters its blocks flew, as (first, count).
    pub(crate) flown: Vec<(usize, usize)>,
}

impl Trial {
    pub(crate) fn nmac_rate(&self) -> Option<f64> {
        self.closed_loop.as_ref().map(|(_, l)| per_1000(l))
    }
}

/// NMACs per 1000 encounters.
pub(crate) fn per_1000(l: &LoopSummary) -> f64 {
    if l.encounters == 0 {
        f64::NAN
    } else {
        1000.0 * l.nmacs as f64 / l.encounters as f64
    }
}

/// The paper's values of a design (§5.8): NMAC/1000, precision, recall, each mean ± s.e.
pub(crate) fn paper(design: &str) -> Option<[Bar; 3]> {
    let b = |mean, se| Bar { mean, se };
    match design {
        "baseline" => Some([b(504.0, 9.6), b(0.78, 0.04), b(0.38, 0.03)]),
        "risk loss" => Some([b(443.0, 6.2), b(0.82, 0.03), b(0.37, 0.02)]),
        "risk data" => Some([b(337.0, 17.0), b(0.77, 0.01), b(0.39, 0.01)]),
        "both" => Some([b(317.0, 8.3), b(0.79, 0.01), b(0.39, 0.01)]),
        _ => None,
    }
}

/// One design: its trials aggregated.
pub(crate) struct Design {
    pub(crate) key: DesignKey,
    pub(crate) name: String,
    pub(crate) trials: Vec<usize>,
    pub(crate) nmacs: Bar,
    pub(crate) precision: Bar,
    pub(crate) recall: Bar,
    pub(crate) encounters: usize,
    pub(crate) detection: Option<DetectionStats>,
    pub(crate) persistence: RangeBin,
    pub(crate) paper: Option<[Bar; 3]>,
    /// Against the baseline on the same encounters, pooled over paired trials: the
    /// discordant pairs summed, and the encounter sign-flip test (its models share
    /// encounters, so their pairs are not independent).
    pub(crate) paired: Option<(Discordant, EncounterSignFlip)>,
    /// Every step's risk of its models, pooled.
    pub(crate) risk_cdf: Option<RiskCdf>,
}

/// A reference perception's closed loop.
pub(crate) struct ReferenceRun {
    /// The instances that flew its blocks.
    pub(crate) instances: Vec<String>,
    pub(crate) reference: Reference,
    pub(crate) summary: LoopSummary,
}

/// The spec's value for a reference (§5.9) and the band a 1000-encounter run should hit.
pub(crate) fn expected(r: Reference) -> (&'static str, (f64, f64)) {
    match r {
        Reference::None => ("985", (975.0, 995.0)),
        Reference::Perfect => ("0", (0.0, 0.0)),
        Reference::Bernoulli => ("260, 255, 279 (3 seeds)", (245.0, 295.0)),
    }
}

pub(crate) fn reference_name(r: Reference) -> &'static str {
    match r {
        Reference::None => "no alerts",
        Reference::Perfect => "perfect perception",
        Reference::Bernoulli => "i.i.d. Bernoulli p_detect",
    }
}

/// One trial of a design beside the baseline trial with the same init seed.
pub(crate) struct Pairing {
    pub(crate) design: usize,
    pub(crate) trial: usize,
    pub(crate) baseline: usize,
    /// The encounters both flew, and whether each ended in an NMAC under the baseline and
    /// under the design.
    pub(crate) encounters: Vec<usize>,
    pub(crate) baseline_nmac: Vec<bool>,
    pub(crate) design_nmac: Vec<bool>,
}

impl Pairing {
    /// The encounters the design saved and lost against its baseline.
    pub(crate) fn discordant(&self) -> Discordant {
        Discordant::of(&self.baseline_nmac, &self.design_nmac)
    }
}

/// The encounters a trial flew.
pub(super) fn flown(t: &Trial) -> std::collections::BTreeSet<usize> {
    t.flown.iter().flat_map(|&(a, n)| a..a + n).collect()
}
