//! File dependencies: the project files a stage reads (its script, its data, its configs),
//! declared under `deps:` and hashed by content into its key, so that editing one reruns
//! exactly the instances that read it and their descendants, and two clones of a project at
//! different paths share results (nothing absolute joins a key).
//!
//! An instance's deps are resolved and hashed when the pipeline is loaded ([`resolve`],
//! [`DepStamps`]); just before the stage runs, each file is checked against the digest its
//! key holds, and after it, against the stat it had then ([`DepRun`]): a file edited while
//! the stage ran fails the instance instead of recording a result of one version under the
//! key of another.

mod glob;
mod resolve;
mod stamps;

use std::collections::BTreeMap;
use std::fs;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

pub(crate) use resolve::{Resolved, Shape, resolve};
pub use stamps::DepStamps;

use crate::engine::fingerprint::{DepKey, Digest};
use crate::engine::regular_file::{Stamp, hash_regular};

/// One declared dep of an instance, resolved to files and hashed.
#[derive(Clone, Debug)]
pub struct Dep {
    /// Its name: the key under a `deps:` mapping, or the path as written in a list.
    pub name: String,
    /// What `{deps.NAME}` stands for (paths relative to the pipeline's folder).
    pub shown: Vec<String>,
    pub(crate) shape: Shape,
    /// What the files' names are relative to ([`Resolved::base`]).
    pub(crate) base: String,
    /// Each file, hashed.
    pub files: Vec<DepFile>,
}

/// One hashed file of a dep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DepFile {
    /// Its name in the key: relative to the dep's folder or glob prefix, empty for a dep
    /// that is one file.
    pub name: String,
    /// Where it is on this machine (never hashed).
    pub path: PathBuf,
    /// Its content's digest.
    pub digest: Digest,
    #[serde(skip)]
    pub(crate) stamp: Option<Stamp>,
}

impl Dep {
    /// What it contributes to a key: a file's digest, or each file's name and digest.
    pub fn key(&self) -> DepKey {
        match self.shape {
            Shape::File => DepKey::File(self.files[0].digest),
            Shape::Folder | Shape::Glob => DepKey::Tree(
                self.files
                    .iter()
                    .map(|f| (f.name.clone(), f.digest))
                    .collect(),
            ),
        }
    }

    /// The file of the project called `name` in this dep, as the project names it (for
    /// messages: `data/raw/b.csv`).
    pub fn file_label(&self, file: &str) -> String {
        match (self.shape, self.base.as_str()) {
            (Shape::File, path) => path.to_string(),
            (Shape::Folder | Shape::Glob, ".") => file.to_string(),
            (Shape::Folder | Shape::Glob, base) => format!("{base}/{file}"),
        }
    }
}

/// Hashes `resolved` through `stamps`.
pub(crate) fn hash(name: &str, resolved: Resolved, stamps: &DepStamps) -> Result<Dep, String> {
    let mut files = Vec::with_capacity(resolved.files.len());
    for (file, path) in resolved.files {
        let (digest, stamp) = stamps
            .digest(&path)
            .map_err(|e| format!("cannot hash `{}`: {e}", path.display()))?;
        files.push(DepFile {
            name: file,
            path,
            digest,
            stamp: Some(stamp),
        });
    }
    Ok(Dep {
        name: name.to_string(),
        shown: resolved.shown,
        base: resolved.base,
        shape: resolved.shape,
        files,
    })
}

/// What a running instance needs of its deps: the paths its placeholders stand for, and
/// the files to check before and after it runs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DepRun {
    /// `{deps.NAME}` → paths relative to the pipeline's folder.
    pub shown: BTreeMap<String, Vec<String>>,
    /// Every file, with the digest its key holds.
    pub files: Vec<(String, DepFile)>,
}

impl DepRun {
    /// The run-time view of `deps`.
    pub(crate) fn of(deps: &[std::sync::Arc<Dep>]) -> DepRun {
        DepRun {
            shown: deps
                .iter()
                .map(|d| (d.name.clone(), d.shown.clone()))
                .collect(),
            files: deps
                .iter()
                .flat_map(|d| d.files.iter().map(|f| (d.name.clone(), f.clone())))
                .collect(),
        }
    }

    /// Before the stage runs: every file still holds the bytes its key was computed from
    /// (a stat when it is as it was hashed, else a rehash). Returns each file's stat now.
    pub(crate) fn check_before(&self) -> Result<Vec<Stamp>, String> {
        self.files
            .iter()
            .map(|(dep, f)| {
                let meta =
                    fs::symlink_metadata(&f.path).map_err(|e| changed(dep, f, &e.to_string()))?;
                let now = Stamp::of(&meta);
                if f.stamp == Some(now) {
                    return Ok(now);
                }
                let (digest, _, stamp) =
                    hash_regular(&f.path).map_err(|e| changed(dep, f, &e.to_string()))?;
                if digest != f.digest {
                    return Err(changed(
                        dep,
                        f,
                        "its content differs from what the key was computed from",
                    ));
                }
                Ok(stamp)
            })
            .collect()
    }

    /// After the stage ran: every file has the stat it had before.
    pub(crate) fn check_after(&self, before: &[Stamp]) -> Result<(), String> {
        for ((dep, f), stamp) in self.files.iter().zip(before) {
            let now = fs::symlink_metadata(&f.path).map(|m| Stamp::of(&m));
            if now.as_ref().ok() != Some(stamp) {
                return Err(format!(
                    "dep `{dep}`: `{}` changed while the stage ran, so its result would not match its key; nothing was recorded (run again)",
                    f.path.display()
                ));
            }
        }
        Ok(())
    }
}

fn changed(dep: &str, f: &DepFile, why: &str) -> String {
    format!(
        "dep `{dep}`: `{}` changed since the pipeline was loaded ({why}); nothing was run (run again to rehash it)",
        f.path.display()
    )
}
