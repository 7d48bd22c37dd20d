//! `pipe cache push [P]`, `pipe cache pull P`, `pipe cache status P`: moving results between
//! the local cache and the project's remote (`pipe.toml`).

use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::Path;

use crate::backends::remote::{Pulled, Pushed, pull_all, push_all};
use crate::cli::error::CliError;
use crate::cli::holdings::{holdings, local_first};
use crate::cli::project::{Variant, open, open_store};
use crate::cli::remotes::{Chosen, choose};
use crate::cli::{err_line, out};
use crate::engine::store::LocalStore;
use crate::engine::{Fingerprint, walk_keys_in_waves};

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
        open(file, cache, &Variant::default())?,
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
    repair: bool,
) -> Result<(), CliError> {
    let (store, keys, start): (LocalStore, Vec<Fingerprint>, &Path) = match pipeline {
        Some(file) => {
            let project = open(file, cache, &Variant::default())?;
            let journal = project
                .store
                .journal(&project.journal_name())?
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
    let uploaded = std::sync::Mutex::new(Pushed::default());
    let pushed = push_all(&store, chosen.remote.as_ref(), &keys, repair, &|p| {
        let mut u = uploaded.lock().expect("a push's progress");
        u.blobs += p.blobs;
        u.bytes += p.bytes;
        if let Some(b) = &progress {
            b.inc(1);
            b.set_message(format!("{} blobs, {} bytes uploaded", u.blobs, u.bytes));
        }
    });
    if let Some(b) = progress {
        b.finish_and_clear();
    }
    let Pushed { blobs, bytes } = pushed.map_err(|e| CliError::Remote(e.to_string()))?;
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
    walk_keys_in_waves(&project.pipeline, |wave| {
        let (mut known, ask) = local_first(&project.store, wave);
        local += known.iter().flatten().count();
        if failure.is_some() {
            return known;
        }
        let fps: Vec<Fingerprint> = ask.iter().map(|&k| wave[k].1).collect();
        let got = pull_all(&project.store, chosen.remote.as_ref(), &fps);
        for (k, r) in ask.into_iter().zip(got) {
            let Some(r) = r else { continue };
            known[k] = match r {
                Ok(Pulled::Local(a)) => {
                    local += 1;
                    Some(a.record.outputs)
                }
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
                    let name = &project.pipeline.instances[wave[k].0].name;
                    rejected.push(format!("`{name}`: {why}"));
                    None
                }
                Err(e) => {
                    failure.get_or_insert(e);
                    None
                }
            };
        }
        if let Some(b) = &progress {
            b.inc(wave.len() as u64);
        }
        known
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
    let (found, failed) = holdings(&project, chosen.remote.as_ref());
    if let Some(e) = &failed {
        err_line(&format!(
            "warning: the remote {} could not be read (showing this cache alone): {e}",
            chosen.remote.describe()
        ));
    }
    let place: Vec<String> = (0..n)
        .map(
            |i| match (found.fingerprints[i], found.local[i], found.remote.get(&i)) {
                (None, ..) => "unknown (an input is nowhere)".to_string(),
                (Some(_), true, _) => "local".to_string(),
                (Some(_), false, Some(hit)) => format!("remote ({} bytes)", hit.bytes),
                (Some(_), false, None) => "nowhere".to_string(),
            },
        )
        .collect();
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
    let count = |s: &str| place.iter().filter(|p| p.starts_with(s)).count();
    let bytes: u64 = found.remote.values().map(|h| h.bytes).sum();
    err_line(&format!(
        "{}: {} local, {} on {} ({bytes} bytes to pull), {} nowhere, {} unknown",
        file.display(),
        count("local"),
        count("remote"),
        chosen.remote.describe(),
        count("nowhere"),
        count("unknown")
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

/// `pipe cache keygen FILE`: a fresh Ed25519 pair; the signing key is written create-only
/// with mode 0600 and never printed.
pub(crate) fn keygen_cmd(file: &Path) -> Result<(), CliError> {
    use std::io::Write as _;
    use std::os::unix::fs::OpenOptionsExt as _;
    let (secret, public) = crate::backends::remote::signing::generate()
        .map_err(|e| CliError::Usage(format!("failed to make a key pair: {e}")))?;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(file)
        .map_err(|e| {
            CliError::Usage(format!(
                "failed to create the signing key file `{}`: {e}",
                file.display()
            ))
        })?;
    f.write_all(format!("{secret}\n").as_bytes())
        .and_then(|()| f.sync_all())
        .map_err(|e| CliError::Usage(format!("failed to write `{}`: {e}", file.display())))?;
    out(&format!("{public}\n"));
    err_line(&format!(
        "the signing key is in `{}` (keep it secret: a push signs with it through PIPE_REMOTE_<NAME>_SIGNING_KEY_FILE={}); put the public key above in `trust = [...]` of the remote in pipe.toml",
        file.display(),
        file.display()
    ));
    Ok(())
}
