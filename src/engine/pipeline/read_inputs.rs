//! A stage's `inputs:` read from the YAML: plain bindings, gathers (`over` axes) and picks
//! (`where` values), each upstream named by its stage id; and the kinds each input accepts.

use crate::engine::did_you_mean::did_you_mean;
use crate::engine::pipeline::fields::{duplicate, fields, mapping, quoted};
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::raw::{Bind, RawInput, RawStage};
use crate::engine::pipeline::read::{GATHER_FIELDS, PICK_FIELDS};
use crate::engine::pipeline::yaml::{Loc, Node, Value};
use crate::engine::registry::StageRegistry;
use std::collections::{BTreeMap, BTreeSet};

/// Every input bound to a stage whose kind it reads.
pub(super) fn check_input_kinds(
    stages: &[RawStage<'_>],
    registry: &StageRegistry,
    problems: &mut Vec<Problem>,
) {
    for stage in stages {
        let Some(info) = registry.get(stage.kind) else {
            continue;
        };
        for input in &stage.inputs {
            let Some(decl) = info.input(&input.name) else {
                continue;
            };
            let Some(up) = stages.iter().find(|s| s.id == input.upstream) else {
                continue;
            };
            if !decl.kinds.is_empty() && !decl.kinds.contains(&up.kind) {
                problems.push(
                    Problem::new(
                        input.loc,
                        format!(
                            "input `{}` of stage `{}` is bound to `{}`, a `{}`; kind `{}` reads {} there",
                            input.name,
                            stage.id,
                            up.id,
                            up.kind,
                            info.kind,
                            quoted(decl.kinds)
                        ),
                    )
                    .maybe_hint({
                        let fits: Vec<&str> = stages
                            .iter()
                            .filter(|s| decl.kinds.contains(&s.kind))
                            .map(|s| s.id.as_str())
                            .collect();
                        (!fits.is_empty()).then(|| format!("stages of that kind here: {}", quoted(&fits)))
                    }),
                );
            }
        }
    }
}

pub(super) fn read_inputs(
    stage: &str,
    inputs: Option<&Node>,
    info: &crate::engine::registry::KindInfo,
    ids: &BTreeSet<&str>,
    problems: &mut Vec<Problem>,
) -> Vec<RawInput> {
    let Some(node) = inputs else {
        return Vec::new();
    };
    if matches!(node.value, Value::Null) {
        return Vec::new();
    }
    let Some(entries) = mapping(
        node,
        "`inputs`",
        "write `inputs: { name: <stage id> }`",
        problems,
    ) else {
        return Vec::new();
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
            problems.push(unknown_input(&key.name, key.loc, info));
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

/// An input name the kind does not read, with what it reads.
fn unknown_input(name: &str, loc: Loc, info: &crate::engine::registry::KindInfo) -> Problem {
    let names: Vec<&str> = info.inputs.iter().map(|i| i.name).collect();
    let hint = did_you_mean(name, names.iter().copied()).unwrap_or_else(|| {
        if names.is_empty() {
            format!("kind `{}` reads no inputs", info.kind)
        } else {
            format!("kind `{}` reads {}", info.kind, quoted(&names))
        }
    });
    Problem::new(
        loc,
        format!("unknown input `{name}` for kind `{}`", info.kind),
    )
    .hint(hint)
}

/// `upstream`, `{gather: upstream, over: [axis, ..]}` or `{pick: upstream, where: {axis: v}}`.
pub(super) fn read_binding(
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
            let given = fields(entries, GATHER_FIELDS, "an input binding", problems);
            let upstream = given
                .get("gather")
                .and_then(|v| stage_id("gather", v, problems));
            let over = given.get("over").and_then(|v| read_axis_list(v, problems));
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
pub(super) fn stage_id(key: &str, v: &Node, problems: &mut Vec<Problem>) -> Option<(String, Loc)> {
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
pub(super) fn read_pick(
    value: &Node,
    entries: &[(crate::engine::pipeline::yaml::Key, Node)],
    problems: &mut Vec<Problem>,
) -> Option<(String, Loc, Bind)> {
    let given = fields(entries, PICK_FIELDS, "an input binding", problems);
    let upstream = given
        .get("pick")
        .and_then(|v| stage_id("pick", v, problems));
    let with = given.get("where").and_then(|v| match v.as_map() {
        Some(m) if !m.is_empty() => Some(
            m.iter()
                .map(|(axis, val)| (axis.name.clone(), val.to_json(), axis.loc))
                .collect::<Vec<_>>(),
        ),
        _ => {
            problems.push(
                Problem::new(
                    v.loc,
                    format!("`where` maps axis names to values, found {}", v.describe()),
                )
                .hint("write `{ pick: train, where: { seed: 1 } }`"),
            );
            None
        }
    });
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

pub(super) fn read_axis_list(
    node: &Node,
    problems: &mut Vec<Problem>,
) -> Option<Vec<(String, Loc)>> {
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
