//! `pipe plan <pipeline>`: a table of the stages (instances cached / will run / waiting,
//! estimated time), the total and the wall time at `--jobs`; `-v` lists every instance
//! with its reasons.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use crate::cli::error::CliError;
use crate::cli::out;
use crate::cli::project::{Variant, open};
use serde::Serialize;

use crate::backends::RunOptions;
use crate::cli::err_line;
use crate::cli::holdings::{Holdings, holdings};
use crate::cli::project::Project;
use crate::engine::{
    Elsewhere, Fingerprint, Pipeline, Plan, PlanStatus, estimate_from, wall_estimate,
};

#[derive(Debug, Args)]
pub(crate) struct PlanArgs {
    /// The pipeline file.
    pipeline: PathBuf,
    /// `--set` overrides, and the experiment they make (`--name`).
    #[command(flatten)]
    variant: Variant,
    /// Print the plan as JSON (every instance, the stage table and the totals).
    #[arg(long)]
    json: bool,
    /// List every instance with why it would run, instead of the table of stages.
    #[arg(long, short)]
    verbose: bool,
    /// The thread slots of the run to estimate the wall time for (default: the cores).
    #[arg(long, short)]
    jobs: Option<usize>,
    /// The shared cache whose records estimate what this cache has no history for
    /// (default: `cache.remote` of `pipe.toml`, or $PIPE_REMOTE).
    #[arg(long, value_name = "NAME")]
    remote: Option<String>,
    /// Never touch a remote.
    #[arg(long, conflicts_with = "remote")]
    offline: bool,
    /// With `slurm`: also list the `sbatch` calls a run would make (the first 5 and how
    /// many; every one with `--json`), with `--remote` as nodes sharing that remote.
    #[arg(long, value_enum, default_value_t = crate::cli::run::Executor::Local)]
    executor: crate::cli::run::Executor,
    /// With `--executor slurm`: an extra `sbatch` option for every job (as `pipe run`).
    #[arg(long = "sbatch", value_name = "OPTION", allow_hyphen_values = true)]
    sbatch: Vec<String>,
}

/// One row of the stage table.
#[derive(Debug, Default, Serialize)]
struct StageRow {
    stage: String,
    kind: String,
    instances: usize,
    cached: usize,
    will_pull: usize,
    will_run: usize,
    waiting: usize,
    /// Estimated stage time of what would run; `None` when none of it has an estimate.
    estimate_s: Option<f64>,
    /// Instances that would run without an estimate.
    unestimated: usize,
}

/// The totals of a plan.
#[derive(Debug, Serialize)]
struct Totals {
    instances: usize,
    cached: usize,
    will_pull: usize,
    pull_bytes: u64,
    will_run: usize,
    waiting: usize,
    stage_s: f64,
    unestimated: usize,
    jobs: usize,
    wall_s: f64,
}

pub(crate) fn run(args: &PlanArgs, cache: Option<&Path>) -> Result<(), CliError> {
    let project = open(&args.pipeline, cache, &args.variant)?;
    let remote = if args.offline {
        None
    } else {
        remote_holdings(&project, args.remote.as_deref())?
    };
    let mut p = plan_with_remote(&project, remote.as_ref())?;
    // Estimates for what this cache has no history of, from the durations the remote's
    // records hold (another machine's runs of the same stages).
    let from_remote = remote.as_ref().map(|(name, held)| {
        let recorded: Vec<(usize, f64)> = held
            .remote
            .iter()
            .map(|(&i, hit)| (i, hit.record.duration_s))
            .collect();
        (
            name.clone(),
            estimate_from(&mut p, &project.pipeline, &recorded),
        )
    });
    let jobs = args.jobs.unwrap_or(RunOptions::default().jobs).max(1);
    let rows = stage_rows(&project.pipeline, &p);
    let (stage_s, unestimated) = p.cost();
    let totals = Totals {
        instances: p.entries.len(),
        cached: p.count(PlanStatus::Cached),
        will_pull: p.count(PlanStatus::WillPull),
        pull_bytes: p.entries.iter().filter_map(|e| e.pull_bytes).sum(),
        will_run: p.count(PlanStatus::WillRun),
        waiting: p.count(PlanStatus::Waiting),
        stage_s,
        unestimated,
        jobs,
        wall_s: wall_estimate(&project.pipeline, &p, jobs),
    };
    let sbatch = match args.executor {
        crate::cli::run::Executor::Slurm => Some(sbatch_preview(args, &project, &p)?),
        crate::cli::run::Executor::Local => None,
    };
    if args.json {
        let mut json =
            serde_json::json!({ "entries": p.entries, "stages": rows, "totals": totals });
        if let Some(lines) = &sbatch {
            json["sbatch"] = serde_json::json!(lines);
        }
        out(&(serde_json::to_string_pretty(&json).expect("plans serialize") + "\n"));
        return Ok(());
    }
    let mut text = if args.verbose {
        instance_lines(&p)
    } else {
        stage_table(&rows, remote.is_some())
    };
    write_totals(&mut text, &totals, remote.is_some());
    if let Some((name, n)) = from_remote.filter(|(_, n)| *n > 0) {
        let _ = writeln!(
            text,
            "({n} of the estimates from the durations the remote `{name}` recorded)"
        );
    }
    if let Some(lines) = &sbatch {
        write_sbatch(&mut text, lines);
    }
    out(&text);
    Ok(())
}

/// The plan, with what the remote holds (`remote`: its name and holdings) as `will pull`.
fn plan_with_remote(
    project: &Project,
    remote: Option<&(String, Holdings)>,
) -> Result<Plan, CliError> {
    let Some((_, held)) = remote else {
        return project.plan();
    };
    let at: HashMap<Fingerprint, Elsewhere> = held
        .remote
        .iter()
        .filter_map(|(&i, hit)| {
            let elsewhere = Elsewhere {
                outputs: hit.record.outputs,
                bytes: hit.bytes,
            };
            Some((held.fingerprints[i]?, elsewhere))
        })
        .collect();
    project.plan_with(&|fp| at.get(fp).copied())
}

/// The counts line and the estimate, under the table.
fn write_totals(text: &mut String, totals: &Totals, with_remote: bool) {
    let pulls = if with_remote || totals.will_pull > 0 {
        format!(
            "{} will pull ({} bytes), ",
            totals.will_pull, totals.pull_bytes
        )
    } else {
        String::new()
    };
    let _ = writeln!(
        text,
        "\n{} instances: {} cached, {pulls}{} will run, {} waiting on upstream",
        totals.instances, totals.cached, totals.will_run, totals.waiting
    );
    write_estimate(text, totals);
}

/// The first 5 of the `sbatch` calls a Slurm run would make, and their count.
fn write_sbatch(text: &mut String, lines: &[String]) {
    let _ = writeln!(
        text,
        "\non Slurm: {} sbatch call(s){}",
        lines.len(),
        if lines.len() > 5 {
            ", the first 5:"
        } else {
            ":"
        }
    );
    for l in lines.iter().take(5) {
        let _ = writeln!(text, "  {l}");
    }
}

/// The `sbatch` lines a Slurm run would submit for what `p` computes (what it would pull
/// too, unless the nodes share the remote it would pull from).
fn sbatch_preview(args: &PlanArgs, project: &Project, p: &Plan) -> Result<Vec<String>, CliError> {
    let slurm = crate::cli::run::slurm_settings(&args.pipeline, &args.sbatch, None, false)?;
    let remote = match (&args.remote, args.offline) {
        (Some(name), false) => crate::cli::remotes::choose(
            crate::cli::run::pipeline_folder(&args.pipeline),
            Some(name),
        )?
        .map(|c| {
            std::sync::Arc::new(crate::backends::remote::RemoteSettings {
                remote: c.remote,
                push: false,
                require: false,
            })
        }),
        _ => None,
    };
    let slurm = crate::cli::run::with_node_remote(slurm, args.remote.as_deref(), &remote);
    let shared = slurm.remote.is_some();
    let submit: Vec<bool> = p
        .entries
        .iter()
        .map(|e| match e.status {
            PlanStatus::WillRun | PlanStatus::Waiting => true,
            PlanStatus::WillPull => !shared,
            _ => false,
        })
        .collect();
    Ok(crate::backends::slurm::sbatch_lines(
        &project.pipeline,
        &project.store,
        &submit,
        &slurm,
        &RunOptions::default().worker,
    ))
}

/// The estimated time of what would be computed, and how much of it is unknown.
fn write_estimate(text: &mut String, totals: &Totals) {
    let (jobs, stage_s, unestimated) = (totals.jobs, totals.stage_s, totals.unestimated);
    let to_run = totals.will_run + totals.waiting;
    if to_run == 0 {
        return;
    }
    let _ = match unestimated {
        0 => writeln!(
            text,
            "estimated: {} of stage time, about {} of wall time at --jobs {jobs} (from the durations of earlier runs)",
            duration(stage_s),
            duration(totals.wall_s)
        ),
        n if n == to_run => writeln!(
            text,
            "estimated: no earlier run of these stages to estimate them by"
        ),
        n => writeln!(
            text,
            "estimated: {} of stage time for {} of them, about {} of wall time at --jobs {jobs} ({n} without history, counted as none)",
            duration(stage_s),
            to_run - n,
            duration(totals.wall_s)
        ),
    };
}

/// The project's remote (unless none is configured) and where the pipeline's results are
/// between it and the local cache; a remote that cannot be read is one warning, and the plan
/// goes on without it.
fn remote_holdings(
    project: &Project,
    remote: Option<&str>,
) -> Result<Option<(String, Holdings)>, CliError> {
    let start = project.pipeline.file.parent().unwrap_or(Path::new("."));
    let Some(chosen) = crate::cli::remotes::choose(start, remote)? else {
        return Ok(None);
    };
    let name = chosen.remote.describe();
    match holdings(project, chosen.remote.as_ref()) {
        (held, None) => Ok(Some((name, held))),
        (_, Some(e)) => {
            err_line(&format!(
                "warning: the remote {name} could not be read (the plan shows this cache alone): {e}"
            ));
            Ok(None)
        }
    }
}

/// Per stage: its kind and how many of its instances are cached, would run, would wait.
fn stage_rows(pipeline: &Pipeline, p: &Plan) -> Vec<StageRow> {
    let mut rows: Vec<StageRow> = pipeline
        .stages
        .iter()
        .map(|s| StageRow {
            stage: s.id.clone(),
            kind: s.kind.clone(),
            ..StageRow::default()
        })
        .collect();
    for (e, inst) in p.entries.iter().zip(&pipeline.instances) {
        let row = &mut rows[inst.stage];
        row.instances += 1;
        match e.status {
            PlanStatus::Cached => row.cached += 1,
            PlanStatus::WillPull => row.will_pull += 1,
            PlanStatus::WillRun => row.will_run += 1,
            PlanStatus::Waiting => row.waiting += 1,
        }
        if e.status.computes() {
            match e.estimate_s {
                Some(s) => *row.estimate_s.get_or_insert(0.0) += s,
                None => row.unestimated += 1,
            }
        }
    }
    rows
}

/// The table of stages; the `will pull` column only where a remote was asked (`pulls`).
fn stage_table(rows: &[StageRow], pulls: bool) -> String {
    let keep = |k: &usize| pulls || *k != 4;
    let header: Vec<&str> = [
        "stage",
        "kind",
        "instances",
        "cached",
        "will pull",
        "will run",
        "waiting",
        "estimate",
    ]
    .into_iter()
    .enumerate()
    .filter(|(k, _)| keep(k))
    .map(|(_, h)| h)
    .collect();
    let cells: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let estimate = match (r.estimate_s, r.unestimated) {
                _ if r.will_run + r.waiting == 0 => "-".to_string(),
                (Some(s), 0) => format!("~{}", duration(s)),
                (Some(s), n) => format!("~{} (+{n} unknown)", duration(s)),
                (None, _) => "unknown".to_string(),
            };
            [
                r.stage.clone(),
                r.kind.clone(),
                r.instances.to_string(),
                r.cached.to_string(),
                r.will_pull.to_string(),
                r.will_run.to_string(),
                r.waiting.to_string(),
                estimate,
            ]
            .into_iter()
            .enumerate()
            .filter(|(k, _)| keep(k))
            .map(|(_, c)| c)
            .collect()
        })
        .collect();
    let mut width: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in &cells {
        for (w, c) in width.iter_mut().zip(row) {
            *w = (*w).max(c.chars().count());
        }
    }
    let mut text = String::new();
    let line = |cols: Vec<&str>| {
        let mut l = String::new();
        for (k, (c, w)) in cols.iter().zip(&width).enumerate() {
            // Names left, counts and estimates right.
            let cell = if k < 2 {
                format!("{c:<w$}")
            } else {
                format!("{c:>w$}")
            };
            l.push_str(&cell);
            l.push_str("  ");
        }
        l.trim_end().to_string()
    };
    let _ = writeln!(text, "{}", line(header));
    for row in &cells {
        let _ = writeln!(text, "{}", line(row.iter().map(String::as_str).collect()));
    }
    text
}

/// Every instance with its status, estimate and reasons (`-v`).
fn instance_lines(p: &Plan) -> String {
    let mut text = String::new();
    for e in &p.entries {
        let status = match e.status {
            PlanStatus::Cached => "cached",
            PlanStatus::WillPull => "will pull",
            PlanStatus::WillRun => "will run",
            PlanStatus::Waiting => "waiting",
        };
        match e.estimate_s {
            Some(secs) => {
                let _ = writeln!(text, "{status:>8}  {}  (~{})", e.name, duration(secs));
            }
            None => {
                let _ = writeln!(text, "{status:>8}  {}", e.name);
            }
        }
        for r in &e.reasons {
            let _ = writeln!(text, "          - {r}");
        }
    }
    text
}

/// `42 s`, `3 min 5 s`, `2 h 10 min`.
fn duration(secs: f64) -> String {
    #[expect(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "durations are small and non-negative"
    )]
    let s = secs.round().max(0.0) as u64;
    match s {
        0..60 if secs < 1.0 => format!("{secs:.2} s"),
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, (s % 3600) / 60),
    }
}
