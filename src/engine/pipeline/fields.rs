//! The checks every mapping of a pipeline file gets: that it is one, and that its fields are
//! known and given once. `read.rs` and `matrix.rs` read through them.

use std::collections::BTreeMap;

use crate::engine::did_you_mean::did_you_mean;
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::yaml::{Key, Loc, Node, Value};

/// The entries of `node`, or a problem "`subject` must be a mapping, found …" (with `hint`).
pub(super) fn mapping<'n>(
    node: &'n Node,
    subject: &str,
    hint: &str,
    problems: &mut Vec<Problem>,
) -> Option<&'n [(Key, Node)]> {
    match node.as_map() {
        Some(entries) => Some(entries),
        None => {
            let p = Problem::new(
                node.loc,
                format!("{subject} must be a mapping, found {}", node.describe()),
            );
            problems.push(if hint.is_empty() { p } else { p.hint(hint) });
            None
        }
    }
}

/// The fields of a mapping by name, each given once and known: a repeated field (after its
/// first) and a field not in `allowed` are reported against `what` and left out.
pub(super) fn fields<'n>(
    entries: &'n [(Key, Node)],
    allowed: &[&str],
    what: &str,
    problems: &mut Vec<Problem>,
) -> Fields<'n> {
    let mut out = Fields(BTreeMap::new());
    let mut seen = BTreeMap::new();
    for (k, v) in entries {
        if let Some(p) = duplicate(k, &seen, "field") {
            problems.push(p);
            continue;
        }
        seen.insert(k.name.clone(), k.loc);
        if allowed.contains(&k.name.as_str()) {
            out.0.insert(k.name.clone(), (k, v));
        } else {
            problems.push(unknown_field(k, allowed, what));
        }
    }
    out
}

/// A mapping's known fields ([`fields`]).
pub(super) struct Fields<'n>(BTreeMap<String, (&'n Key, &'n Node)>);

impl<'n> Fields<'n> {
    /// The value of field `name`, when given.
    pub(super) fn get(&self, name: &str) -> Option<&'n Node> {
        self.0.get(name).map(|(_, v)| *v)
    }

    /// Every given field, in name order.
    pub(super) fn iter(&self) -> impl Iterator<Item = (&'n Key, &'n Node)> + '_ {
        self.0.values().copied()
    }
}

/// Every key that appears twice in one mapping anywhere below `node`.
pub(super) fn duplicate_keys(node: &Node, what: &str, problems: &mut Vec<Problem>) {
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

pub(super) fn duplicate(key: &Key, seen: &BTreeMap<String, Loc>, what: &str) -> Option<Problem> {
    seen.get(&key.name).map(|first| {
        Problem::new(key.loc, format!("duplicate {what} `{}`", key.name))
            .hint(format!("first defined at line {}", first.line))
    })
}

/// `a`, `b`, `c`.
pub(super) fn quoted(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}
