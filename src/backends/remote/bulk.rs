//! Many keys at once, up to the remote's `transfers` requests in flight: what a remote holds
//! for each (`pipe plan`, `pipe cache status`), pulls of whole waves (`pipe cache pull`) and
//! pushes (`pipe cache push`). Each result keeps its own order (a push's blobs before its
//! record), so a killed batch leaves what a killed single push would.

use crate::backends::remote::parallel;
use crate::backends::remote::transfer::{Pulled, Pushed, pull, push};
use crate::backends::remote::wire::{RemoteRecord, read_record};
use crate::backends::remote::{Remote, RemoteError};
use crate::engine::fingerprint::Fingerprint;
use crate::engine::store::{LocalStore, Record};

/// A result a remote holds, as a pull would take it (its record checked, its manifest read).
#[derive(Debug)]
pub struct RemoteHit {
    /// Its record.
    pub record: Record,
    /// The bytes of its files.
    pub bytes: u64,
}

/// What `remote` holds for each of `fps`, in order (`None`: nothing a pull would take).
/// Stops at the first failure of the remote itself.
pub fn look_up_all(
    remote: &dyn Remote,
    fps: &[Fingerprint],
) -> Result<Vec<Option<RemoteHit>>, RemoteError> {
    let found = parallel::each(fps, remote.policy().transfers, |fp| look_up(remote, fp));
    found.into_iter().map(|r| r.unwrap_or(Ok(None))).collect()
}

/// The remote's result for `fp`, if its record and manifest would be served to a pull.
fn look_up(remote: &dyn Remote, fp: &Fingerprint) -> Result<Option<RemoteHit>, RemoteError> {
    let served = match read_record(remote, fp)? {
        RemoteRecord::Valid(s) => *s,
        _ => return Ok(None),
    };
    let Ok((manifest, _)) = served.manifest(remote)? else {
        return Ok(None);
    };
    let bytes = manifest.files.values().map(|f| f.size).sum();
    Ok(Some(RemoteHit {
        record: served.record,
        bytes,
    }))
}

/// Pulls each of `fps` from `remote` into `store` (see
/// [`pull`]), in order of `fps`, the remote's `transfers`
/// shared among them; `None` where an earlier failure stopped the rest.
pub fn pull_all(
    store: &LocalStore,
    remote: &dyn Remote,
    fps: &[Fingerprint],
) -> Vec<Option<Result<Pulled, RemoteError>>> {
    let (at_once, each) = shares(remote, fps.len());
    parallel::each(fps, at_once, |fp| pull(store, remote, fp, each))
}

/// Pushes each of `fps` of `store` to `remote` (see [`push`]; `repair`: checking the bytes
/// of every blob it would skip), the remote's `transfers` shared among them, telling `done`
/// of each; the first failure.
pub fn push_all(
    store: &LocalStore,
    remote: &dyn Remote,
    fps: &[Fingerprint],
    repair: bool,
    done: &(dyn Fn(Pushed) + Sync),
) -> Result<Pushed, RemoteError> {
    let (at_once, each) = shares(remote, fps.len());
    let pushed = parallel::each(fps, at_once, |fp| {
        let p = push(store, remote, fp, each, repair)?;
        done(p);
        Ok::<_, RemoteError>(p)
    });
    let mut total = Pushed::default();
    for p in pushed.into_iter().flatten() {
        let p = p?;
        total.blobs += p.blobs;
        total.bytes += p.bytes;
    }
    Ok(total)
}

/// How many of `n` results go at once, and how many requests each then keeps in flight.
fn shares(remote: &dyn Remote, n: usize) -> (usize, usize) {
    let transfers = remote.policy().transfers;
    let at_once = transfers.min(n).max(1);
    (at_once, (transfers / at_once).max(1))
}
