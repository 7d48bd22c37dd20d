//! The project's shared caches, from `pipe.toml` (the nearest one in the pipeline's folder or
//! above it, or `$PIPE_CONFIG`):
//!
//! ```toml
//! [cache]
//! remote = "team"          # the remote runs and `pipe cache push/pull/status` use
//! push = false             # write-through by default (`pipe run --push` asks once)
//!
//! [remotes.team]
//! kind = "dir"             # a folder on a shared filesystem
//! path = "/shared/pipe-cache"
//! read_only = false        # true: pulls only (a team's CI pushes, everybody else pulls)
//! ```
//!
//! `PIPE_REMOTE=NAME` picks another remote, `PIPE_REMOTE=none` none. No credentials live in
//! the file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::cli::error::CliError;
use crate::engine::remote::Remote;
use crate::engine::remote::dir::DirRemote;

/// The file's name.
pub(crate) const FILE: &str = "pipe.toml";

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct Config {
    #[serde(default)]
    cache: CacheSection,
    #[serde(default)]
    remotes: BTreeMap<String, RemoteDef>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct CacheSection {
    remote: Option<String>,
    #[serde(default)]
    push: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RemoteDef {
    kind: String,
    path: Option<PathBuf>,
    url: Option<String>,
    #[serde(default)]
    read_only: bool,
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

/// The remote for a command started at `start` (the pipeline's folder): `name` (from
/// `--remote`), else `$PIPE_REMOTE`, else the file's `cache.remote`; `None` when there is
/// none.
pub(crate) fn choose(start: &Path, name: Option<&str>) -> Result<Option<Chosen>, CliError> {
    let env = std::env::var("PIPE_REMOTE").ok();
    let wanted = name.map(str::to_string).or(env);
    if wanted.as_deref() == Some("none") {
        return Ok(None);
    }
    let Some(file) = find(start) else {
        return match wanted {
            Some(n) => Err(CliError::Usage(format!(
                "remote `{n}` is asked for, but there is no {FILE} in `{}` or above it (nor $PIPE_CONFIG)",
                start.display()
            ))),
            None => Ok(None),
        };
    };
    let text = std::fs::read_to_string(&file)
        .map_err(|e| CliError::Usage(format!("failed to read `{}`: {e}", file.display())))?;
    let config: Config = toml::from_str(&text)
        .map_err(|e| CliError::Usage(format!("`{}` is not valid: {e}", file.display())))?;
    let Some(name) = wanted.or(config.cache.remote.clone()) else {
        return Ok(None);
    };
    let def = config.remotes.get(&name).ok_or_else(|| {
        let known: Vec<&str> = config.remotes.keys().map(String::as_str).collect();
        CliError::Usage(format!(
            "`{}` defines no remote `{name}` (it defines: {})",
            file.display(),
            if known.is_empty() {
                "none".to_string()
            } else {
                known.join(", ")
            }
        ))
    })?;
    let at = |what: &str| format!("`{}`, remote `{name}`", file.display()) + what;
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
        "http" | "s3" => {
            return Err(CliError::Usage(at(&format!(
                ": kind `{}` is not supported by this pipe yet (it has `dir`, a folder on a shared filesystem)",
                def.kind
            ))));
        }
        other => {
            return Err(CliError::Usage(at(&format!(
                ": unknown kind `{other}` (this pipe has `dir`)"
            ))));
        }
    };
    Ok(Some(Chosen {
        remote,
        push: config.cache.push,
    }))
}
