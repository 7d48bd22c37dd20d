//! Params by dotted path (`scene.shade_side`, `seeds[1]`): reading, setting, locating in the
//! YAML, and the problems a kind's params report, each at its place in the file.

use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::raw::RawStage;
use crate::engine::pipeline::yaml::{Loc, Value};
use crate::engine::registry::ParamsError;
use std::collections::BTreeSet;

pub(super) fn params_problems(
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
            // serde's "missing field `seed`", in the words of a pipeline file.
            let message = match message.strip_prefix("missing field ") {
                Some(rest) => format!("missing required param {rest}"),
                None => message,
            };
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
                format!("run `pipe stages {}` to see its params", stage.kind)
            };
            Problem::new(loc, text).hint(hint)
        })
        .collect()
}

/// The location of `params.<path>`, or the closest enclosing node that exists.
pub(crate) fn param_loc(stage: &RawStage<'_>, path: &str) -> Loc {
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

pub(super) enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

/// `grid.theta` → [grid, theta]; `items[2].x` → [items, 2, x] (serde_path_to_error's form).
pub(super) fn path_segments(path: &str) -> Vec<Seg<'_>> {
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

/// The value at dotted `path` (`grid.theta`) of a params object.
pub(crate) fn get_path<'v>(
    value: &'v serde_json::Value,
    path: &str,
) -> Option<&'v serde_json::Value> {
    path.split('.').try_fold(value, |v, seg| v.get(seg))
}

/// Sets `value` at dotted `path`, creating missing mappings on the way. A value on the way
/// that is not a mapping is never replaced: the error names the part of the path it is at.
pub(super) fn set_path(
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

pub(super) fn describe_json(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "a sequence",
        serde_json::Value::Object(_) => "a mapping",
    }
}
