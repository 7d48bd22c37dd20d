//! Which upstream instances an input may bind, and which of their axes it keeps.

use crate::engine::pipeline::Instance;
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::raw::{Bind, RawInput};
use crate::engine::pipeline::rows::{Expanded, same_value};
use std::collections::BTreeSet;

/// The upstream instances an input may bind and the upstream axes it keeps (what a
/// `pick` pins and a `gather` gathers over are not kept); `false` when a `where` or
/// `over` is wrong.
pub(super) fn candidates(
    instances: &[Instance],
    problems: &mut Vec<Problem>,
    input: &RawInput,
    up: &Expanded,
) -> (Vec<usize>, BTreeSet<String>, bool) {
    let mut ok = true;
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
                let axes: Vec<&str> = with.iter().map(|(a, _, _)| a.as_str()).collect();
                problems.push(no_match(instances, input, up, &axes));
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
    (candidates, kept, ok)
}

/// A `where` that matches no upstream instance, with the values each of its axes has.
fn no_match(instances: &[Instance], input: &RawInput, up: &Expanded, axes: &[&str]) -> Problem {
    let values: Vec<String> = axes
        .iter()
        .map(|&axis| {
            let mut seen: Vec<String> = up
                .instances
                .iter()
                .filter_map(|&u| instances[u].axes.get(axis).map(ToString::to_string))
                .collect();
            seen.sort();
            seen.dedup();
            format!("`{axis}` has {}", seen.join(", "))
        })
        .collect();
    Problem::new(
        input.loc,
        format!(
            "`where` of input `{}` matches no instance of stage `{}`",
            input.name, input.upstream
        ),
    )
    .hint(format!(
        "in stage `{}`, {}",
        input.upstream,
        values.join("; ")
    ))
}
