//! `pipe plan <pipeline>`: a table of the stages (instances cached / will run / waiting,
//! estimated time), the total and the wall time at `--jobs`; `-v` lists every instance
//! with its reasons.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;

use crate::cli::error::CliError;
use crate::cli::out;
use crate::cli::project::open;
use serde::Serialize;

use crate::backends::RunOptions;
use crate::backends::remote::remote_record;
use crate::cli::err_line;
use crate::cli::project::Project;
use crate::engine::{
    Pipeline, Plan, PlanStatus, Store as _, estimate_from, walk_keys, wall_estimate,
};

#[derive(Debug, Args)]
pub(crate) struct PlanArgs {
    /// The pipeline file.
    pipeline: PathBuf,
    /// Override a param: `--set stage.param=value` (repeatable).
    #[arg(long = "set", value_name = "STAGE.PARAM=VALUE")]
    sets: Vec<String>,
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
}

/// One row of the stage table.
#[derive(Debug, Default, Serialize)]
struct StageRow {
    stage: String,
    kind: String,
    instances: usize,
    cached: usize,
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
    will_run: usize,
    waiting: usize,
    stage_s: f64,
    unestimated: usize,
    jobs: usize,
    wall_s: f64,
}

pub(crate) fn run(args: &PlanArgs, cache: Option<&Path>) -> Result<(), CliError> {
    let project = open(&args.pipeline, cache, &args.sets)?;
    let mut p = project.plan()?;
    let from_remote = if args.offline {
        None
    } else {
        remote_estimates(&project, &mut p, args.remote.as_deref())?
    };
    let jobs = args.jobs.unwrap_or(RunOptions::default().jobs).max(1);
    let rows = stage_rows(&project.pipeline, &p);
    let (stage_s, unestimated) = p.cost();
    let totals = Totals {
        instances: p.entries.len(),
        cached: p.count(PlanStatus::Cached),
        will_run: p.count(PlanStatus::WillRun),
        waiting: p.count(PlanStatus::Waiting),
        stage_s,
        unestimated,
        jobs,
        wall_s: wall_estimate(&project.pipeline, &p, jobs),
    };
    if args.json {
        let json = serde_json::json!({ "entries": p.entries, "stages": rows, "totals": totals });
        out(&(serde_json::to_string_pretty(&json).expect("plans serialize") + "\n"));
        return Ok(());
    }
    let mut text = if args.verbose {
        instance_lines(&p)
    } else {
        stage_table(&rows)
    };
    let _ = writeln!(
        text,
        "\n{} instances: {} cached, {} will run, {} waiting on upstream",
        totals.instances, totals.cached, totals.will_run, totals.waiting
    );
    let to_run = totals.will_run + totals.waiting;
    if to_run > 0 {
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
    if let Some((name, n)) = from_remote.filter(|(_, n)| *n > 0) {
        let _ = writeln!(
            text,
            "({n} of the estimates from the durations the remote `{name}` recorded)"
        );
    }
    out(&text);
    Ok(())
}

/// Estimates for what this cache has no history of, from the records of the project's
/// remote (another machine's runs): the keys are walked through local results and the
/// remote's records, so the instances a colleague's results feed are keyed too. Only when
/// something lacks an estimate; a remote that cannot be read is one warning. Returns the
/// remote's name and how many estimates it gave.
fn remote_estimates(
    project: &Project,
    p: &mut Plan,
    remote: Option<&str>,
) -> Result<Option<(String, usize)>, CliError> {
    let lacking = p
        .entries
        .iter()
        .any(|e| e.status != PlanStatus::Cached && e.estimate_s.is_none());
    if !lacking {
        return Ok(None);
    }
    let start = project.pipeline.file.parent().unwrap_or(Path::new("."));
    let Some(chosen) = crate::cli::remotes::choose(start, remote)? else {
        return Ok(None);
    };
    let name = chosen.remote.describe();
    let mut recorded = Vec::new();
    let mut failed = None;
    walk_keys(&project.pipeline, |i, fp| {
        if let Ok(Some(r)) = project.store.record(fp) {
            return Some(r.outputs);
        }
        if failed.is_some() {
            return None;
        }
        match remote_record(chosen.remote.as_ref(), fp) {
            Ok(Some(r)) => {
                recorded.push((i, r.duration_s));
                Some(r.outputs)
            }
            Ok(None) => None,
            Err(e) => {
                failed = Some(e.to_string());
                None
            }
        }
    });
    if let Some(e) = failed {
        err_line(&format!(
            "warning: the remote {name} could not be read for estimates: {e}"
        ));
    }
    Ok(Some((name, estimate_from(p, &project.pipeline, &recorded))))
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
            PlanStatus::WillRun => row.will_run += 1,
            PlanStatus::Waiting => row.waiting += 1,
        }
        if e.status != PlanStatus::Cached {
            match e.estimate_s {
                Some(s) => *row.estimate_s.get_or_insert(0.0) += s,
                None => row.unestimated += 1,
            }
        }
    }
    rows
}

fn stage_table(rows: &[StageRow]) -> String {
    let header = [
        "stage",
        "kind",
        "instances",
        "cached",
        "will run",
        "waiting",
        "estimate",
    ];
    let cells: Vec<[String; 7]> = rows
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
                r.will_run.to_string(),
                r.waiting.to_string(),
                estimate,
            ]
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
    let _ = writeln!(text, "{}", line(header.to_vec()));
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
