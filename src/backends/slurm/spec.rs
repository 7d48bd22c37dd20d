//! What a submission freezes for its jobs: each submitted instance's [`KeyTemplate`], and the
//! fingerprints of the cached results they read. A job resolves its key from it against the
//! cache — its upstream jobs have committed by then — so it runs under exactly the key the
//! client would compute, even if the pipeline file changes while the job waits.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::engine::executor::InputSource;
use crate::engine::fingerprint::{Fingerprint, KeyComponents};
use crate::engine::instance_key::KeyTemplate;
use crate::engine::store::{Artifact, Check, Store};

/// The frozen part of one submission.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Spec {
    /// The pipeline file, for messages.
    pub(crate) pipeline: String,
    /// The folder of the pipeline file.
    pub(crate) pipeline_dir: PathBuf,
    /// Pipeline index → what a job needs of that instance.
    pub(crate) instances: BTreeMap<usize, SpecInstance>,
}

/// One instance of a [`Spec`].
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SpecInstance {
    pub(crate) name: String,
    pub(crate) axes: BTreeMap<String, serde_json::Value>,
    pub(crate) threads: usize,
    pub(crate) key: SpecKey,
    /// Its deps (checked by content on the node before it runs).
    #[serde(default)]
    pub(crate) deps: crate::engine::deps::DepRun,
}

/// How a job finds an instance's result.
#[derive(Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub(crate) enum SpecKey {
    /// It was cached when the run was submitted.
    Cached(Fingerprint),
    /// It is submitted too: its key follows from its inputs' results.
    Template(KeyTemplate),
}

/// An instance's key and its inputs' results, as its job resolves them.
pub(crate) struct Resolved {
    pub(crate) key: KeyComponents,
    pub(crate) inputs: BTreeMap<String, Vec<InputSource>>,
}

impl Spec {
    /// Resolves the key of instance `target` and its inputs' results from `store`; a result
    /// `store` lacks is asked of `fetch` (a remote), which puts it there.
    pub(crate) fn resolve(
        &self,
        store: &dyn Store,
        target: usize,
        fetch: &dyn Fn(&Fingerprint) -> Result<Option<Artifact>, String>,
    ) -> Result<Resolved, String> {
        let entry = |i: usize| {
            self.instances
                .get(&i)
                .ok_or_else(|| format!("instance #{i} is not in this submission"))
        };
        let SpecKey::Template(template) = &entry(target)?.key else {
            return Err(format!(
                "`{}` was cached when this was submitted",
                entry(target)?.name
            ));
        };
        // Every ancestor the target's key depends on, resolved in pipeline (dependency) order.
        let mut needed = BTreeSet::new();
        let mut stack: Vec<usize> = template
            .inputs
            .values()
            .flat_map(|t| t.upstream())
            .collect();
        while let Some(u) = stack.pop() {
            if needed.insert(u)
                && let SpecKey::Template(t) = &entry(u)?.key
            {
                stack.extend(t.inputs.values().flat_map(|t| t.upstream()));
            }
        }
        let mut results: BTreeMap<usize, (Fingerprint, Artifact)> = BTreeMap::new();
        for u in needed {
            let e = entry(u)?;
            let fingerprint = match &e.key {
                SpecKey::Cached(fp) => *fp,
                SpecKey::Template(t) => t
                    .clone()
                    .resolve(|v| results.get(&v).map(|(_, a)| a.record.outputs))
                    .map_err(|v| format!("input #{v} of `{}` was not resolved", e.name))?
                    .fingerprint(),
            };
            let artifact = cached_result(store, &e.name, &fingerprint, fetch)?;
            results.insert(u, (fingerprint, artifact));
        }
        let mut inputs = BTreeMap::new();
        for (name, t) in &template.inputs {
            let sources = t
                .upstream()
                .into_iter()
                .map(|u| {
                    let (fingerprint, artifact) = &results[&u];
                    let e = &self.instances[&u];
                    InputSource {
                        instance: e.name.clone(),
                        axes: e.axes.clone(),
                        fingerprint: *fingerprint,
                        manifest: artifact.manifest.clone(),
                    }
                })
                .collect();
            inputs.insert(name.clone(), sources);
        }
        let key = template
            .clone()
            .resolve(|u| results.get(&u).map(|(_, a)| a.record.outputs))
            .map_err(|u| format!("input #{u} was not resolved"))?;
        Ok(Resolved { key, inputs })
    }
}

/// The result an upstream's job left in the cache, or why the job cannot read it.
fn cached_result(
    store: &dyn Store,
    name: &str,
    fingerprint: &Fingerprint,
    fetch: &dyn Fn(&Fingerprint) -> Result<Option<Artifact>, String>,
) -> Result<Artifact, String> {
    match store.check(fingerprint) {
        Ok(Check::Hit(a)) => Ok(*a),
        Ok(Check::Miss) => match fetch(fingerprint) {
            Ok(Some(a)) => Ok(a),
            Ok(None) => Err(format!(
                "the result of `{name}` ({fingerprint}) is not in the cache at {}: did its job run \
             against another cache?",
                store.location()
            )),
            Err(e) => Err(format!("failed to pull the result of `{name}`: {e}")),
        },
        Ok(Check::Corrupt(why)) => Err(format!(
            "the result of `{name}` is corrupt in the cache: {why}"
        )),
        Err(err) => Err(format!("failed to read the result of `{name}`: {err}")),
    }
}
