//! A stage's `deps:` as written — a list of paths (`deps: [train.py, data/]`) or a mapping
//! of names to paths (`deps: { script: train.py, data: "data/{vars.set}/" }`) — and, per
//! instance, each entry with its placeholders filled from the instance's params, resolved
//! to files and hashed (`engine::deps`). One resolution per distinct path, whatever the
//! number of instances naming it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::engine::deps::{self, Dep, DepStamps};
use crate::engine::pipeline::fields::duplicate;
use crate::engine::pipeline::param_paths::get_path;
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::yaml::{Loc, Node, Value};

/// One `deps:` entry.
#[derive(Clone, Debug)]
pub(crate) struct RawDep {
    /// The mapping key, or the path itself in a list.
    pub(crate) name: String,
    /// The path, a folder or a glob, relative to the pipeline's folder, with `{param}`
    /// placeholders.
    pub(crate) pattern: String,
    pub(crate) loc: Loc,
}

/// The entries of a `deps:` node.
pub(super) fn read_deps(node: &Node, stage: &str, problems: &mut Vec<Problem>) -> Vec<RawDep> {
    let path_of = |n: &Node, problems: &mut Vec<Problem>| match n.as_str() {
        Some(s) => Some(s.to_string()),
        None => {
            problems.push(
                Problem::new(
                    n.loc,
                    format!("a dep of stage `{stage}` is a path, found {}", n.describe()),
                )
                .hint("write a file, a folder or a glob relative to the pipeline's folder, e.g. `train.py`"),
            );
            None
        }
    };
    let mut out = Vec::new();
    match &node.value {
        Value::Null => {}
        Value::Seq(items) => {
            for item in items {
                if let Some(p) = path_of(item, problems) {
                    out.push(RawDep {
                        name: p.clone(),
                        pattern: p,
                        loc: item.loc,
                    });
                }
            }
        }
        Value::Map(entries) => {
            let mut seen = std::collections::BTreeMap::new();
            for (k, v) in entries {
                if let Some(p) = duplicate(k, &seen, "dep") {
                    problems.push(p);
                    continue;
                }
                seen.insert(k.name.clone(), k.loc);
                if k.name.is_empty()
                    || !k
                        .name
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
                {
                    problems.push(
                        Problem::new(k.loc, format!("invalid dep name `{}`", k.name))
                            .hint("use letters, digits, `_` and `-`: the name is how `{deps.NAME}` refers to it"),
                    );
                    continue;
                }
                if let Some(p) = path_of(v, problems) {
                    out.push(RawDep {
                        name: k.name.clone(),
                        pattern: p,
                        loc: v.loc,
                    });
                }
            }
        }
        _ => problems.push(
            Problem::new(
                node.loc,
                format!(
                    "`deps` of stage `{stage}` must be a list or a mapping of paths, found {}",
                    node.describe()
                ),
            )
            .hint("write `deps: [train.py, data/]` or `deps: { script: train.py }`"),
        ),
    }
    out
}

/// Resolves and hashes the deps of instances, remembering each distinct one.
pub(crate) struct DepResolver<'s> {
    /// The project folder (canonical): no dep may leave it.
    pub(crate) root: PathBuf,
    /// The pipeline's folder (canonical): deps are relative to it.
    pub(crate) dir: PathBuf,
    pub(crate) stamps: &'s DepStamps,
    memo: HashMap<(String, String), Result<Arc<Dep>, String>>,
}

impl<'s> DepResolver<'s> {
    pub(crate) fn new(root: PathBuf, dir: PathBuf, stamps: &'s DepStamps) -> Self {
        DepResolver {
            root,
            dir,
            stamps,
            memo: HashMap::new(),
        }
    }

    /// The deps of one instance of `stage` with `params`; problems located at the entries.
    pub(crate) fn instance_deps(
        &mut self,
        stage: &str,
        raw: &[RawDep],
        params: &serde_json::Value,
        problems: &mut Vec<Problem>,
    ) -> Option<Vec<Arc<Dep>>> {
        let mut out = Vec::with_capacity(raw.len());
        let mut ok = true;
        for d in raw {
            let pattern = match fill(&d.pattern, params) {
                Ok(p) => p,
                Err(e) => {
                    problems.push(
                        Problem::new(d.loc, format!("dep `{}` of stage `{stage}`: {e}", d.name))
                            .hint("a placeholder names a param of the stage, e.g. `{vars.model}` for a matrix axis `vars.model`"),
                    );
                    ok = false;
                    continue;
                }
            };
            let key = (d.name.clone(), pattern.clone());
            let (root, dir, stamps) = (&self.root, &self.dir, self.stamps);
            let dep = self.memo.entry(key).or_insert_with(|| {
                deps::resolve(root, dir, &pattern)
                    .and_then(|r| deps::hash(&d.name, r, stamps))
                    .map(Arc::new)
            });
            match dep {
                Ok(dep) => out.push(dep.clone()),
                Err(e) => {
                    problems.push(
                        Problem::new(d.loc, format!("dep `{}` of stage `{stage}`: {e}", d.name))
                            .hint("a dep is a file, folder or glob of the project, relative to the pipeline's folder"),
                    );
                    ok = false;
                }
            }
        }
        ok.then_some(out)
    }
}

/// `pattern` with each `{a.b}` replaced by the param at that dotted path.
fn fill(pattern: &str, params: &serde_json::Value) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = pattern;
    while let Some(start) = rest.find('{') {
        out.push_str(&rest[..start]);
        let after = &rest[start + 1..];
        let end = after
            .find('}')
            .ok_or_else(|| format!("unclosed `{{` in `{pattern}`"))?;
        let path = &after[..end];
        let value = get_path(params, path)
            .ok_or_else(|| format!("`{{{path}}}` in `{pattern}` names no param"))?;
        match value {
            serde_json::Value::String(s) => out.push_str(s),
            serde_json::Value::Number(_) | serde_json::Value::Bool(_) => {
                out.push_str(&value.to_string());
            }
            _ => {
                return Err(format!(
                    "`{{{path}}}` in `{pattern}` is not a string or number"
                ));
            }
        }
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// The project folder of a pipeline in `dir`: the nearest folder at or above it that holds
/// `pipe.toml`, a `cache/` folder or `.git`; else `dir` itself.
pub(crate) fn project_root(dir: &Path) -> PathBuf {
    dir.ancestors()
        .find(|d| {
            d.join("pipe.toml").is_file() || d.join("cache").is_dir() || d.join(".git").exists()
        })
        .unwrap_or(dir)
        .to_path_buf()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_come_from_params() {
        let params = serde_json::json!({ "vars": { "model": "big", "n": 3 } });
        assert_eq!(
            fill("configs/{vars.model}-{vars.n}.yaml", &params).unwrap(),
            "configs/big-3.yaml"
        );
        assert!(
            fill("{vars.nope}", &params)
                .unwrap_err()
                .contains("names no param")
        );
        assert!(fill("{vars", &params).is_err());
    }
}
