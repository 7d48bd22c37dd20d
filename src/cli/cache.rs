//! `pipe cache ls | du | verify | gc`.

use std::fmt::Write as _;
use std::path::Path;

use clap::Subcommand;

use crate::cli::error::CliError;
use crate::cli::out;
use crate::cli::project::open_store;

#[derive(Debug, Subcommand)]
pub(crate) enum CacheCommand {
    /// List the results in the cache.
    Ls,
    /// How much the cache holds.
    Du,
    /// Check every record and blob against its digest (exit 5 if any is corrupt).
    Verify,
    /// Remove what the latest run of each pipeline does not use.
    Gc {
        /// Only report what would be removed.
        #[arg(long)]
        dry_run: bool,
    },
}

pub(crate) fn run(cmd: &CacheCommand, cache: Option<&Path>) -> Result<(), CliError> {
    let store = open_store(cache)?;
    let mut text = String::new();
    match cmd {
        CacheCommand::Ls => {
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
        }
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
        CacheCommand::Verify => {
            let report = store.verify()?;
            if report.problems.is_empty() {
                let _ = writeln!(
                    text,
                    "ok: {} records and {} blobs verified",
                    report.records, report.blobs
                );
            } else {
                out(&text);
                return Err(CliError::CacheCorrupt(format!(
                    "the cache at `{}` has {} problem(s):\n  {}\n\nhint: the next `pipe run` sets corrupt entries aside and recomputes them; `pipe cache gc` removes corrupt blobs that no result uses",
                    store.root().display(),
                    report.problems.len(),
                    report.problems.join("\n  ")
                )));
            }
        }
        CacheCommand::Gc { dry_run } => {
            let r = store.gc(*dry_run)?;
            if !r.unreadable_journals.is_empty() {
                crate::cli::err_line(&format!(
                    "warning: {} unreadable, so gc cannot tell which results its pipeline uses: every record was kept\nhint: rerun that pipeline (its journal is rewritten), or delete the file if the pipeline is gone",
                    r.unreadable_journals.join(", ")
                ));
            }
            let verb = if *dry_run { "would remove" } else { "removed" };
            let _ = writeln!(
                text,
                "{verb} {} records and {} blobs ({} bytes)",
                r.records, r.blobs, r.bytes
            );
        }
    }
    out(&text);
    Ok(())
}
