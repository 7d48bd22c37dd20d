//! `pipe cache push [P]`, `pipe cache pull P`, `pipe cache status P`: moving results between
//! the local cache and the project's remote (`pipe.toml`).

use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::Path;

use crate::backends::remote::{Pulled, pull, push, remote_record};
use crate::cli::error::CliError;
use crate::cli::project::{open, open_store};
use crate::cli::remotes::{Chosen, choose};
use crate::cli::{err_line, out};
use crate::engine::store::{Check, LocalStore};
use crate::engine::{Fingerprint, Store as _, walk_keys};

fn folder_of(file: &Path) -> &Path {
    file.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

fn remote_for(start: &Path, name: Option<&str>) -> Result<Chosen, CliError> {
    choose(start, name)?.ok_or_else(|| {
        CliError::Usage(format!(
            "no remote: configure one in {} (see the README's \"Sharing a cache\") or name it with --remote",
            crate::cli::remotes::FILE
        ))
    })
}

/// The project of `file` and its remote.
fn with_remote(
    file: &Path,
    cache: Option<&Path>,
    remote: Option<&str>,
) -> Result<(crate::cli::project::Project, Chosen), CliError> {
    Ok((
        open(file, cache, &[])?,
        remote_for(folder_of(file), remote)?,
    ))
}

fn bar(total: usize) -> Option<indicatif::ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(total as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} results, {msg}")
                .expect("a valid template"),
        );
        b
    })
}

/// `pipe cache push [P]`: what P's latest run used (every result, without P).
pub(crate) fn push_cmd(
    pipeline: Option<&Path>,
    cache: Option<&Path>,
    remote: Option<&str>,
) -> Result<(), CliError> {
    let (store, keys, start): (LocalStore, Vec<Fingerprint>, &Path) = match pipeline {
        Some(file) => {
            let project = open(file, cache, &[])?;
            let journal = project
                .store
                .journal(&project.pipeline.file)?
                .ok_or_else(|| {
                    CliError::NotCached(format!(
                        "`{}` has not run with this cache: run it first, then push",
                        file.display()
                    ))
                })?;
            let keys = journal
                .instances
                .iter()
                .filter(|e| e.outputs.is_some())
                .filter_map(|e| e.fingerprint)
                .collect();
            (project.store, keys, folder_of(file))
        }
        None => {
            let store = open_store(cache)?;
            let keys = store
                .records()?
                .into_iter()
                .filter(|(_, r)| r.is_ok())
                .map(|(k, _)| k)
                .collect();
            (store, keys, Path::new("."))
        }
    };
    let chosen = remote_for(start, remote)?;
    let progress = bar(keys.len());
    let (mut blobs, mut bytes) = (0usize, 0u64);
    for fp in &keys {
        let p = push(&store, chosen.remote.as_ref(), fp)
            .map_err(|e| CliError::Remote(e.to_string()))?;
        blobs += p.blobs;
        bytes += p.bytes;
        if let Some(b) = &progress {
            b.inc(1);
            b.set_message(format!("{blobs} blobs, {bytes} bytes uploaded"));
        }
    }
    if let Some(b) = progress {
        b.finish_and_clear();
    }
    out(&format!(
        "pushed {} results to {}: {blobs} blobs uploaded ({bytes} bytes), the rest were there\n",
        keys.len(),
        chosen.remote.describe()
    ));
    Ok(())
}

/// `pipe cache pull P`: every result P needs that the remote has.
pub(crate) fn pull_cmd(
    file: &Path,
    cache: Option<&Path>,
    remote: Option<&str>,
) -> Result<(), CliError> {
    let (project, chosen) = with_remote(file, cache, remote)?;
    let progress = bar(project.pipeline.instances.len());
    let (mut local, mut pulled, mut bytes, mut absent) = (0usize, 0usize, 0u64, 0usize);
    let mut rejected = Vec::new();
    let mut failure = None;
    walk_keys(&project.pipeline, |i, fp| {
        if let Some(b) = &progress {
            b.inc(1);
        }
        if failure.is_some() {
            return None;
        }
        if let Ok(Check::Hit(a)) = project.store.check(fp) {
            local += 1;
            return Some(a.record.outputs);
        }
        match pull(&project.store, chosen.remote.as_ref(), fp) {
            Ok(Pulled::Got(a, n)) => {
                pulled += 1;
                bytes += n;
                Some(a.record.outputs)
            }
            Ok(Pulled::Absent) => {
                absent += 1;
                None
            }
            Ok(Pulled::Rejected(why)) => {
                rejected.push(format!("`{}`: {why}", project.pipeline.instances[i].name));
                None
            }
            Err(e) => {
                failure = Some(e);
                None
            }
        }
    });
    if let Some(b) = progress {
        b.finish_and_clear();
    }
    if let Some(e) = failure {
        return Err(CliError::Remote(e.to_string()));
    }
    out(&format!(
        "{}: {local} already local, {pulled} pulled ({bytes} bytes), {absent} not on {}\n",
        file.display(),
        chosen.remote.describe()
    ));
    if !rejected.is_empty() {
        return Err(CliError::Remote(format!(
            "rejected {} result(s) the remote serves wrongly (nothing of them entered the local cache):\n  {}",
            rejected.len(),
            rejected.join("\n  ")
        )));
    }
    Ok(())
}

/// `pipe cache status P`: where each instance's result is.
pub(crate) fn status_cmd(
    file: &Path,
    cache: Option<&Path>,
    remote: Option<&str>,
) -> Result<(), CliError> {
    let (project, chosen) = with_remote(file, cache, remote)?;
    let n = project.pipeline.instances.len();
    let mut place = vec!["unknown (an input is nowhere)"; n];
    let mut failure = None;
    walk_keys(&project.pipeline, |i, fp| {
        if let Ok(Check::Hit(a)) = project.store.check(fp) {
            place[i] = "local";
            return Some(a.record.outputs);
        }
        if failure.is_some() {
            return None;
        }
        match remote_record(chosen.remote.as_ref(), fp) {
            Ok(Some(r)) => {
                place[i] = "remote";
                Some(r.outputs)
            }
            Ok(None) => {
                place[i] = "nowhere";
                None
            }
            Err(e) => {
                failure = Some(e);
                None
            }
        }
    });
    if let Some(e) = failure {
        return Err(CliError::Remote(e.to_string()));
    }
    let width = project
        .pipeline
        .instances
        .iter()
        .map(|i| i.name.len())
        .max()
        .unwrap_or(8);
    let mut text = String::new();
    for (inst, p) in project.pipeline.instances.iter().zip(&place) {
        let _ = writeln!(text, "{:width$}  {p}", inst.name);
    }
    out(&text);
    let count = |s: &str| place.iter().filter(|p| **p == s).count();
    err_line(&format!(
        "{}: {} local, {} on {}, {} nowhere, {} unknown",
        file.display(),
        count("local"),
        count("remote"),
        chosen.remote.describe(),
        count("nowhere"),
        n - count("local") - count("remote") - count("nowhere")
    ));
    Ok(())
}

/// `pipe cache gc --remote [NAME] [--min-age AGE] [--dry-run]`.
pub(crate) fn gc_cmd(remote: Option<&str>, min_age: &str, dry_run: bool) -> Result<(), CliError> {
    // Slurm's duration forms (`30m`, `24h`, `7d`, `1-12:00:00`), or plain seconds.
    let min_age_s = crate::engine::pipeline::slurm_block::duration_secs(min_age)
        .or_else(|| min_age.trim().parse().ok())
        .ok_or_else(|| {
        CliError::Usage(format!(
            "--min-age `{min_age}` is not an age: seconds, or a number with s, m, h or d (`30m`, `24h`, `7d`), or `[D-]HH:MM:SS`"
        ))
    })?;
    let chosen = remote_for(Path::new("."), remote)?;
    let r = crate::backends::remote::gc(chosen.remote.as_ref(), min_age_s, dry_run)
        .map_err(|e| CliError::Remote(e.to_string()))?;
    let verb = if dry_run { "would remove" } else { "removed" };
    let mut text = String::new();
    for (name, why) in &r.broken {
        let _ = writeln!(text, "{verb} record {name}: {why}");
    }
    let _ = writeln!(
        text,
        "{}: {} results ({} blobs) kept; {verb} {} broken records, {} unreferenced blobs ({} bytes) and {} temporary uploads; {} unreferenced blobs younger than {min_age} kept",
        chosen.remote.describe(),
        r.records,
        r.referenced,
        r.broken.len(),
        r.removed,
        r.removed_bytes,
        r.temporary,
        r.recent
    );
    out(&text);
    if r.other_format > 0 {
        err_line(&format!(
            "warning: {} records are of another cache format (another pipe's), so gc cannot tell which blobs they use: no blob was removed",
            r.other_format
        ));
    }
    Ok(())
}
