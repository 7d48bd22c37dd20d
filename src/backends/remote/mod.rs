//! Shared caches: a team pulls each other's results instead of recomputing them.
//!
//! A remote holds the local cache's two kinds of object under the same names — `cas/<hex>`
//! blobs and `ac/<hex>` records — and is reached through [`Remote`]: get, size, put, list,
//! delete. Only this module forms the names, from typed digests, so nothing read from or
//! written to a remote can name another path. What a remote serves is never trusted:
//!
//! - a record is taken only if it parses, has the current schema, and belongs to its key
//!   (its fingerprint and the hash of its key components are the one asked for), and, on a
//!   remote with `trust`, only if a trusted key signed its key and outputs ([`signing`]);
//! - the small blobs a record carries inline are checked against their digests and bounds
//!   like downloaded ones ([`wire`]);
//! - every blob it names is downloaded into the pulling instance's private reservation,
//!   hashed while it streams, and rejected unless it has its digest and size; only then are
//!   blobs published and the record written, create-only, as a local commit would;
//! - pushes put blobs first and the record last, each object written whole or not at all,
//!   so a reader (or a killed push) never sees a record whose blobs are missing; blobs are
//!   content-addressed, so two clients pushing the same result write the same bytes.
//!
//! [`dir`] is a folder on a shared filesystem; [`http`] an HTTP cache (nginx WebDAV, Bazel's);
//! [`s3`] a bucket on AWS or any S3-compatible server.

mod budget;
mod bulk;
pub(crate) mod dates;
mod deadline;
pub mod dir;
mod gc;
pub mod http;
mod parallel;
pub mod policy;
mod repair;
pub mod s3;
pub mod signing;
pub mod sigv4;
mod transfer;
mod wire;
mod xml;

use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::engine::events::{Event, Observer};
use crate::engine::executor::Outcome;
use crate::engine::fingerprint::Fingerprint;

pub use bulk::{RemoteHit, look_up_all, pull_all, push_all};
pub use gc::{RemoteGc, gc};
pub use policy::{Policy, WithPolicy};
pub use transfer::{Pulled, Pushed, pull, push};

/// A shared cache, as [`pull`] and [`push`] use it. Implementations write each object
/// atomically (readers see all of it or none).
pub trait Remote: Send + Sync {
    /// Its name and where it is, for messages.
    fn describe(&self) -> String;
    /// Whether pushes are allowed.
    fn writable(&self) -> bool;
    /// Streams object `name` into `sink`, at most `limit` bytes; `Ok(false)` if absent.
    fn get(&self, name: &str, sink: &mut dyn Write, limit: u64) -> Result<bool, RemoteError>;
    /// The size of object `name`, `None` if it is absent.
    fn size(&self, name: &str) -> Result<Option<u64>, RemoteError>;
    /// Writes object `name` from the file at `from`.
    fn put(&self, name: &str, from: &Path) -> Result<(), RemoteError>;
    /// The objects whose names start with `folder` (`cas/`, `ac/`, `tmp/`; none if absent).
    fn list(&self, folder: &str) -> Result<Vec<Listed>, RemoteError>;
    /// Removes object `name` (absent already is fine).
    fn delete(&self, name: &str) -> Result<(), RemoteError>;
    /// Whether reading an object back costs about as little as asking its size (a folder):
    /// a push then checks the bytes of every blob it would skip ([`repair`]).
    fn cheap_reads(&self) -> bool {
        false
    }
    /// This client's rules for it (signatures, requests in flight): `pipe.toml`'s, through
    /// [`WithPolicy`]; the defaults otherwise.
    fn policy(&self) -> &Policy {
        &policy::DEFAULT_POLICY
    }
}

/// One object of a [`Remote::list`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Listed {
    /// Its full name (`cas/<hex>`).
    pub name: String,
    /// Its size in bytes.
    pub size: u64,
    /// When it was last written, in seconds since the Unix epoch, if the remote says.
    pub modified: Option<u64>,
}

/// A remote that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError {
    /// It cannot be reached (a missing folder, a server that does not answer).
    #[error("remote {remote} cannot be reached: {detail}")]
    Unreachable {
        /// Which remote.
        remote: String,
        /// Why.
        detail: String,
    },
    /// It refused us (credentials, permissions).
    #[error("remote {remote} refused access: {detail}")]
    Denied {
        /// Which remote.
        remote: String,
        /// Why.
        detail: String,
    },
    /// It is read-only and a push was asked for.
    #[error("remote {remote} is read-only: pushing needs a writable remote")]
    ReadOnly {
        /// Which remote.
        remote: String,
    },
    /// Reading or writing one object failed.
    #[error("remote {remote}: failed to {action} `{name}`: {detail}")]
    Object {
        /// Which remote.
        remote: String,
        /// What was being done.
        action: &'static str,
        /// The object.
        name: String,
        /// Why.
        detail: String,
    },
    /// An object is larger than its reader's bound.
    #[error("remote {remote}: `{name}` is larger than {limit} bytes")]
    TooLarge {
        /// Which remote.
        remote: String,
        /// The object.
        name: String,
        /// The bound.
        limit: u64,
    },
    /// The local cache failed while pulling or pushing.
    #[error(transparent)]
    Local(#[from] crate::engine::store::StoreError),
}

/// Streams the body of object `name` of `remote` into `sink`: at most `limit` bytes, or
/// [`RemoteError::TooLarge`]. Every kind's `get` ends here.
fn copy_bounded(
    remote: &dyn Remote,
    name: &str,
    body: impl std::io::Read,
    sink: &mut dyn Write,
    limit: u64,
) -> Result<bool, RemoteError> {
    let copied = std::io::copy(&mut body.take(limit.saturating_add(1)), sink).map_err(|e| {
        // A server that stalls or drips is down for this run, not one broken object (ureq's
        // own deadlines arrive wrapped in an `Other`).
        let timed_out = e.kind() == std::io::ErrorKind::TimedOut
            || e.get_ref()
                .and_then(|inner| inner.downcast_ref::<ureq::Error>())
                .is_some_and(|u| matches!(u, ureq::Error::Timeout(_)));
        if timed_out {
            return RemoteError::Unreachable {
                remote: remote.describe(),
                detail: format!("reading `{name}`: {e}"),
            };
        }
        RemoteError::Object {
            remote: remote.describe(),
            action: "read",
            name: name.to_string(),
            detail: e.to_string(),
        }
    })?;
    if copied > limit {
        return Err(RemoteError::TooLarge {
            remote: remote.describe(),
            name: name.to_string(),
            limit,
        });
    }
    Ok(true)
}

/// The error for a request to an HTTP server (`http`, `s3`) that got no answer: the server
/// cannot be reached, or the one object failed.
fn transport_error(
    remote: String,
    action: &'static str,
    name: &str,
    e: &ureq::Error,
) -> RemoteError {
    let unreachable = match e {
        ureq::Error::Io(io) => matches!(
            io.kind(),
            std::io::ErrorKind::ConnectionRefused
                | std::io::ErrorKind::ConnectionReset
                | std::io::ErrorKind::TimedOut
                | std::io::ErrorKind::NotConnected
        ),
        ureq::Error::HostNotFound | ureq::Error::Timeout(_) | ureq::Error::ConnectionFailed => true,
        _ => false,
    };
    let tls = match e {
        ureq::Error::Tls(_) | ureq::Error::Rustls(_) => true,
        ureq::Error::Io(io) => io
            .get_ref()
            .is_some_and(|inner| inner.is::<rustls::Error>()),
        _ => false,
    };
    if tls {
        return RemoteError::Unreachable {
            remote,
            detail: format!(
                "TLS: {e} (is the server's certificate signed by a CA in $PIPE_CA_BUNDLE, $SSL_CERT_FILE or the system's bundle?)"
            ),
        };
    }
    if unreachable {
        RemoteError::Unreachable {
            remote,
            detail: e.to_string(),
        }
    } else {
        RemoteError::Object {
            remote,
            action,
            name: name.to_string(),
            detail: e.to_string(),
        }
    }
}

/// The client of the `http` and `s3` remotes: statuses are answers, not errors; the
/// deadlines of [`deadline`];
/// with `https`, rustls (ring) trusting the PEM bundle of `$PIPE_CA_BUNDLE`, else
/// `$SSL_CERT_FILE`, else the system's (`/etc/ssl/certs/ca-certificates.crt`) — read only
/// then: a plain-http remote does not pay for parsing it.
fn agent(https: bool, allow_webdav: bool) -> ureq::Agent {
    let mut config = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_connect(Some(deadline::CONNECT))
        .timeout_send_request(Some(deadline::FIRST_BYTE))
        .timeout_recv_response(Some(deadline::FIRST_BYTE))
        .timeout_per_read(Some(deadline::STALL))
        .timeout_per_write(Some(deadline::STALL))
        // Every request in flight keeps its connection for the next (a new one costs a round
        // trip more, TLS two).
        .max_idle_connections(policy::MAX_TRANSFERS)
        .max_idle_connections_per_host(policy::MAX_TRANSFERS)
        .allow_non_standard_methods(allow_webdav); // WebDAV's PROPFIND, for `gc --remote`
    if https {
        config = config.tls_config(tls_config());
    }
    config.build().into()
}

fn tls_config() -> ureq::tls::TlsConfig {
    use std::sync::Arc;
    use ureq::tls::{RootCerts, TlsConfig, TlsProvider};
    let roots: Vec<ureq::tls::Certificate<'static>> = ca_bundle()
        .and_then(|p| std::fs::read(p).ok())
        .map(|pem| {
            ureq::tls::parse_pem(&pem)
                .filter_map(|item| match item {
                    Ok(ureq::tls::PemItem::Certificate(c)) => Some(c),
                    _ => None,
                })
                .collect()
        })
        .unwrap_or_default();
    // ring, not aws-lc-rs (ureq's default), whose C build would add minutes to a cold build;
    // rustls deprecates it only for lacking post-quantum key exchange.
    #[allow(deprecated)]
    let crypto = rustls::crypto::ring::default_provider();
    TlsConfig::builder()
        .provider(TlsProvider::Rustls)
        .unversioned_rustls_crypto_provider(Arc::new(crypto))
        .root_certs(RootCerts::Specific(Arc::new(roots)))
        .build()
}

/// The CA bundle `https` remotes trust.
fn ca_bundle() -> Option<std::path::PathBuf> {
    ["PIPE_CA_BUNDLE", "SSL_CERT_FILE"]
        .iter()
        .find_map(|v| std::env::var_os(v).filter(|p| !p.is_empty()))
        .map(std::path::PathBuf::from)
        .or_else(|| {
            let system = Path::new("/etc/ssl/certs/ca-certificates.crt");
            system.is_file().then(|| system.to_path_buf())
        })
}

/// `req` under `agent`'s deadlines, with the time its body of `sending` bytes may take. A
/// `GET`'s or `PROPFIND`'s answer is read under [`read_body`]'s deadline (or, for a
/// listing, the stall bound alone); any other answer is short, and bounded here.
fn with_deadlines<S: ureq::AsSendBody>(
    agent: &ureq::Agent,
    req: ureq::http::Request<S>,
    sending: u64,
) -> ureq::http::Request<S> {
    let short_answer = !matches!(req.method().as_str(), "GET" | "PROPFIND");
    agent
        .configure_request(req)
        .timeout_send_body(Some(deadline::for_body(sending)))
        .timeout_recv_body(short_answer.then(|| deadline::for_body(1 << 20)))
        .build()
}

/// The body of a `200` response, read within the deadline of its size (its
/// `Content-Length`, else `limit`), into `sink`: at most `limit` bytes.
fn read_body(
    remote: &dyn Remote,
    name: &str,
    resp: &mut ureq::http::Response<ureq::Body>,
    sink: &mut dyn Write,
    limit: u64,
) -> Result<bool, RemoteError> {
    let expected = match resp.headers().get("content-length") {
        Some(_) => content_length(resp.headers()).min(limit),
        None => limit,
    };
    let reader = resp.body_mut().with_config().limit(u64::MAX / 2).reader();
    copy_bounded(
        remote,
        name,
        deadline::Deadline::new(reader, expected),
        sink,
        limit,
    )
}

/// A response's `Content-Length` (0 without one).
fn content_length(headers: &ureq::http::HeaderMap) -> u64 {
    headers
        .get("content-length")
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

/// How a run uses a remote: read-through always, write-through when `push`.
pub struct RemoteSettings {
    /// The remote.
    pub remote: Box<dyn Remote>,
    /// Push each result this run computes.
    pub push: bool,
    /// Fail instead of computing locally when the remote cannot be used.
    pub require: bool,
}

impl std::fmt::Debug for RemoteSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "RemoteSettings({}, push: {}, require: {})",
            self.remote.describe(),
            self.push,
            self.require
        )
    }
}

/// A run's remote with the local cache it pulls into, and whether it has failed (a remote
/// that is down is warned about once, then left alone for the rest of the run).
pub(crate) struct RemoteUse {
    pub(crate) settings: std::sync::Arc<RemoteSettings>,
    pub(crate) local: crate::engine::store::LocalStore,
    down: AtomicBool,
    push_down: AtomicBool,
    /// Pulls in flight (they share the remote's `transfers`).
    pulling: std::sync::atomic::AtomicUsize,
}

impl RemoteUse {
    pub(crate) fn new(
        settings: std::sync::Arc<RemoteSettings>,
        local: crate::engine::store::LocalStore,
    ) -> RemoteUse {
        RemoteUse {
            settings,
            local,
            down: false.into(),
            push_down: false.into(),
            pulling: 0.into(),
        }
    }

    /// Before computing `fp`: the pulled result, a failure (with `require`), or `None` to
    /// compute it here.
    pub(crate) fn pull(
        &self,
        instance: &str,
        fp: &Fingerprint,
        observer: &dyn Observer,
    ) -> Option<Outcome> {
        if self.down.load(Ordering::Relaxed) {
            return None;
        }
        let remote = self.settings.remote.as_ref();
        let at_once = self.pulling.fetch_add(1, Ordering::Relaxed) + 1;
        let pulled = pull(
            &self.local,
            remote,
            fp,
            (remote.policy().transfers / at_once).max(1),
        );
        self.pulling.fetch_sub(1, Ordering::Relaxed);
        match pulled {
            Ok(Pulled::Got(a, _)) => Some(Outcome::Pulled(*a)),
            Ok(Pulled::Local(a)) => Some(Outcome::Cached(*a)),
            Ok(Pulled::Absent) => None,
            Ok(Pulled::Rejected(why)) => {
                observer.on_event(&Event::Warning {
                    message: &format!(
                        "rejected the remote's copy of `{instance}`: {why}; computing it here"
                    ),
                });
                None
            }
            Err(e) if self.settings.require => Some(Outcome::Failed(format!(
                "{e} (and `--require-remote` was given)"
            ))),
            Err(e) => {
                // A server that does not answer takes no pushes either: one warning, one
                // deadline, for the whole run.
                let unreachable = matches!(e, RemoteError::Unreachable { .. });
                let also = if unreachable && self.settings.push {
                    self.push_down.store(true, Ordering::Relaxed);
                    " or pushes"
                } else {
                    ""
                };
                give_up(
                    &self.down,
                    observer,
                    &format!("{e}; computing locally (no more pulls{also} this run)"),
                )
            }
        }
    }

    /// After `fp` ran: pushes it when asked to; a failure only with `require`.
    pub(crate) fn push(&self, fp: &Fingerprint, observer: &dyn Observer) -> Option<Outcome> {
        if !self.settings.push || self.push_down.load(Ordering::Relaxed) {
            return None;
        }
        let remote = self.settings.remote.as_ref();
        match push(&self.local, remote, fp, remote.policy().transfers, false) {
            Ok(_) => None,
            Err(e) if self.settings.require => Some(Outcome::Failed(format!(
                "its result is kept locally, but pushing it failed: {e}"
            ))),
            Err(e) => give_up(
                &self.push_down,
                observer,
                &format!("{e}; results stay local (no more pushes this run)"),
            ),
        }
    }
}

/// Marks `flag` (a remote that failed) and warns the first time; the caller computes locally.
fn give_up(flag: &AtomicBool, observer: &dyn Observer, message: &str) -> Option<Outcome> {
    if !flag.swap(true, Ordering::Relaxed) {
        observer.on_event(&Event::Warning { message });
    }
    None
}
