//! Handing a run's uncached instances to Slurm: in dependency order, the instances of a stage
//! that wait on the same upstream jobs as one `sbatch --array` ([`arrays`](super::arrays)),
//! adopting the jobs of an earlier submission still queued for the same keys; never more of
//! this run's jobs in the queue than `max_queued` (the rest go out as earlier ones end); a
//! submission the cluster refuses for a limit is tried again later, smaller, with backoff.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::time::{Duration, Instant};

use crate::backends::slurm::arrays::{self, Group, JobRef, Ready};
use crate::backends::slurm::client::*;
use crate::backends::slurm::on_remote::NodeRemote;
use crate::backends::slurm::queue::{self, JobId, JobState};
use crate::backends::slurm::spec::{Spec, SpecInstance, SpecKey};
use crate::backends::slurm::state::{self, RunDir, Submitted, template_digest};
use crate::engine::events::Event;
use crate::engine::fingerprint::Digest;
use crate::engine::instance_key::KeyTemplate;

/// The longest wait between two tries of a refused submission.
const MOST_BACKOFF: Duration = Duration::from_secs(60);

/// A submission in progress: what is left to submit lives in the client's states (`ToRun`).
pub(super) struct Submission {
    run: RunDir,
    command: JobCommand,
    templates: BTreeMap<usize, Digest>,
    /// The cluster's `MaxArraySize`.
    max_array: u32,
    /// Each instance's [`Client::class`], worked out once.
    classes: HashMap<usize, String>,
    /// The elements of each array job of this run.
    arrays: HashMap<JobId, usize>,
    /// Elements per `sbatch`, halved by each refusal for a limit and doubled by each success.
    cap: usize,
    /// After a refusal: when to try again, and the wait that got there.
    retry: Option<(Instant, Duration)>,
    refusals: u32,
}

/// Builds the worker, freezes the spec, records the submission and adopts the jobs of an
/// earlier one; `None` when nothing can be submitted (the instances failed, saying why).
pub(super) fn begin(
    c: &mut Client<'_>,
    to_run: &[usize],
    worker: &std::path::Path,
    slurm: &SlurmOptions,
) -> Option<Submission> {
    build_worker(c, to_run, worker);
    let pipeline = c.pipeline;
    let templates: BTreeMap<usize, KeyTemplate> = to_run
        .iter()
        .map(|&i| (i, KeyTemplate::of(pipeline, i)))
        .collect();
    let spec = spec_of(c, &templates);
    // Read before this submission becomes the latest.
    let earlier = still_queued(c);
    let mut run = match RunDir::create(c.store, &pipeline.file, &spec) {
        Ok(r) => r,
        Err(e) => return fail_all(c, to_run, &format!("failed to record the submission: {e}")),
    };
    let templates = templates
        .iter()
        .map(|(&i, t)| (i, template_digest(t)))
        .collect();
    let shared = match &slurm.remote {
        Some(r) => {
            let file = state::spec_path(c.store, &run.id);
            if let Err(e) = r.share(c.store, &spec, &file, &run.spec_digest) {
                return fail_all(c, to_run, &e);
            }
            Some(run.spec_digest.to_hex())
        }
        None => None,
    };
    adopt(c, to_run, &templates, earlier, &mut run);
    Some(Submission {
        command: JobCommand::of(c, &run.id, slurm, shared),
        run,
        templates,
        max_array: queue::max_array_size(),
        classes: classes(c, to_run),
        arrays: HashMap::new(),
        cap: usize::MAX,
        retry: None,
        refusals: 0,
    })
}

/// Fails every instance of `to_run` not yet submitted: nothing of the submission can go out.
fn fail_all(c: &mut Client<'_>, to_run: &[usize], why: &str) -> Option<Submission> {
    for &i in to_run {
        if c.st[i] == St::ToRun {
            c.fail(i, why);
        }
    }
    None
}

/// Jobs of the latest submission still queued under the same keys are waited on, not
/// submitted twice (a client killed mid-run, then rerun).
fn adopt(
    c: &mut Client<'_>,
    to_run: &[usize],
    templates: &BTreeMap<usize, Digest>,
    (previous, states): (HashMap<usize, Submitted>, HashMap<JobId, JobState>),
    run: &mut RunDir,
) {
    let mut adopted = BTreeSet::new();
    for &i in to_run {
        if c.st[i] != St::ToRun {
            continue;
        }
        let upstream_adopted = c.pipeline.instances[i]
            .deps()
            .into_iter()
            .all(|u| c.st[u] == St::Done || adopted.contains(&u));
        let Some(s) = previous.get(&i).filter(|s| {
            s.template == templates[&i] && still_active(&states, s) && upstream_adopted
        }) else {
            continue;
        };
        adopted.insert(i);
        if let Err(e) = run.record(s) {
            c.observer.on_event(&Event::Warning { message: &e });
        }
        c.st[i] = St::Queued;
        c.jobs.insert(i, s.clone());
    }
    if !adopted.is_empty() {
        c.observer.on_event(&Event::Warning {
            message: &format!(
                "{} job(s) of an earlier submission were still queued under the same keys; waiting for them instead of submitting them again",
                adopted.len()
            ),
        });
    }
}

impl Submission {
    /// Submits what can go out now: every instance whose upstream jobs exist, within
    /// `max_queued`. Whether anything went out or failed.
    pub(super) fn submit_ready(
        &mut self,
        c: &mut Client<'_>,
        keep_going: bool,
        slurm: &SlurmOptions,
    ) -> bool {
        if self.retry.is_some_and(|(at, _)| Instant::now() < at) {
            return false;
        }
        let mut changed = false;
        loop {
            let room = slurm
                .max_queued
                .map_or(usize::MAX, |n| n.saturating_sub(c.jobs.len()));
            if room == 0 || crate::process::interrupt::requested().is_some() {
                return changed;
            }
            let ready = ready(c, &self.classes);
            if ready.is_empty() {
                return changed;
            }
            let tasks_of = |job: &JobId| self.arrays.get(job).copied();
            let groups = arrays::group(&ready, tasks_of, self.max_array);
            let mut room = room;
            for mut g in groups {
                while !g.elements.is_empty() && room > 0 {
                    let part = g.split_off_front(room.min(self.cap));
                    match self.sbatch(c, &part, slurm) {
                        Ok(n) => room -= n,
                        Err(Refusal::Passing) => return true,
                        Err(Refusal::Failed) if !keep_going => {
                            c.stop(&HashMap::new());
                            return true;
                        }
                        Err(Refusal::Failed) => {}
                    }
                    changed = true;
                }
                if room == 0 {
                    break;
                }
            }
        }
    }

    /// One `sbatch` of `g`: the elements submitted, or why none was.
    fn sbatch(
        &mut self,
        c: &mut Client<'_>,
        g: &Group,
        slurm: &SlurmOptions,
    ) -> Result<usize, Refusal> {
        let args = c.sbatch_args(g, &self.run.id, slurm);
        let job = match queue::submit(
            &args,
            &self.command.line(g),
            &[(
                crate::backends::worker::PROGRAM_ENV,
                &self.command.worker_env,
            )],
        ) {
            Ok(job) => job,
            Err(e) if e.is_passing() => {
                self.refused(c, g, &e.to_string());
                return Err(Refusal::Passing);
            }
            Err(e) => {
                for &(_, i) in &g.elements {
                    if c.st[i] == St::ToRun {
                        c.fail(i, &format!("failed to submit it: {e}"));
                    }
                }
                return Err(Refusal::Failed);
            }
        };
        self.retry = None;
        self.refusals = 0;
        self.cap = self.cap.saturating_mul(2);
        if g.is_array() {
            self.arrays.insert(job.clone(), g.elements.len());
        }
        for &(task, i) in &g.elements {
            let submitted = Submitted {
                index: i,
                instance: c.name(i).to_string(),
                job: g.element_job(&job, task),
                run: self.run.id.clone(),
                template: self.templates[&i],
            };
            if let Err(e) = self.run.record(&submitted) {
                c.observer.on_event(&Event::Warning { message: &e });
            }
            c.st[i] = St::Queued;
            c.jobs.insert(i, submitted);
        }
        Ok(g.elements.len())
    }

    /// Slurm refused `g` for a limit: try again later with half as many elements.
    fn refused(&mut self, c: &Client<'_>, g: &Group, why: &str) {
        let wait = self
            .retry
            .map_or(Duration::from_secs(1), |(_, w)| (w * 2).min(MOST_BACKOFF));
        self.retry = Some((Instant::now() + wait, wait));
        self.cap = (g.elements.len() / 2).max(1);
        self.refusals += 1;
        if self.refusals == 1 || self.refusals.is_multiple_of(10) {
            let first = why.lines().last().unwrap_or(why);
            c.observer.on_event(&Event::Warning {
                message: &format!(
                    "Slurm refused {} job(s) for now ({first}); {} of this run's are queued; trying again in {}s, {} at a time",
                    g.elements.len(),
                    c.jobs.len(),
                    wait.as_secs(),
                    self.cap
                ),
            });
        }
    }
}

/// The [`Client::class`] of each of `instances`.
pub(super) fn classes(c: &Client<'_>, instances: &[usize]) -> HashMap<usize, String> {
    instances.iter().map(|&i| (i, c.class(i))).collect()
}

/// The instances to submit whose upstream instances are all done or queued.
pub(super) fn ready(c: &Client<'_>, classes: &HashMap<usize, String>) -> Vec<Ready> {
    let pipeline = c.pipeline;
    (0..c.st.len())
        .filter(|&i| c.st[i] == St::ToRun)
        .filter_map(|i| {
            let deps = pipeline.instances[i].deps();
            let mut upstream = Vec::new();
            for u in deps {
                match c.st[u] {
                    St::Done => {}
                    St::Queued => upstream.push(JobRef::parse(&c.jobs.get(&u)?.job)),
                    _ => return None,
                }
            }
            Some(Ready {
                index: i,
                class: classes[&i].clone(),
                upstream,
            })
        })
        .collect()
}

/// Why an `sbatch` sent nothing.
enum Refusal {
    /// A limit: the same can go out later.
    Passing,
    /// The jobs cannot go out; their instances failed.
    Failed,
}

/// Builds the worker once when an instance to run needs it; a failed build fails exactly
/// those instances.
fn build_worker(c: &mut Client<'_>, to_run: &[usize], worker: &std::path::Path) {
    let pipeline = c.pipeline;
    let in_worker =
        |i: usize| pipeline.instances[i].stage_impl.runs_in() == crate::engine::RunsIn::Worker;
    if !to_run.iter().any(|&i| in_worker(i)) {
        return;
    }
    let built = crate::backends::worker::ensure(worker, |message| {
        c.observer.on_event(&Event::Warning { message });
    });
    if let Err(e) = built {
        for &i in to_run {
            if in_worker(i) && c.st[i] == St::ToRun {
                c.fail(i, &e);
            }
        }
    }
}

/// Whether an earlier submission's job is still queued or running and can still start.
fn still_active(states: &HashMap<JobId, JobState>, s: &Submitted) -> bool {
    queue::state_of(states, &s.job).is_some_and(|st| st.active() && !st.never_satisfied())
}

/// What a submission freezes for its jobs: each instance to run with its key template, and
/// the cached upstreams they read by fingerprint.
fn spec_of(c: &Client<'_>, templates: &BTreeMap<usize, KeyTemplate>) -> Spec {
    let pipeline = c.pipeline;
    let mut spec = Spec {
        pipeline: pipeline.file.display().to_string(),
        pipeline_dir: pipeline.dir.clone(),
        instances: BTreeMap::new(),
    };
    for (&i, t) in templates {
        let inst = &pipeline.instances[i];
        spec.instances.insert(
            i,
            SpecInstance {
                name: inst.name.clone(),
                axes: inst.axes.clone(),
                threads: inst.resources.threads.max(1),
                key: SpecKey::Template(t.clone()),
                deps: crate::engine::deps::DepRun::of(&inst.file_deps),
            },
        );
        for u in inst.deps() {
            if let Some(fp) = c.ledger.results[u]
                .fingerprint
                .filter(|_| c.st[u] == St::Done)
            {
                spec.instances.entry(u).or_insert_with(|| SpecInstance {
                    name: pipeline.instances[u].name.clone(),
                    axes: pipeline.instances[u].axes.clone(),
                    threads: 1,
                    key: SpecKey::Cached(fp),
                    deps: Default::default(),
                });
            }
        }
    }
    spec
}

/// The latest submission's jobs for instances of this pipeline, and the queue's states.
fn still_queued(c: &Client<'_>) -> (HashMap<usize, Submitted>, HashMap<JobId, JobState>) {
    let pipeline = c.pipeline;
    let previous: HashMap<usize, Submitted> = state::latest(c.store, &pipeline.file)
        .into_iter()
        .filter(|s| {
            s.index < pipeline.instances.len() && pipeline.instances[s.index].name == s.instance
        })
        .map(|s| (s.index, s))
        .collect();
    let states = if previous.is_empty() {
        HashMap::new()
    } else {
        queue::states().unwrap_or_default()
    };
    (previous, states)
}

/// What every job of a submission executes: `pipe __slurm-job` on the frozen spec with its
/// instance (or, in an array, the elements' instances), and the worker it starts.
pub(super) struct JobCommand {
    how: How,
    worker_env: String,
}

/// Where the jobs find the spec and the cache.
enum How {
    /// `exec pipe --cache DIR __slurm-job SPEC`, all on the shared filesystem.
    Shared(String),
    /// The spec (by its digest) and results on the remote, the cache on the node.
    Remote(NodeRemote, String, String),
}

impl JobCommand {
    pub(super) fn of(
        c: &Client<'_>,
        run: &str,
        slurm: &SlurmOptions,
        shared: Option<String>,
    ) -> Self {
        let program = slurm.program.display().to_string();
        let how = match (&slurm.remote, shared) {
            (Some(r), Some(digest)) => How::Remote(r.clone(), program, digest),
            _ => How::Shared(format!(
                "exec {} --cache {} {} {}",
                queue::shell_quote(&program),
                queue::shell_quote(&c.store.cache_dir().display().to_string()),
                crate::backends::slurm::node::ARG,
                queue::shell_quote(&state::spec_path(c.store, run).display().to_string()),
            )),
        };
        JobCommand {
            how,
            worker_env: slurm
                .worker
                .as_deref()
                .unwrap_or(c.worker)
                .display()
                .to_string(),
        }
    }

    /// The command of `g`'s job.
    pub(super) fn line(&self, g: &Group) -> String {
        let which = if g.is_array() {
            format!("--elements {}", arrays::element_list(&g.elements))
        } else {
            g.elements[0].1.to_string()
        };
        match &self.how {
            How::Shared(prefix) => format!("{prefix} {which}"),
            How::Remote(r, program, digest) => r.job_line(program, digest, &which),
        }
    }
}
