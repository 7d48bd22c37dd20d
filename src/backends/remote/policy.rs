//! How this client uses a remote beyond its objects: whose record signatures it takes and
//! with which key it signs ([`Signing`]), and how many requests it keeps in flight.

use std::path::Path;

use crate::backends::remote::signing::Signing;
use crate::backends::remote::{Listed, Remote, RemoteError};

/// Requests kept in flight by default (`[cache] transfers`).
pub const DEFAULT_TRANSFERS: usize = 16;
/// The most `[cache] transfers` may ask for.
pub const MAX_TRANSFERS: usize = 256;

/// A remote's rules for this client.
#[derive(Debug)]
pub struct Policy {
    /// Signatures taken and made.
    pub signing: Signing,
    /// Requests in flight at once (lookups, blobs, parts), at least 1.
    pub transfers: usize,
}

/// What a remote without a `pipe.toml` entry's rules uses.
pub static DEFAULT_POLICY: Policy = Policy {
    signing: Signing::NONE,
    transfers: DEFAULT_TRANSFERS,
};

/// A remote under a [`Policy`]: objects go to `inner`.
pub struct WithPolicy {
    inner: Box<dyn Remote>,
    policy: Policy,
}

impl WithPolicy {
    /// `inner` under `policy`.
    pub fn new(inner: Box<dyn Remote>, policy: Policy) -> WithPolicy {
        WithPolicy { inner, policy }
    }
}

impl Remote for WithPolicy {
    fn describe(&self) -> String {
        self.inner.describe()
    }
    fn writable(&self) -> bool {
        self.inner.writable()
    }
    fn get(
        &self,
        name: &str,
        sink: &mut dyn std::io::Write,
        limit: u64,
    ) -> Result<bool, RemoteError> {
        self.inner.get(name, sink, limit)
    }
    fn size(&self, name: &str) -> Result<Option<u64>, RemoteError> {
        self.inner.size(name)
    }
    fn put(&self, name: &str, from: &Path) -> Result<(), RemoteError> {
        self.inner.put(name, from)
    }
    fn list(&self, folder: &str) -> Result<Vec<Listed>, RemoteError> {
        self.inner.list(folder)
    }
    fn delete(&self, name: &str) -> Result<(), RemoteError> {
        self.inner.delete(name)
    }
    fn cheap_reads(&self) -> bool {
        self.inner.cheap_reads()
    }
    fn policy(&self) -> &Policy {
        &self.policy
    }
}
