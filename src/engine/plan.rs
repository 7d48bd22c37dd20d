//! [`Plan`]: what a run would do, instance by instance, and why (`pipe plan`, `pipe why`).
//!
//! Keys are computed for every instance whose inputs are already cached; the rest wait on
//! an upstream that will run, since their keys depend on what it writes. Reasons compare
//! each key component with the same instance in the pipeline's latest run.

use std::collections::HashMap;

use serde::Serialize;

use crate::engine::fingerprint::{Digest, InputKey, KeyComponents};
use crate::engine::instance_key::instance_key;
use crate::engine::pipeline::Pipeline;
use crate::engine::store::{Check, Journal, Store, StoreError};

/// What a run would do with one instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// Its result is in the cache.
    Cached,
    /// It would run now.
    WillRun,
    /// It would run after an upstream that will run (its key is not known yet).
    Waiting,
}

/// One instance of a plan.
#[derive(Clone, Debug, Serialize)]
pub struct PlanEntry {
    /// Its name.
    pub name: String,
    /// Its stage id.
    pub stage: String,
    /// What would happen.
    pub status: PlanStatus,
    /// Its fingerprint, when known.
    pub fingerprint: Option<Digest>,
    /// Why it would run (empty when cached).
    pub reasons: Vec<String>,
    /// The upstream instance it waits for, when waiting.
    pub waits_for: Option<String>,
}

/// A whole plan.
#[derive(Clone, Debug, Serialize)]
pub struct Plan {
    /// Each instance, in dependency order.
    pub entries: Vec<PlanEntry>,
}

impl Plan {
    /// How many instances have `status`.
    pub fn count(&self, status: PlanStatus) -> usize {
        self.entries.iter().filter(|e| e.status == status).count()
    }
}

/// Plans a run of `pipeline` against `store`; `last` is the pipeline's latest run.
pub fn plan(
    pipeline: &Pipeline,
    store: &dyn Store,
    last: Option<&Journal>,
) -> Result<Plan, StoreError> {
    let mut outputs: Vec<Option<Digest>> = vec![None; pipeline.instances.len()];
    let mut entries = Vec::with_capacity(pipeline.instances.len());
    let previous: HashMap<&str, &KeyComponents> = last
        .iter()
        .flat_map(|j| &j.instances)
        .filter_map(|e| Some((e.name.as_str(), e.key.as_ref()?)))
        .collect();
    for (i, inst) in pipeline.instances.iter().enumerate() {
        let previous_key = previous.get(inst.name.as_str()).copied();
        let mut waits_for = None;
        let (status, fingerprint, mut reasons) = match instance_key(pipeline, i, &outputs) {
            Err(u) => {
                waits_for = Some(pipeline.instances[u].name.clone());
                let mut reasons = vec![format!(
                    "waits for `{}`, which will run",
                    pipeline.instances[u].name
                )];
                if let Some(old) = previous_key {
                    reasons.extend(own_changes(&partial_key(pipeline, i), old));
                }
                (PlanStatus::Waiting, None, reasons)
            }
            Ok(key) => {
                let fp = key.fingerprint();
                match store.check(&fp)? {
                    Check::Hit(a) => {
                        outputs[i] = Some(a.record.outputs);
                        (PlanStatus::Cached, Some(fp), Vec::new())
                    }
                    Check::Corrupt(why) => (
                        PlanStatus::WillRun,
                        Some(fp),
                        vec![format!("its cached result is corrupt ({why})")],
                    ),
                    Check::Miss => {
                        let reasons = match previous_key {
                            None => vec!["new: not in this pipeline's last run".to_string()],
                            Some(old) if *old == key => vec![
                                "unchanged, but its result is not in the cache (it never finished, or gc removed it)".to_string(),
                            ],
                            Some(old) => {
                                let mut r = own_changes(&key, old);
                                r.extend(input_changes(&key, old));
                                r
                            }
                        };
                        (PlanStatus::WillRun, Some(fp), reasons)
                    }
                }
            }
        };
        if reasons.is_empty() && status == PlanStatus::WillRun {
            reasons.push("no cached result".to_string());
        }
        reasons.dedup();
        entries.push(PlanEntry {
            name: inst.name.clone(),
            stage: pipeline.stages[inst.stage].id.clone(),
            status,
            fingerprint,
            reasons,
            waits_for,
        });
    }
    Ok(Plan { entries })
}

/// The key of instance `i` without its inputs (for comparing own components only).
fn partial_key(pipeline: &Pipeline, i: usize) -> KeyComponents {
    let inst = &pipeline.instances[i];
    KeyComponents {
        kind: inst.kind.clone(),
        version: inst.version,
        params: inst.params.clone(),
        inputs: std::collections::BTreeMap::new(),
        context: std::collections::BTreeMap::new(),
    }
}

/// Changes of kind, version and params.
fn own_changes(new: &KeyComponents, old: &KeyComponents) -> Vec<String> {
    let mut out = Vec::new();
    if new.kind != old.kind {
        out.push(format!("kind changed: `{}` → `{}`", old.kind, new.kind));
    }
    if new.version != old.version {
        out.push(format!(
            "code version of `{}` changed: {} → {}",
            new.kind, old.version, new.version
        ));
    }
    diff_json("params", &old.params, &new.params, &mut out);
    out
}

fn input_changes(new: &KeyComponents, old: &KeyComponents) -> Vec<String> {
    let mut out = Vec::new();
    for (name, key) in &new.inputs {
        match old.inputs.get(name) {
            None => out.push(format!("input `{name}` is new")),
            Some(o) if o == key => {}
            Some(InputKey::Many(o)) => match key {
                InputKey::Many(n) if n.len() != o.len() => out.push(format!(
                    "input `{name}` gathers {} results, was {}",
                    n.len(),
                    o.len()
                )),
                _ => out.push(format!(
                    "input `{name}` changed: upstream wrote different outputs"
                )),
            },
            Some(_) => out.push(format!(
                "input `{name}` changed: upstream wrote different outputs"
            )),
        }
    }
    for name in old.inputs.keys() {
        if !new.inputs.contains_key(name) {
            out.push(format!("input `{name}` was removed"));
        }
    }
    out
}

fn diff_json(path: &str, old: &serde_json::Value, new: &serde_json::Value, out: &mut Vec<String>) {
    use serde_json::Value as J;
    match (old, new) {
        (J::Object(a), J::Object(b)) => {
            for (k, v) in b {
                let p = format!("{path}.{k}");
                match a.get(k) {
                    Some(o) => diff_json(&p, o, v, out),
                    None => out.push(format!("`{p}` added: {v}")),
                }
            }
            for k in a.keys() {
                if !b.contains_key(k) {
                    out.push(format!("`{path}.{k}` removed"));
                }
            }
        }
        (a, b) if a != b => out.push(format!("`{path}` changed: {a} → {b}")),
        _ => {}
    }
}
