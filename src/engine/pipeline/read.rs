//! Reading a pipeline file's located YAML tree into [`RawStage`]s: the top level, each
//! stage's fields, its kind, inputs and bindings, `resources:`; every problem collected.

use crate::engine::pipeline::read_inputs::{check_input_kinds, read_inputs};
use std::collections::{BTreeMap, BTreeSet};

use crate::engine::did_you_mean::did_you_mean;
use crate::engine::pipeline::deps::read_deps;
use crate::engine::pipeline::fields::{duplicate, duplicate_keys, fields, mapping};
use crate::engine::pipeline::matrix::parse_matrix;
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::raw::{Override, RawStage, ResourcesOverride};
use crate::engine::pipeline::slurm_block::{parse_memory, parse_time, read_slurm_block};
use crate::engine::pipeline::yaml::{Key, Loc, Node, Value};
use crate::engine::registry::{KindInfo, StageRegistry};

const TOP_FIELDS: &[&str] = &["version", "stages", "slurm"];
const STAGE_FIELDS: &[&str] = &[
    "kind",
    "params",
    "inputs",
    "matrix",
    "resources",
    "publish",
    "slurm",
    "deps",
];
const RESOURCE_FIELDS: &[&str] = &["threads", "gpu", "memory", "time"];
pub(super) const GATHER_FIELDS: &[&str] = &["gather", "over"];
pub(super) const PICK_FIELDS: &[&str] = &["pick", "where"];

/// The stages of the file rooted at `root`, with `overrides` attached to theirs.
pub(super) fn read_stages<'n>(
    root: &'n Node,
    registry: &StageRegistry,
    overrides: &[Override],
    problems: &mut Vec<Problem>,
) -> Option<Vec<RawStage<'n>>> {
    let top = mapping(
        root,
        "a pipeline file",
        "start the file with `version: 1` and a `stages:` mapping",
        problems,
    )?;
    let top = fields(top, TOP_FIELDS, "a pipeline file", problems);
    let version = top.get("version");
    let stages_node = top.get("stages");
    let file_slurm = top
        .get("slurm")
        .and_then(|n| read_slurm_block(n, "`slurm`", problems))
        .unwrap_or_default();
    check_version(root, version, problems);
    let Some(stages_node) = stages_node else {
        problems.push(
            Problem::new(root.loc, "missing field `stages`")
                .hint("add a `stages:` mapping of stage id to `{kind, params, inputs}`"),
        );
        return None;
    };
    let entries = mapping(
        stages_node,
        "`stages`",
        "map each stage id to its stage: `{kind, params, inputs}`",
        problems,
    )?;

    let ids: BTreeSet<&str> = entries.iter().map(|(k, _)| k.name.as_str()).collect();
    let mut seen = BTreeMap::new();
    let mut stages = Vec::new();
    for (key, body) in entries {
        if let Some(p) = duplicate(key, &seen, "stage id") {
            problems.push(p.hint("stage ids must be unique; rename one of them"));
            continue;
        }
        seen.insert(key.name.clone(), key.loc);
        if !valid_id(&key.name) {
            problems.push(
                Problem::new(key.loc, format!("invalid stage id `{}`", key.name))
                    .hint("use letters, digits, `_` and `-`"),
            );
        }
        if let Some(mut stage) = read_stage(key, body, registry, &ids, problems) {
            stage.slurm = std::mem::take(&mut stage.slurm).over(&file_slurm);
            stages.push(stage);
        }
    }
    check_input_kinds(&stages, registry, problems);
    apply_overrides(&mut stages, overrides, &ids, problems);
    Some(stages)
}

/// `version: 1`, the one this pipe reads.
fn check_version(root: &Node, version: Option<&Node>, problems: &mut Vec<Problem>) {
    match version {
        None => problems.push(
            Problem::new(root.loc, "missing field `version`").hint("add `version: 1` at the top"),
        ),
        Some(v) if !matches!(v.value, Value::Int(1)) => problems.push(
            Problem::new(v.loc, "unsupported pipeline `version`")
                .hint("this pipe reads `version: 1`"),
        ),
        Some(_) => {}
    }
}

/// `--set stage.path=value`: a list for a matrix axis replaces its values, anything else
/// becomes an override of the stage's params; an unknown stage is a problem.
fn apply_overrides(
    stages: &mut [RawStage<'_>],
    overrides: &[Override],
    ids: &BTreeSet<&str>,
    problems: &mut Vec<Problem>,
) {
    for o in overrides {
        match stages.iter_mut().find(|s| s.id == o.stage) {
            Some(stage) => {
                // A list for a matrix axis replaces the axis's values.
                let replaced = match (stage.matrix.as_mut(), &o.value) {
                    (Some(m), serde_json::Value::Array(values)) => {
                        m.replace_axis(&o.path, values.clone())
                    }
                    _ => Ok(false),
                };
                match replaced {
                    Ok(true) => {}
                    Ok(false) => stage.overrides.push(o.clone()),
                    Err(e) => problems.push(
                        Problem::new(
                            Loc::default(),
                            format!("`--set {}.{}` cannot be applied: {e}", o.stage, o.path),
                        )
                        .hint("a list replaces the values of a plain matrix axis"),
                    ),
                }
            }
            None => problems.push(
                Problem::new(
                    Loc::default(),
                    format!("`--set` names unknown stage `{}`", o.stage),
                )
                .maybe_hint(did_you_mean(&o.stage, ids.iter().copied())),
            ),
        }
    }
}

pub(super) fn valid_id(id: &str) -> bool {
    !id.is_empty()
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

fn read_stage<'n>(
    key: &Key,
    body: &'n Node,
    registry: &StageRegistry,
    ids: &BTreeSet<&str>,
    problems: &mut Vec<Problem>,
) -> Option<RawStage<'n>> {
    let entries = mapping(
        body,
        &format!("stage `{}`", key.name),
        "write `kind:` and, as needed, `params:`, `inputs:`, `matrix:`",
        problems,
    )?;
    let given = fields(
        entries,
        STAGE_FIELDS,
        &format!("stage `{}`", key.name),
        problems,
    );
    let (kind, params, inputs) = (given.get("kind"), given.get("params"), given.get("inputs"));
    let (matrix, resources, publish) = (
        given.get("matrix"),
        given.get("resources"),
        given.get("publish"),
    );
    let info = read_kind(key, kind, registry, problems)?;
    for (field, node) in [
        ("params", params),
        ("matrix", matrix),
        ("resources", resources),
    ] {
        if let Some(node) = node {
            duplicate_keys(
                node,
                &format!("`{field}` of stage `{}`", key.name),
                problems,
            );
        }
    }
    if let Some(p) = params
        && !matches!(p.value, Value::Null)
    {
        mapping(p, "`params`", "", problems);
    }
    let bound = read_inputs(&key.name, inputs, info, ids, problems);
    missing_inputs(key, inputs, info, problems);
    let matrix = matrix.and_then(|m| parse_matrix(m, &info.fields, info.kind, problems));
    let resources = resources.and_then(|r| read_resources(r, problems));
    let slurm = given
        .get("slurm")
        .and_then(|n| read_slurm_block(n, &format!("`slurm` of stage `{}`", key.name), problems))
        .unwrap_or_default();
    let publish = publish.and_then(|p| match p.value {
        Value::Bool(b) => Some(b),
        _ => {
            problems.push(Problem::new(
                p.loc,
                format!("`publish` must be true or false, found {}", p.describe()),
            ));
            None
        }
    });
    let deps = given
        .get("deps")
        .map(|n| read_deps(n, &key.name, problems))
        .unwrap_or_default();
    Some(RawStage {
        id: key.name.clone(),
        deps,
        loc: key.loc,
        kind: info.kind,
        params,
        inputs: bound,
        matrix,
        resources,
        publish: publish.unwrap_or(info.publish),
        overrides: Vec::new(),
        slurm,
    })
}

/// The stage's `kind`: given, a string, and one the registry knows.
fn read_kind<'r>(
    key: &Key,
    kind: Option<&Node>,
    registry: &'r StageRegistry,
    problems: &mut Vec<Problem>,
) -> Option<&'r KindInfo> {
    let Some(kind_node) = kind else {
        problems.push(
            Problem::new(key.loc, format!("stage `{}` has no `kind`", key.name))
                .hint("run `pipe stages` to list the kinds"),
        );
        return None;
    };
    let Some(kind_name) = kind_node.as_str() else {
        problems.push(Problem::new(
            kind_node.loc,
            format!("`kind` must be a string, found {}", kind_node.describe()),
        ));
        return None;
    };
    let info = registry.get(kind_name);
    if info.is_none() {
        let hint = did_you_mean(kind_name, registry.kinds().map(|k| k.kind))
            .unwrap_or_else(|| "run `pipe stages` to list the kinds".to_string());
        problems.push(
            Problem::new(kind_node.loc, format!("unknown stage kind `{kind_name}`")).hint(hint),
        );
    }
    info
}

/// Each input the kind requires that `inputs:` does not bind.
fn missing_inputs(key: &Key, inputs: Option<&Node>, info: &KindInfo, problems: &mut Vec<Problem>) {
    let written: BTreeSet<&str> = inputs
        .and_then(Node::as_map)
        .map(|m| m.iter().map(|(k, _)| k.name.as_str()).collect())
        .unwrap_or_default();
    for decl in info.inputs {
        if !decl.optional && !written.contains(decl.name) {
            problems.push(
                Problem::new(
                    inputs.map_or(key.loc, |n| n.loc),
                    format!(
                        "stage `{}` is missing input `{}` (kind `{}` reads it)",
                        key.name, decl.name, info.kind
                    ),
                )
                .hint(format!(
                    "bind it under `inputs:`: `{}: <stage id>`",
                    decl.name
                )),
            );
        }
    }
}

fn read_resources(node: &Node, problems: &mut Vec<Problem>) -> Option<ResourcesOverride> {
    let entries = mapping(
        node,
        "`resources`",
        "write `resources: { threads: 2, gpu: true }`",
        problems,
    )?;
    let mut out = ResourcesOverride::default();
    // Other schedulers' words for thread slots, which no edit distance leads to `threads`.
    let (cpus, entries): (Vec<_>, Vec<_>) = entries.iter().cloned().partition(|(k, _)| {
        matches!(
            k.name.as_str(),
            "cpus" | "cpu" | "cores" | "ncpus" | "nthreads"
        )
    });
    for (k, _) in cpus {
        problems.push(
            Problem::new(k.loc, format!("unknown field `{}` in `resources`", k.name)).hint(
                "write `threads: N`: the thread slots a stage reserves (Slurm's `--cpus-per-task`)",
            ),
        );
    }
    for (k, v) in fields(&entries, RESOURCE_FIELDS, "`resources`", problems).iter() {
        match (k.name.as_str(), &v.value) {
            ("threads", Value::Int(n)) if *n >= 1 => {
                out.threads = Some(usize::try_from(*n).unwrap_or(usize::MAX));
            }
            ("threads", Value::Int(n)) => problems.push(Problem::new(
                v.loc,
                format!("`threads` must be a positive integer, found {n}"),
            )),
            ("threads", _) => problems.push(Problem::new(
                v.loc,
                format!(
                    "`threads` must be a positive integer, found {}",
                    v.describe()
                ),
            )),
            ("gpu", Value::Bool(b)) => out.gpu = Some(*b),
            ("gpu", Value::Int(n @ (0 | 1))) => out.gpu = Some(*n == 1),
            ("gpu", _) => problems.push(
                Problem::new(v.loc, "`gpu` must be true/false or 0/1")
                    .hint("there is one `gpu` slot; a stage holds it or not"),
            ),
            ("memory", _) => match parse_memory(v) {
                Ok(mb) => out.memory_mb = Some(mb),
                Err(e) => problems.push(Problem::new(v.loc, e)),
            },
            ("time", _) => match parse_time(v) {
                Ok(s) => out.time_s = Some(s),
                Err(e) => problems.push(Problem::new(v.loc, e)),
            },
            _ => unreachable!("`fields` keeps only the resource fields"),
        }
    }
    Some(out)
}
