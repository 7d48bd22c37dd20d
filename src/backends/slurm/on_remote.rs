//! Slurm runs whose nodes do not share the client's cache (`--executor slurm --remote NAME`):
//! the remote is the only channel. The client uploads the submission's spec to the remote
//! (`slurm/<digest>.json`, content-addressed) with the cached results its jobs read; each job
//! pulls its inputs into a cache on its node (`[slurm] node_cache`, else
//! `$TMPDIR/pipe-cache`), computes, pushes its result and writes its log on the node; the
//! client waits on the queue and pulls each result from the remote into its own cache, which
//! no job ever writes.

use std::path::PathBuf;
use std::sync::Arc;

use crate::backends::remote::{Pulled, RemoteSettings, pull, push_all};
use crate::backends::slurm::queue::shell_quote;
use crate::backends::slurm::spec::{Spec, SpecKey};
use crate::engine::fingerprint::{Digest, Fingerprint};
use crate::engine::store::{Artifact, LocalStore};

/// The most bytes a submission's spec may have on the remote.
const SPEC_MAX: u64 = 256 << 20;

/// The remote a Slurm run's nodes share instead of the cache.
#[derive(Clone, Debug)]
pub struct NodeRemote {
    /// Its name in `pipe.toml` (a job finds it there, from the pipeline's folder).
    pub name: String,
    /// The remote.
    pub settings: Arc<RemoteSettings>,
    /// The cache folder on each node; `None`: `$TMPDIR/pipe-cache` (or `/tmp/pipe-cache`).
    pub node_cache: Option<PathBuf>,
}

/// The object a spec whose digest is `hex` is stored under.
fn spec_object(hex: &str) -> String {
    format!("slurm/{hex}.json")
}

impl NodeRemote {
    /// Uploads the spec in `file`, whose digest is `digest` (the name jobs fetch it by), and
    /// the cached results it names, which the jobs will pull.
    pub(crate) fn share(
        &self,
        store: &LocalStore,
        spec: &Spec,
        file: &std::path::Path,
        digest: &Digest,
    ) -> Result<(), String> {
        let remote = self.settings.remote.as_ref();
        let cached: Vec<Fingerprint> = spec
            .instances
            .values()
            .filter_map(|e| match &e.key {
                SpecKey::Cached(fp) => Some(*fp),
                SpecKey::Template(_) => None,
            })
            .collect();
        push_all(store, remote, &cached, false, &|_| {})
            .map_err(|e| format!("failed to push the cached results the jobs read: {e}"))?;
        remote
            .put(&spec_object(&digest.to_hex()), file)
            .map_err(|e| format!("failed to upload the submission: {e}"))
    }

    /// The shell command of a job running `pipe __slurm-job` with `args` on its node: the
    /// node's cache and the job's log there (`<node cache>/slurm-logs/<job>.log`).
    pub(crate) fn job_line(&self, program: &str, digest: &str, args: &str) -> String {
        let cache = match &self.node_cache {
            Some(p) => shell_quote(&p.display().to_string()),
            None => "\"${TMPDIR:-/tmp}/pipe-cache\"".to_string(),
        };
        format!(
            "D={cache}; L=${{SLURM_ARRAY_JOB_ID:+${{SLURM_ARRAY_JOB_ID}}_$SLURM_ARRAY_TASK_ID}}; \
             mkdir -p \"$D/slurm-logs\" && exec {} --cache \"$D\" {} --remote {} {} {args} \
             >\"$D/slurm-logs/${{L:-$SLURM_JOB_ID}}.log\" 2>&1",
            shell_quote(program),
            crate::backends::slurm::node::ARG,
            shell_quote(&self.name),
            digest,
        )
    }

    /// Where a job's log is on the node that ran it, for messages.
    pub(crate) fn log_on_node(&self, job: &str) -> PathBuf {
        let cache = self.node_cache.clone().unwrap_or_else(|| {
            std::env::temp_dir().join("pipe-cache") // the client's guess of the node's $TMPDIR
        });
        cache.join("slurm-logs").join(format!("{job}.log"))
    }

    /// Pulls result `fp` into `store`, if the remote has it.
    pub(crate) fn fetch(
        &self,
        store: &LocalStore,
        fp: &Fingerprint,
    ) -> Result<Option<Artifact>, String> {
        let remote = self.settings.remote.as_ref();
        match pull(store, remote, fp, remote.policy().transfers) {
            Ok(Pulled::Got(a, _) | Pulled::Local(a)) => Ok(Some(*a)),
            Ok(Pulled::Absent) => Ok(None),
            Ok(Pulled::Rejected(why)) => Err(format!("the remote's copy was rejected: {why}")),
            Err(e) => Err(e.to_string()),
        }
    }
}

/// A job's side: the spec with `digest`, checked against it.
pub(crate) fn fetch_spec(settings: &RemoteSettings, digest: &str) -> Result<Vec<u8>, String> {
    let remote = settings.remote.as_ref();
    let name = spec_object(digest);
    let mut bytes = Vec::new();
    let found = remote
        .get(&name, &mut bytes, SPEC_MAX)
        .map_err(|e| format!("failed to fetch the submission: {e}"))?;
    if !found {
        return Err(format!("{} has no `{name}`", remote.describe()));
    }
    if Digest::of(&bytes).to_hex() != digest {
        return Err(format!(
            "{}: `{name}` does not hash to its name",
            remote.describe()
        ));
    }
    Ok(bytes)
}
