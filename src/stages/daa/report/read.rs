//! Reading the report's inputs into trials and references, and aggregating them into designs
//! and pairings.

use super::model::*;
use super::*;
use crate::engine::StageContext;
use crate::report::bars::Bar;
use crate::report::grouping::{differing_setting, is_seed};
use crate::stages::daa::artifacts::{Design as DesignKey, LoopSummary, PerceptionRef, Scores};
use crate::stages::json_file::JsonArtifact as _;
use crate::systems::daa::detection_stats::DetectionStats;
use crate::systems::daa::step_risk::RiskCdf;
use std::collections::BTreeMap;

pub(super) fn read_trials(ctx: &StageContext<'_>) -> anyhow::Result<Vec<Trial>> {
    let mut by_model: BTreeMap<String, Trial> = BTreeMap::new();
    let bound = |n: &str| ctx.input_names().any(|b| b == n);
    if bound("scores") {
        for a in ctx.inputs(SCORES.name)? {
            let s = Scores::read(&a.dir)?;
            let t = by_model
                .entry(s.model.fingerprint.clone())
                .or_insert_with(|| Trial {
                    model: s.model.clone(),
                    scores: None,
                    closed_loop: None,
                    flown: Vec::new(),
                });
            anyhow::ensure!(
                t.scores.is_none(),
                "input `scores` holds two scores of model `{}`",
                s.model.instance
            );
            t.scores = Some((a.instance.clone(), s));
        }
    }
    if bound("loops") {
        for a in ctx.inputs(LOOPS.name)? {
            let l = LoopSummary::read(&a.dir)?;
            let PerceptionRef::Model(m) = &l.perception else {
                anyhow::bail!(
                    "input `loops` gathers `{}`, which flew a reference perception: bind it as `references`",
                    a.instance
                );
            };
            let t = by_model
                .entry(m.fingerprint.clone())
                .or_insert_with(|| Trial {
                    model: m.clone(),
                    scores: None,
                    closed_loop: None,
                    flown: Vec::new(),
                });
            t.flown.push((l.first_encounter, l.encounters));
            match &mut t.closed_loop {
                None => t.closed_loop = Some((vec![a.instance.clone()], l)),
                Some((names, pooled)) => {
                    pooled.merge(&l).map_err(|e| {
                        anyhow::anyhow!(
                            "input `loops`: `{}` of model `{}`: {e}",
                            a.instance,
                            m.instance
                        )
                    })?;
                    names.push(a.instance.clone());
                }
            }
        }
    }
    let mut trials: Vec<Trial> = by_model.into_values().collect();
    trials.sort_by(|a, b| a.model.instance.cmp(&b.model.instance));
    Ok(trials)
}

pub(super) fn read_references(ctx: &StageContext<'_>) -> anyhow::Result<Vec<ReferenceRun>> {
    if !ctx.input_names().any(|n| n == REFERENCES.name) {
        return Ok(Vec::new());
    }
    let mut runs: Vec<ReferenceRun> = Vec::new();
    for a in ctx.inputs(REFERENCES.name)? {
        let summary = LoopSummary::read(&a.dir)?;
        let PerceptionRef::Reference { reference } = summary.perception else {
            anyhow::bail!(
                "input `references` gathers `{}`, which flew a trained model: bind it as `loops`",
                a.instance
            );
        };
        match runs
            .iter_mut()
            .find(|r| r.summary.flyer() == summary.flyer())
        {
            Some(r) => {
                r.summary
                    .merge(&summary)
                    .map_err(|e| anyhow::anyhow!("input `references`: `{}`: {e}", a.instance))?;
                r.instances.push(a.instance.clone());
            }
            None => runs.push(ReferenceRun {
                instances: vec![a.instance.clone()],
                reference,
                summary,
            }),
        }
    }
    runs.sort_by_key(|r| (r.reference as u8, r.summary.detect_seed));
    Ok(runs)
}

/// Sums detection statistics; `None` when there are none.
pub(super) fn pooled<'a>(
    stats: impl Iterator<Item = &'a DetectionStats>,
) -> anyhow::Result<Option<DetectionStats>> {
    let mut sum: Option<DetectionStats> = None;
    for s in stats {
        match &mut sum {
            None => sum = Some(s.clone()),
            Some(acc) => acc.add(s)?,
        }
    }
    Ok(sum)
}

/// A design pools its models over their seeds only: any other setting of their training
/// or data that differs (an `epochs` axis, say) would be averaged into one row unseen.
fn refuse_hidden_axes<'a>(
    design: &str,
    members: impl Iterator<Item = &'a Trial>,
) -> anyhow::Result<()> {
    let settings: Vec<serde_json::Value> = members
        .map(|t| serde_json::json!({ "params": t.model.info.params, "data": t.model.info.data }))
        .collect();
    if let Some((path, values)) = differing_setting(&settings, |p| !is_seed(p)) {
        anyhow::bail!(
            "the models of design `{design}` differ in `{path}` ({}): the report pools a design's models over their seeds only; give each value its own report (or its own design)",
            values.into_iter().collect::<Vec<_>>().join(", ")
        );
    }
    Ok(())
}

pub(super) fn designs(trials: &[Trial], band: [f64; 2]) -> anyhow::Result<Vec<Design>> {
    let mut names: Vec<DesignKey> = trials.iter().map(|t| t.model.info.design()).collect();
    names.sort_by_key(DesignKey::order);
    names.dedup();
    names
        .into_iter()
        .map(|key| {
            let ids: Vec<usize> = (0..trials.len())
                .filter(|&i| trials[i].model.info.design() == key)
                .collect();
            refuse_hidden_axes(&key.name(), ids.iter().map(|&i| &trials[i]))?;
            let of = |f: &dyn Fn(&Trial) -> Option<f64>| {
                Bar::of_samples(
                    &ids.iter()
                        .filter_map(|&i| f(&trials[i]))
                        .collect::<Vec<_>>(),
                )
            };
            let detection = pooled(
                ids.iter()
                    .filter_map(|&i| trials[i].closed_loop.as_ref().map(|(_, l)| &l.detection)),
            )?;
            let mut risk_cdf: Option<RiskCdf> = None;
            for &i in &ids {
                if let Some((_, l)) = &trials[i].closed_loop
                    && let Some(c) = &l.risk_cdf
                {
                    risk_cdf.get_or_insert_with(RiskCdf::default).add(c);
                }
            }
            Ok(Design {
                key,
                name: key.name(),
                paired: None,
                risk_cdf,
                nmacs: of(&Trial::nmac_rate),
                precision: of(&|t| t.scores.as_ref().map(|(_, s)| s.precision)),
                recall: of(&|t| t.scores.as_ref().map(|(_, s)| s.recall)),
                encounters: ids
                    .iter()
                    .filter_map(|&i| trials[i].closed_loop.as_ref().map(|(_, l)| l.encounters))
                    .sum(),
                persistence: detection
                    .as_ref()
                    .map(|d| d.within(band[0], band[1]))
                    .unwrap_or_default(),
                detection,
                paper: paper(key.kind),
                trials: ids,
            })
        })
        .collect()
}

/// Pairs every non-baseline trial with the baseline trial of its init seed, over the
/// encounters both flew with the same encounter, noise and detector seeds.
pub(super) fn pairings(trials: &[Trial], designs: &[Design]) -> Vec<Pairing> {
    let Some(base) = designs.iter().find(|d| d.key.kind == "baseline") else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for (di, d) in designs.iter().enumerate() {
        if d.key.kind == "baseline" {
            continue;
        }
        for &ti in &d.trials {
            let t = &trials[ti];
            let Some(bi) = base
                .trials
                .iter()
                .copied()
                .find(|&b| trials[b].model.info.params.seed == t.model.info.params.seed)
            else {
                continue;
            };
            let (Some((_, a)), Some((_, b))) = (&trials[bi].closed_loop, &t.closed_loop) else {
                continue;
            };
            if (a.encounter_seed, a.noise_seed, a.detect_seed)
                != (b.encounter_seed, b.noise_seed, b.detect_seed)
            {
                continue;
            }
            let common: Vec<usize> = flown(&trials[bi])
                .intersection(&flown(t))
                .copied()
                .collect();
            let flags = |l: &LoopSummary| {
                let set: std::collections::BTreeSet<usize> =
                    l.nmac_encounters.iter().copied().collect();
                common
                    .iter()
                    .map(|e| set.contains(e))
                    .collect::<Vec<bool>>()
            };
            let (baseline_nmac, design_nmac) = (flags(a), flags(b));
            out.push(Pairing {
                design: di,
                trial: ti,
                baseline: bi,
                encounters: common,
                baseline_nmac,
                design_nmac,
            });
        }
    }
    out
}
