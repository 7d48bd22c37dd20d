//! Stage kind `command`: runs an external program, so a lab can plug in its own simulator
//! or script and still get caching.
//!
//! ```yaml
//! simulate:
//!   kind: command
//!   inputs: { policy: train }                 # any names; `{ gather: .. }` binds a list
//!   matrix: { vars.alpha: [0.2, 0.5] }
//!   params:
//!     argv: [python3, sim.py, --alpha, "{vars.alpha}", --policy, "{inputs.policy}", --out, "{out}/result.csv"]
//!     outputs: [result.csv]
//! ```
//! Placeholders: `{out}` (the output folder), `{inputs.NAME}` (an input's folder; an
//! argument that is exactly the placeholder of a gathering input becomes one argument per
//! folder), `{deps.NAME}` (a dep's path relative to the pipeline's folder; an argument that
//! is exactly the placeholder of a glob dep becomes one argument per file), `{vars.NAME}`,
//! `{threads}`, `{instance}`, `{pipeline_dir}`; `{{` and `}}` are literal braces.
//! `{instance}` and `{pipeline_dir}` join the instance's key when used (they change what
//! runs; the folder relative to the project folder, so clones share); `{out}` and
//! `{inputs.NAME}` are private folders of this run and `{threads}` is the thread
//! reservation, none of which may change what the program writes.
//! The program runs in the pipeline file's folder with `PIPE_OUT`,
//! `PIPE_THREADS` and `OMP_NUM_THREADS` set; its stdout and stderr go to the instance's log
//! in the store. It must exit 0 and write every declared output. Params, inputs and the
//! stage's `deps:` (by content) are hashed: a script or data file the command reads must be
//! declared there (`deps: { script: train.py }`, then `{deps.script}`), and the loader
//! warns about a file of the pipeline's folder that the argv names but no dep lists
//! (`--strict-deps` makes it an error). Commands are not sandboxed: the program can do whatever its user
//! can; `pipe` only guarantees what it records (outputs under `{out}`, inputs read-only and
//! checked unchanged, every process of the stage ended with it).

use std::collections::BTreeMap;

use anyhow::{Context as _, bail};
use serde::{Deserialize, Serialize};

use crate::engine::{ContextValue, Mention, Mentioned, ParamIssue, Run, Stage, StageContext};
use crate::process::interrupt::{run_stage_process, stage_command};

/// Params of `command`.
#[derive(Clone, Debug, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Command {
    /// The program and its arguments, with placeholders.
    pub argv: Vec<String>,
    /// Values for `{vars.NAME}`; matrix axes `vars.NAME` bind here.
    #[serde(default)]
    pub vars: BTreeMap<String, serde_json::Value>,
    /// Files (relative to `{out}`) the program must write.
    #[serde(default)]
    pub outputs: Vec<String>,
    /// Extra environment variables.
    #[serde(default)]
    pub env: BTreeMap<String, String>,
}

/// A piece of a templated argument.
#[derive(Debug, PartialEq, Eq)]
enum Piece<'a> {
    Text(String),
    Field(&'a str),
}

fn parse_template(arg: &str) -> Result<Vec<Piece<'_>>, String> {
    let mut pieces = Vec::new();
    let mut text = String::new();
    let mut rest = arg;
    while let Some(c) = rest.chars().next() {
        if let Some(r) = rest.strip_prefix("{{") {
            text.push('{');
            rest = r;
        } else if let Some(r) = rest.strip_prefix("}}") {
            text.push('}');
            rest = r;
        } else if c == '{' {
            let end = rest
                .find('}')
                .ok_or_else(|| format!("unclosed `{{` in `{arg}`"))?;
            if !text.is_empty() {
                pieces.push(Piece::Text(std::mem::take(&mut text)));
            }
            pieces.push(Piece::Field(&rest[1..end]));
            rest = &rest[end + 1..];
        } else if c == '}' {
            return Err(format!(
                "unmatched `}}` in `{arg}` (write `}}}}` for a brace)"
            ));
        } else {
            text.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    if !text.is_empty() {
        pieces.push(Piece::Text(text));
    }
    Ok(pieces)
}

fn var_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

impl Command {
    /// The argument list with every placeholder filled in.
    fn expand(&self, ctx: &StageContext<'_>) -> anyhow::Result<Vec<String>> {
        let mut out = Vec::new();
        for arg in &self.argv {
            let pieces = parse_template(arg).map_err(anyhow::Error::msg)?;
            if let [Piece::Field(f)] = pieces.as_slice() {
                if let Some(name) = f.strip_prefix("inputs.") {
                    for input in ctx.inputs(name)? {
                        out.push(input.dir.display().to_string());
                    }
                    continue;
                }
                if let Some(name) = f.strip_prefix("deps.") {
                    out.extend(ctx.dep(name)?.iter().cloned());
                    continue;
                }
            }
            let mut s = String::new();
            for p in pieces {
                match p {
                    Piece::Text(t) => s.push_str(&t),
                    Piece::Field(f) => s.push_str(&self.field(f, ctx)?),
                }
            }
            out.push(s);
        }
        Ok(out)
    }

    fn field(&self, f: &str, ctx: &StageContext<'_>) -> anyhow::Result<String> {
        Ok(match f {
            "out" => ctx.out_dir().display().to_string(),
            "threads" => ctx.threads().to_string(),
            "instance" => ctx.instance().to_string(),
            "pipeline_dir" => ctx.pipeline_dir().display().to_string(),
            _ => {
                if let Some(name) = f.strip_prefix("inputs.") {
                    ctx.inputs(name)?
                        .iter()
                        .map(|i| i.dir.display().to_string())
                        .collect::<Vec<_>>()
                        .join(" ")
                } else if let Some(name) = f.strip_prefix("deps.") {
                    ctx.dep(name)?.join(" ")
                } else if let Some(name) = f.strip_prefix("vars.") {
                    var_text(
                        self.vars
                            .get(name)
                            .with_context(|| format!("no var `{name}`"))?,
                    )
                } else {
                    bail!("unknown placeholder `{{{f}}}`")
                }
            }
        })
    }
}

impl Stage for Command {
    const KIND: &'static str = "command";
    const VERSION: u32 = 1;
    const DOC: &'static str =
        "runs an external program with templated arguments and declared outputs";
    const ANY_INPUTS: bool = true;

    fn key_context(&self) -> Vec<ContextValue> {
        let fields: Vec<String> = self
            .argv
            .iter()
            .filter_map(|a| parse_template(a).ok())
            .flatten()
            .filter_map(|p| match p {
                Piece::Field(f) => Some(f.to_string()),
                Piece::Text(_) => None,
            })
            .collect();
        let mut used = Vec::new();
        if fields.iter().any(|f| f == "instance") {
            used.push(ContextValue::Instance);
        }
        if fields.iter().any(|f| f == "pipeline_dir") {
            used.push(ContextValue::PipelineDir);
        }
        used
    }

    fn mentions(&self) -> Vec<Mention> {
        let mut out = Vec::new();
        for (i, arg) in self.argv.iter().enumerate() {
            let Ok(pieces) = parse_template(arg) else {
                continue;
            };
            let param = format!("argv[{i}]");
            let mention = |what| Mention {
                param: param.clone(),
                what,
            };
            for p in &pieces {
                if let Piece::Field(f) = p {
                    if let Some(n) = f.strip_prefix("inputs.") {
                        out.push(mention(Mentioned::Input(n.to_string())));
                    } else if let Some(n) = f.strip_prefix("deps.") {
                        out.push(mention(Mentioned::Dep(n.to_string())));
                    }
                }
            }
            // Text that may name a file of the pipeline's folder: a whole argument
            // (`train.py`), the value of `--flag=value`, or what follows `{pipeline_dir}/`.
            let path = match pieces.as_slice() {
                [Piece::Text(t)] => Some(t.split_once('=').map_or(t.as_str(), |(_, v)| v)),
                [Piece::Field("pipeline_dir"), Piece::Text(t)] => t.strip_prefix('/'),
                _ => None,
            };
            if let Some(p) = path.filter(|p| !p.is_empty() && !p.contains(char::is_whitespace)) {
                out.push(mention(Mentioned::Path(p.to_string())));
            }
        }
        out
    }

    fn validate(&self) -> Vec<ParamIssue> {
        let mut issues = Vec::new();
        if self.argv.is_empty() {
            issues.push(ParamIssue::new("argv", "must name a program"));
        }
        for name in self.env.keys() {
            if name.is_empty() || name.contains(['=', '\0']) {
                issues.push(ParamIssue::new(
                    format!("env.{name}"),
                    format!("`{name}` is not an environment variable name (it must be non-empty, without `=` or NUL)"),
                ));
            }
        }
        for (name, value) in &self.env {
            if value.contains('\0') {
                issues.push(ParamIssue::new(
                    format!("env.{name}"),
                    "an environment value cannot hold a NUL character",
                ));
            }
        }
        for (i, arg) in self.argv.iter().enumerate() {
            match parse_template(arg) {
                Err(e) => issues.push(ParamIssue::new(format!("argv[{i}]"), e)),
                Ok(pieces) => {
                    for p in pieces {
                        if let Piece::Field(f) = p {
                            let known =
                                matches!(f, "out" | "threads" | "instance" | "pipeline_dir")
                                    || f.strip_prefix("inputs.").is_some_and(|n| !n.is_empty())
                                    || f.strip_prefix("deps.").is_some_and(|n| !n.is_empty())
                                    || f.strip_prefix("vars.")
                                        .is_some_and(|n| self.vars.contains_key(n));
                            if !known {
                                issues.push(ParamIssue::new(
                                    format!("argv[{i}]"),
                                    format!("unknown placeholder `{{{f}}}` (known: out, threads, instance, pipeline_dir, inputs.NAME, deps.NAME, vars.NAME for the names under `vars`)"),
                                ));
                            }
                        }
                    }
                }
            }
        }
        for (i, o) in self.outputs.iter().enumerate() {
            let p = std::path::Path::new(o);
            if o.is_empty()
                || p.is_absolute()
                || p.components()
                    .any(|c| matches!(c, std::path::Component::ParentDir))
            {
                issues.push(ParamIssue::new(
                    format!("outputs[{i}]"),
                    format!("`{o}` must be a relative path inside the output folder"),
                ));
            }
        }
        issues
    }
}

impl Run for Command {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let argv = self.expand(ctx)?;
        ctx.log(&format!("$ {}", argv.join(" ")))?;
        let log = ctx.log_file()?;
        let mut cmd = stage_command(&argv[0]);
        cmd.args(&argv[1..])
            .current_dir(ctx.pipeline_dir())
            .env("PIPE_OUT", ctx.out_dir())
            .env("PIPE_THREADS", ctx.threads().to_string())
            .env("OMP_NUM_THREADS", ctx.threads().to_string())
            .envs(&self.env)
            .stdout(log.try_clone().context("failed to open the stage log")?)
            .stderr(log);
        let status =
            run_stage_process(cmd).with_context(|| format!("failed to start `{}`", argv[0]))?;
        if status.code() == Some(crate::process::watchdog::GATE_NOT_STARTED) {
            bail!(
                "`{}` exited with {status} (not found, or not executable: see its log)",
                argv[0]
            );
        }
        if !status.success() {
            bail!("`{}` exited with {status}", argv[0]);
        }
        for o in &self.outputs {
            if !ctx.out_dir().join(o).is_file() {
                bail!("`{}` did not write its declared output `{o}`", argv[0]);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn templates_split_into_text_and_fields() {
        assert_eq!(
            parse_template("--a={vars.x}/{{lit}}").unwrap(),
            vec![
                Piece::Text("--a=".into()),
                Piece::Field("vars.x"),
                Piece::Text("/{lit}".into())
            ]
        );
        assert!(parse_template("{oops").is_err());
        assert!(parse_template("oops}").is_err());
    }

    #[test]
    fn unknown_placeholders_are_param_issues() {
        let c = Command {
            argv: vec!["echo".into(), "{vars.nope}".into(), "{wat}".into()],
            vars: BTreeMap::new(),
            outputs: vec!["../x".into()],
            env: BTreeMap::new(),
        };
        let issues = c.validate();
        assert_eq!(issues.len(), 3, "{issues:?}");
    }
}
