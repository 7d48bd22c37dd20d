//! What a project's remote holds of a pipeline's results that the local cache lacks
//! (`pipe plan`, `pipe cache status`): keys walked in waves through local results and the
//! remote's records, so what a colleague's results feed is keyed too, each wave looked up
//! with the remote's `transfers` requests in flight.

use std::collections::BTreeMap;

use crate::backends::remote::{Remote, RemoteError, RemoteHit, look_up_all};
use crate::cli::project::Project;
use crate::engine::store::{Check, LocalStore, Store as _};
use crate::engine::{Digest, Fingerprint, walk_keys_in_waves};

/// Where a pipeline's results are.
pub(crate) struct Holdings {
    /// Each instance's fingerprint, where its inputs are somewhere.
    pub(crate) fingerprints: Vec<Option<Fingerprint>>,
    /// Whether each is in the local cache.
    pub(crate) local: Vec<bool>,
    /// What the remote holds of the rest, by instance.
    pub(crate) remote: BTreeMap<usize, RemoteHit>,
}

/// Where `project`'s results are, between its cache and `remote`; with the remote's failure,
/// if it failed (what it held before is kept, the rest is this cache's alone).
pub(crate) fn holdings(project: &Project, remote: &dyn Remote) -> (Holdings, Option<RemoteError>) {
    let mut local = vec![false; project.pipeline.instances.len()];
    let mut held = BTreeMap::new();
    let mut failure = None;
    let fingerprints = walk_keys_in_waves(&project.pipeline, |wave| {
        let (mut known, ask) = local_first(&project.store, wave);
        for (k, &(i, _)) in wave.iter().enumerate() {
            local[i] = known[k].is_some();
        }
        if failure.is_some() || ask.is_empty() {
            return known;
        }
        let fps: Vec<Fingerprint> = ask.iter().map(|&k| wave[k].1).collect();
        match look_up_all(remote, &fps) {
            Ok(found) => {
                for (k, hit) in ask.into_iter().zip(found) {
                    if let Some(hit) = hit {
                        known[k] = Some(hit.record.outputs);
                        held.insert(wave[k].0, hit);
                    }
                }
            }
            Err(e) => failure = Some(e),
        }
        known
    });
    let found = Holdings {
        fingerprints,
        local,
        remote: held,
    };
    (found, failure)
}

/// Of a wave of keys, what `store` holds intact: the outputs of those (by place in the wave)
/// and the places of the rest, to ask a remote about.
pub(crate) fn local_first(
    store: &LocalStore,
    wave: &[(usize, Fingerprint)],
) -> (Vec<Option<Digest>>, Vec<usize>) {
    let mut known = vec![None; wave.len()];
    let mut ask = Vec::new();
    for (k, (_, fp)) in wave.iter().enumerate() {
        match store.check(fp) {
            Ok(Check::Hit(a)) => known[k] = Some(a.record.outputs),
            _ => ask.push(k),
        }
    }
    (known, ask)
}
