//! `pipe stages [KIND]`: every kind this build knows (or one), with its inputs, the kinds
//! each input reads, and its params.

use std::fmt::Write as _;

use clap::Args;

use crate::cli::error::CliError;
use crate::cli::out;
use crate::cli::param_words::describe;
use crate::stages::registry;

#[derive(Debug, Args)]
pub(crate) struct StagesArgs {
    /// Only this kind, e.g. `daa.train`.
    kind: Option<String>,
    /// Print as JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &StagesArgs) -> Result<(), CliError> {
    let r = registry();
    if let Some(k) = &args.kind
        && r.get(k).is_none()
    {
        let names: Vec<&str> = r.kinds().map(|k| k.kind).collect();
        return Err(CliError::Usage(format!(
            "unknown stage kind `{k}` (known: {})",
            names.join(", ")
        )));
    }
    let chosen = |k: &&crate::engine::KindInfo| args.kind.as_deref().is_none_or(|n| n == k.kind);
    if args.json {
        let kinds: Vec<serde_json::Value> = r.kinds().filter(chosen).map(kind_json).collect();
        out(&(serde_json::to_string_pretty(&kinds).expect("kinds serialize") + "\n"));
        return Ok(());
    }
    let mut text = String::new();
    for k in r.kinds().filter(chosen) {
        let _ = writeln!(text, "{} (v{})\n  {}", k.kind, k.version, k.doc);
        if args.kind.is_some() {
            write_params_in_words(&mut text, k);
        } else if !k.fields.is_empty() {
            let _ = writeln!(text, "  params: {}", k.fields.join(", "));
        }
        for i in k.inputs {
            let how = if i.many { "gathers" } else { "reads" };
            let opt = if i.optional { ", optional" } else { "" };
            let from = if i.kinds.is_empty() {
                String::new()
            } else {
                format!(" [reads {}]", i.kinds.join(" | "))
            };
            let _ = writeln!(text, "  input `{}` ({how}{opt}): {}{from}", i.name, i.doc);
        }
        if k.any_inputs {
            let _ = writeln!(text, "  inputs: any names");
        }
        text.push('\n');
    }
    out(&text);
    Ok(())
}

/// One kind as `pipe stages --json` prints it.
fn kind_json(k: &crate::engine::KindInfo) -> serde_json::Value {
    let details: Vec<serde_json::Value> = describe(&(k.schema)(), &k.fields)
        .into_iter()
        .map(|p| {
            serde_json::json!({
                "name": p.name, "type": p.kind, "required": p.required,
                "default": p.default, "doc": p.doc,
            })
        })
        .collect();
    serde_json::json!({
        "kind": k.kind,
        "version": k.version,
        "doc": k.doc,
        "params": k.fields,
        "param_details": details,
        "resources": k.resources,
        "inputs": k.inputs.iter().map(|i| serde_json::json!({"name": i.name, "many": i.many, "optional": i.optional, "doc": i.doc, "kinds": i.kinds})).collect::<Vec<_>>(),
        "any_inputs": k.any_inputs,
        "publish": k.publish,
    })
}

/// One kind's params in words, and its resources.
fn write_params_in_words(text: &mut String, k: &crate::engine::KindInfo) {
    for p in describe(&(k.schema)(), &k.fields) {
        let need = match (&p.default, p.required) {
            (_, true) => "required".to_string(),
            // A whole block of defaults (the world's renderer) is for `--json`.
            (Some(d), false) if d.chars().count() > 60 => {
                "every field has a default (`pipe stages --json` lists them)".to_string()
            }
            (Some(d), false) => format!("default {d}"),
            (None, false) => "optional".to_string(),
        };
        let doc = p.doc.map_or_else(String::new, |d| format!(" — {d}"));
        let _ = writeln!(text, "  param `{}`: {}, {need}{doc}", p.name, p.kind);
    }
    let r = k.resources;
    let gpu = if r.gpu { ", the gpu slot" } else { "" };
    let _ = writeln!(
        text,
        "  resources: {} thread slot{}{gpu} (a pipeline's `resources:` overrides)",
        r.threads,
        if r.threads == 1 { "" } else { "s" }
    );
}
