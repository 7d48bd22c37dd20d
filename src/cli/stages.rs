//! `pipe stages [KIND]`: every kind this build knows (or one), with its inputs, the kinds
//! each input reads, and its params.

use std::fmt::Write as _;

use clap::Args;

use crate::cli::error::CliError;
use crate::cli::out;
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
        let kinds: Vec<serde_json::Value> = r
            .kinds()
            .filter(chosen)
            .map(|k| {
                serde_json::json!({
                    "kind": k.kind,
                    "version": k.version,
                    "doc": k.doc,
                    "params": k.fields,
                    "inputs": k.inputs.iter().map(|i| serde_json::json!({"name": i.name, "many": i.many, "optional": i.optional, "doc": i.doc, "kinds": i.kinds})).collect::<Vec<_>>(),
                    "any_inputs": k.any_inputs,
                    "publish": k.publish,
                })
            })
            .collect();
        out(&(serde_json::to_string_pretty(&kinds).expect("kinds serialize") + "\n"));
        return Ok(());
    }
    let mut text = String::new();
    for k in r.kinds().filter(chosen) {
        let _ = writeln!(text, "{} (v{})\n  {}", k.kind, k.version, k.doc);
        if !k.fields.is_empty() {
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
