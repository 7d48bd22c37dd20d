//! The worker's side: read [`Request`]s, execute each against the cache, answer.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead as _, Write as _};
use std::path::Path;
use std::sync::Mutex;

use anyhow::Context as _;

use crate::backends::worker::protocol::{Reply, Request};
use crate::engine::events::{Event, Observer};
use crate::engine::executor::{InputSource, Job, Outcome, execute};
use crate::engine::registry::StageRegistry;
use crate::engine::store::{Check, LocalStore, Store};

/// Serves requests from stdin until it closes, executing each instance against the cache at
/// `cache_dir` with the kinds of `registry` (which must give every worker kind its body).
/// Replies go to what was stdout; stdout itself is pointed at stderr, so nothing a library
/// prints can corrupt the protocol.
pub fn serve(registry: &StageRegistry, cache_dir: &Path) -> anyhow::Result<()> {
    let protocol = rustix::io::dup(std::io::stdout()).context("failed to keep the reply stream")?;
    rustix::stdio::dup2_stdout(std::io::stderr()).context("failed to point stdout at stderr")?;
    let replies = Replies(Mutex::new(File::from(protocol)));
    let store = LocalStore::open(cache_dir)?;
    for line in std::io::stdin().lock().lines() {
        let line = line.context("failed to read a request")?;
        if line.trim().is_empty() {
            continue;
        }
        let request: Request =
            serde_json::from_str(&line).context("the planner sent a malformed request")?;
        let reply = match run(registry, &store, &request, &replies) {
            Outcome::Ran(_, duration_s) => Reply::Ran { duration_s },
            Outcome::Cached(_) | Outcome::Pulled(_) => Reply::Cached,
            Outcome::Failed(message) => Reply::Failed { message },
        };
        replies.send(&reply)?;
    }
    Ok(())
}

/// The reply stream, shared by the stage's progress callbacks.
struct Replies(Mutex<File>);

impl Replies {
    fn send(&self, reply: &Reply) -> anyhow::Result<()> {
        let mut line = serde_json::to_string(reply).expect("replies serialize");
        line.push('\n');
        let mut f = self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        f.write_all(line.as_bytes())
            .context("the planner stopped reading replies")
    }
}

impl Observer for Replies {
    fn on_event(&self, event: &Event<'_>) {
        let reply = match *event {
            Event::Started { .. } => Reply::Started,
            Event::Progress { done, total, .. } => Reply::Progress { done, total },
            _ => return,
        };
        // A planner that went away ends this worker at its next read.
        let _ = self.send(&reply);
    }
}

fn run(registry: &StageRegistry, store: &dyn Store, r: &Request, replies: &Replies) -> Outcome {
    let key = &r.key;
    let Some(kind) = registry.get(&key.kind) else {
        return Outcome::Failed(format!(
            "this worker does not know stage kind `{}`",
            key.kind
        ));
    };
    if kind.version != key.version {
        return Outcome::Failed(format!(
            "this worker runs version {} of `{}`, the planner keyed version {}: `pipe` and \
             `pipe-worker` come from different builds",
            kind.version, key.kind, key.version
        ));
    }
    let stage = match kind.build(key.params.clone()) {
        Ok(s) => s,
        Err(e) => {
            return Outcome::Failed(format!(
                "the params of `{}` do not build: {e:?}",
                r.instance
            ));
        }
    };
    let mut inputs = BTreeMap::new();
    for (name, list) in &r.inputs {
        let mut sources = Vec::with_capacity(list.len());
        for input in list {
            match store.check(&input.fingerprint) {
                Ok(Check::Hit(a)) => sources.push(InputSource {
                    instance: input.instance.clone(),
                    axes: input.axes.clone(),
                    fingerprint: input.fingerprint,
                    manifest: a.manifest,
                }),
                Ok(Check::Miss) => {
                    return Outcome::Failed(format!(
                        "input `{name}` (`{}`, {}) is not in the cache at {}",
                        input.instance,
                        input.fingerprint,
                        store.location()
                    ));
                }
                Ok(Check::Corrupt(why)) => {
                    return Outcome::Failed(format!(
                        "input `{name}` (`{}`) is corrupt in the cache: {why}",
                        input.instance
                    ));
                }
                Err(e) => return Outcome::Failed(format!("failed to read input `{name}`: {e}")),
            }
        }
        inputs.insert(name.clone(), sources);
    }
    let job = Job {
        name: &r.instance,
        axes: &r.axes,
        stage: stage.as_ref(),
        key: key.clone(),
        fingerprint: key.fingerprint(),
        inputs,
        threads: r.threads.max(1),
        pipeline_dir: &r.pipeline_dir,
        deps: r.deps.clone(),
    };
    execute(job, store, replies)
}
