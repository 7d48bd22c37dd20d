//! The local executor: a dependency-counting ready queue, each started instance on a thread
//! of its own (plain threads, not a rayon pool: a stage that waits on a rayon pool of its
//! own — `StageContext::parallel`, a library's pool — would otherwise let the waiting worker steal the
//! next queued instance and run it nested inside its own, holding both slots and delaying
//! its completion until the stolen one ends).
//!
//! An instance becomes ready when all its inputs have results; its key is then computed
//! and the store checked inline (cached instances complete without taking a slot). Misses
//! wait for slots: each reserves `threads` of the `--jobs` slots (all of them at most) and,
//! if it needs one, the single `gpu` slot. A failure skips its descendants; without
//! `keep_going` nothing new starts after it, though running instances finish and publish.
//! `--jobs 1` takes the same path as any other count.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use crate::engine::deps::DepRun;
use crate::engine::events::{Event, Observer};
use crate::engine::executor::{Executor, InputSource, Job, Outcome};
use crate::engine::fingerprint::{Digest, Fingerprint, KeyComponents};
use crate::engine::instance_key::instance_key;
use crate::engine::pipeline::Pipeline;
use crate::engine::store::{Artifact, Check, Store};
use crate::engine::summary::{InstanceResult, RunSummary, Status};

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Thread slots (`--jobs`).
    pub jobs: usize,
    /// Keep starting independent instances after a failure.
    pub keep_going: bool,
    /// The `pipe-worker` program that runs the kinds needing libtorch
    /// ([`worker::program`](crate::engine::worker::program) by default).
    pub worker: PathBuf,
    /// Where instances execute.
    pub executor: ExecutorChoice,
    /// A shared cache to pull from (and push to), for local runs.
    pub remote: Option<std::sync::Arc<crate::engine::remote::RemoteSettings>>,
}

/// Where a run's instances execute.
#[derive(Clone, Debug, Default)]
pub enum ExecutorChoice {
    /// On this machine, `jobs` thread slots at a time.
    #[default]
    Local,
    /// As Slurm jobs (the cache must be on a filesystem the nodes share).
    Slurm(crate::engine::slurm::SlurmOptions),
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            jobs: std::thread::available_parallelism().map_or(1, usize::from),
            keep_going: false,
            worker: crate::engine::worker::program(),
            executor: ExecutorChoice::Local,
            remote: None,
        }
    }
}

enum State {
    Waiting(usize),
    Queued,
    Running,
    Done,
    Failed,
    Skipped(usize),
    NotRun,
}

/// What a run leaves besides its summary: each instance's key, for the journal.
pub(crate) struct Executed {
    pub(crate) summary: RunSummary,
    pub(crate) keys: Vec<Option<KeyComponents>>,
    pub(crate) artifacts: Vec<Option<Artifact>>,
}

struct Run<'a> {
    pipeline: &'a Pipeline,
    store: &'a dyn Store,
    observer: &'a dyn Observer,
    state: Vec<State>,
    consumers: Vec<Vec<usize>>,
    keys: Vec<Option<KeyComponents>>,
    fingerprints: Vec<Option<Fingerprint>>,
    outputs: Vec<Option<Digest>>,
    artifacts: Vec<Option<Artifact>>,
    results: Vec<InstanceResult>,
    queue: BTreeSet<usize>,
    stopping: bool,
}

impl Run<'_> {
    fn result(&mut self, i: usize) -> &mut InstanceResult {
        &mut self.results[i]
    }

    /// `i` has a result: record it and wake its consumers.
    fn complete(&mut self, i: usize, artifact: Artifact, status: Status, duration: Option<f64>) {
        self.state[i] = State::Done;
        self.outputs[i] = Some(artifact.record.outputs);
        let r = self.result(i);
        r.status = status;
        r.outputs = Some(artifact.record.outputs);
        r.duration_s = duration;
        self.artifacts[i] = Some(artifact);
        let mut ready = Vec::new();
        for &c in &self.consumers[i] {
            if let State::Waiting(n) = &mut self.state[c] {
                *n -= 1;
                if *n == 0 {
                    ready.push(c);
                }
            }
        }
        for c in ready {
            self.make_ready(c);
        }
    }

    /// All inputs of `i` have results: key it, and complete it inline when cached.
    fn make_ready(&mut self, i: usize) {
        if self.stopping {
            self.state[i] = State::NotRun;
            return;
        }
        let key = instance_key(self.pipeline, i, &self.outputs).expect("inputs are done");
        let fp = key.fingerprint();
        self.keys[i] = Some(key);
        self.fingerprints[i] = Some(fp);
        self.results[i].fingerprint = Some(fp);
        let name = &self.pipeline.instances[i].name;
        match self.store.check(&fp) {
            Ok(Check::Hit(a)) => {
                self.observer.on_event(&Event::Cached { instance: name });
                self.complete(i, *a, Status::Cached, None);
            }
            Ok(Check::Miss) => {
                self.state[i] = State::Queued;
                self.queue.insert(i);
            }
            Ok(Check::Corrupt(why)) => {
                let message =
                    format!("cached result of `{name}` is corrupt ({why}); recomputing it");
                self.observer
                    .on_event(&Event::Warning { message: &message });
                self.state[i] = State::Queued;
                self.queue.insert(i);
            }
            Err(e) => self.fail(i, &format!("failed to read the cache: {e}")),
        }
    }

    fn fail(&mut self, i: usize, error: &str) {
        self.state[i] = State::Failed;
        let name = self.pipeline.instances[i].name.clone();
        self.observer.on_event(&Event::Failed {
            instance: &name,
            error,
        });
        let r = self.result(i);
        r.status = Status::Failed;
        r.error = Some(error.to_string());
        for d in self.pipeline.descendants(i) {
            if matches!(self.state[d], State::Waiting(_) | State::Queued) {
                self.queue.remove(&d);
                self.state[d] = State::Skipped(i);
                let dn = &self.pipeline.instances[d].name;
                self.observer.on_event(&Event::Skipped {
                    instance: dn,
                    because: &name,
                });
            }
        }
    }

    /// The verified results bound to `i`'s inputs (laid out privately once it runs).
    fn inputs_of(&self, i: usize) -> BTreeMap<String, Vec<InputSource>> {
        let inst = &self.pipeline.instances[i];
        let mut inputs = BTreeMap::new();
        for (name, binding) in &inst.inputs {
            let mut list = Vec::with_capacity(binding.instances.len());
            for &u in &binding.instances {
                let a = self.artifacts[u].as_ref().expect("input done");
                list.push(InputSource {
                    instance: self.pipeline.instances[u].name.clone(),
                    axes: self.pipeline.instances[u].axes.clone(),
                    fingerprint: a.record.fingerprint,
                    manifest: a.manifest.clone(),
                });
            }
            inputs.insert(name.clone(), list);
        }
        inputs
    }
}

/// Runs every instance of `pipeline` that is not cached.
pub(crate) fn execute_pipeline(
    pipeline: &Pipeline,
    executor: &dyn Executor,
    store: &dyn Store,
    observer: &dyn Observer,
    options: RunOptions,
) -> Executed {
    let clock = Instant::now();
    let n = pipeline.instances.len();
    let jobs = options.jobs.max(1);
    let mut consumers = vec![Vec::new(); n];
    let mut state = Vec::with_capacity(n);
    for (i, inst) in pipeline.instances.iter().enumerate() {
        let deps = inst.deps();
        for &d in &deps {
            consumers[d].push(i);
        }
        state.push(State::Waiting(deps.len()));
    }
    let results = InstanceResult::not_run(pipeline);
    let mut run = Run {
        pipeline,
        store,
        observer,
        state,
        consumers,
        keys: vec![None; n],
        fingerprints: vec![None; n],
        outputs: vec![None; n],
        artifacts: vec![None; n],
        results,
        queue: BTreeSet::new(),
        stopping: false,
    };
    observer.on_event(&Event::Planned { total: n });
    for i in 0..n {
        if matches!(run.state[i], State::Waiting(0)) {
            run.make_ready(i);
        }
    }

    let (tx, rx) = mpsc::channel::<(usize, Outcome)>();
    let mut free_slots = jobs;
    let mut gpu_free = true;
    let mut running = 0usize;
    let mut held: BTreeMap<usize, (usize, bool)> = BTreeMap::new();

    std::thread::scope(|scope| {
        loop {
            if crate::engine::interrupt::requested().is_some() {
                run.stopping = true;
            }
            // Start what fits, in dependency order. Every instance needs a slot, so the scan
            // ends when none is free: a completion costs what it starts, not the queue length.
            let mut after = None;
            while !run.stopping && free_slots > 0 {
                let next = match after {
                    None => run.queue.first().copied(),
                    Some(a) => run.queue.range(a + 1..).next().copied(),
                };
                let Some(i) = next else { break };
                after = Some(i);
                let res = pipeline.instances[i].resources;
                let need = res.threads.clamp(1, jobs);
                if need > free_slots || (res.gpu && !gpu_free) {
                    continue;
                }
                run.queue.remove(&i);
                let inputs = run.inputs_of(i);
                free_slots -= need;
                if res.gpu {
                    gpu_free = false;
                }
                held.insert(i, (need, res.gpu));
                running += 1;
                run.state[i] = State::Running;
                let inst = &pipeline.instances[i];
                let job = Job {
                    name: &inst.name,
                    axes: &inst.axes,
                    stage: inst.stage_impl.as_ref(),
                    key: run.keys[i].clone().expect("keyed when ready"),
                    fingerprint: run.fingerprints[i].expect("keyed when ready"),
                    inputs,
                    threads: need,
                    pipeline_dir: &pipeline.dir,
                    deps: DepRun::of(&inst.file_deps),
                };
                let tx = tx.clone();
                std::thread::Builder::new()
                    .name(format!("pipe-worker-{i}"))
                    .spawn_scoped(scope, move || {
                        let outcome = executor.execute(job, store, observer);
                        let _ = tx.send((i, outcome));
                    })
                    .expect("a worker thread");
            }
            if running == 0 {
                break;
            }
            let (i, outcome) = rx.recv().expect("workers report");
            running -= 1;
            let (need, gpu) = held.remove(&i).expect("held slots");
            free_slots += need;
            if gpu {
                gpu_free = true;
            }
            let name = pipeline.instances[i].name.clone();
            match outcome {
                Outcome::Cached(a) => {
                    observer.on_event(&Event::Cached { instance: &name });
                    run.complete(i, a, Status::Cached, None);
                }
                Outcome::Ran(a, secs) => {
                    observer.on_event(&Event::Finished {
                        instance: &name,
                        elapsed: Duration::from_secs_f64(secs),
                    });
                    run.complete(i, a, Status::Ran, Some(secs));
                }
                Outcome::Failed(e) => {
                    run.fail(i, &e);
                    if !options.keep_going {
                        run.stopping = true;
                    }
                }
            }
        }
    });

    for i in 0..n {
        match run.state[i] {
            State::Skipped(because) => {
                run.results[i].status = Status::Skipped;
                run.results[i].skipped_because = Some(pipeline.instances[because].name.clone());
            }
            State::Waiting(_) | State::Queued | State::NotRun => {
                run.results[i].status = Status::NotRun;
            }
            State::Running | State::Done | State::Failed => {}
        }
    }
    Executed {
        summary: RunSummary::new(
            pipeline.file.display().to_string(),
            run.results,
            clock.elapsed().as_secs_f64(),
        ),
        keys: run.keys,
        artifacts: run.artifacts,
    }
}
