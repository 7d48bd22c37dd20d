//! The key of an instance once its inputs' output digests are known: a [`KeyTemplate`] (all
//! of the key but those digests, fixed when the pipeline is loaded) resolved against them.
//! A Slurm job resolves the template it was submitted with, so the key it runs under is the
//! one the planner would compute.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::engine::fingerprint::{
    DepKey, Digest, Fingerprint, GatheredKey, InputKey, KeyComponents,
};
use crate::engine::isa_pin as numerics;
use crate::engine::pipeline::Pipeline;
use crate::engine::stage::{ContextValue, RunsIn};

/// An instance's key before its inputs have results.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct KeyTemplate {
    pub(crate) kind: String,
    pub(crate) version: u32,
    pub(crate) params: serde_json::Value,
    /// Input name → the upstream instances (indices into the pipeline) it binds.
    pub(crate) inputs: BTreeMap<String, TemplateInput>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub(crate) deps: BTreeMap<String, DepKey>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub(crate) context: BTreeMap<String, String>,
}

/// What one input will contribute.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub(crate) enum TemplateInput {
    /// One upstream's output digest.
    One(usize),
    /// Each gathered upstream's matrix values and output digest.
    Many(Vec<(usize, BTreeMap<String, serde_json::Value>)>),
}

impl TemplateInput {
    /// The upstream instances it names.
    pub(crate) fn upstream(&self) -> Vec<usize> {
        match self {
            TemplateInput::One(u) => vec![*u],
            TemplateInput::Many(list) => list.iter().map(|(u, _)| *u).collect(),
        }
    }
}

impl KeyTemplate {
    /// The template of instance `i`.
    pub(crate) fn of(pipeline: &Pipeline, i: usize) -> KeyTemplate {
        let inst = &pipeline.instances[i];
        let inputs = inst
            .inputs
            .iter()
            .map(|(name, binding)| {
                let input = if binding.many {
                    TemplateInput::Many(
                        binding
                            .instances
                            .iter()
                            .map(|&u| (u, pipeline.instances[u].axes.clone()))
                            .collect(),
                    )
                } else {
                    TemplateInput::One(binding.instances[0])
                };
                (name.clone(), input)
            })
            .collect();
        let mut context: BTreeMap<String, String> = inst
            .stage_impl
            .key_context()
            .into_iter()
            .map(|c| match c {
                ContextValue::Instance => ("instance".to_string(), inst.name.clone()),
                ContextValue::PipelineDir => {
                    ("pipeline_dir".to_string(), pipeline.dir_in_project())
                }
            })
            .collect();
        // libtorch's kernels decide a worker's bytes: the pin they run under joins the key,
        // and so does a thread count above one (two threads sum a convolution's gradients
        // in another order than one; a worker instance runs with exactly the threads it
        // declares, whatever `--jobs` is).
        if inst.stage_impl.runs_in() == RunsIn::Worker {
            context.insert("numerics".into(), numerics::key_value().into());
            if inst.resources.threads > 1 {
                context.insert("threads".into(), inst.resources.threads.to_string());
            }
        }
        KeyTemplate {
            kind: inst.kind.clone(),
            version: inst.version,
            params: inst.params.clone(),
            inputs,
            deps: inst
                .file_deps
                .iter()
                .map(|d| (d.name.clone(), d.key()))
                .collect(),
            context,
        }
    }

    /// The key, given each upstream's output digest, or the first upstream without one.
    pub(crate) fn resolve(
        self,
        outputs: impl Fn(usize) -> Option<Digest>,
    ) -> Result<KeyComponents, usize> {
        let mut inputs = BTreeMap::new();
        for (name, input) in self.inputs {
            let key = match input {
                TemplateInput::One(u) => InputKey::One(outputs(u).ok_or(u)?),
                TemplateInput::Many(list) => {
                    let mut gathered = Vec::with_capacity(list.len());
                    for (u, axes) in list {
                        gathered.push(GatheredKey {
                            axes,
                            outputs: outputs(u).ok_or(u)?,
                        });
                    }
                    InputKey::Many(gathered)
                }
            };
            inputs.insert(name, key);
        }
        Ok(KeyComponents {
            kind: self.kind,
            version: self.version,
            params: self.params,
            inputs,
            deps: self.deps,
            context: self.context,
        })
    }
}

/// The key components of instance `i`, or the first input whose output is not yet known.
pub(crate) fn instance_key(
    pipeline: &Pipeline,
    i: usize,
    outputs: &[Option<Digest>],
) -> Result<KeyComponents, usize> {
    KeyTemplate::of(pipeline, i).resolve(|u| outputs[u])
}

/// Keys every instance of `pipeline` in dependency order, asking `outputs(i, fingerprint)`
/// for the output digest of each keyed instance (`None`: unknown, so what reads it cannot be
/// keyed). Returns each instance's fingerprint, when its inputs were known.
pub fn walk_keys(
    pipeline: &Pipeline,
    mut outputs: impl FnMut(usize, &crate::engine::fingerprint::Fingerprint) -> Option<Digest>,
) -> Vec<Option<crate::engine::fingerprint::Fingerprint>> {
    let n = pipeline.instances.len();
    let mut known: Vec<Option<Digest>> = vec![None; n];
    let mut fps = vec![None; n];
    for i in 0..n {
        let Ok(key) = instance_key(pipeline, i, &known) else {
            continue;
        };
        let fp = key.fingerprint();
        known[i] = outputs(i, &fp);
        fps[i] = Some(fp);
    }
    fps
}

/// [`walk_keys`] in waves, for lookups that pay a round trip each: every instance whose
/// inputs are known is keyed, then `outputs` is asked about the whole wave at once, as
/// (instance, fingerprint) pairs, and answers one output digest (or `None`) per pair, so it
/// can look them up in parallel; the next wave is what those answers made keyable.
pub fn walk_keys_in_waves(
    pipeline: &Pipeline,
    mut outputs: impl FnMut(&[(usize, Fingerprint)]) -> Vec<Option<Digest>>,
) -> Vec<Option<Fingerprint>> {
    let n = pipeline.instances.len();
    let mut known: Vec<Option<Digest>> = vec![None; n];
    let mut fps: Vec<Option<Fingerprint>> = vec![None; n];
    loop {
        let wave: Vec<(usize, Fingerprint)> = (0..n)
            .filter(|&i| fps[i].is_none())
            .filter_map(|i| Some((i, instance_key(pipeline, i, &known).ok()?.fingerprint())))
            .collect();
        if wave.is_empty() {
            return fps;
        }
        let answers = outputs(&wave);
        assert_eq!(
            answers.len(),
            wave.len(),
            "one answer per instance of a wave"
        );
        for ((i, fp), out) in wave.into_iter().zip(answers) {
            fps[i] = Some(fp);
            known[i] = out;
        }
    }
}
