//! Sweeps → instances. Each stage, in dependency order, gets the rows of its own matrix
//! joined with the matrix values of its inputs: a plain input fans the consumer out with
//! its upstream (instances with equal values on shared axes bind each other), a gathering
//! input binds every upstream instance that differs only on the gathered (`over`) axes.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use crate::engine::pipeline::candidates::candidates;
use crate::engine::pipeline::deps::DepResolver;
use crate::engine::pipeline::matrix::{Matrix, Row};
use crate::engine::pipeline::param_paths::{get_path, param_loc, params_problems, set_path};
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::raw::{Bind, RawStage};
use crate::engine::pipeline::rows::{Expanded, compare_axes, instance_name, project};
use crate::engine::pipeline::yaml::{Loc, Node};
use crate::engine::pipeline::{Binding, Instance, StageDef};
use crate::engine::registry::StageRegistry;

/// Upstream instance indices by the join key of their kept axes.
type UpstreamIndex = HashMap<String, Vec<usize>>;

/// How one input joins: the upstream axes it keeps and its upstream instances by their
/// kept values.
struct Join {
    kept: BTreeSet<String>,
    by_kept: UpstreamIndex,
}

/// The expansion so far: every stage in topological order, one [`Expander::stage`] each.
struct Expander<'a, 'n, 's> {
    registry: &'a StageRegistry,
    deps: &'a mut DepResolver<'s>,
    max_instances: usize,
    problems: &'a mut Vec<Problem>,
    instances: Vec<Instance>,
    defs: Vec<StageDef>,
    done: HashMap<&'n str, Expanded>,
}

/// Expands `stages` (in topological `order`) into their instances: each stage's matrix
/// rows joined with its inputs' instances, params built and checked per row.
pub(crate) fn expand(
    stages: &[RawStage<'_>],
    order: &[usize],
    registry: &StageRegistry,
    max_instances: usize,
    deps: &mut DepResolver<'_>,
    problems: &mut Vec<Problem>,
) -> (Vec<StageDef>, Vec<Instance>) {
    let mut x = Expander {
        registry,
        deps,
        max_instances,
        problems,
        instances: Vec::new(),
        defs: Vec::new(),
        done: HashMap::new(),
    };
    for &si in order {
        x.stage(&stages[si]);
    }
    (x.defs, x.instances)
}

impl<'n> Expander<'_, 'n, '_> {
    fn budget(&self) -> usize {
        self.max_instances.saturating_sub(self.instances.len())
    }

    /// Expands one stage whose upstream stages are done (or failed).
    fn stage(&mut self, stage: &'n RawStage<'_>) {
        let own: BTreeSet<String> = stage
            .matrix
            .as_ref()
            .map(|m| m.axis_names().into_iter().map(String::from).collect())
            .unwrap_or_default();
        if let Some(m) = &stage.matrix {
            let count = m.max_rows();
            if count.is_none_or(|c| c > self.budget()) {
                self.problems
                    .push(too_many(stage, count, self.max_instances));
                return;
            }
        }
        let mut rows = own_rows(stage);
        let mut keys = own.clone();
        let mut joins: BTreeMap<&str, Join> = BTreeMap::new();
        let mut ok = true;
        for input in &stage.inputs {
            let Some(up) = self.done.get(input.upstream.as_str()) else {
                ok = false;
                continue;
            };
            let (candidates, kept, pinned_ok) =
                candidates(&self.instances, self.problems, input, up);
            ok &= pinned_ok;
            match self.join(stage, &rows, &keys, &candidates, &kept) {
                Some(joined) => rows = joined,
                None => {
                    ok = false;
                    rows.clear();
                    break;
                }
            }
            let by_kept = self.index_by(&candidates, &kept);
            keys.extend(kept.iter().cloned());
            joins.insert(input.name.as_str(), Join { kept, by_kept });
        }
        // With an upstream that did not expand, this stage gets no instances, but its own
        // params are still checked so that a file's problems all show at once.
        let upstream_failed = !ok;
        if upstream_failed {
            rows = own_rows(stage);
        }
        if rows.is_empty() {
            self.problems.push(
                Problem::new(stage.loc, format!("stage `{}` has no instances", stage.id))
                    .hint("its matrix values and those of its inputs share no combination"),
            );
            return;
        }
        let Some(base) = self.base_params(stage, &own) else {
            return;
        };
        let Some(mine) = self.instances_of(stage, rows, &base, &own, &joins, upstream_failed)
        else {
            // Its consumers are not expanded: their problems would only echo this one.
            return;
        };
        self.defs.push(StageDef {
            id: stage.id.clone(),
            kind: stage.kind.to_string(),
            publish: stage.publish,
            loc: stage.loc,
            instances: mine.clone(),
            slurm: stage.slurm.clone(),
        });
        self.done.insert(
            stage.id.as_str(),
            Expanded {
                keys,
                instances: mine,
            },
        );
    }

    /// `candidates` by the projection of their axes on `kept`.
    fn index_by(&self, candidates: &[usize], kept: &BTreeSet<String>) -> UpstreamIndex {
        let mut by_kept: UpstreamIndex = HashMap::new();
        for &u in candidates {
            by_kept
                .entry(project(&self.instances[u].axes, kept))
                .or_default()
                .push(u);
        }
        by_kept
    }

    /// The rows so far joined with the distinct kept values of an input's candidates on
    /// the axes both carry; `None` (the problem reported) past the instance budget.
    fn join(
        &mut self,
        stage: &RawStage<'_>,
        rows: &[Row],
        keys: &BTreeSet<String>,
        candidates: &[usize],
        kept: &BTreeSet<String>,
    ) -> Option<Vec<Row>> {
        let shared: BTreeSet<String> = keys.intersection(kept).cloned().collect();
        let mut index: HashMap<String, Vec<Row>> = HashMap::new();
        let mut seen = BTreeSet::new();
        for &u in candidates {
            let projected: Row = self.instances[u]
                .axes
                .iter()
                .filter(|(k, _)| kept.contains(*k))
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect();
            if seen.insert(project(&projected, kept)) {
                index
                    .entry(project(&projected, &shared))
                    .or_default()
                    .push(projected);
            }
        }
        let joined = rows.iter().try_fold(0usize, |n, r| {
            n.checked_add(index.get(&project(r, &shared)).map_or(0, Vec::len))
        });
        if joined.is_none_or(|c| c > self.budget()) {
            self.problems
                .push(too_many(stage, joined, self.max_instances));
            return None;
        }
        Some(
            rows.iter()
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
                .collect(),
        )
    }

    /// The stage's `params:` with `--set` overrides applied, every value finite and no
    /// matrix axis set twice; `None` when something is wrong.
    fn base_params(
        &mut self,
        stage: &RawStage<'_>,
        own: &BTreeSet<String>,
    ) -> Option<serde_json::Value> {
        let mut ok = true;
        if let Some(params) = stage.params {
            let mut bad = Vec::new();
            params.non_finite("", &mut bad);
            for (path, loc, value) in bad {
                self.problems.push(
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
                return None;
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
        for axis in own {
            if get_path(&base, axis).is_some() {
                self.problems.push(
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
                self.problems.push(
                    Problem::new(
                        Loc::default(),
                        format!(
                            "`--set {}.{}` sets a matrix axis of stage `{}`",
                            o.stage, o.path, stage.id
                        ),
                    )
                    .hint(format!(
                        "give a list to replace the axis's values: `--set '{}.{}=[a, b]'`",
                        o.stage, o.path
                    )),
                );
            } else if let Err(e) = set_path(&mut base, &o.path, o.value.clone()) {
                self.problems.push(
                    Problem::new(
                        Loc::default(),
                        format!("`--set {}.{}` cannot be applied: {e}", o.stage, o.path),
                    )
                    .hint("`--set` replaces a value or adds one to a mapping; it never turns a value into a mapping"),
                );
                ok = false;
            }
        }
        // `gpu: true` computes on the GPU it holds, where the kind has a `device` param that
        // neither the file nor its matrix sets.
        let info = self.registry.get(stage.kind).expect("kind checked in load");
        if stage.resources.and_then(|r| r.gpu) == Some(true)
            && !own.contains("device")
            && get_path(&base, "device").is_none()
            && (info.schema)()["properties"].get("device").is_some()
        {
            let _ = set_path(&mut base, "device", serde_json::json!("cuda"));
        }
        ok.then_some(base)
    }

    /// One instance per row: params built and validated by the kind, inputs bound. With
    /// `upstream_failed` the params are still checked but nothing is added. `None` when a
    /// row failed (its problems reported).
    fn instances_of(
        &mut self,
        stage: &RawStage<'_>,
        rows: Vec<Row>,
        base: &serde_json::Value,
        own: &BTreeSet<String>,
        joins: &BTreeMap<&str, Join>,
        upstream_failed: bool,
    ) -> Option<Vec<usize>> {
        let info = self.registry.get(stage.kind).expect("kind checked in load");
        let mut mine = Vec::with_capacity(rows.len());
        let mut failed = false;
        for row in rows {
            let mut params = base.clone();
            let mut unset = false;
            for axis in own {
                if let Err(e) = set_path(&mut params, axis, row[axis].clone()) {
                    self.problems.push(Problem::new(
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
                    self.problems.extend(params_problems(stage, own, &name, e));
                    failed = true;
                    continue;
                }
            };
            let params_json = built.params_json();
            let Some(deps) =
                self.deps
                    .instance_deps(&stage.id, &stage.deps, &params_json, self.problems)
            else {
                failed = true;
                continue;
            };
            if upstream_failed {
                continue;
            }
            let resources = stage.resources.unwrap_or_default().apply(built.resources());
            let inputs = self.bindings(stage, &row, joins);
            mine.push(self.instances.len());
            self.instances.push(Instance {
                name,
                stage: self.defs.len(),
                kind: stage.kind.to_string(),
                version: info.version,
                axes: row,
                params: params_json,
                resources,
                inputs,
                file_deps: deps,
                stage_impl: built,
            });
        }
        (!failed && !upstream_failed).then_some(mine)
    }

    /// The upstream instances each input of a `row` binds, ordered by their matrix values.
    fn bindings(
        &self,
        stage: &RawStage<'_>,
        row: &Row,
        joins: &BTreeMap<&str, Join>,
    ) -> BTreeMap<String, Binding> {
        let mut bindings = BTreeMap::new();
        for input in &stage.inputs {
            let join = &joins[input.name.as_str()];
            let mut bound = join
                .by_kept
                .get(&project(row, &join.kept))
                .cloned()
                .unwrap_or_default();
            bound.sort_by(|&a, &b| compare_axes(&self.instances[a].axes, &self.instances[b].axes));
            bindings.insert(
                input.name.clone(),
                Binding {
                    many: matches!(input.bind, Bind::Gather { .. }),
                    instances: bound,
                },
            );
        }
        bindings
    }
}

/// A stage's own matrix rows (one empty row without a matrix).
fn own_rows(stage: &RawStage<'_>) -> Vec<Row> {
    stage
        .matrix
        .as_ref()
        .map_or_else(|| vec![Row::new()], Matrix::rows)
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
