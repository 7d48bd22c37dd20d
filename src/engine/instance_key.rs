//! The key of an instance once its inputs' output digests are known.

use std::collections::BTreeMap;

use crate::engine::fingerprint::{Digest, GatheredKey, InputKey, KeyComponents};
use crate::engine::pipeline::Pipeline;
use crate::engine::stage::ContextValue;

/// The key components of instance `i`, or the first input whose output is not yet known.
pub(crate) fn instance_key(
    pipeline: &Pipeline,
    i: usize,
    outputs: &[Option<Digest>],
) -> Result<KeyComponents, usize> {
    let inst = &pipeline.instances[i];
    let mut inputs = BTreeMap::new();
    for (name, binding) in &inst.inputs {
        let key = if binding.many {
            let mut gathered = Vec::with_capacity(binding.instances.len());
            for &u in &binding.instances {
                gathered.push(GatheredKey {
                    axes: pipeline.instances[u].axes.clone(),
                    outputs: outputs[u].ok_or(u)?,
                });
            }
            InputKey::Many(gathered)
        } else {
            let u = binding.instances[0];
            InputKey::One(outputs[u].ok_or(u)?)
        };
        inputs.insert(name.clone(), key);
    }
    let context = inst
        .stage_impl
        .key_context()
        .into_iter()
        .map(|c| match c {
            ContextValue::Instance => ("instance".to_string(), inst.name.clone()),
            ContextValue::PipelineDir => (
                "pipeline_dir".to_string(),
                pipeline.dir.display().to_string(),
            ),
        })
        .collect();
    Ok(KeyComponents {
        kind: inst.kind.clone(),
        version: inst.version,
        params: inst.params.clone(),
        inputs,
        context,
    })
}
