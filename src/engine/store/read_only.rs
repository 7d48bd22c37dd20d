//! [`ReadOnly`]: a store through which nothing can be written, for `pipe plan`, `pipe why`
//! and `pipe show` (an accidental write becomes an error, not a side effect) and for
//! read-only access to a shared cache.

use std::path::PathBuf;

use crate::engine::fingerprint::{Digest, Fingerprint};
use crate::engine::store::{
    Artifact, Check, Lookup, Manifest, Record, RecordDraft, Reservation, Store, StoreError,
};

/// Wraps a store, refusing every write.
pub struct ReadOnly<S>(pub S);

impl<S: Store> Store for ReadOnly<S> {
    fn location(&self) -> String {
        self.0.location()
    }

    fn check(&self, key: &Fingerprint) -> Result<Check, StoreError> {
        self.0.check(key)
    }

    fn reserve(&self, _key: &Fingerprint) -> Result<Lookup, StoreError> {
        Err(StoreError::ReadOnly {
            location: self.location(),
            action: "reserve an entry",
        })
    }

    fn commit(&self, _r: Reservation, _d: RecordDraft) -> Result<Artifact, StoreError> {
        Err(StoreError::ReadOnly {
            location: self.location(),
            action: "commit an entry",
        })
    }

    fn lay_out(
        &self,
        _reservation: &mut Reservation,
        _slot: &str,
        _manifest: &Manifest,
    ) -> Result<PathBuf, StoreError> {
        Err(StoreError::ReadOnly {
            location: self.location(),
            action: "lay out inputs",
        })
    }

    fn read_blob(&self, digest: &Digest) -> Result<Vec<u8>, StoreError> {
        self.0.read_blob(digest)
    }

    fn record(&self, key: &Fingerprint) -> Result<Option<Record>, StoreError> {
        self.0.record(key)
    }
}
