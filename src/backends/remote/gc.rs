//! `pipe cache gc --remote`: removes from a remote the blobs no record names — what killed
//! pushes leave — and the records that cannot be served (garbage, another key's, or without
//! their manifest), which pulls reject anyway.
//!
//! A push uploads a result's blobs before its record, so a blob without a record may be one
//! a push in flight has just written: only blobs older than `min_age` are removed. A remote
//! holding records of another cache format (another `pipe`) has blobs this one cannot account
//! for: then no blob is removed.

use std::collections::{BTreeMap, BTreeSet};
use std::str::FromStr as _;
use std::time::{SystemTime, UNIX_EPOCH};

use crate::backends::remote::wire::{BLOBS, RECORDS, RemoteRecord, blob_name, read_record};
use crate::backends::remote::{Listed, Remote, RemoteError};
use crate::engine::fingerprint::Digest;
use crate::engine::store::blobs_of;

/// What a remote gc found and did.
#[derive(Debug, Default)]
pub struct RemoteGc {
    /// Records that can be served.
    pub records: usize,
    /// Records removed (or, in a dry run, to remove), each with why.
    pub broken: Vec<(String, String)>,
    /// Records of another cache format, kept (their blobs too: no blob was removed).
    pub other_format: usize,
    /// Blobs some record names.
    pub referenced: usize,
    /// Unreferenced blobs removed (or to remove), and their bytes.
    pub removed: usize,
    /// Their bytes.
    pub removed_bytes: u64,
    /// Unreferenced blobs kept because they are younger than `min_age` (or of unknown age).
    pub recent: usize,
    /// Leftover temporary uploads removed (a `dir` remote's `tmp/`).
    pub temporary: usize,
}

/// Collects garbage on `remote`: `min_age_s` protects pushes in flight; `dry_run` removes
/// nothing.
pub fn gc(remote: &dyn Remote, min_age_s: u64, dry_run: bool) -> Result<RemoteGc, RemoteError> {
    if !remote.writable() && !dry_run {
        return Err(RemoteError::ReadOnly {
            remote: remote.describe(),
        });
    }
    let now = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let old = |modified: Option<u64>| modified.is_some_and(|m| now.saturating_sub(m) >= min_age_s);
    let mut report = RemoteGc::default();
    let mut referenced: BTreeSet<Digest> = BTreeSet::new();
    // Blobs are listed before records: a record listed later may name blobs uploaded after
    // this listing, so only records older than `min_age` are judged by it.
    let blobs: BTreeMap<Digest, Listed> = remote
        .list(BLOBS)?
        .into_iter()
        .filter_map(|l| {
            let d = Digest::from_str(l.name.strip_prefix(BLOBS)?).ok()?;
            Some((d, l))
        })
        .collect();
    for listed in remote.list(RECORDS)? {
        let Some(hex) = listed.name.strip_prefix(RECORDS) else {
            continue;
        };
        let Ok(fp) = Digest::from_str(hex) else {
            continue; // not a name pipe writes: not pipe's to remove
        };
        let mut refs = record_refs(remote, &fp)?;
        if let Refs::Served(digests) = &refs
            && old(listed.modified)
            && let Some(gone) = digests.iter().find(|d| !blobs.contains_key(d))
        {
            refs = Refs::Broken(format!("its blob {} is missing", blob_name(gone)));
        }
        match refs {
            Refs::Served(digests) => {
                report.records += 1;
                referenced.extend(digests);
            }
            Refs::OtherFormat => report.other_format += 1,
            Refs::Broken(why) => {
                // A record is written whole, after its blobs: a broken one stays broken.
                if !dry_run {
                    remote.delete(&listed.name)?;
                }
                report.broken.push((listed.name, why));
            }
        }
    }
    report.referenced = referenced.len();
    if report.other_format == 0 {
        for (d, listed) in blobs {
            if referenced.contains(&d) {
                continue;
            }
            if !old(listed.modified) {
                report.recent += 1;
                continue;
            }
            if !dry_run {
                remote.delete(&listed.name)?;
            }
            report.removed += 1;
            report.removed_bytes += listed.size;
        }
    }
    for listed in remote.list("tmp/")? {
        if old(listed.modified) {
            if !dry_run {
                remote.delete(&listed.name)?;
            }
            report.temporary += 1;
        }
    }
    Ok(report)
}

enum Refs {
    Served(Vec<Digest>),
    OtherFormat,
    Broken(String),
}

/// The blobs record `fp` names that the remote holds apart from it (its manifest's files, the
/// manifest, the log — less those the record carries inline).
fn record_refs(remote: &dyn Remote, fp: &Digest) -> Result<Refs, RemoteError> {
    let served = match read_record(remote, fp)? {
        RemoteRecord::Valid(r) => r,
        RemoteRecord::Absent => return Ok(Refs::Broken("it vanished while gc read it".into())),
        RemoteRecord::OtherFormat(_) => return Ok(Refs::OtherFormat),
        RemoteRecord::Broken(why) => return Ok(Refs::Broken(why)),
    };
    let manifest = match served.manifest(remote)? {
        Ok((manifest, _)) => manifest,
        Err(why) => return Ok(Refs::Broken(why)),
    };
    Ok(Refs::Served(
        blobs_of(&served.record, &manifest)
            .filter(|d| !served.inline.contains_key(d))
            .collect(),
    ))
}
