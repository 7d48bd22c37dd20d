//! File → [`Pipeline`]: structure, kinds, inputs and cycles are checked on the located YAML
//! tree, every problem collected; then the matrix is expanded and each instance's params
//! are built (deserialized and validated) by its kind.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use petgraph::algo::tarjan_scc;
use petgraph::graph::{DiGraph, NodeIndex};

use crate::engine::pipeline::expand::{Bind, RawInput, RawStage, expand};
use crate::engine::pipeline::matrix::parse_matrix;
use crate::engine::pipeline::problem::{Problem, did_you_mean};
use crate::engine::pipeline::yaml::{self, Key, Loc, Node, Value};
use crate::engine::pipeline::{Pipeline, PipelineError};
use crate::engine::registry::StageRegistry;
use crate::engine::regular_file::read_regular;
use crate::engine::stage::Resources;

/// A `--set stage.param=value` from the command line.
#[derive(Clone, Debug)]
pub struct Override {
    /// The stage id.
    pub stage: String,
    /// Dotted path below `params`.
    pub path: String,
    /// The value.
    pub value: serde_json::Value,
}

impl Override {
    /// Parses `stage.param=value` (the value as a YAML scalar: `0.5`, `true`, `name`).
    pub fn parse(text: &str) -> Result<Override, String> {
        let (lhs, rhs) = text
            .split_once('=')
            .ok_or_else(|| format!("`{text}` is not of the form `stage.param=value`"))?;
        let (stage, path) = lhs
            .split_once('.')
            .ok_or_else(|| format!("`{lhs}` names no param: use `stage.param=value`"))?;
        if stage.is_empty() || path.is_empty() {
            return Err(format!("`{text}` is not of the form `stage.param=value`"));
        }
        let value = yaml::parse_scalar(rhs).map_err(|e| format!("bad value in `{text}`: {e}"))?;
        Ok(Override {
            stage: stage.to_string(),
            path: path.to_string(),
            value,
        })
    }
}

const TOP_FIELDS: &[&str] = &["version", "stages"];
const STAGE_FIELDS: &[&str] = &["kind", "params", "inputs", "matrix", "resources", "publish"];
const RESOURCE_FIELDS: &[&str] = &["threads", "gpu"];
const GATHER_FIELDS: &[&str] = &["gather", "over"];
const PICK_FIELDS: &[&str] = &["pick", "where"];

/// The most instances a pipeline may expand to unless the caller allows more.
pub const DEFAULT_MAX_INSTANCES: usize = 1_000_000;

/// Reads, validates and expands the pipeline at `file` (at most
/// [`DEFAULT_MAX_INSTANCES`] instances).
pub fn load(
    file: &Path,
    registry: &StageRegistry,
    overrides: &[Override],
) -> Result<Pipeline, PipelineError> {
    load_with(file, registry, overrides, DEFAULT_MAX_INSTANCES)
}

/// [`load`] with a budget of `max_instances`: a file whose sweeps would expand to more is
/// refused with the count before the instances are made.
pub fn load_with(
    file: &Path,
    registry: &StageRegistry,
    overrides: &[Override],
    max_instances: usize,
) -> Result<Pipeline, PipelineError> {
    let read_error = |source| PipelineError::Read {
        file: file.to_path_buf(),
        source,
    };
    // A FIFO, a device or a huge file is refused before anything is read from it.
    let bytes = read_regular(file, MAX_FILE_BYTES).map_err(read_error)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        read_error(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("is not UTF-8 text ({e})"),
        ))
    })?;
    let invalid = |problems: Vec<Problem>| PipelineError::Invalid {
        file: file.to_path_buf(),
        problems,
    };
    let name = pipeline_name(file).map_err(|p| invalid(vec![p]))?;
    let root = yaml::parse(&text).map_err(|e| {
        let hint = if e.message.contains("budget") {
            "the file exceeds pipe's limits on YAML size, nesting and alias expansion; write it out without alias chains"
        } else {
            "fix the syntax; every other check waits for a file that parses"
        };
        invalid(vec![
            Problem::new(e.loc, format!("invalid YAML: {}", e.message)).hint(hint),
        ])
    })?;

    let mut problems = Vec::new();
    let stages = read_stages(&root, registry, overrides, &mut problems);
    check_cycles(&stages, &mut problems);
    // Params are checked even when the structure has problems, so that one pass reports
    // everything: stages on a cycle, and those reading a broken stage, are left out.
    let order = topo_order(&stages);
    let (stage_defs, instances) = expand(&stages, &order, registry, max_instances, &mut problems);
    if !problems.is_empty() {
        problems.sort();
        problems.dedup();
        return Err(invalid(problems));
    }
    let dir = file
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    // Absolute, so that commands (which run in it) and the paths handed to them agree.
    let dir = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    Ok(Pipeline {
        file: file.to_path_buf(),
        dir,
        name,
        stages: stage_defs,
        instances,
    })
}

/// The largest pipeline file read.
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// The pipeline's name, its file's stem: it names `reports/<name>/`, so it must be a plain
/// folder name.
fn pipeline_name(file: &Path) -> Result<String, Problem> {
    let name = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let bad = name.is_empty()
        || name == "."
        || name == ".."
        || name.contains(['/', '\\'])
        || name.chars().any(char::is_control);
    if bad {
        Err(Problem::new(
            Loc::default(),
            format!(
                "the file name `{}` gives the pipeline the name `{name}`, which cannot name its reports folder",
                file.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned())
            ),
        )
        .hint("rename the file, e.g. `experiment.yaml`: its stem names `reports/<stem>/`"))
    } else {
        Ok(name)
    }
}

/// Every key that appears twice in one mapping anywhere below `node`.
fn duplicate_keys(node: &Node, what: &str, problems: &mut Vec<Problem>) {
    match &node.value {
        Value::Map(entries) => {
            let mut seen: BTreeMap<&str, Loc> = BTreeMap::new();
            for (k, v) in entries {
                if let Some(first) = seen.get(k.name.as_str()) {
                    problems.push(
                        Problem::new(k.loc, format!("duplicate key `{}` in {what}", k.name)).hint(
                            format!(
                                "first given at line {}, column {}; keep one of them",
                                first.line, first.column
                            ),
                        ),
                    );
                } else {
                    seen.insert(&k.name, k.loc);
                }
                duplicate_keys(v, what, problems);
            }
        }
        Value::Seq(items) => {
            for item in items {
                duplicate_keys(item, what, problems);
            }
        }
        _ => {}
    }
}

fn unknown_field(key: &Key, fields: &[&str], what: &str) -> Problem {
    let hint = did_you_mean(&key.name, fields.iter().copied()).unwrap_or_else(|| {
        format!(
            "{what} takes {}",
            fields
                .iter()
                .map(|f| format!("`{f}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    });
    Problem::new(key.loc, format!("unknown field `{}` in {what}", key.name)).hint(hint)
}

fn duplicate(key: &Key, seen: &BTreeMap<String, Loc>, what: &str) -> Option<Problem> {
    seen.get(&key.name).map(|first| {
        Problem::new(key.loc, format!("duplicate {what} `{}`", key.name))
            .hint(format!("first defined at line {}", first.line))
    })
}

fn read_stages<'n>(
    root: &'n Node,
    registry: &StageRegistry,
    overrides: &[Override],
    problems: &mut Vec<Problem>,
) -> Vec<RawStage<'n>> {
    let Some(top) = root.as_map() else {
        problems.push(
            Problem::new(
                root.loc,
                format!("a pipeline file is a mapping, found {}", root.describe()),
            )
            .hint("start the file with `version: 1` and a `stages:` mapping"),
        );
        return Vec::new();
    };
    let mut version = None;
    let mut stages_node = None;
    let mut seen = BTreeMap::new();
    for (key, value) in top {
        if let Some(p) = duplicate(key, &seen, "field") {
            problems.push(p);
            continue;
        }
        seen.insert(key.name.clone(), key.loc);
        match key.name.as_str() {
            "version" => version = Some(value),
            "stages" => stages_node = Some((key, value)),
            _ => problems.push(unknown_field(key, TOP_FIELDS, "a pipeline file")),
        }
    }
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
    let Some((_, stages_node)) = stages_node else {
        problems.push(
            Problem::new(root.loc, "missing field `stages`")
                .hint("add a `stages:` mapping of stage id to `{kind, params, inputs}`"),
        );
        return Vec::new();
    };
    let Some(entries) = stages_node.as_map() else {
        problems.push(Problem::new(
            stages_node.loc,
            format!(
                "`stages` must be a mapping of stage id to stage, found {}",
                stages_node.describe()
            ),
        ));
        return Vec::new();
    };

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
        if let Some(stage) = read_stage(key, body, registry, &ids, problems) {
            stages.push(stage);
        }
    }
    for o in overrides {
        match stages.iter_mut().find(|s| s.id == o.stage) {
            Some(stage) => stage.overrides.push(o.clone()),
            None => problems.push(
                Problem::new(
                    Loc::default(),
                    format!("`--set` names unknown stage `{}`", o.stage),
                )
                .maybe_hint(did_you_mean(&o.stage, ids.iter().copied())),
            ),
        }
    }
    stages
}

fn valid_id(id: &str) -> bool {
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
    let Some(fields) = body.as_map() else {
        problems.push(
            Problem::new(
                body.loc,
                format!(
                    "stage `{}` must be a mapping, found {}",
                    key.name,
                    body.describe()
                ),
            )
            .hint("write `kind:` and, as needed, `params:`, `inputs:`, `matrix:`"),
        );
        return None;
    };
    let what = format!("stage `{}`", key.name);
    let mut kind = None;
    let mut params = None;
    let mut inputs = None;
    let mut matrix = None;
    let mut resources = None;
    let mut publish = None;
    let mut seen = BTreeMap::new();
    for (k, v) in fields {
        if let Some(p) = duplicate(k, &seen, "field") {
            problems.push(p);
            continue;
        }
        seen.insert(k.name.clone(), k.loc);
        match k.name.as_str() {
            "kind" => kind = Some(v),
            "params" => params = Some(v),
            "inputs" => inputs = Some(v),
            "matrix" => matrix = Some(v),
            "resources" => resources = Some(v),
            "publish" => publish = Some(v),
            _ => problems.push(unknown_field(k, STAGE_FIELDS, &what)),
        }
    }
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
    let Some(info) = registry.get(kind_name) else {
        let hint = did_you_mean(kind_name, registry.kinds().map(|k| k.kind))
            .unwrap_or_else(|| "run `pipe stages` to list the kinds".to_string());
        problems.push(
            Problem::new(kind_node.loc, format!("unknown stage kind `{kind_name}`")).hint(hint),
        );
        return None;
    };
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
        && !matches!(p.value, Value::Map(_) | Value::Null)
    {
        problems.push(Problem::new(
            p.loc,
            format!("`params` must be a mapping, found {}", p.describe()),
        ));
    }
    let bound = read_inputs(&key.name, inputs, info, ids, problems);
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
    let matrix = matrix.and_then(|m| parse_matrix(m, &info.fields, info.kind, problems));
    let resources = resources.and_then(|r| read_resources(r, problems));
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
    Some(RawStage {
        id: key.name.clone(),
        loc: key.loc,
        kind: info.kind,
        params,
        inputs: bound,
        matrix,
        resources,
        publish: publish.unwrap_or(info.publish),
        overrides: Vec::new(),
    })
}

fn read_inputs(
    stage: &str,
    inputs: Option<&Node>,
    info: &crate::engine::registry::KindInfo,
    ids: &BTreeSet<&str>,
    problems: &mut Vec<Problem>,
) -> Vec<RawInput> {
    let Some(node) = inputs else {
        return Vec::new();
    };
    let entries = match &node.value {
        Value::Map(entries) => entries,
        Value::Null => return Vec::new(),
        _ => {
            problems.push(
                Problem::new(
                    node.loc,
                    format!("`inputs` must be a mapping, found {}", node.describe()),
                )
                .hint("write `inputs: { name: <stage id> }`"),
            );
            return Vec::new();
        }
    };
    let mut out = Vec::new();
    let mut seen = BTreeMap::new();
    for (key, value) in entries {
        if let Some(p) = duplicate(key, &seen, "input") {
            problems.push(p);
            continue;
        }
        seen.insert(key.name.clone(), key.loc);
        let decl = info.input(&key.name);
        if decl.is_none() && !info.any_inputs {
            let names: Vec<&str> = info.inputs.iter().map(|i| i.name).collect();
            let hint = did_you_mean(&key.name, names.iter().copied()).unwrap_or_else(|| {
                if names.is_empty() {
                    format!("kind `{}` reads no inputs", info.kind)
                } else {
                    format!("kind `{}` reads {}", info.kind, quoted(&names))
                }
            });
            problems.push(
                Problem::new(
                    key.loc,
                    format!("unknown input `{}` for kind `{}`", key.name, info.kind),
                )
                .hint(hint),
            );
            continue;
        }
        let many = decl.is_some_and(|d| d.many);
        let Some((upstream, upstream_loc, bind)) = read_binding(value, many, problems) else {
            continue;
        };
        if !ids.contains(upstream.as_str()) {
            let hint = did_you_mean(&upstream, ids.iter().copied())
                .unwrap_or_else(|| "inputs name a stage id of this file".to_string());
            problems.push(
                Problem::new(
                    upstream_loc,
                    format!(
                        "input `{}` of stage `{stage}` names unknown stage `{upstream}`",
                        key.name
                    ),
                )
                .hint(hint),
            );
            continue;
        }
        if decl.is_some_and(|d| !d.many) && matches!(bind, Bind::Gather { .. }) {
            problems.push(
                Problem::new(
                    value.loc,
                    format!(
                        "input `{}` of kind `{}` takes one result and cannot gather",
                        key.name, info.kind
                    ),
                )
                .hint(format!("bind it plainly: `{}: {upstream}`", key.name)),
            );
            continue;
        }
        out.push(RawInput {
            name: key.name.clone(),
            loc: value.loc,
            upstream,
            bind,
        });
    }
    out
}

fn quoted(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `upstream`, `{gather: upstream, over: [axis, ..]}` or `{pick: upstream, where: {axis: v}}`.
fn read_binding(
    value: &Node,
    many: bool,
    problems: &mut Vec<Problem>,
) -> Option<(String, Loc, Bind)> {
    match &value.value {
        Value::Str(s) => Some((
            s.clone(),
            value.loc,
            if many {
                Bind::Gather { over: None }
            } else {
                Bind::One
            },
        )),
        Value::Map(entries) if entries.iter().any(|(k, _)| k.name == "pick") => {
            read_pick(value, entries, problems)
        }
        Value::Map(entries) => {
            let mut upstream = None;
            let mut over = None;
            for (k, v) in entries {
                match k.name.as_str() {
                    "gather" => upstream = stage_id("gather", v, problems),
                    "over" => over = read_axis_list(v, problems),
                    _ => problems.push(unknown_field(k, GATHER_FIELDS, "an input binding")),
                }
            }
            let Some((name, loc)) = upstream else {
                problems.push(
                    Problem::new(value.loc, "a gathering input needs `gather: <stage id>`")
                        .hint("write `{ gather: train }` or `{ gather: train, over: [seed] }`"),
                );
                return None;
            };
            Some((name, loc, Bind::Gather { over }))
        }
        _ => {
            problems.push(
                Problem::new(
                    value.loc,
                    format!("an input binds a stage id, found {}", value.describe()),
                )
                .hint("write `name: <stage id>` or `name: { gather: <stage id> }`"),
            );
            None
        }
    }
}

/// The stage id under `key` of a binding.
fn stage_id(key: &str, v: &Node, problems: &mut Vec<Problem>) -> Option<(String, Loc)> {
    match v.as_str() {
        Some(s) => Some((s.to_string(), v.loc)),
        None => {
            problems.push(Problem::new(
                v.loc,
                format!("`{key}` names a stage id, found {}", v.describe()),
            ));
            None
        }
    }
}

/// `{pick: upstream, where: {axis: value, ..}}`: the one upstream instance with those values.
fn read_pick(
    value: &Node,
    entries: &[(crate::engine::pipeline::yaml::Key, Node)],
    problems: &mut Vec<Problem>,
) -> Option<(String, Loc, Bind)> {
    let mut upstream = None;
    let mut with = None;
    for (k, v) in entries {
        match k.name.as_str() {
            "pick" => upstream = stage_id("pick", v, problems),
            "where" => match v.as_map() {
                Some(m) if !m.is_empty() => {
                    with = Some(
                        m.iter()
                            .map(|(axis, val)| (axis.name.clone(), val.to_json(), axis.loc))
                            .collect::<Vec<_>>(),
                    );
                }
                _ => problems.push(
                    Problem::new(
                        v.loc,
                        format!("`where` maps axis names to values, found {}", v.describe()),
                    )
                    .hint("write `{ pick: train, where: { seed: 1 } }`"),
                ),
            },
            _ => problems.push(unknown_field(k, PICK_FIELDS, "an input binding")),
        }
    }
    let (name, loc) = upstream?;
    let Some(with) = with else {
        problems.push(
            Problem::new(value.loc, "a picking input needs `where: { axis: value }`")
                .hint("write `{ pick: train, where: { seed: 1 } }`"),
        );
        return None;
    };
    Some((name, loc, Bind::Pick { with }))
}

fn read_axis_list(node: &Node, problems: &mut Vec<Problem>) -> Option<Vec<(String, Loc)>> {
    let Value::Seq(items) = &node.value else {
        problems.push(Problem::new(
            node.loc,
            format!("`over` is a list of axis names, found {}", node.describe()),
        ));
        return None;
    };
    let mut names = Vec::new();
    for item in items {
        match item.as_str() {
            Some(s) => names.push((s.to_string(), item.loc)),
            None => problems.push(Problem::new(
                item.loc,
                format!("an axis name is a string, found {}", item.describe()),
            )),
        }
    }
    Some(names)
}

fn read_resources(node: &Node, problems: &mut Vec<Problem>) -> Option<ResourcesOverride> {
    let Some(entries) = node.as_map() else {
        problems.push(
            Problem::new(
                node.loc,
                format!("`resources` must be a mapping, found {}", node.describe()),
            )
            .hint("write `resources: { threads: 2, gpu: true }`"),
        );
        return None;
    };
    let mut out = ResourcesOverride::default();
    for (k, v) in entries {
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
            _ => problems.push(unknown_field(k, RESOURCE_FIELDS, "`resources`")),
        }
    }
    Some(out)
}

/// A stage's `resources:` block: each field, when given, replaces the kind's own wish.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ResourcesOverride {
    threads: Option<usize>,
    gpu: Option<bool>,
}

impl ResourcesOverride {
    pub(crate) fn apply(self, base: Resources) -> Resources {
        Resources {
            threads: self.threads.unwrap_or(base.threads),
            gpu: self.gpu.unwrap_or(base.gpu),
        }
    }
}

fn graph(stages: &[RawStage<'_>]) -> DiGraph<usize, ()> {
    let mut g = DiGraph::new();
    let nodes: Vec<NodeIndex> = (0..stages.len()).map(|i| g.add_node(i)).collect();
    let index: BTreeMap<&str, usize> = stages
        .iter()
        .enumerate()
        .map(|(i, s)| (s.id.as_str(), i))
        .collect();
    for (i, s) in stages.iter().enumerate() {
        for input in &s.inputs {
            if let Some(&u) = index.get(input.upstream.as_str()) {
                g.update_edge(nodes[u], nodes[i], ());
            }
        }
    }
    g
}

fn check_cycles(stages: &[RawStage<'_>], problems: &mut Vec<Problem>) {
    let g = graph(stages);
    for scc in tarjan_scc(&g) {
        let self_loop = scc.len() == 1 && g.contains_edge(scc[0], scc[0]);
        if scc.len() < 2 && !self_loop {
            continue;
        }
        let start = *scc.iter().min_by_key(|n| g[**n]).expect("non-empty scc");
        let members: BTreeSet<NodeIndex> = scc.iter().copied().collect();
        let cycle = find_cycle(&g, start, &members);
        let names: Vec<&str> = cycle.iter().map(|n| stages[g[*n]].id.as_str()).collect();
        let s = &stages[g[start]];
        problems.push(
            Problem::new(
                s.loc,
                format!("cycle between stages: {} → {}", names.join(" → "), names[0]),
            )
            .hint("a stage cannot read its own results, directly or through others; remove one of these inputs"),
        );
    }
}

/// A path start → … → start inside one strongly connected component.
fn find_cycle(
    g: &DiGraph<usize, ()>,
    start: NodeIndex,
    members: &BTreeSet<NodeIndex>,
) -> Vec<NodeIndex> {
    let mut path = vec![start];
    let mut visited = BTreeSet::from([start]);
    fn dfs(
        g: &DiGraph<usize, ()>,
        start: NodeIndex,
        members: &BTreeSet<NodeIndex>,
        path: &mut Vec<NodeIndex>,
        visited: &mut BTreeSet<NodeIndex>,
    ) -> bool {
        let here = *path.last().expect("non-empty path");
        let mut next: Vec<NodeIndex> = g.neighbors(here).collect();
        next.sort_by_key(|n| g[*n]);
        for n in next {
            if n == start {
                return true;
            }
            if members.contains(&n) && visited.insert(n) {
                path.push(n);
                if dfs(g, start, members, path, visited) {
                    return true;
                }
                path.pop();
            }
        }
        false
    }
    dfs(g, start, members, &mut path, &mut visited);
    path
}

/// Stage indices so that every upstream precedes its consumers (file order among equals).
fn topo_order(stages: &[RawStage<'_>]) -> Vec<usize> {
    let g = graph(stages);
    let mut indegree: Vec<usize> = g
        .node_indices()
        .map(|n| {
            g.neighbors_directed(n, petgraph::Direction::Incoming)
                .count()
        })
        .collect();
    let mut ready: BTreeSet<usize> = (0..stages.len()).filter(|&i| indegree[i] == 0).collect();
    let mut order = Vec::with_capacity(stages.len());
    while let Some(i) = ready.pop_first() {
        order.push(i);
        for n in g.neighbors(NodeIndex::new(i)) {
            let j = g[n];
            indegree[j] -= 1;
            if indegree[j] == 0 {
                ready.insert(j);
            }
        }
    }
    order
}
