//! `pipe cache ls | du | verify | gc`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Subcommand;

use crate::backends::{Recomputed, cached_instances, recompute};
use crate::cli::error::CliError;
use crate::cli::out;
use crate::cli::project::open_store;
use crate::engine::store::Artifact;

#[derive(Debug, Subcommand)]
pub(crate) enum CacheCommand {
    /// List the results in the cache.
    Ls,
    /// How much the cache holds.
    Du,
    /// Check every record and blob against its digest (exit 5 if any is corrupt).
    Verify {
        /// Also recompute N results of `--pipeline`, drawn at random, and compare their output
        /// digests with the cached ones (exit 5 if any differs): catches a poisoned or
        /// non-reproducible cache, which digests alone cannot.
        #[arg(long, value_name = "N", requires = "pipeline")]
        recompute: Option<usize>,
        /// The pipeline whose results `--recompute` draws from.
        #[arg(long, value_name = "FILE")]
        pipeline: Option<PathBuf>,
        /// The seed of the draw (default: from the clock; printed, to redo a draw).
        #[arg(long, requires = "recompute")]
        seed: Option<u64>,
    },
    /// Upload what a pipeline's latest run used (every result, without one) to the remote.
    Push {
        /// The pipeline.
        pipeline: Option<PathBuf>,
        /// The remote (default: `cache.remote` of `pipe.toml`, or $PIPE_REMOTE).
        #[arg(long)]
        remote: Option<String>,
        /// Read back every blob the remote already has and upload again those whose bytes
        /// do not match their names (a `dir` remote is always checked so).
        #[arg(long)]
        repair: bool,
    },
    /// Download every result a pipeline needs that the remote has (verified).
    Pull {
        /// The pipeline.
        pipeline: PathBuf,
        /// The remote (default: `cache.remote` of `pipe.toml`, or $PIPE_REMOTE).
        #[arg(long)]
        remote: Option<String>,
    },
    /// Which of a pipeline's results are local, on the remote, or nowhere.
    Status {
        /// The pipeline.
        pipeline: PathBuf,
        /// The remote (default: `cache.remote` of `pipe.toml`, or $PIPE_REMOTE).
        #[arg(long)]
        remote: Option<String>,
    },
    /// Remove what the latest run of each pipeline does not use; with `--remote`, the blobs
    /// no record of the remote names (what killed pushes leave) and its broken records.
    Gc {
        /// Only report what would be removed, and why.
        #[arg(long)]
        dry_run: bool,
        /// Also drop the journals of pipelines whose file no longer exists (gc names them;
        /// what only they use is then collected).
        #[arg(long, conflicts_with = "remote")]
        drop_missing: bool,
        /// Collect the remote's garbage instead of the local cache's (`--remote` alone: the
        /// remote of `pipe.toml` or $PIPE_REMOTE).
        #[arg(long, value_name = "NAME", num_args = 0..=1, default_missing_value = "")]
        remote: Option<String>,
        /// With `--remote`: keep unreferenced blobs younger than this (`30m`, `24h`, `7d`),
        /// which a push in flight may have just written.
        #[arg(long, value_name = "AGE", default_value = "24h", requires = "remote")]
        min_age: String,
    },
    /// Make a key pair for signed records: the signing key goes to FILE (created, readable
    /// by you alone, never printed); the public key is printed, for `trust` in pipe.toml.
    Keygen {
        /// Where the signing key goes (it must not exist).
        file: PathBuf,
    },
}

pub(crate) fn run(cmd: &CacheCommand, cache: Option<&Path>) -> Result<(), CliError> {
    use crate::cli::remote_cmds::{pull_cmd, push_cmd, status_cmd};
    match cmd {
        CacheCommand::Push {
            pipeline,
            remote,
            repair,
        } => {
            return push_cmd(pipeline.as_deref(), cache, remote.as_deref(), *repair);
        }
        CacheCommand::Pull { pipeline, remote } => {
            return pull_cmd(pipeline, cache, remote.as_deref());
        }
        CacheCommand::Status { pipeline, remote } => {
            return status_cmd(pipeline, cache, remote.as_deref());
        }
        CacheCommand::Gc {
            dry_run,
            remote: Some(remote),
            min_age,
            ..
        } => {
            let name = Some(remote.as_str()).filter(|n| !n.is_empty());
            return crate::cli::remote_cmds::gc_cmd(name, min_age, *dry_run);
        }
        CacheCommand::Keygen { file } => return crate::cli::remote_cmds::keygen_cmd(file),
        _ => {}
    }
    let store = open_store(cache)?;
    let mut text = String::new();
    match cmd {
        CacheCommand::Ls => list(&store, &mut text)?,
        CacheCommand::Du => {
            let u = store.usage()?;
            let _ = writeln!(
                text,
                "{}: {} records, {} blobs, {} bytes",
                store.root().display(),
                u.records,
                u.blobs,
                u.blob_bytes
            );
        }
        CacheCommand::Verify {
            recompute,
            pipeline,
            seed,
        } => verify(
            &store,
            cache,
            *recompute,
            pipeline.as_deref(),
            *seed,
            &mut text,
        )?,
        CacheCommand::Push { .. }
        | CacheCommand::Pull { .. }
        | CacheCommand::Status { .. }
        | CacheCommand::Keygen { .. } => {
            unreachable!("handled above")
        }
        CacheCommand::Gc {
            dry_run,
            drop_missing,
            ..
        } => gc(&store, *dry_run, *drop_missing, &mut text)?,
    }
    out(&text);
    Ok(())
}

/// `pipe cache ls`: every record, one line each.
fn list(store: &crate::engine::LocalStore, text: &mut String) -> Result<(), CliError> {
    for (key, record) in store.records()? {
        match record {
            Ok(r) => {
                let _ = writeln!(
                    text,
                    "{}  {:<20} {:>8.2}s  {}",
                    key.short(),
                    r.key.kind,
                    r.duration_s,
                    r.instance
                );
            }
            Err(e) => {
                let _ = writeln!(text, "{}  (unreadable: {e})", key.short());
            }
        }
    }
    Ok(())
}

/// `pipe cache verify [--recompute N --pipeline FILE]`.
fn verify(
    store: &crate::engine::LocalStore,
    cache: Option<&Path>,
    recompute: Option<usize>,
    pipeline: Option<&Path>,
    seed: Option<u64>,
    text: &mut String,
) -> Result<(), CliError> {
    let report = store.verify()?;
    if report.problems.is_empty() {
        let _ = writeln!(
            text,
            "ok: {} records and {} blobs verified",
            report.records, report.blobs
        );
    } else {
        out(text);
        return Err(CliError::CacheCorrupt(format!(
            "the cache at `{}` has {} problem(s):\n  {}\n\nhint: the next `pipe run` sets corrupt entries aside and recomputes them; `pipe cache gc` removes corrupt blobs that no result uses",
            store.root().display(),
            report.problems.len(),
            report.problems.join("\n  ")
        )));
    }
    if let (Some(n), Some(file)) = (recompute, pipeline) {
        out(text);
        text.clear();
        recompute_some(file, cache, n, seed)?;
    }
    Ok(())
}

/// `pipe cache gc [--dry-run]` on the local cache.
fn gc(
    store: &crate::engine::LocalStore,
    dry_run: bool,
    drop_missing: bool,
    text: &mut String,
) -> Result<(), CliError> {
    let r = store.gc(dry_run, drop_missing, &crate::backends::slurm::live_runs)?;
    if !r.unreadable_journals.is_empty() {
        crate::cli::err_line(&format!(
            "warning: {} unreadable, so gc cannot tell which results its pipeline uses: every record was kept\nhint: rerun that pipeline (its journal is rewritten), or delete the file if the pipeline is gone",
            r.unreadable_journals.join(", ")
        ));
    }
    if !r.missing_pipelines.is_empty() {
        let named: Vec<String> = r
            .missing_pipelines
            .iter()
            .map(|(p, e)| match e {
                Some(e) => format!("`{p}` (experiment `{e}`)"),
                None => format!("`{p}`"),
            })
            .collect();
        let what = if r.dropped_missing {
            if dry_run {
                "would drop their journals"
            } else {
                "dropped their journals"
            }
        } else {
            "their results are kept: `pipe cache gc --drop-missing` drops their journals"
        };
        crate::cli::err_line(&format!("{} no longer exist: {what}", named.join(", ")));
    }
    let verb = if dry_run { "would remove" } else { "removed" };
    if dry_run {
        for (instance, why) in &r.removed {
            let _ = writeln!(text, "{verb} `{instance}`: {why}");
        }
    }
    let _ = writeln!(
        text,
        "{verb} {} records and {} blobs ({} bytes)",
        r.records, r.blobs, r.bytes
    );
    Ok(())
}

/// `--recompute N --pipeline FILE`: draws `n` cached results of the pipeline and recomputes
/// each in a scratch cache.
fn recompute_some(
    file: &Path,
    cache: Option<&Path>,
    n: usize,
    seed: Option<u64>,
) -> Result<(), CliError> {
    use rand::SeedableRng as _;
    use rand::seq::IndexedRandom as _;
    let project = crate::cli::project::open(file, cache, &crate::cli::project::Variant::default())?;
    let cached: BTreeMap<usize, Artifact> = cached_instances(&project.pipeline, &project.store)?
        .into_iter()
        .collect();
    let seed = seed.unwrap_or_else(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs())
    });
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let all: Vec<usize> = cached.keys().copied().collect();
    let mut chosen: Vec<usize> = all.choose_multiple(&mut rng, n).copied().collect();
    chosen.sort_unstable();
    crate::cli::err_line(&format!(
        "recomputing {} of the {} cached results of {} (seed {seed})",
        chosen.len(),
        all.len(),
        file.display()
    ));
    let worker = crate::backends::worker::program();
    let (mut differ, mut failed) = (Vec::new(), Vec::new());
    for i in chosen {
        let name = &project.pipeline.instances[i].name;
        match recompute(&project.pipeline, &project.store, &cached, i, &worker)? {
            Recomputed::Same => out(&format!("same     {name}\n")),
            Recomputed::Differs { cached, recomputed } => {
                out(&format!(
                    "DIFFERS  {name}: cached outputs {}, recomputed {}\n",
                    cached.short(),
                    recomputed.short()
                ));
                differ.push(name.clone());
            }
            Recomputed::Failed(why) => {
                out(&format!("failed   {name}: {}\n", why.replace('\n', "\n  ")));
                failed.push(name.clone());
            }
        }
    }
    if !differ.is_empty() {
        return Err(CliError::CacheCorrupt(format!(
            "{} recomputed result(s) differ from the cache: {}\n\nhint: the cache holds bytes their keys do not produce here: it was altered, or the stage is not reproducible (`pipe show` prints each result's host and numerics)",
            differ.len(),
            differ.join(", ")
        )));
    }
    if !failed.is_empty() {
        return Err(CliError::StageFailed(format!(
            "{} result(s) could not be recomputed: {}",
            failed.len(),
            failed.join(", ")
        )));
    }
    Ok(())
}
