//! The local executor: a dependency-counting ready queue, each started instance on a thread
//! of its own (plain threads, not a rayon pool: a stage that waits on a rayon pool of its
//! own — `StageContext::parallel`, a library's pool — would otherwise let the waiting worker steal the
//! next queued instance and run it nested inside its own, holding both slots and delaying
//! its completion until the stolen one ends).
//!
//! An instance becomes ready when all its inputs have results; its key is then computed
//! and the store checked inline (cached instances complete without taking a slot). Misses
//! wait for slots, the head of the longest chain still to come first ([`ReadyQueue`]): each
//! reserves `threads` of the `--jobs` slots (all of them at most) and, if it needs one, the
//! single `gpu` slot. Where the executor can fetch results from
//! elsewhere (a shared cache), a miss is first looked up there, up to its `fetch_limit` at
//! once and without a slot, and queued for a slot only if that finds nothing: a run of remote
//! hits waits on round trips in parallel, not one per slot. A failure skips its descendants; without
//! `keep_going` nothing new starts after it, though running instances finish and publish.
//! `--jobs 1` takes the same path as any other count.

use std::collections::{BTreeMap, VecDeque};
use std::sync::mpsc;
use std::time::Duration;

use crate::engine::deps::DepRun;
use crate::engine::events::{Event, Observer};
use crate::engine::executor::{Executor, InputSource, Job, Outcome};
use crate::engine::fingerprint::Fingerprint;
use crate::engine::ledger::{Executed, Found, Ledger};
use crate::engine::pipeline::Pipeline;
use crate::engine::ready::ReadyQueue;
use crate::engine::slots::{Held, Slots};
use crate::engine::store::{Artifact, Store};
use crate::engine::summary::Status;

enum State {
    Waiting(usize),
    Queued,
    Running,
    Done,
    Failed,
    Skipped,
    NotRun,
}

struct Run<'a> {
    ledger: Ledger<'a>,
    store: &'a dyn Store,
    state: Vec<State>,
    consumers: Vec<Vec<usize>>,
    queue: ReadyQueue,
    /// Misses to look up elsewhere before they queue for a slot (when the executor fetches).
    to_fetch: VecDeque<usize>,
    fetches: bool,
    stopping: bool,
}

/// What a thread of the run reports.
enum Report {
    /// Instance `i` ran (or was found) with this outcome.
    Ended(usize, Outcome),
    /// Looking `i` up elsewhere found this (`None`: compute it).
    Fetched(usize, Option<Outcome>),
}

impl<'a> Run<'a> {
    /// A run of `pipeline` against `store`: each instance waits on its inputs, and those
    /// with none are made ready (keyed, and completed inline when cached).
    fn new(
        pipeline: &'a Pipeline,
        store: &'a dyn Store,
        observer: &'a dyn Observer,
        fetches: bool,
    ) -> Self {
        let n = pipeline.instances.len();
        let mut consumers = vec![Vec::new(); n];
        let mut state = Vec::with_capacity(n);
        for (i, inst) in pipeline.instances.iter().enumerate() {
            let deps = inst.deps();
            for &d in &deps {
                consumers[d].push(i);
            }
            state.push(State::Waiting(deps.len()));
        }
        let mut run = Run {
            ledger: Ledger::new(pipeline, observer),
            store,
            state,
            queue: ReadyQueue::of(pipeline, &consumers),
            consumers,
            to_fetch: VecDeque::new(),
            fetches,
            stopping: false,
        };
        for i in 0..n {
            if matches!(run.state[i], State::Waiting(0)) {
                run.make_ready(i);
            }
        }
        run
    }

    /// Running `i` ended with `outcome`.
    fn ended(&mut self, i: usize, outcome: Outcome, keep_going: bool) {
        let (name, observer) = (self.ledger.name(i), self.ledger.observer);
        match outcome {
            Outcome::Cached(a) => {
                observer.on_event(&Event::Cached { instance: name });
                self.complete(i, a, Status::Cached, None);
            }
            Outcome::Pulled(a) => {
                observer.on_event(&Event::Cached { instance: name });
                self.complete(i, a, Status::Pulled, None);
            }
            Outcome::Ran(a, secs) => {
                observer.on_event(&Event::Finished {
                    instance: name,
                    elapsed: Duration::from_secs_f64(secs),
                });
                self.complete(i, a, Status::Ran, Some(secs));
            }
            Outcome::Failed(e) => {
                self.fail(i, &e);
                if !keep_going {
                    self.stopping = true;
                }
            }
        }
    }

    /// Nothing runs any more: what never started did not run.
    fn finish(self) -> Executed {
        let not_run: Vec<_> = (0..self.state.len())
            .filter(|&i| {
                matches!(
                    self.state[i],
                    State::Waiting(_) | State::Queued | State::NotRun
                )
            })
            .map(|i| (i, Status::NotRun))
            .collect();
        self.ledger.finish(not_run)
    }

    /// `i` has a result: record it and wake its consumers.
    fn complete(&mut self, i: usize, artifact: Artifact, status: Status, duration: Option<f64>) {
        self.ledger.complete(i, artifact, status, duration);
        self.completed(i);
    }

    fn completed(&mut self, i: usize) {
        self.state[i] = State::Done;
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
        self.ledger.key(i).expect("inputs are done");
        match self.ledger.look_up(i, self.store) {
            Found::Cached => self.completed(i),
            Found::Missing if self.fetches => {
                self.state[i] = State::Queued;
                self.to_fetch.push_back(i);
            }
            Found::Missing => {
                self.state[i] = State::Queued;
                self.queue.insert(i);
            }
            Found::Unreadable(e) => self.fail(i, &e),
        }
    }

    fn fail(&mut self, i: usize, error: &str) {
        self.state[i] = State::Failed;
        self.ledger.fail(i, error);
        for d in self.ledger.pipeline.descendants(i) {
            if matches!(self.state[d], State::Waiting(_) | State::Queued) {
                self.queue.remove(d);
                self.state[d] = State::Skipped;
                self.ledger.skip(d, i);
            }
        }
    }

    /// The verified results bound to `i`'s inputs (laid out privately once it runs).
    fn inputs_of(&self, i: usize) -> BTreeMap<String, Vec<InputSource>> {
        let pipeline = self.ledger.pipeline;
        let inst = &pipeline.instances[i];
        let mut inputs = BTreeMap::new();
        for (name, binding) in &inst.inputs {
            let mut list = Vec::with_capacity(binding.instances.len());
            for &u in &binding.instances {
                let a = self.ledger.artifacts[u].as_ref().expect("input done");
                list.push(InputSource {
                    instance: pipeline.instances[u].name.clone(),
                    axes: pipeline.instances[u].axes.clone(),
                    fingerprint: a.record.fingerprint,
                    manifest: a.manifest.clone(),
                });
            }
            inputs.insert(name.clone(), list);
        }
        inputs
    }
}

impl<'a> Run<'a> {
    /// The job that runs instance `i`, its inputs done, on `slots` of the run's slots.
    fn job(&self, pipeline: &'a Pipeline, i: usize, slots: usize) -> Job<'a> {
        let inst = &pipeline.instances[i];
        let key = self.ledger.keys[i].as_ref().expect("keyed when ready");
        Job {
            name: &inst.name,
            axes: &inst.axes,
            stage: inst.stage_impl.as_ref(),
            key: key.clone(),
            fingerprint: self.ledger.fingerprint(i),
            inputs: self.inputs_of(i),
            // A worker's bytes depend on its thread count (it joins the key), so it runs
            // with the threads it declares even where `--jobs` is fewer.
            threads: if inst.stage_impl.runs_in() == crate::engine::RunsIn::Worker {
                inst.resources.threads.max(1)
            } else {
                slots
            },
            pipeline_dir: &pipeline.dir,
            deps: DepRun::of(&inst.file_deps),
        }
    }
}

/// Runs every instance of `pipeline` that is not cached.
pub(crate) fn execute_pipeline(
    pipeline: &Pipeline,
    executor: &dyn Executor,
    store: &dyn Store,
    observer: &dyn Observer,
    jobs: usize,
    keep_going: bool,
) -> Executed {
    let fetch_limit = executor.fetch_limit();
    let mut run = Run::new(pipeline, store, observer, fetch_limit > 0);
    let (tx, rx) = mpsc::channel::<Report>();
    let mut flight = InFlight {
        slots: Slots::new(jobs),
        held: BTreeMap::new(),
        fetching: 0,
    };
    // Fetches go to `fetch_limit` threads kept for the run (a thread per lookup would cost
    // more than a local lookup does).
    let (to_fetchers, fetches) = mpsc::channel::<(usize, &str, Fingerprint)>();
    let fetches = std::sync::Mutex::new(fetches);
    std::thread::scope(|scope| {
        for k in 0..fetch_limit {
            let (fetches, tx) = (&fetches, tx.clone());
            std::thread::Builder::new()
                .name(format!("pipe-fetch-{k}"))
                .spawn_scoped(scope, move || {
                    loop {
                        let next = fetches.lock().expect("the fetch queue").recv();
                        let Ok((i, name, fp)) = next else { return };
                        let found = executor.fetch(name, &fp, observer);
                        let _ = tx.send(Report::Fetched(i, found));
                    }
                })
                .expect("a fetch thread");
        }
        loop {
            if crate::process::interrupt::requested().is_some() {
                run.stopping = true;
            }
            while !run.stopping && flight.fetching < fetch_limit {
                let Some(i) = run.to_fetch.pop_front() else {
                    break;
                };
                flight.fetching += 1;
                run.state[i] = State::Running;
                let job = (i, run.ledger.name(i), run.ledger.fingerprint(i));
                to_fetchers.send(job).expect("fetch threads wait for work");
            }
            flight.start_ready(&mut run, pipeline, |i, job| {
                let tx = tx.clone();
                std::thread::Builder::new()
                    .name(format!("pipe-worker-{i}"))
                    .spawn_scoped(scope, move || {
                        let outcome = executor.execute(job, store, observer);
                        let _ = tx.send(Report::Ended(i, outcome));
                    })
                    .expect("a worker thread");
            });
            if flight.held.is_empty() && flight.fetching == 0 {
                break;
            }
            flight.take(&mut run, rx.recv().expect("workers report"), keep_going);
        }
        drop(to_fetchers);
    });
    run.finish()
}

/// What a run has in flight: its slots, what each running instance holds of them, and the
/// lookups being fetched.
struct InFlight {
    slots: Slots,
    held: BTreeMap<usize, Held>,
    fetching: usize,
}

impl InFlight {
    /// Starts what fits, in the queue's order (the longest chains first), each through
    /// `spawn`. Every instance needs a slot, so the scan ends when none is free: a completion
    /// costs what it starts, not the queue length.
    fn start_ready<'a>(
        &mut self,
        run: &mut Run<'a>,
        pipeline: &'a Pipeline,
        mut spawn: impl FnMut(usize, Job<'a>),
    ) {
        let mut after = None;
        while !run.stopping && self.slots.any_free() {
            let Some((i, held)) = self
                .slots
                .admit_next(&mut run.queue, after, |i| pipeline.instances[i].resources)
            else {
                break;
            };
            after = Some(i);
            self.held.insert(i, held);
            run.state[i] = State::Running;
            spawn(i, run.job(pipeline, i, Slots::slots_of(held)));
        }
    }

    /// Takes in what a fetch or an instance reported.
    fn take(&mut self, run: &mut Run<'_>, report: Report, keep_going: bool) {
        match report {
            Report::Fetched(i, Some(outcome)) => {
                self.fetching -= 1;
                run.ended(i, outcome, keep_going);
            }
            Report::Fetched(i, None) => {
                self.fetching -= 1;
                run.state[i] = State::Queued;
                run.queue.insert(i);
            }
            Report::Ended(i, outcome) => {
                let held = self.held.remove(&i).expect("held slots");
                self.slots.release(held);
                run.ended(i, outcome, keep_going);
            }
        }
    }
}
