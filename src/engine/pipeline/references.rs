//! Checks that need the expanded pipeline: what a stage's params name (`{inputs.X}`,
//! `{deps.X}`: bound and declared, with a did-you-mean) and the files its command reads
//! without declaring them (a warning once per stage, an error with `--strict-deps`).

use std::path::Path;

use crate::engine::did_you_mean::did_you_mean;
use crate::engine::pipeline::param_paths::param_loc;
use crate::engine::pipeline::problem::Problem;
use crate::engine::pipeline::raw::RawStage;
use crate::engine::pipeline::{Instance, StageDef};
use crate::engine::stage::Mentioned;

/// Checks the first instance of every stage (what its params name does not vary with its
/// matrix values).
pub(super) fn check_references(
    stages: &[RawStage<'_>],
    defs: &[StageDef],
    instances: &[Instance],
    dir: &Path,
    warnings: &mut Vec<Problem>,
    problems: &mut Vec<Problem>,
) {
    for def in defs {
        let Some(&first) = def.instances.first() else {
            continue;
        };
        let Some(raw) = stages.iter().find(|s| s.id == def.id) else {
            continue;
        };
        check_required_inputs(def, raw, instances, problems);
        let inst = &instances[first];
        for m in inst.stage_impl.mentions() {
            let loc = param_loc(raw, &m.param);
            match m.what {
                Mentioned::Input(name) if !inst.inputs.contains_key(&name) => {
                    let hint = did_you_mean(&name, inst.inputs.keys().map(String::as_str))
                        .unwrap_or_else(|| "bind it under the stage's `inputs:`".to_string());
                    problems.push(
                        Problem::new(
                            loc,
                            format!(
                                "`{{inputs.{name}}}` in `{}` of stage `{}` names no input of the stage",
                                m.param, def.id
                            ),
                        )
                        .hint(hint),
                    );
                }
                Mentioned::Dep(name) if !inst.file_deps.iter().any(|d| d.name == name) => {
                    let hint = did_you_mean(&name, inst.file_deps.iter().map(|d| d.name.as_str()))
                        .unwrap_or_else(|| format!("declare it: `deps: {{ {name}: <path> }}`"));
                    problems.push(
                        Problem::new(
                            loc,
                            format!(
                                "`{{deps.{name}}}` in `{}` of stage `{}` names no dep of the stage",
                                m.param, def.id
                            ),
                        )
                        .hint(hint),
                    );
                }
                Mentioned::Path(text) => {
                    let path = dir.join(&text);
                    if !path.is_file() {
                        continue;
                    }
                    let canonical = std::fs::canonicalize(&path).unwrap_or(path);
                    let declared = inst
                        .file_deps
                        .iter()
                        .flat_map(|d| &d.files)
                        .any(|f| f.path == canonical);
                    if !declared {
                        warnings.push(
                            Problem::new(
                                loc,
                                format!(
                                    "`{text}` is read by the command of stage `{}` but not declared in deps: editing it will not rerun the stage",
                                    def.id
                                ),
                            )
                            .hint(format!("add `deps: [{text}]` to stage `{}`", def.id)),
                        );
                    }
                }
                Mentioned::Input(_) | Mentioned::Dep(_) => {}
            }
        }
    }
}

/// Every instance binds the inputs its kind requires given its params (e.g. λ > 0 needs
/// risk labels).
fn check_required_inputs(
    def: &StageDef,
    raw: &RawStage<'_>,
    instances: &[Instance],
    problems: &mut Vec<Problem>,
) {
    for &i in &def.instances {
        let inst = &instances[i];
        for (input, why) in inst.stage_impl.required_inputs() {
            if !inst.inputs.contains_key(input) {
                problems.push(
                    Problem::new(
                        raw.loc,
                        format!("stage `{}` needs input `{input}`: {why}", def.id),
                    )
                    .hint(format!("bind it under `inputs:`: `{input}: <stage id>`")),
                );
            }
        }
    }
}
