//! `pipe cache verify --recompute N`: recompute results of a pipeline and compare digests,
//! the check that catches a poisoned cache (a result whose blobs and record were rewritten
//! together, so every digest in the cache agrees) and one that is not reproducible.
//!
//! Each chosen instance runs in a scratch cache under `tmp/` that holds only its inputs'
//! results (hard links to the verified blobs, records copied), through the same
//! reserve → run → commit as a run (libtorch kinds in a `pipe-worker` on that scratch
//! cache); its output digest is then compared with the cached record's. Nothing is written to
//! the real cache but the scratch folder, which is removed.

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use crate::backends::local::Local;
use crate::backends::worker::WorkerPool;
use crate::engine::deps::DepRun;
use crate::engine::events::Silent;
use crate::engine::executor::{Executor as _, InputSource, Job, Outcome};
use crate::engine::fingerprint::{Digest, Fingerprint};
use crate::engine::instance_key::walk_keys;
use crate::engine::pipeline::Pipeline;
use crate::engine::store::{Artifact, Check, LocalStore, Store, StoreError, local::unique};

/// What recomputing one cached result found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Recomputed {
    /// The same output digest.
    Same,
    /// Other bytes: the cache holds a result its key does not produce (here, now).
    Differs {
        /// The cached output digest.
        cached: Digest,
        /// The recomputed one.
        recomputed: Digest,
    },
    /// It could not be recomputed (the message says why).
    Failed(String),
}

/// The instances of `pipeline` whose results are in `store`, with their artifacts, in
/// dependency order.
pub fn cached_instances(
    pipeline: &Pipeline,
    store: &dyn Store,
) -> Result<Vec<(usize, Artifact)>, StoreError> {
    let mut found = Vec::new();
    let mut failure = None;
    walk_keys(pipeline, |i, fp| match store.check(fp) {
        Ok(Check::Hit(a)) => {
            let outputs = a.record.outputs;
            found.push((i, *a));
            Some(outputs)
        }
        Ok(_) => None,
        Err(e) => {
            failure.get_or_insert(e);
            None
        }
    });
    failure.map_or(Ok(found), Err)
}

/// Links (or copies) `from` to `to`, creating `to`'s folder.
fn link(from: &Path, to: &Path) -> std::io::Result<()> {
    if let Some(dir) = to.parent() {
        fs::create_dir_all(dir)?;
    }
    if to.exists() {
        return Ok(());
    }
    fs::hard_link(from, to).or_else(|_| fs::copy(from, to).map(|_| ()))
}

/// Puts the result `fp` of `store` (record, manifest, files, log) into `scratch`.
fn import(
    store: &LocalStore,
    scratch: &LocalStore,
    fp: &Fingerprint,
    a: &Artifact,
) -> std::io::Result<()> {
    for d in a.blobs() {
        link(&store.blob_path(&d), &scratch.blob_path(&d))?;
    }
    fs::copy(store.record_path(fp), scratch.record_path(fp)).map(|_| ())
}

/// Recomputes cached instance `i`, its inputs taken from `store`; `cached` holds what
/// [`cached_instances`] found.
pub fn recompute(
    pipeline: &Pipeline,
    store: &LocalStore,
    cached: &BTreeMap<usize, Artifact>,
    i: usize,
    worker: &Path,
) -> Result<Recomputed, StoreError> {
    let Some(mine) = cached.get(&i) else {
        return Ok(Recomputed::Failed(format!(
            "`{}` has no result in the cache",
            pipeline.instances[i].name
        )));
    };
    let inst = &pipeline.instances[i];
    let scratch_dir = store
        .root()
        .join("tmp")
        .join(format!("recompute-{}", unique()));
    let scratch = LocalStore::open(&scratch_dir)?;
    let result = (|| {
        let mut inputs = BTreeMap::new();
        for (name, binding) in &inst.inputs {
            let mut list = Vec::with_capacity(binding.instances.len());
            for &u in &binding.instances {
                let Some(a) = cached.get(&u) else {
                    return Ok(Recomputed::Failed(format!(
                        "input `{name}` (`{}`) is not in the cache",
                        pipeline.instances[u].name
                    )));
                };
                let fp = a.record.fingerprint;
                if let Err(e) = import(store, &scratch, &fp, a) {
                    return Ok(Recomputed::Failed(format!(
                        "failed to stage input `{name}`: {e}"
                    )));
                }
                list.push(InputSource {
                    instance: pipeline.instances[u].name.clone(),
                    axes: pipeline.instances[u].axes.clone(),
                    fingerprint: fp,
                    manifest: a.manifest.clone(),
                });
            }
            inputs.insert(name.clone(), list);
        }
        let job = Job {
            name: &inst.name,
            axes: &inst.axes,
            stage: inst.stage_impl.as_ref(),
            key: mine.record.key.clone(),
            fingerprint: mine.record.fingerprint,
            inputs,
            threads: inst.resources.threads.max(1),
            pipeline_dir: &pipeline.dir,
            deps: DepRun::of(&inst.file_deps),
        };
        let local = Local {
            workers: WorkerPool::new(worker.to_path_buf(), scratch.cache_dir()),
            remote: None,
        };
        Ok(match local.execute(job, &scratch, &Silent) {
            Outcome::Ran(a, _) | Outcome::Cached(a) | Outcome::Pulled(a)
                if a.record.outputs == mine.record.outputs =>
            {
                Recomputed::Same
            }
            Outcome::Ran(a, _) | Outcome::Cached(a) | Outcome::Pulled(a) => Recomputed::Differs {
                cached: mine.record.outputs,
                recomputed: a.record.outputs,
            },
            Outcome::Failed(message) => Recomputed::Failed(message),
        })
    })();
    crate::engine::store::layout::make_removable(&scratch_dir);
    let _ = fs::remove_dir_all(&scratch_dir);
    result
}
