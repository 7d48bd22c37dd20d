//! `pipe exp list P` and `pipe exp rm P NAME`: the experiments of a pipeline — runs with
//! `--set` (or `--name`), each with its own journal and reports (`reports/<P>@<NAME>/`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Subcommand;

use crate::cli::error::CliError;
use crate::cli::out;
use crate::cli::project::{Variant, open};

#[derive(Debug, Subcommand)]
pub(crate) enum ExpCommand {
    /// List a pipeline's experiments: name, overrides, when it last ran, its results.
    List {
        /// The pipeline.
        pipeline: PathBuf,
        /// As JSON.
        #[arg(long)]
        json: bool,
    },
    /// Remove an experiment: its journal (what only it used is then `pipe cache gc`'s) and
    /// its reports folder.
    Rm {
        /// The pipeline.
        pipeline: PathBuf,
        /// The experiment's name (`pipe exp list` shows them).
        name: String,
    },
}

pub(crate) fn run(cmd: &ExpCommand, cache: Option<&Path>) -> Result<(), CliError> {
    match cmd {
        ExpCommand::List { pipeline, json } => list(pipeline, cache, *json),
        ExpCommand::Rm { pipeline, name } => remove(pipeline, cache, name),
    }
}

fn list(file: &Path, cache: Option<&Path>, json: bool) -> Result<(), CliError> {
    let project = open(file, cache, &Variant::default())?;
    let experiments = project.store.experiments(&project.journal_name())?;
    if json {
        let rows: Vec<serde_json::Value> = experiments
            .iter()
            .filter_map(|j| {
                let e = j.experiment.as_ref()?;
                Some(serde_json::json!({
                    "name": e.name,
                    "overrides": e.overrides,
                    "finished_unix": j.finished_unix,
                    "instances": j.instances.len(),
                    "results": j.instances.iter().filter(|i| i.outputs.is_some()).count(),
                    "reports": project.reports.join(crate::backends::reports_folder(&project.pipeline, Some(e))),
                }))
            })
            .collect();
        out(&(serde_json::to_string_pretty(&rows).expect("rows serialize") + "\n"));
        return Ok(());
    }
    let mut text = String::new();
    if experiments.is_empty() {
        let _ = writeln!(
            text,
            "`{}` has no experiments (a run with `--set` or `--name` makes one)",
            file.display()
        );
    }
    for j in &experiments {
        let Some(e) = &j.experiment else { continue };
        let done = j.instances.iter().filter(|i| i.outputs.is_some()).count();
        let sets: Vec<String> = e.overrides.iter().map(|o| format!("--set {o}")).collect();
        let _ = writeln!(
            text,
            "{}  {}  ({done} of {} instances with results)",
            e.name,
            if sets.is_empty() {
                "(no overrides)".to_string()
            } else {
                sets.join(" ")
            },
            j.instances.len()
        );
    }
    out(&text);
    Ok(())
}

fn remove(file: &Path, cache: Option<&Path>, name: &str) -> Result<(), CliError> {
    let variant = Variant {
        sets: Vec::new(),
        name: Some(name.to_string()),
    };
    let project = open(file, cache, &variant)?;
    if !project.store.remove_journal(&project.journal_name())? {
        return Err(CliError::Usage(format!(
            "`{}` has no experiment `{name}` (`pipe exp list {}` shows its experiments)",
            file.display(),
            file.display()
        )));
    }
    let reports = project.reports_of();
    if reports.is_dir() {
        std::fs::remove_dir_all(&reports)?;
    }
    out(&format!(
        "removed experiment `{name}` of `{}` and {}; `pipe cache gc` collects what only it used\n",
        file.display(),
        reports.display()
    ));
    Ok(())
}
