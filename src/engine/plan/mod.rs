//! [`Plan`]: what a run would do, instance by instance, and why (`pipe plan`, `pipe why`).
//!
//! Keys are computed for every instance whose inputs are already cached; the rest wait on
//! an upstream that will run, since their keys depend on what it writes. Reasons compare
//! each key component with the same instance in the pipeline's latest run.

mod cost;
mod reason;
mod wall;

use std::collections::HashMap;

use serde::Serialize;

pub use reason::{FileChange, Reason};
pub use wall::wall_estimate;

use crate::engine::fingerprint::{DepKey, Digest, Fingerprint, InputKey, KeyComponents};
use crate::engine::instance_key::instance_key;
use crate::engine::pipeline::Pipeline;
use crate::engine::plan::cost::History;
use crate::engine::store::{Check, Journal, Store, StoreError};

/// What a run would do with one instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// Its result is in the cache.
    Cached,
    /// Its result is on the shared cache: a run would pull it.
    WillPull,
    /// It would run now.
    WillRun,
    /// It would run after an upstream that will run (its key is not known yet).
    Waiting,
}

impl PlanStatus {
    /// Whether a run would compute it (now or after an upstream).
    pub fn computes(self) -> bool {
        matches!(self, PlanStatus::WillRun | PlanStatus::Waiting)
    }
}

/// A result the shared cache holds, as a plan sees it: what a run would pull instead of
/// computing.
#[derive(Clone, Copy, Debug)]
pub struct Elsewhere {
    /// Its manifest's digest (which keys its consumers).
    pub outputs: Digest,
    /// The bytes of its files.
    pub bytes: u64,
}

/// One instance of a plan.
#[derive(Clone, Debug, Serialize)]
pub struct PlanEntry {
    /// Its name.
    pub name: String,
    /// Its stage id.
    pub stage: String,
    /// Its matrix values, axis by axis (the values its name shows, typed).
    pub axes: std::collections::BTreeMap<String, serde_json::Value>,
    /// What would happen.
    pub status: PlanStatus,
    /// Its fingerprint, when known.
    pub fingerprint: Option<Digest>,
    /// Why it would run (empty when cached).
    pub reasons: Vec<Reason>,
    /// The upstream instance it waits for, when waiting.
    pub waits_for: Option<String>,
    /// What it would take, from the durations of earlier runs (for what would run).
    pub estimate_s: Option<f64>,
    /// The bytes a run would pull (for what it would pull).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pull_bytes: Option<u64>,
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

    /// The estimated stage time of everything that would run, and how many of those
    /// instances have no history to estimate them by.
    pub fn cost(&self) -> (f64, usize) {
        let to_run = self.entries.iter().filter(|e| e.status.computes());
        to_run.fold((0.0, 0), |(secs, unknown), e| match e.estimate_s {
            Some(s) => (secs + s, unknown),
            None => (secs, unknown + 1),
        })
    }
}

/// Fills the estimates `plan` lacks from durations recorded elsewhere — another machine's
/// results on a shared cache — given as (instance index, seconds): the same instance, else
/// its stage's mean, else its kind's. Returns how many estimates it filled.
pub fn estimate_from(plan: &mut Plan, pipeline: &Pipeline, recorded: &[(usize, f64)]) -> usize {
    let mut history = History::default();
    for &(i, secs) in recorded {
        let inst = &pipeline.instances[i];
        history.add(&inst.name, &inst.kind, secs);
    }
    let mut filled = 0;
    for (e, inst) in plan.entries.iter_mut().zip(&pipeline.instances) {
        if e.status.computes() && e.estimate_s.is_none() {
            e.estimate_s = history.estimate(&e.name, &e.stage, &inst.kind);
            filled += usize::from(e.estimate_s.is_some());
        }
    }
    filled
}

/// Plans a run of `pipeline` against `store`; `last` is the pipeline's latest run;
/// `elsewhere` says which results missing here the shared cache holds.
pub fn plan(
    pipeline: &Pipeline,
    store: &dyn Store,
    last: Option<&Journal>,
    elsewhere: &dyn Fn(&Fingerprint) -> Option<Elsewhere>,
) -> Result<Plan, StoreError> {
    let mut outputs: Vec<Option<Digest>> = vec![None; pipeline.instances.len()];
    // Durations (and kinds) of the records the checks below read, for the cost estimate.
    let mut seen = HashMap::new();
    let mut entries = Vec::with_capacity(pipeline.instances.len());
    let previous: HashMap<&str, &KeyComponents> = last
        .iter()
        .flat_map(|j| &j.instances)
        .filter_map(|e| Some((e.name.as_str(), e.key.as_ref()?)))
        .collect();
    for (i, inst) in pipeline.instances.iter().enumerate() {
        let previous_key = previous.get(inst.name.as_str()).copied();
        let mut waits_for = None;
        let mut pull_bytes = None;
        let (status, fingerprint, mut reasons) = match instance_key(pipeline, i, &outputs) {
            Err(u) => {
                waits_for = Some(pipeline.instances[u].name.clone());
                let mut reasons = vec![Reason::WaitsFor {
                    upstream: pipeline.instances[u].name.clone(),
                }];
                if let Some(old) = previous_key {
                    let partial = partial_key(pipeline, i);
                    reasons.extend(own_changes(&partial, old));
                    reasons.extend(dep_changes(pipeline, i, &partial, old));
                }
                (PlanStatus::Waiting, None, reasons)
            }
            Ok(key) => {
                let fp = key.fingerprint();
                let check = store.check(&fp)?;
                let pulled = match check {
                    Check::Hit(_) => None,
                    Check::Miss | Check::Corrupt(_) => elsewhere(&fp),
                };
                if let Some(hit) = pulled {
                    outputs[i] = Some(hit.outputs);
                    pull_bytes = Some(hit.bytes);
                }
                match check {
                    _ if pulled.is_some() => (PlanStatus::WillPull, Some(fp), Vec::new()),
                    Check::Hit(a) => {
                        outputs[i] = Some(a.record.outputs);
                        seen.insert(fp, (a.record.duration_s, a.record.key.kind));
                        (PlanStatus::Cached, Some(fp), Vec::new())
                    }
                    Check::Corrupt(why) => {
                        (PlanStatus::WillRun, Some(fp), vec![Reason::Corrupt { why }])
                    }
                    Check::Miss => (
                        PlanStatus::WillRun,
                        Some(fp),
                        miss_reasons(pipeline, i, &key, previous_key),
                    ),
                }
            }
        };
        if reasons.is_empty() && status == PlanStatus::WillRun {
            reasons.push(Reason::Missing);
        }
        reasons.dedup();
        entries.push(PlanEntry {
            name: inst.name.clone(),
            stage: pipeline.stages[inst.stage].id.clone(),
            axes: inst.axes.clone(),
            status,
            fingerprint,
            reasons,
            waits_for,
            estimate_s: None,
            pull_bytes,
        });
    }
    // Records are read only when something would run.
    if entries.iter().any(|e| e.status.computes()) {
        let history = History::of(store, last, &seen);
        for (e, inst) in entries.iter_mut().zip(&pipeline.instances) {
            if e.status.computes() {
                e.estimate_s = history.estimate(&e.name, &e.stage, &inst.kind);
            }
        }
    }
    Ok(Plan { entries })
}

/// Why an instance with no result would run, against its key in the latest run.
fn miss_reasons(
    pipeline: &Pipeline,
    i: usize,
    key: &KeyComponents,
    previous_key: Option<&KeyComponents>,
) -> Vec<Reason> {
    match previous_key {
        None => vec![Reason::New],
        Some(old) if old == key => vec![Reason::Missing],
        Some(old) => {
            let mut r = own_changes(key, old);
            r.extend(dep_changes(pipeline, i, key, old));
            r.extend(input_changes(key, old));
            r.extend(context_changes(key, old));
            r
        }
    }
}

/// The key of instance `i` without its inputs (for comparing own components only).
fn partial_key(pipeline: &Pipeline, i: usize) -> KeyComponents {
    let inst = &pipeline.instances[i];
    KeyComponents {
        kind: inst.kind.clone(),
        version: inst.version,
        params: inst.params.clone(),
        inputs: std::collections::BTreeMap::new(),
        deps: inst
            .file_deps
            .iter()
            .map(|d| (d.name.clone(), d.key()))
            .collect(),
        context: std::collections::BTreeMap::new(),
    }
}

/// Changes of the deps: each file that changed, appeared or went, by its project path.
fn dep_changes(
    pipeline: &Pipeline,
    i: usize,
    new: &KeyComponents,
    old: &KeyComponents,
) -> Vec<Reason> {
    let label = |name: &str, file: &str| {
        pipeline.instances[i]
            .file_deps
            .iter()
            .find(|d| d.name == name)
            .map_or_else(|| file.to_string(), |d| d.file_label(file))
    };
    let mut out = Vec::new();
    for (name, key) in &new.deps {
        let Some(was) = old.deps.get(name) else {
            out.push(Reason::DepAdded { name: name.clone() });
            continue;
        };
        if was == key {
            continue;
        }
        let files = |k: &DepKey| -> std::collections::BTreeMap<String, Digest> {
            match k {
                DepKey::File(d) => [(String::new(), *d)].into(),
                DepKey::Tree(t) => t.clone(),
            }
        };
        let (now, before) = (files(key), files(was));
        for (file, digest) in &now {
            let change = match before.get(file) {
                None => FileChange::Added,
                Some(d) if d != digest => FileChange::Changed,
                Some(_) => continue,
            };
            out.push(Reason::DepChanged {
                name: name.clone(),
                file: label(name, file),
                change,
            });
        }
        for file in before.keys().filter(|f| !now.contains_key(*f)) {
            out.push(Reason::DepChanged {
                name: name.clone(),
                file: label(name, file),
                change: FileChange::Removed,
            });
        }
    }
    for name in old.deps.keys().filter(|n| !new.deps.contains_key(*n)) {
        out.push(Reason::DepRemoved { name: name.clone() });
    }
    out
}

/// Changes of kind, version and params.
fn own_changes(new: &KeyComponents, old: &KeyComponents) -> Vec<Reason> {
    let mut out = Vec::new();
    if new.kind != old.kind {
        out.push(Reason::KindChanged {
            from: old.kind.clone(),
            to: new.kind.clone(),
        });
    }
    if new.version != old.version {
        out.push(Reason::VersionChanged {
            kind: new.kind.clone(),
            from: old.version,
            to: new.version,
        });
    }
    diff_json("params", &old.params, &new.params, &mut out);
    out
}

fn input_changes(new: &KeyComponents, old: &KeyComponents) -> Vec<Reason> {
    let mut out = Vec::new();
    for (name, key) in &new.inputs {
        let name = name.clone();
        match old.inputs.get(&name) {
            None => out.push(Reason::InputAdded { name }),
            Some(o) if o == key => {}
            Some(InputKey::Many(o)) => match key {
                InputKey::Many(n) if n.len() != o.len() => out.push(Reason::InputCountChanged {
                    name,
                    from: o.len(),
                    to: n.len(),
                }),
                _ => out.push(Reason::InputChanged { name }),
            },
            Some(_) => out.push(Reason::InputChanged { name }),
        }
    }
    for name in old.inputs.keys() {
        if !new.inputs.contains_key(name) {
            out.push(Reason::InputRemoved { name: name.clone() });
        }
    }
    out
}

fn context_changes(new: &KeyComponents, old: &KeyComponents) -> Vec<Reason> {
    let names: std::collections::BTreeSet<&String> =
        new.context.keys().chain(old.context.keys()).collect();
    names
        .into_iter()
        .filter(|n| new.context.get(*n) != old.context.get(*n))
        .map(|n| Reason::ContextChanged { name: n.clone() })
        .collect()
}

fn diff_json(path: &str, old: &serde_json::Value, new: &serde_json::Value, out: &mut Vec<Reason>) {
    use serde_json::Value as J;
    match (old, new) {
        (J::Object(a), J::Object(b)) => {
            for (k, v) in b {
                let p = format!("{path}.{k}");
                match a.get(k) {
                    Some(o) => diff_json(&p, o, v, out),
                    None => out.push(Reason::ParamAdded {
                        path: p,
                        value: v.clone(),
                    }),
                }
            }
            for k in a.keys() {
                if !b.contains_key(k) {
                    out.push(Reason::ParamRemoved {
                        path: format!("{path}.{k}"),
                    });
                }
            }
        }
        (a, b) if a != b => out.push(Reason::ParamChanged {
            path: path.to_string(),
            from: a.clone(),
            to: b.clone(),
        }),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(params: serde_json::Value) -> KeyComponents {
        KeyComponents {
            kind: "k".into(),
            version: 1,
            params,
            inputs: Default::default(),
            deps: Default::default(),
            context: Default::default(),
        }
    }

    #[test]
    fn param_edits_become_typed_reasons() {
        let old = key(serde_json::json!({ "a": 1, "b": { "c": 2 }, "gone": true }));
        let mut new = key(serde_json::json!({ "a": 1, "b": { "c": 3 }, "fresh": "x" }));
        new.version = 2;
        let r = own_changes(&new, &old);
        assert_eq!(
            r,
            vec![
                Reason::VersionChanged {
                    kind: "k".into(),
                    from: 1,
                    to: 2
                },
                Reason::ParamChanged {
                    path: "params.b.c".into(),
                    from: 2.into(),
                    to: 3.into()
                },
                Reason::ParamAdded {
                    path: "params.fresh".into(),
                    value: "x".into()
                },
                Reason::ParamRemoved {
                    path: "params.gone".into()
                },
            ]
        );
        assert_eq!(r[1].to_string(), "`params.b.c` changed: 2 → 3");
        let json = serde_json::to_value(&r[0]).unwrap();
        assert_eq!(json["reason"], "version_changed");
    }

    #[test]
    fn input_and_context_edits_become_typed_reasons() {
        use crate::engine::fingerprint::Digest;
        let mut old = key(serde_json::Value::Null);
        let mut new = old.clone();
        let d = |b: u8| Digest::of(&[b]);
        old.inputs.insert("one".into(), InputKey::One(d(1)));
        new.inputs.insert("one".into(), InputKey::One(d(2)));
        old.inputs.insert("all".into(), InputKey::Many(vec![]));
        new.inputs.insert("all".into(), InputKey::Many(vec![]));
        old.inputs.insert("gone".into(), InputKey::One(d(1)));
        new.context.insert("instance".into(), "x".into());
        let mut r = input_changes(&new, &old);
        r.extend(context_changes(&new, &old));
        assert_eq!(
            r,
            vec![
                Reason::InputChanged { name: "one".into() },
                Reason::InputRemoved {
                    name: "gone".into()
                },
                Reason::ContextChanged {
                    name: "instance".into()
                },
            ]
        );
    }
}
