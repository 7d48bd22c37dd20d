//! `pipe dag <pipeline>`: the instance graph (or stage graph) as DOT or Mermaid.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, ValueEnum};

use crate::cli::error::CliError;
use crate::cli::out;
use crate::engine::load;
use crate::stages::registry;

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Format {
    Dot,
    Mermaid,
}

#[derive(Debug, Args)]
pub(crate) struct DagArgs {
    /// The pipeline file.
    pipeline: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value = "dot")]
    format: Format,
    /// One node per stage instead of per instance.
    #[arg(long)]
    stages: bool,
}

pub(crate) fn run(args: &DagArgs) -> Result<(), CliError> {
    let p = load(&args.pipeline, &registry(), &[])?;
    let (nodes, edges): (Vec<String>, BTreeSet<(usize, usize)>) = if args.stages {
        let nodes = p
            .stages
            .iter()
            .map(|s| format!("{} ({})", s.id, s.kind))
            .collect();
        let edges = p
            .instances
            .iter()
            .flat_map(|i| {
                i.deps()
                    .into_iter()
                    .map(|d| (p.instances[d].stage, i.stage))
                    .collect::<Vec<_>>()
            })
            .collect();
        (nodes, edges)
    } else {
        let nodes = p.instances.iter().map(|i| i.name.clone()).collect();
        let edges = p
            .instances
            .iter()
            .enumerate()
            .flat_map(|(n, i)| i.deps().into_iter().map(move |d| (d, n)))
            .collect();
        (nodes, edges)
    };
    let mut text = String::new();
    match args.format {
        Format::Dot => {
            text.push_str("digraph pipeline {\n  rankdir=LR;\n  node [shape=box];\n");
            for (i, n) in nodes.iter().enumerate() {
                let _ = writeln!(text, "  n{i} [label=\"{}\"];", n.replace('"', "\\\""));
            }
            for (a, b) in &edges {
                let _ = writeln!(text, "  n{a} -> n{b};");
            }
            text.push_str("}\n");
        }
        Format::Mermaid => {
            text.push_str("flowchart LR\n");
            for (i, n) in nodes.iter().enumerate() {
                let _ = writeln!(text, "  n{i}[\"{}\"]", n.replace('"', "#quot;"));
            }
            for (a, b) in &edges {
                let _ = writeln!(text, "  n{a} --> n{b}");
            }
        }
    }
    out(&text);
    Ok(())
}
