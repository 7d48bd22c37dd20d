//! The project's shared caches, from `pipe.toml` (the nearest one in the pipeline's folder or
//! above it, or `$PIPE_CONFIG`), with the user's own `~/.config/pipe/pipe.toml` on top (its
//! `cache` keys win; its remotes add to the project's):
//!
//! ```toml
//! [cache]
//! remote = "team"          # the remote runs and `pipe cache push/pull/status` use
//! push = false             # write-through by default (`pipe run --push` asks once)
//! transfers = 16           # requests in flight at once (lookups, blobs, parts)
//!
//! [remotes.team]
//! kind = "dir"             # a folder on a shared filesystem
//! path = "/shared/pipe-cache"
//! read_only = false        # true: pulls only (a team's CI pushes, everybody else pulls)
//! trust = ["ed25519:…"]    # optional: serve only records these keys signed
//!
//! [remotes.lab]
//! kind = "http"            # an HTTP cache (nginx WebDAV, Bazel-style)
//! url = "http://cache.lab:8088/pipe"
//!
//! [remotes.bucket]
//! kind = "s3"              # an S3 bucket (AWS credentials from the environment/profile)
//! endpoint = "https://s3.eu-west-1.amazonaws.com"   # or any S3-compatible server
//! bucket = "pipe-cache"
//! prefix = "team-a/"       # optional
//! region = "us-east-1"     # optional (else AWS_REGION, the profile, us-east-1)
//! profile = "lab"          # optional (else AWS_PROFILE, default)
//! part_mb = 64             # optional: multipart uploads above this size, in parts of it
//! ```
//!
//! `PIPE_REMOTE=NAME` picks another remote, `PIPE_REMOTE=none` none. No credentials live in
//! the file, nor signing keys: a push signs with `PIPE_REMOTE_<NAME>_SIGNING_KEY` (the key)
//! or `PIPE_REMOTE_<NAME>_SIGNING_KEY_FILE` (a file holding it), as `pipe cache keygen` makes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::backends::remote::dir::DirRemote;
use crate::backends::remote::http::HttpRemote;
use crate::backends::remote::policy::{DEFAULT_TRANSFERS, MAX_TRANSFERS};
use crate::backends::remote::s3::{DEFAULT_PART_SIZE, S3Location, S3Remote};
use crate::backends::remote::signing::{Signing, parse_public};
use crate::backends::remote::{Policy, Remote, WithPolicy};
use crate::cli::aws;
use crate::cli::credentials::{credentials, signing_key};
use crate::cli::error::CliError;

/// The file's name.
pub(crate) const FILE: &str = "pipe.toml";

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct Config {
    #[serde(default)]
    cache: CacheSection,
    #[serde(default)]
    remotes: BTreeMap<String, RemoteDef>,
    #[serde(default)]
    slurm: SlurmSection,
}

/// `[slurm]`: how `pipe run --executor slurm` uses the cluster.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SlurmSection {
    /// The most of a run's jobs (array elements count) pending or running at once.
    pub(crate) max_queued: Option<usize>,
    /// With `--remote`: the cache folder on each node (default `$TMPDIR/pipe-cache`).
    pub(crate) node_cache: Option<PathBuf>,
    /// The `pipe` program on the nodes (default: this one's path).
    pub(crate) pipe: Option<PathBuf>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct CacheSection {
    remote: Option<String>,
    push: Option<bool>,
    transfers: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RemoteDef {
    kind: String,
    path: Option<PathBuf>,
    url: Option<String>,
    endpoint: Option<String>,
    bucket: Option<String>,
    prefix: Option<String>,
    region: Option<String>,
    profile: Option<String>,
    part_mb: Option<u64>,
    #[serde(default)]
    read_only: bool,
    trust: Option<Vec<String>>,
}

/// The remote a command uses, and whether the project pushes by default.
pub(crate) struct Chosen {
    pub(crate) remote: Box<dyn Remote>,
    pub(crate) push: bool,
}

fn find(start: &Path) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("PIPE_CONFIG") {
        return Some(PathBuf::from(p));
    }
    let start = std::fs::canonicalize(start).unwrap_or_else(|_| start.to_path_buf());
    start
        .ancestors()
        .map(|d| d.join(FILE))
        .find(|f| f.is_file())
}

/// The user's own file, which adds remotes and overrides the project's choices:
/// `$PIPE_USER_CONFIG`, else `$XDG_CONFIG_HOME/pipe/pipe.toml`, else `~/.config/pipe/pipe.toml`.
fn user_file() -> Option<PathBuf> {
    let file = std::env::var_os("PIPE_USER_CONFIG")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("XDG_CONFIG_HOME").map(|d| Path::new(&d).join("pipe").join(FILE))
        })
        .or_else(|| {
            std::env::var_os("HOME").map(|h| Path::new(&h).join(".config/pipe").join(FILE))
        })?;
    file.is_file().then_some(file)
}

fn read(file: &Path) -> Result<Config, CliError> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| CliError::Usage(format!("failed to read `{}`: {e}", file.display())))?;
    // The file's lines are quoted in toml's messages: a key pasted into it stays unshown.
    toml::from_str(&text).map_err(|e| {
        CliError::Usage(format!(
            "`{}` is not valid: {}",
            file.display(),
            crate::process::secrets::redact(&e.to_string())
        ))
    })
}

/// The project's file and the user's, merged: the user's `cache` keys win, and its remotes
/// add to (or replace, by name) the project's. Each remote keeps the file it came from.
struct Merged {
    files: Vec<PathBuf>,
    remote: Option<String>,
    push: bool,
    transfers: Option<(usize, PathBuf)>,
    remotes: BTreeMap<String, (RemoteDef, PathBuf)>,
    slurm: SlurmSection,
}

fn merged(start: &Path) -> Result<Option<Merged>, CliError> {
    let files: Vec<PathBuf> = find(start).into_iter().chain(user_file()).collect();
    if files.is_empty() {
        return Ok(None);
    }
    let mut m = Merged {
        files: files.clone(),
        remote: None,
        push: false,
        transfers: None,
        remotes: BTreeMap::new(),
        slurm: SlurmSection::default(),
    };
    for file in files {
        let c = read(&file)?;
        m.remote = c.cache.remote.or(m.remote);
        m.push = c.cache.push.unwrap_or(m.push);
        m.transfers = c.cache.transfers.map(|n| (n, file.clone())).or(m.transfers);
        for (name, def) in c.remotes {
            m.remotes.insert(name, (def, file.clone()));
        }
        if c.slurm.max_queued == Some(0) {
            return Err(CliError::Usage(format!(
                "`{}`: `[slurm] max_queued` must be at least 1",
                file.display()
            )));
        }
        m.slurm = SlurmSection {
            max_queued: c.slurm.max_queued.or(m.slurm.max_queued),
            node_cache: c.slurm.node_cache.or(m.slurm.node_cache),
            pipe: c.slurm.pipe.or(m.slurm.pipe),
        };
    }
    Ok(Some(m))
}

/// The `[slurm]` settings of the files for a command started at `start`.
pub(crate) fn slurm(start: &Path) -> Result<SlurmSection, CliError> {
    Ok(merged(start)?.map(|m| m.slurm).unwrap_or_default())
}

/// The remote for a command started at `start` (the pipeline's folder): `name` (from
/// `--remote`), else `$PIPE_REMOTE`, else `cache.remote` of the files; `None` when there is
/// none.
pub(crate) fn choose(start: &Path, name: Option<&str>) -> Result<Option<Chosen>, CliError> {
    let env = std::env::var("PIPE_REMOTE").ok();
    let wanted = name.map(str::to_string).or(env);
    if wanted.as_deref() == Some("none") {
        return Ok(None);
    }
    let Some(config) = merged(start)? else {
        return match wanted {
            Some(n) => Err(CliError::Usage(format!(
                "remote `{n}` is asked for, but there is no {FILE} in `{}` or above it (nor $PIPE_CONFIG, nor the user's ~/.config/pipe/{FILE})",
                start.display()
            ))),
            None => Ok(None),
        };
    };
    let Some(name) = wanted.or(config.remote.clone()) else {
        return Ok(None);
    };
    let (def, file) = config.remotes.get(&name).ok_or_else(|| {
        let known: Vec<&str> = config.remotes.keys().map(String::as_str).collect();
        let files: Vec<String> = config
            .files
            .iter()
            .map(|f| format!("`{}`", f.display()))
            .collect();
        CliError::Usage(format!(
            "{} define no remote `{name}` (defined: {})",
            files.join(" and "),
            if known.is_empty() {
                "none".to_string()
            } else {
                known.join(", ")
            }
        ))
    })?;
    let at = |what: &str| format!("`{}`, remote `{name}`", file.display()) + what;
    let policy =
        policy(&name, def, config.transfers.as_ref()).map_err(|e| CliError::Usage(at(&e)))?;
    let remote: Box<dyn Remote> = match def.kind.as_str() {
        "dir" => {
            let path = def
                .path
                .as_ref()
                .ok_or_else(|| CliError::Usage(at(": a `dir` remote needs `path`")))?;
            if def.url.is_some() {
                return Err(CliError::Usage(at(
                    ": a `dir` remote takes `path`, not `url`",
                )));
            }
            let base = file.parent().unwrap_or(Path::new("."));
            Box::new(DirRemote::new(&name, &base.join(path), !def.read_only))
        }
        "http" => {
            let url = def
                .url
                .as_deref()
                .ok_or_else(|| CliError::Usage(at(": an `http` remote needs `url`")))?;
            let host = url_host(url, "url").map_err(|e| CliError::Usage(at(&e)))?;
            Box::new(HttpRemote::new(
                &name,
                url,
                credentials(&name, &host),
                !def.read_only,
            ))
        }
        "s3" => Box::new(
            s3_remote(&name, def)
                .map_err(|e| CliError::Usage(at(&e)))?
                .with_parts_at_once(policy.transfers),
        ),
        other => {
            return Err(CliError::Usage(at(&format!(
                ": unknown kind `{other}` (this pipe has `dir`, `http` and `s3`)"
            ))));
        }
    };
    Ok(Some(Chosen {
        remote: Box::new(WithPolicy::new(remote, policy)),
        push: config.push,
    }))
}

/// Remote `name`'s rules: its `trust` list, the signing key of its environment, and
/// `[cache] transfers` (with the file that set it).
fn policy(
    name: &str,
    def: &RemoteDef,
    transfers: Option<&(usize, PathBuf)>,
) -> Result<Policy, String> {
    if def.trust.as_ref().is_some_and(Vec::is_empty) {
        return Err(": `trust = []` trusts no key, so no record could be served; list the public keys whose records to take, or remove `trust` to take unsigned records".into());
    }
    let trust = def
        .trust
        .iter()
        .flatten()
        .map(|t| parse_public(t).map_err(|e| format!(": in `trust`, {e}")))
        .collect::<Result<Vec<_>, _>>()?;
    let transfers = match transfers {
        None => DEFAULT_TRANSFERS,
        Some(&(n, _)) if (1..=MAX_TRANSFERS).contains(&n) => n,
        Some((n, file)) => {
            return Err(format!(
                " (its `[cache] transfers = {n}` in `{}` is out of range: 1 to {MAX_TRANSFERS})",
                file.display()
            ));
        }
    };
    Ok(Policy {
        signing: Signing::new(trust, signing_key(name)?),
        transfers,
    })
}

/// The host of an `http://` or `https://` URL from the file's field `field`.
fn url_host(url: &str, field: &str) -> Result<String, String> {
    let Some(rest) = url
        .strip_prefix("http://")
        .or_else(|| url.strip_prefix("https://"))
    else {
        return Err(format!(": `{field}` must start with http:// or https://"));
    };
    let host_port = rest.split('/').next().unwrap_or_default();
    if host_port.contains('@') {
        return Err(": credentials do not belong in the file: use PIPE_REMOTE_<NAME>_TOKEN, _USER/_PASSWORD, ~/.netrc, or AWS's variables/profile for s3".into());
    }
    if host_port.is_empty() {
        return Err(format!(": `{field}` names no host"));
    }
    Ok(host_port
        .rsplit_once(':')
        .map_or(host_port, |(h, _)| h)
        .to_string())
}

/// An `s3` remote from its entry: a bucket at an endpoint, with AWS credentials.
fn s3_remote(name: &str, def: &RemoteDef) -> Result<S3Remote, String> {
    if def.path.is_some() || def.url.is_some() {
        return Err(
            ": an `s3` remote takes `endpoint`, `bucket` and `prefix`, not `path` or `url`".into(),
        );
    }
    let endpoint = def
        .endpoint
        .as_deref()
        .ok_or(": an `s3` remote needs `endpoint` (AWS: `https://s3.<region>.amazonaws.com`)")?;
    url_host(endpoint, "endpoint")?;
    if endpoint
        .trim_end_matches('/')
        .split("://")
        .nth(1)
        .is_some_and(|r| r.contains('/'))
    {
        return Err(
            ": `endpoint` is the server only (`http://host:port`); the bucket goes in `bucket`"
                .into(),
        );
    }
    let bucket = def
        .bucket
        .as_deref()
        .ok_or(": an `s3` remote needs `bucket`")?;
    let bucket_ok = (3..=63).contains(&bucket.len())
        && bucket
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-' || b == b'.');
    if !bucket_ok {
        return Err(format!(
            ": `{bucket}` is not a bucket name (3 to 63 of a-z, 0-9, `-` and `.`)"
        ));
    }
    let mut prefix = def.prefix.clone().unwrap_or_default();
    let prefix_ok = prefix
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.' | b'/'))
        && !prefix.split('/').any(|seg| seg == "." || seg == "..")
        && !prefix.starts_with('/');
    if !prefix_ok {
        return Err(format!(
            ": prefix `{prefix}` may hold only a-z, A-Z, 0-9, `-`, `_`, `.` and `/` (no `..` and no leading `/`)"
        ));
    }
    if !prefix.is_empty() && !prefix.ends_with('/') {
        prefix.push('/');
    }
    let part_mb = def.part_mb.unwrap_or(DEFAULT_PART_SIZE >> 20);
    if !(5..=5 * 1024).contains(&part_mb) {
        return Err(format!(
            ": part_mb = {part_mb} is out of range (5 to 5120: S3 parts are at least 5 MiB)"
        ));
    }
    let profile = def.profile.as_deref();
    Ok(S3Remote::new(
        name,
        S3Location {
            endpoint: endpoint.trim_end_matches('/').to_string(),
            bucket: bucket.to_string(),
            prefix,
            region: aws::region(def.region.as_deref(), profile),
        },
        aws::credentials(profile),
        !def.read_only,
        part_mb << 20,
    ))
}
