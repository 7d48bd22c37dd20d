//! A matrix's `zip:` axes and the checks its `include`/`exclude` rows must pass.

use super::*;
use crate::engine::did_you_mean::did_you_mean;
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::yaml::{Loc, Node};
use std::collections::BTreeSet;

/// `zip:` — axes that move together: equally long, no position repeated.
pub(super) fn read_zip(
    value: &Node,
    fields: &[&str],
    kind: &str,
    m: &mut Matrix,
    problems: &mut Vec<Problem>,
) {
    let Some(zip) = value.as_map() else {
        problems.push(Problem::new(
            value.loc,
            format!(
                "`zip` maps axis names to equally long lists, found {}",
                value.describe()
            ),
        ));
        return;
    };
    for (k, v) in zip {
        // A zipped axis may repeat a value: only the tuples must be distinct.
        if let Some(values) = read_axis(&k.name, k.loc, v, fields, kind, Repeats::Allowed, problems)
        {
            m.zip.push((k.name.clone(), values));
        }
    }
    let lens: BTreeSet<usize> = m.zip.iter().map(|(_, v)| v.len()).collect();
    if lens.len() > 1 {
        problems.push(
            Problem::new(value.loc, "the axes under `zip` have different lengths")
                .hint("zipped axes move together, so each needs the same number of values"),
        );
    } else if let Some(repeat) = repeated_tuple(&m.zip) {
        problems.push(
            Problem::new(value.loc, format!("`zip` gives {repeat} twice"))
                .hint("zipped axes move together, so each position must differ from every other in some axis"),
        );
    }
}

/// The axes appear once each; `exclude` names only axes; every `include` entry gives every
/// axis (or, without axes, the same keys as the first), each binding a param.
pub(super) fn check_rows(
    at: Loc,
    fields: &[&str],
    kind: &str,
    m: &Matrix,
    include: &[(Loc, Row)],
    exclude: &[(Loc, Row)],
    problems: &mut Vec<Problem>,
) {
    let all: BTreeSet<String> = m
        .axes
        .iter()
        .chain(&m.zip)
        .map(|(n, _)| n.clone())
        .collect();
    if all.len() < m.axes.len() + m.zip.len() {
        problems.push(Problem::new(
            at,
            "an axis appears both as an axis and under `zip`",
        ));
    }
    for (loc, row) in exclude {
        for k in row.keys() {
            if !all.contains(k) {
                problems.push(
                    Problem::new(*loc, format!("`exclude` names `{k}`, which is not an axis"))
                        .maybe_hint(did_you_mean(k, all.iter().map(String::as_str))),
                );
            }
        }
    }
    let first_keys: Option<BTreeSet<String>> = if all.is_empty() {
        include
            .first()
            .map(|(_, r): &(Loc, Row)| r.keys().cloned().collect())
    } else {
        Some(all.clone())
    };
    for (loc, row) in include {
        let keys: BTreeSet<String> = row.keys().cloned().collect();
        if Some(&keys) != first_keys.as_ref() {
            let want = first_keys
                .iter()
                .flatten()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>();
            problems.push(
                Problem::new(
                    *loc,
                    "an `include` entry must give every axis of the matrix",
                )
                .hint(format!("give exactly {}", want.join(", "))),
            );
        }
        for k in row.keys() {
            if !binds(k, fields) {
                problems.push(axis_binds_nothing(k, *loc, fields, kind));
            }
        }
    }
}
