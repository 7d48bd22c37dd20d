//! Sweeps → instances. Each stage, in dependency order, gets the rows of its own matrix
//! joined with the matrix values of its inputs: a plain input fans the consumer out with
//! its upstream (instances with equal values on shared axes bind each other), a gathering
//! input binds every upstream instance that differs only on the gathered (`over`) axes.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use crate::engine::pipeline::load::{Override, ResourcesOverride};
use crate::engine::pipeline::matrix::{Matrix, Row};
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::yaml::{Loc, Node, Value};
use crate::engine::pipeline::{Binding, Instance, StageDef};
use crate::engine::registry::{ParamsError, StageRegistry};

/// A stage as read from the file, checked but not expanded.
pub(crate) struct RawStage<'n> {
    pub(crate) id: String,
    pub(crate) loc: Loc,
    pub(crate) kind: &'static str,
    pub(crate) params: Option<&'n Node>,
    pub(crate) inputs: Vec<RawInput>,
    pub(crate) matrix: Option<Matrix>,
    pub(crate) resources: Option<ResourcesOverride>,
    pub(crate) publish: bool,
    pub(crate) overrides: Vec<Override>,
}

/// One `inputs:` entry.
pub(crate) struct RawInput {
    pub(crate) name: String,
    pub(crate) loc: Loc,
    pub(crate) upstream: String,
    pub(crate) bind: Bind,
}

/// How an input binds its upstream's instances.
pub(crate) enum Bind {
    /// Exactly one, matched on shared axes.
    One,
    /// Exactly one among those with the given axis values (which do not fan out the
    /// consumer), matched on the remaining shared axes.
    Pick {
        with: Vec<(String, serde_json::Value, Loc)>,
    },
    /// All that agree outside `over` (all of them when `over` is absent).
    Gather { over: Option<Vec<(String, Loc)>> },
}

/// Canonical text of `row` restricted to `keys`: the join key.
fn project(row: &Row, keys: &BTreeSet<String>) -> String {
    let parts: Vec<(&String, &serde_json::Value)> =
        row.iter().filter(|(k, _)| keys.contains(*k)).collect();
    serde_json::to_string(&parts).expect("rows serialize")
}

/// Whether two axis values are equal (numbers by value: `0` and `0.0` are the same).
fn same_value(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// Orders rows by their values, axis by axis (numbers numerically), so that a gathered
/// list does not depend on the order values are written in the file.
fn compare_axes(a: &Row, b: &Row) -> std::cmp::Ordering {
    use serde_json::Value as J;
    fn value(a: &J, b: &J) -> std::cmp::Ordering {
        match (a, b) {
            (J::Number(x), J::Number(y)) => {
                let (x, y) = (x.as_f64().unwrap_or(0.0), y.as_f64().unwrap_or(0.0));
                x.total_cmp(&y)
            }
            (J::String(x), J::String(y)) => x.cmp(y),
            (J::Bool(x), J::Bool(y)) => x.cmp(y),
            _ => a.to_string().cmp(&b.to_string()),
        }
    }
    a.iter()
        .zip(b.iter())
        .map(|((ka, va), (kb, vb))| ka.cmp(kb).then_with(|| value(va, vb)))
        .find(|o| o.is_ne())
        .unwrap_or(std::cmp::Ordering::Equal)
}

/// `train[alpha=0.2,lambda=1]`.
pub(crate) fn instance_name(id: &str, axes: &Row) -> String {
    if axes.is_empty() {
        return id.to_string();
    }
    let parts: Vec<String> = axes
        .iter()
        .map(|(k, v)| match v {
            serde_json::Value::String(s) => format!("{k}={s}"),
            other => format!("{k}={other}"),
        })
        .collect();
    format!("{id}[{}]", parts.join(","))
}

/// Upstream instance indices by the join key of their kept axes.
type UpstreamIndex = HashMap<String, Vec<usize>>;

struct Expanded {
    keys: BTreeSet<String>,
    instances: Vec<usize>,
}

pub(crate) fn expand(
    stages: &[RawStage<'_>],
    order: &[usize],
    registry: &StageRegistry,
    max_instances: usize,
    problems: &mut Vec<Problem>,
) -> (Vec<StageDef>, Vec<Instance>) {
    let mut instances: Vec<Instance> = Vec::new();
    let mut defs: Vec<StageDef> = Vec::new();
    let mut done: HashMap<&str, (usize, Expanded)> = HashMap::new();

    for &si in order {
        let stage = &stages[si];
        let own: BTreeSet<String> = stage
            .matrix
            .as_ref()
            .map(|m| m.axis_names().into_iter().map(String::from).collect())
            .unwrap_or_default();
        let budget = max_instances.saturating_sub(instances.len());
        if let Some(m) = &stage.matrix {
            let count = m.max_rows();
            if count.is_none_or(|c| c > budget) {
                problems.push(too_many(stage, count, max_instances));
                continue;
            }
        }
        let mut rows: Vec<Row> = stage
            .matrix
            .as_ref()
            .map_or_else(|| vec![Row::new()], Matrix::rows);
        let mut keys = own.clone();
        let mut ok = true;

        // Join with each input's instances.
        // Per input: the axes it keeps, and its upstream instances by their kept values.
        let mut bind_index: BTreeMap<&str, (BTreeSet<String>, UpstreamIndex)> = BTreeMap::new();
        for input in &stage.inputs {
            let Some((_, up)) = done.get(input.upstream.as_str()) else {
                ok = false;
                continue;
            };
            let mut candidates: Vec<usize> = up.instances.clone();
            let kept: BTreeSet<String> = match &input.bind {
                Bind::One => up.keys.clone(),
                Bind::Pick { with } => {
                    for (axis, _, loc) in with {
                        if !up.keys.contains(axis) {
                            problems.push(Problem::new(
                                *loc,
                                format!(
                                    "`where` names `{axis}`, which is not an axis of stage `{}`",
                                    input.upstream
                                ),
                            ));
                            ok = false;
                        }
                    }
                    candidates.retain(|&u| {
                        with.iter().all(|(axis, v, _)| {
                            instances[u]
                                .axes
                                .get(axis)
                                .is_some_and(|a| same_value(a, v))
                        })
                    });
                    if ok && candidates.is_empty() {
                        problems.push(Problem::new(
                            input.loc,
                            format!(
                                "`where` of input `{}` matches no instance of stage `{}`",
                                input.name, input.upstream
                            ),
                        ));
                        ok = false;
                    }
                    let pinned: BTreeSet<String> = with.iter().map(|(a, _, _)| a.clone()).collect();
                    up.keys.difference(&pinned).cloned().collect()
                }
                Bind::Gather { over } => {
                    let over: BTreeSet<String> = match over {
                        None => up.keys.clone(),
                        Some(list) => {
                            for (axis, loc) in list {
                                if !up.keys.contains(axis) {
                                    problems.push(Problem::new(
                                        *loc,
                                        format!(
                                            "`over` names `{axis}`, which is not an axis of stage `{}`",
                                            input.upstream
                                        ),
                                    ));
                                    ok = false;
                                }
                            }
                            list.iter().map(|(a, _)| a.clone()).collect()
                        }
                    };
                    up.keys.difference(&over).cloned().collect()
                }
            };
            let mut by_kept: HashMap<String, Vec<usize>> = HashMap::new();
            for &u in &candidates {
                by_kept
                    .entry(project(&instances[u].axes, &kept))
                    .or_default()
                    .push(u);
            }
            bind_index.insert(input.name.as_str(), (kept.clone(), by_kept));
            let shared: BTreeSet<String> = keys.intersection(&kept).cloned().collect();
            let mut index: HashMap<String, Vec<Row>> = HashMap::new();
            let mut seen = BTreeSet::new();
            for &u in &candidates {
                let projected: Row = instances[u]
                    .axes
                    .iter()
                    .filter(|(k, _)| kept.contains(*k))
                    .map(|(k, v)| (k.clone(), v.clone()))
                    .collect();
                if seen.insert(project(&projected, &kept)) {
                    index
                        .entry(project(&projected, &shared))
                        .or_default()
                        .push(projected);
                }
            }
            let joined = rows.iter().try_fold(0usize, |n, r| {
                n.checked_add(index.get(&project(r, &shared)).map_or(0, Vec::len))
            });
            if joined.is_none_or(|c| c > budget) {
                problems.push(too_many(stage, joined, max_instances));
                ok = false;
                rows.clear();
                break;
            }
            rows = rows
                .iter()
                .flat_map(|r| {
                    index
                        .get(&project(r, &shared))
                        .into_iter()
                        .flatten()
                        .map(move |u| {
                            let mut merged = r.clone();
                            merged.extend(u.iter().map(|(k, v)| (k.clone(), v.clone())));
                            merged
                        })
                })
                .collect();
            keys.extend(kept);
        }
        // With an upstream that did not expand, this stage gets no instances, but its own
        // params are still checked so that a file's problems all show at once.
        let upstream_failed = !ok;
        if upstream_failed {
            rows = stage
                .matrix
                .as_ref()
                .map_or_else(|| vec![Row::new()], Matrix::rows);
            ok = true;
        }
        if rows.is_empty() {
            problems.push(
                Problem::new(stage.loc, format!("stage `{}` has no instances", stage.id))
                    .hint("its matrix values and those of its inputs share no combination"),
            );
            continue;
        }

        if let Some(params) = stage.params {
            let mut bad = Vec::new();
            params.non_finite("", &mut bad);
            for (path, loc, value) in bad {
                problems.push(
                    Problem::new(
                        loc,
                        format!(
                            "param `{path}` of stage `{}` must be a finite number, found {value}",
                            stage.id
                        ),
                    )
                    .hint("NaN and infinities cannot be hashed or compared; give a finite value"),
                );
                ok = false;
            }
            if !ok {
                continue;
            }
        }
        let base = stage.params.map_or_else(
            || serde_json::Value::Object(serde_json::Map::new()),
            Node::to_json,
        );
        let mut base = match base {
            serde_json::Value::Null => serde_json::Value::Object(serde_json::Map::new()),
            v => v,
        };
        for axis in &own {
            if get_path(&base, axis).is_some() {
                problems.push(
                    Problem::new(
                        param_loc(stage, axis),
                        format!(
                            "param `{axis}` of stage `{}` is set in `params` and by its matrix",
                            stage.id
                        ),
                    )
                    .hint("remove it from `params`; the matrix gives each instance its value"),
                );
            }
        }
        for o in &stage.overrides {
            if own.contains(&o.path) {
                problems.push(
                    Problem::new(
                        Loc::default(),
                        format!(
                            "`--set {}.{}` sets a matrix axis of stage `{}`",
                            o.stage, o.path, stage.id
                        ),
                    )
                    .hint("edit the matrix in the file to change its values"),
                );
            } else if let Err(e) = set_path(&mut base, &o.path, o.value.clone()) {
                problems.push(
                    Problem::new(
                        Loc::default(),
                        format!("`--set {}.{}` cannot be applied: {e}", o.stage, o.path),
                    )
                    .hint("`--set` replaces a value or adds one to a mapping; it never turns a value into a mapping"),
                );
                ok = false;
            }
        }

        if !ok {
            continue;
        }
        let info = registry.get(stage.kind).expect("kind checked in load");
        let mut mine = Vec::with_capacity(rows.len());
        let mut failed = false;
        for row in rows {
            let mut params = base.clone();
            let mut unset = false;
            for axis in &own {
                if let Err(e) = set_path(&mut params, axis, row[axis].clone()) {
                    problems.push(Problem::new(
                        stage.matrix.as_ref().map_or(stage.loc, |m| m.loc),
                        format!(
                            "matrix axis `{axis}` of stage `{}` cannot be set: {e}",
                            stage.id
                        ),
                    ));
                    unset = true;
                }
            }
            if unset {
                failed = true;
                continue;
            }
            let name = instance_name(&stage.id, &row);
            let built = match info.build(params) {
                Ok(b) => b,
                Err(e) => {
                    problems.extend(params_problems(stage, &own, &name, e));
                    failed = true;
                    continue;
                }
            };
            if upstream_failed {
                continue;
            }
            let resources = stage.resources.unwrap_or_default().apply(built.resources());
            let mut bindings = BTreeMap::new();
            for input in &stage.inputs {
                let (kept, by_kept) = &bind_index[input.name.as_str()];
                let mut bound = by_kept
                    .get(&project(&row, kept))
                    .cloned()
                    .unwrap_or_default();
                bound.sort_by(|&a, &b| compare_axes(&instances[a].axes, &instances[b].axes));
                bindings.insert(
                    input.name.clone(),
                    Binding {
                        many: matches!(input.bind, Bind::Gather { .. }),
                        instances: bound,
                    },
                );
            }
            let index = instances.len();
            instances.push(Instance {
                name,
                stage: defs.len(),
                kind: stage.kind.to_string(),
                version: info.version,
                axes: row,
                params: built.params_json(),
                resources,
                inputs: bindings,
                stage_impl: built,
            });
            mine.push(index);
        }
        if failed || upstream_failed {
            // Its consumers are not expanded: their problems would only echo this one.
            continue;
        }
        defs.push(StageDef {
            id: stage.id.clone(),
            kind: stage.kind.to_string(),
            publish: stage.publish,
            loc: stage.loc,
            instances: mine.clone(),
        });
        done.insert(
            stage.id.as_str(),
            (
                defs.len() - 1,
                Expanded {
                    keys,
                    instances: mine,
                },
            ),
        );
    }
    (defs, instances)
}

fn too_many(stage: &RawStage<'_>, count: Option<usize>, max: usize) -> Problem {
    let count = count.map_or_else(|| "more than 2^64".to_string(), |c| c.to_string());
    Problem::new(
        stage.matrix.as_ref().map_or(stage.loc, |m| m.loc),
        format!(
            "stage `{}` would expand to {count} instances, past the limit of {max} for the whole pipeline",
            stage.id
        ),
    )
    .hint("split the sweep, or raise the limit with `PIPE_MAX_INSTANCES` if you mean it")
}

fn params_problems(
    stage: &RawStage<'_>,
    own: &BTreeSet<String>,
    instance: &str,
    error: ParamsError,
) -> Vec<Problem> {
    let issues = match error {
        ParamsError::Shape { path, message } => vec![(path, message)],
        ParamsError::Values(issues) => issues.into_iter().map(|i| (i.path, i.message)).collect(),
    };
    issues
        .into_iter()
        .map(|(path, message)| {
            let from_matrix = own
                .iter()
                .any(|a| path == *a || path.starts_with(&format!("{a}.")));
            let overridden = stage.overrides.iter().find(|o| path.starts_with(&o.path));
            let subject = if path.is_empty() {
                format!("params of stage `{}`", stage.id)
            } else {
                format!("param `{path}` of stage `{}`", stage.id)
            };
            let mut text = format!("{subject}: {message}");
            if from_matrix {
                text = format!("{text} (in instance `{instance}`)");
            }
            let loc = if from_matrix {
                stage.matrix.as_ref().map_or(stage.loc, |m| m.loc)
            } else if overridden.is_some() {
                Loc::default()
            } else {
                param_loc(stage, &path)
            };
            let hint = if overridden.is_some() {
                format!("the value came from `--set {}.{path}`", stage.id)
            } else {
                format!(
                    "run `pipe stages` to see the params of kind `{}`",
                    stage.kind
                )
            };
            Problem::new(loc, text).hint(hint)
        })
        .collect()
}

/// The location of `params.<path>`, or the closest enclosing node that exists.
fn param_loc(stage: &RawStage<'_>, path: &str) -> Loc {
    let Some(mut node) = stage.params else {
        return stage.loc;
    };
    let mut loc = node.loc;
    for seg in path_segments(path) {
        let next = match (&node.value, seg) {
            (Value::Map(entries), Seg::Key(k)) => entries
                .iter()
                .rev()
                .find(|(key, _)| key.name == k)
                .map(|(key, v)| (key.loc, v)),
            (Value::Seq(items), Seg::Index(i)) => items.get(i).map(|v| (v.loc, v)),
            _ => None,
        };
        match next {
            Some((l, n)) => {
                loc = l;
                node = n;
            }
            None => break,
        }
    }
    loc
}

enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

/// `grid.theta` → [grid, theta]; `items[2].x` → [items, 2, x] (serde_path_to_error's form).
fn path_segments(path: &str) -> Vec<Seg<'_>> {
    let mut out = Vec::new();
    for part in path.split('.').filter(|p| !p.is_empty()) {
        let (head, rest) = part.split_once('[').unwrap_or((part, ""));
        if !head.is_empty() {
            out.push(Seg::Key(head));
        }
        for idx in rest.split('[') {
            if let Ok(i) = idx.trim_end_matches(']').parse() {
                out.push(Seg::Index(i));
            }
        }
    }
    out
}

fn get_path<'v>(value: &'v serde_json::Value, path: &str) -> Option<&'v serde_json::Value> {
    path.split('.').try_fold(value, |v, seg| v.get(seg))
}

/// Sets `value` at dotted `path`, creating missing mappings on the way. A value on the way
/// that is not a mapping is never replaced: the error names the part of the path it is at.
fn set_path(
    target: &mut serde_json::Value,
    path: &str,
    value: serde_json::Value,
) -> Result<(), String> {
    let mut cur = target;
    let segs: Vec<&str> = path.split('.').collect();
    for (i, seg) in segs.iter().enumerate() {
        if cur.is_null() {
            *cur = serde_json::Value::Object(serde_json::Map::new());
        }
        if !cur.is_object() {
            return Err(format!(
                "`{}` is {}, not a mapping",
                segs[..i].join("."),
                describe_json(cur)
            ));
        }
        let map = cur.as_object_mut().expect("an object");
        if i + 1 == segs.len() {
            map.insert((*seg).to_string(), value);
            return Ok(());
        }
        cur = map
            .entry((*seg).to_string())
            .or_insert_with(|| serde_json::Value::Object(serde_json::Map::new()));
    }
    Ok(())
}

fn describe_json(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "a sequence",
        serde_json::Value::Object(_) => "a mapping",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_list_axes_in_order() {
        let row: Row = [
            ("lambda".to_string(), serde_json::json!(1)),
            ("alpha".to_string(), serde_json::json!(0.2)),
        ]
        .into();
        assert_eq!(instance_name("train", &row), "train[alpha=0.2,lambda=1]");
        assert_eq!(instance_name("train", &Row::new()), "train");
    }

    #[test]
    fn set_path_creates_nested_maps() {
        let mut v = serde_json::json!({"a": 1});
        set_path(&mut v, "grid.theta", serde_json::json!(3)).unwrap();
        assert_eq!(v, serde_json::json!({"a": 1, "grid": {"theta": 3}}));
        let e = set_path(&mut v, "a.b.c", serde_json::json!(3)).unwrap_err();
        assert_eq!(e, "`a` is a number, not a mapping");
        assert_eq!(v["a"], 1, "the scalar is left alone");
    }
}
