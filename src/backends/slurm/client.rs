//! The client of a Slurm run: plan against the cache, submit the instances that are not
//! cached (as arrays, after their upstream jobs: [`submit`]), then poll the queue and the
//! cache until every job has ended, submitting the rest as room frees, and reporting the
//! same [`Event`]s as a local run.
//!
//! The cache is the only channel between jobs and the one source of truth: a job succeeded
//! when its result is in the cache under the key the client computes, whatever the queue
//! says. A failure cancels the jobs downstream of it (whether or not the cluster sets
//! `kill_invalid_depend`); without `--keep-going` it also cancels every job still pending.

use crate::backends::slurm::arrays::{self, Group};
use crate::backends::slurm::on_remote::NodeRemote;
use crate::backends::slurm::poll::poll;
use crate::backends::slurm::submit::begin;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::PathBuf;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use crate::backends::slurm::queue::{self, JobId, JobState};
use crate::backends::slurm::state::{self, Submitted};
use crate::engine::events::{Event, Observer};
use crate::engine::fingerprint::Fingerprint;
use crate::engine::ledger::{Executed, Found, Ledger};
use crate::engine::pipeline::Pipeline;
use crate::engine::store::{Artifact, Check, LocalStore, Store};
use crate::engine::summary::Status;

/// How to hand a run to Slurm.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    /// The `pipe` program a job runs (`pipe __slurm-job …`); nodes must reach it at this path.
    pub program: PathBuf,
    /// The `pipe-worker` jobs start, when not the client's (`[slurm] pipe`'s, beside it).
    pub worker: Option<PathBuf>,
    /// Return once everything is submitted (`pipe status` shows the rest).
    pub detach: bool,
    /// How often to ask the queue.
    pub poll: Duration,
    /// `sbatch` options for every job (from the command line), after the pipeline's own.
    pub sbatch: Vec<String>,
    /// The most of this run's jobs (array elements count) pending or running at once.
    pub max_queued: Option<usize>,
    /// The remote the nodes share instead of the cache (`--remote` with `--executor slurm`).
    pub remote: Option<NodeRemote>,
    /// `[slurm] node_cache`, for [`NodeRemote::node_cache`].
    pub node_cache: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum St {
    Done,
    /// Submitted (or adopted) and not yet over.
    Queued,
    Failed,
    Skipped(usize),
    NotRun,
    /// Not submitted yet.
    ToRun,
}

pub(super) struct Client<'a> {
    pub(super) ledger: Ledger<'a>,
    pub(super) pipeline: &'a Pipeline,
    pub(super) store: &'a LocalStore,
    pub(super) observer: &'a dyn Observer,
    /// The `pipe-worker` the jobs start.
    pub(super) worker: &'a std::path::Path,
    pub(super) st: Vec<St>,
    pub(super) jobs: BTreeMap<usize, Submitted>,
    pub(super) started: BTreeSet<usize>,
    pub(super) submitted_unix: u64,
    /// The remote the nodes share, if they do not share the cache.
    pub(super) remote: Option<&'a NodeRemote>,
}

/// The slice of a job's log worth showing with its failure.
pub(super) fn tail(text: &str, lines: usize) -> String {
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

/// A job name Slurm shows in `squeue`: the instance's name, with anything unusual replaced.
pub(super) fn job_name(instance: &str) -> String {
    let clean: String = instance
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_.-=,:[]".contains(c) {
                c
            } else {
                '_'
            }
        })
        .take(120)
        .collect();
    format!("pipe:{clean}")
}

/// `--time` as Slurm reads it: `D-HH:MM:SS`.
pub(super) fn slurm_time(secs: u64) -> String {
    let (d, r) = (secs / 86_400, secs % 86_400);
    format!("{d}-{:02}:{:02}:{:02}", r / 3600, r % 3600 / 60, r % 60)
}

impl Client<'_> {
    /// Whether instances are left to submit.
    pub(super) fn waiting(&self) -> bool {
        self.st.contains(&St::ToRun)
    }

    pub(super) fn name(&self, i: usize) -> &str {
        &self.pipeline.instances[i].name
    }

    pub(super) fn key(&mut self, i: usize) -> Option<Fingerprint> {
        self.ledger.key(i)
    }

    pub(super) fn complete(&mut self, i: usize, a: Artifact, status: Status) {
        self.st[i] = St::Done;
        let duration = (status == Status::Ran).then_some(a.record.duration_s);
        self.ledger.complete(i, a, status, duration);
    }

    /// Fails `i` and cancels (or never submits) everything downstream of it.
    pub(super) fn fail(&mut self, i: usize, error: &str) {
        self.st[i] = St::Failed;
        self.jobs.remove(&i);
        self.ledger.fail(i, error);
        let mut cancel = Vec::new();
        for d in self.pipeline.descendants(i) {
            if matches!(self.st[d], St::Queued | St::ToRun) {
                if let Some(s) = self.jobs.remove(&d) {
                    cancel.push(s.job);
                }
                self.skip(d, i);
            }
        }
        self.cancel(&cancel);
    }

    pub(super) fn skip(&mut self, d: usize, because: usize) {
        self.st[d] = St::Skipped(because);
        self.ledger.skip(d, because);
    }

    pub(super) fn cancel(&self, jobs: &[JobId]) {
        if let Err(e) = queue::cancel(jobs) {
            self.observer.on_event(&Event::Warning {
                message: &format!("failed to cancel jobs {}: {e}", jobs.join(",")),
            });
        }
    }

    /// Stops starting anything new: cancels every job still pending (running ones finish),
    /// and submits nothing more.
    pub(super) fn stop(&mut self, states: &HashMap<JobId, JobState>) {
        let mut cancel = Vec::new();
        for i in 0..self.st.len() {
            let pending = match self.jobs.get(&i) {
                Some(s) => !matches!(queue::state_of(states, &s.job), Some(JobState::Running)),
                None => self.st[i] == St::ToRun,
            };
            if pending && matches!(self.st[i], St::Queued | St::ToRun) {
                if let Some(s) = self.jobs.remove(&i) {
                    cancel.push(s.job);
                }
                self.st[i] = St::NotRun;
            }
        }
        self.cancel(&cancel);
    }

    /// The failed upstream that made `i`'s dependency unsatisfiable.
    pub(super) fn failed_upstream(&self, i: usize) -> Option<usize> {
        let mut seen = BTreeSet::new();
        let mut stack = self.pipeline.instances[i].deps();
        while let Some(u) = stack.pop() {
            if !seen.insert(u) {
                continue;
            }
            match self.st[u] {
                St::Failed => return Some(u),
                St::Skipped(b) => return Some(b),
                _ => stack.extend(self.pipeline.instances[u].deps()),
            }
        }
        None
    }

    /// `i`'s job left the queue (`state` as the queue or accounting last said): its result
    /// is in the cache or it failed.
    pub(super) fn ended(&mut self, i: usize, state: &str) {
        let Some(s) = self.jobs.get(&i).cloned() else {
            return;
        };
        if let Some(b) = self.failed_upstream(i) {
            self.jobs.remove(&i);
            self.skip(i, b);
            return;
        }
        if let Some(fp) = self.key(i) {
            match self.check(&fp) {
                Ok(Check::Hit(a)) => {
                    self.jobs.remove(&i);
                    let ran = a.record.started_unix + 1 >= self.submitted_unix;
                    let name = self.name(i).to_string();
                    if ran {
                        if self.started.insert(i) {
                            self.observer.on_event(&Event::Started { instance: &name });
                        }
                        self.observer.on_event(&Event::Finished {
                            instance: &name,
                            elapsed: Duration::from_secs_f64(a.record.duration_s.max(0.0)),
                        });
                    } else {
                        self.observer.on_event(&Event::Cached { instance: &name });
                    }
                    self.complete(i, *a, if ran { Status::Ran } else { Status::Cached });
                    return;
                }
                Ok(Check::Corrupt(why)) => {
                    let e = format!("Slurm job {} left a corrupt result: {why}", s.job);
                    return self.fail(i, &e);
                }
                Ok(Check::Miss) | Err(_) => {}
            }
        }
        let (log, place) = match self.remote {
            Some(r) => (r.log_on_node(&s.job), "on the remote"),
            None => (state::log_path(self.store, &s), "in the cache"),
        };
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let mut message = format!(
            "Slurm job {} ended {state} without a result {place} (its log: {}{})",
            s.job,
            log.display(),
            if self.remote.is_some() {
                " on the node that ran it"
            } else {
                ""
            }
        );
        if !text.trim().is_empty() {
            message.push_str("\nlast lines of the job's log:\n");
            message.push_str(&tail(&text, 25));
        }
        self.fail(i, &message);
    }

    /// Looks `fp` up in the cache, then (nodes sharing a remote) on the remote, pulling it.
    fn check(&self, fp: &Fingerprint) -> Result<Check, String> {
        match self.store.check(fp).map_err(|e| e.to_string())? {
            Check::Miss => match self.remote {
                Some(r) => Ok(r
                    .fetch(self.store, fp)?
                    .map_or(Check::Miss, |a| Check::Hit(Box::new(a)))),
                None => Ok(Check::Miss),
            },
            found => Ok(found),
        }
    }

    /// What `i`'s job asks of the cluster, apart from what each job differs in: its
    /// resources and its stage's `slurm:` options.
    fn wishes(&self, i: usize) -> Vec<String> {
        let inst = &self.pipeline.instances[i];
        let res = inst.resources;
        let mut args = vec![format!("--cpus-per-task={}", res.threads.max(1))];
        if res.gpu {
            args.push("--gres=gpu:1".to_string());
        }
        if let Some(mb) = res.memory_mb {
            args.push(format!("--mem={mb}M"));
        }
        if let Some(s) = res.time_s {
            args.push(format!("--time={}", slurm_time(s)));
        }
        args.extend(self.pipeline.stages[inst.stage].slurm.sbatch_args());
        args
    }

    /// Instances of one class can share a job script (one array).
    pub(super) fn class(&self, i: usize) -> String {
        let stage = self.pipeline.instances[i].stage;
        format!("{stage}\0{}", self.wishes(i).join("\0"))
    }

    /// The `sbatch` options of group `g` of submission `run`.
    pub(super) fn sbatch_args(&self, g: &Group, run: &str, slurm: &SlurmOptions) -> Vec<String> {
        let first = g.elements[0].1;
        let inst = &self.pipeline.instances[first];
        let logs = state::logs_dir(self.store, run);
        let (name, log) = if g.is_array() {
            let stage = &self.pipeline.stages[inst.stage].id;
            (stage.as_str(), logs.join("%A_%a.log"))
        } else {
            (inst.name.as_str(), logs.join("%j.log"))
        };
        // Nodes sharing a remote write their logs on the node (`NodeRemote::job_line`).
        let log = if self.remote.is_some() {
            "/dev/null".into()
        } else {
            log
        };
        let mut args = vec![
            format!("--job-name={}", job_name(name)),
            format!("--output={}", log.display()),
            format!("--chdir={}", self.pipeline.dir.display()),
            "--kill-on-invalid-dep=yes".to_string(),
        ];
        if g.is_array() {
            args.push(format!("--array={}", arrays::task_list(&g.elements)));
        }
        if let Some(d) = g.after.dependency() {
            args.push(format!("--dependency={d}"));
        }
        args.extend(self.wishes(first));
        args.extend(slurm.sbatch.iter().cloned());
        args
    }
}

pub(super) fn now_unix() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// Runs `pipeline` on Slurm against the cache `store` (which the nodes must see at the same
/// path). `worker` is the `pipe-worker` the jobs use.
pub(crate) fn execute_pipeline(
    pipeline: &Pipeline,
    store: &LocalStore,
    observer: &dyn Observer,
    keep_going: bool,
    worker: &std::path::Path,
    slurm: &SlurmOptions,
) -> Executed {
    let n = pipeline.instances.len();
    let mut c = Client {
        ledger: Ledger::new(pipeline, observer),
        pipeline,
        store,
        observer,
        worker,
        st: vec![St::ToRun; n],
        jobs: BTreeMap::new(),
        started: BTreeSet::new(),
        submitted_unix: now_unix(),
        remote: slurm.remote.as_ref(),
    };
    // What the cache (or the remote the nodes share) already holds.
    for i in 0..n {
        let Some(fp) = c.key(i) else {
            continue;
        };
        match c.ledger.look_up(i, store) {
            Found::Cached => c.st[i] = St::Done,
            Found::Missing => pull_before(&mut c, i, &fp),
            Found::Unreadable(e) => c.fail(i, &e),
        }
    }
    let to_run: Vec<usize> = (0..n).filter(|&i| c.st[i] == St::ToRun).collect();
    if !to_run.is_empty()
        && let Some(mut submission) = begin(&mut c, &to_run, worker, slurm)
    {
        submission.submit_ready(&mut c, keep_going, slurm);
        let detached = slurm.detach && !c.waiting();
        if !detached || crate::process::interrupt::requested().is_some() {
            poll(&mut c, &mut submission, keep_going, slurm);
        }
    }
    let status = if slurm.detach {
        Status::Submitted
    } else {
        Status::NotRun
    };
    let queued: Vec<_> = (0..n)
        .filter(|&i| c.st[i] == St::Queued)
        .map(|i| (i, status))
        .collect();
    c.ledger.finish(queued)
}

/// With nodes sharing a remote: takes `i`'s result from it when it has one.
fn pull_before(c: &mut Client<'_>, i: usize, fp: &Fingerprint) {
    let Some(remote) = c.remote else {
        return;
    };
    match remote.fetch(c.store, fp) {
        Ok(Some(a)) => {
            let name = c.name(i).to_string();
            c.observer.on_event(&Event::Cached { instance: &name });
            c.complete(i, a, Status::Pulled);
        }
        Ok(None) => {}
        Err(e) => c.observer.on_event(&Event::Warning {
            message: &format!("failed to pull `{}` from the remote: {e}", c.name(i)),
        }),
    }
}
