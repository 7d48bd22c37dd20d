//! `pipe show <pipeline> <instance>`: the record behind an instance's result, its inputs,
//! its output files and its log.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use crate::backends::remote::dates::utc_time;
use crate::backends::slurm;
use crate::cli::error::CliError;
use crate::cli::out;
use crate::cli::project::open;
use crate::cli::project::{Project, Variant};
use crate::engine::{PlanEntry, PlanStatus, ReadOnly, Store, store::Manifest};

#[derive(Debug, Args)]
pub(crate) struct ShowArgs {
    /// The pipeline file.
    pipeline: PathBuf,
    /// The instance, e.g. `train[alpha=0.2]`.
    instance: String,
    /// `--set` overrides, and the experiment they make (`--name`).
    #[command(flatten)]
    variant: Variant,
    /// As JSON: matrix values, params, inputs, deps, the result (fingerprint, output folder,
    /// files, when and where it ran) and the log.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &ShowArgs, cache: Option<&Path>) -> Result<(), CliError> {
    let project = open(&args.pipeline, cache, &args.variant)?;
    let Some(index) = project.pipeline.instance(&args.instance) else {
        return Err(CliError::Usage(format!(
            "no instance `{}` in `{}`\n\nhint: `pipe plan {}` lists them",
            args.instance,
            args.pipeline.display(),
            args.pipeline.display()
        )));
    };
    let store = ReadOnly(project.store.clone());
    let p = project.plan()?;
    let entry = &p.entries[index];
    if args.json {
        out(
            &(serde_json::to_string_pretty(&shown(&project, &store, entry, index)?)
                .expect("JSON serializes")
                + "\n"),
        );
        return Ok(());
    }
    let mut text = format!("instance  {}\nstage     {}\n", entry.name, entry.stage);
    let inst = &project.pipeline.instances[index];
    let _ = writeln!(text, "kind      {} (v{})", inst.kind, inst.version);
    let _ = writeln!(text, "params    {}", inst.params);
    for (name, b) in &inst.inputs {
        let names: Vec<&str> = b
            .instances
            .iter()
            .map(|&u| project.pipeline.instances[u].name.as_str())
            .collect();
        let _ = writeln!(text, "input     {name} ← {}", names.join(", "));
    }
    let record = match (entry.status, entry.fingerprint) {
        (PlanStatus::Cached, Some(fp)) => store.record(&fp)?,
        _ => None,
    };
    let Some(r) = record else {
        write_not_cached(&mut text, &project, entry);
        out(&text);
        return Ok(());
    };
    let _ = writeln!(text, "fingerprint {}", r.fingerprint);
    let manifest: Manifest = serde_json::from_slice(&store.read_blob(&r.outputs)?)
        .map_err(|e| CliError::Internal(e.into()))?;
    // The read-only folder of the outputs (made now if need be; not in a read-only cache).
    match project.store.view(&r.outputs, &manifest) {
        Ok(view) => {
            let _ = writeln!(text, "outputs   {} ({})", r.outputs, view.display());
        }
        Err(e) => {
            let _ = writeln!(text, "outputs   {} (no folder to show: {e})", r.outputs);
        }
    }
    let _ = writeln!(
        text,
        "ran       on {} with pipe {}, {:.2}s, started {}",
        r.host,
        r.pipe_version,
        r.duration_s,
        utc_time(r.started_unix)
    );
    if !r.numerics.is_empty() {
        let facts: Vec<String> = r.numerics.iter().map(|(k, v)| format!("{k}={v}")).collect();
        let _ = writeln!(text, "numerics  {}", facts.join(", "));
    }
    let _ = writeln!(text, "\nfiles:");
    for (path, f) in &manifest.files {
        let _ = writeln!(text, "  {path}  {} bytes  {}", f.size, f.digest.short());
    }
    let log = store.read_blob(&r.log)?;
    let _ = writeln!(text, "\nlog ({} bytes):", log.len());
    text.push_str(&String::from_utf8_lossy(&log));
    out(&text);
    Ok(())
}

/// `pipe show --json`: the instance and, when cached, its result.
fn shown(
    project: &Project,
    store: &dyn Store,
    entry: &PlanEntry,
    index: usize,
) -> Result<serde_json::Value, CliError> {
    let inst = &project.pipeline.instances[index];
    let inputs: serde_json::Map<String, serde_json::Value> = inst
        .inputs
        .iter()
        .map(|(name, b)| {
            let names: Vec<&str> = b
                .instances
                .iter()
                .map(|&u| project.pipeline.instances[u].name.as_str())
                .collect();
            (name.clone(), serde_json::json!(names))
        })
        .collect();
    let deps: serde_json::Map<String, serde_json::Value> = inst
        .file_deps
        .iter()
        .map(|d| (d.name.clone(), serde_json::json!(d.key())))
        .collect();
    let mut v = serde_json::json!({
        "instance": entry.name,
        "stage": entry.stage,
        "axes": entry.axes,
        "kind": inst.kind,
        "version": inst.version,
        "params": inst.params,
        "inputs": inputs,
        "deps": deps,
        "status": entry.status,
        "fingerprint": entry.fingerprint,
        "reasons": entry.reasons,
    });
    let record = match (entry.status, entry.fingerprint) {
        (PlanStatus::Cached, Some(fp)) => store.record(&fp)?,
        _ => None,
    };
    let Some(r) = record else {
        return Ok(v);
    };
    let manifest: Manifest = serde_json::from_slice(&store.read_blob(&r.outputs)?)
        .map_err(|e| CliError::Internal(e.into()))?;
    let folder = project.store.view(&r.outputs, &manifest).ok();
    let log = store.read_blob(&r.log)?;
    v["result"] = serde_json::json!({
        "outputs": r.outputs,
        "folder": folder,
        "files": manifest.files,
        "host": r.host,
        "pipe_version": r.pipe_version,
        "duration_s": r.duration_s,
        "started_unix": r.started_unix,
        "started": utc_time(r.started_unix),
        "numerics": r.numerics,
        "log": String::from_utf8_lossy(&log),
    });
    Ok(v)
}

/// Why an instance has no result, and the logs of its last failed attempt and Slurm job.
fn write_not_cached(text: &mut String, project: &Project, entry: &PlanEntry) {
    let _ = writeln!(text, "\nno result in the cache: a run would compute it");
    for reason in &entry.reasons {
        let _ = writeln!(text, "  - {reason}");
    }
    if let Some(log) = entry
        .fingerprint
        .and_then(|fp| project.store.failed_log(&fp))
    {
        let _ = writeln!(
            text,
            "\nlog of its last failed attempt ({} bytes):",
            log.len()
        );
        text.push_str(&String::from_utf8_lossy(&log));
    }
    if let Some((job, log)) = slurm::job_log(&project.pipeline, &project.store, &entry.name) {
        let _ = writeln!(
            text,
            "\nlog of its Slurm job {job} in the latest submission ({} bytes):",
            log.len()
        );
        text.push_str(&String::from_utf8_lossy(&log));
    }
}
