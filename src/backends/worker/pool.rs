//! The planner's side: persistent `pipe-worker` processes, one per concurrently running
//! worker instance, each fed one [`Request`] at a time.

use std::io::{BufRead as _, BufReader, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::Mutex;

use crate::backends::worker::protocol::{InputRef, Reply, Request};
use crate::engine::events::{Event, Observer};
use crate::engine::executor::{Job, Outcome};
use crate::engine::store::{Check, Store};
use crate::process::interrupt;

/// Workers started for one run, idle ones kept for the next instance.
pub(crate) struct WorkerPool {
    program: PathBuf,
    cache: PathBuf,
    idle: Mutex<Vec<Worker>>,
}

/// One running `pipe-worker serve`.
struct Worker {
    child: Child,
    requests: Option<ChildStdin>,
    replies: BufReader<ChildStdout>,
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Closing its stdin ends an idle worker; one abandoned mid-instance is killed.
        drop(self.requests.take());
        if !matches!(self.child.try_wait(), Ok(Some(_))) {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
        interrupt::forget_group(self.child.id());
    }
}

impl WorkerPool {
    /// A pool starting `program serve --cache <cache>` on demand.
    pub(crate) fn new(program: PathBuf, cache: &Path) -> Self {
        WorkerPool {
            program,
            cache: cache.to_path_buf(),
            idle: Mutex::new(Vec::new()),
        }
    }

    /// Executes `job` in a worker: its result is committed to `store` by the worker, and
    /// read back from it here.
    pub(crate) fn execute(
        &self,
        job: Job<'_>,
        store: &dyn Store,
        observer: &dyn Observer,
    ) -> Outcome {
        let request = Request {
            instance: job.name.to_string(),
            axes: job.axes.clone(),
            key: job.key.clone(),
            inputs: job
                .inputs
                .iter()
                .map(|(name, list)| {
                    let refs = list
                        .iter()
                        .map(|s| InputRef {
                            instance: s.instance.clone(),
                            axes: s.axes.clone(),
                            fingerprint: s.fingerprint,
                        })
                        .collect();
                    (name.clone(), refs)
                })
                .collect(),
            threads: job.threads,
            pipeline_dir: job.pipeline_dir.to_path_buf(),
            deps: job.deps.clone(),
        };
        let mut worker = match self.take(observer) {
            Ok(w) => w,
            Err(e) => return Outcome::Failed(e),
        };
        let reply = match worker.exchange(&request, observer) {
            Ok(reply) => {
                self.put(worker);
                reply
            }
            Err(e) => {
                let status = worker.end();
                let message = format!(
                    "the worker running it ({}) {e}{status}",
                    self.program.display()
                );
                return Outcome::Failed(match interrupt::requested() {
                    Some(_) => format!("interrupted: {message}"),
                    None => message,
                });
            }
        };
        match reply {
            Reply::Ran { duration_s } => match committed(store, &job) {
                Ok(a) => Outcome::Ran(a, duration_s),
                Err(e) => Outcome::Failed(e),
            },
            Reply::Cached => match committed(store, &job) {
                Ok(a) => Outcome::Cached(a),
                Err(e) => Outcome::Failed(e),
            },
            Reply::Failed { message } => Outcome::Failed(message),
            Reply::Started | Reply::Progress { .. } => {
                unreachable!("exchange returns a final reply")
            }
        }
    }

    fn take(&self, observer: &dyn Observer) -> Result<Worker, String> {
        let idle = self
            .idle
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .pop();
        match idle {
            Some(w) => Ok(w),
            None => self.start(observer),
        }
    }

    fn put(&self, worker: Worker) {
        self.idle
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .push(worker);
    }

    fn start(&self, observer: &dyn Observer) -> Result<Worker, String> {
        super::ensure(&self.program, |message| {
            observer.on_event(&Event::Warning { message });
        })?;
        let isa = crate::engine::isa_pin::effective()?;
        let mut cmd = Command::new(&self.program);
        crate::engine::isa_pin::pin(&mut cmd, isa);
        cmd.arg("serve")
            .arg("--cache")
            .arg(&self.cache)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        let mut child = interrupt::spawn_in_group(cmd, true).map_err(|e| {
            format!(
                "failed to start the worker `{}`: {e}",
                self.program.display()
            )
        })?;
        let requests = child.stdin.take().expect("piped stdin");
        let replies = BufReader::new(child.stdout.take().expect("piped stdout"));
        Ok(Worker {
            child,
            requests: Some(requests),
            replies,
        })
    }
}

impl Worker {
    /// Sends `request`, forwards progress, and returns the final reply. An error means
    /// the worker is unusable (it died or spoke out of protocol).
    fn exchange(&mut self, request: &Request, observer: &dyn Observer) -> Result<Reply, String> {
        let mut line = serde_json::to_string(request).expect("requests serialize");
        line.push('\n');
        let stdin = self.requests.as_mut().expect("open until dropped");
        stdin
            .write_all(line.as_bytes())
            .and_then(|()| stdin.flush())
            .map_err(|e| format!("did not take the request: {e}"))?;
        let name = request.instance.as_str();
        let mut buf = String::new();
        loop {
            buf.clear();
            match self.replies.read_line(&mut buf) {
                Ok(0) => return Err("ended before answering".to_string()),
                Ok(_) => {}
                Err(e) => return Err(format!("could not be read: {e}")),
            }
            let reply: Reply = serde_json::from_str(buf.trim_end())
                .map_err(|e| format!("answered out of protocol ({e}): {}", buf.trim_end()))?;
            match reply {
                Reply::Started => observer.on_event(&Event::Started { instance: name }),
                Reply::Progress { done, total } => observer.on_event(&Event::Progress {
                    instance: name,
                    done,
                    total,
                }),
                last => return Ok(last),
            }
        }
    }

    /// Ends a worker that failed the protocol; says how it exited.
    fn end(mut self) -> String {
        drop(self.requests.take());
        let _ = self.child.kill();
        match self.child.wait() {
            Ok(s) => format!(" ({s})"),
            Err(_) => String::new(),
        }
    }
}

/// The result a worker committed, read back (and verified) from the store.
fn committed(store: &dyn Store, job: &Job<'_>) -> Result<crate::engine::store::Artifact, String> {
    match store.check(&job.fingerprint) {
        Ok(Check::Hit(a)) => Ok(*a),
        Ok(Check::Miss) => Err(format!(
            "the worker reported a result for {} that is not in the cache at {}",
            job.fingerprint,
            store.location()
        )),
        Ok(Check::Corrupt(why)) => Err(format!(
            "the worker's result is corrupt in the cache: {why}"
        )),
        Err(e) => Err(format!("failed to read the worker's result: {e}")),
    }
}
