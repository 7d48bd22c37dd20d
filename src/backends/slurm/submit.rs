//! Handing a run's uncached instances to Slurm: one job each in dependency order, adopting the
//! jobs of an earlier submission still queued for the same keys, with their upstream jobs as
//! `afterok` dependencies.

use crate::backends::slurm::client::*;
use crate::backends::slurm::queue::{self, JobId, JobState, shell_quote};
use crate::backends::slurm::spec::{Spec, SpecInstance, SpecKey};
use crate::backends::slurm::state::{self, RunDir, Submitted, template_digest};
use crate::engine::events::Event;
use crate::engine::fingerprint::Digest;
use crate::engine::instance_key::KeyTemplate;
use std::collections::{BTreeMap, BTreeSet, HashMap};

pub(super) fn submit(
    c: &mut Client<'_>,
    to_run: &[usize],
    keep_going: bool,
    worker: &std::path::Path,
    slurm: &SlurmOptions,
) {
    build_worker(c, to_run, worker);
    let pipeline = c.pipeline;
    let templates: BTreeMap<usize, KeyTemplate> = to_run
        .iter()
        .map(|&i| (i, KeyTemplate::of(pipeline, i)))
        .collect();
    let spec = spec_of(c, &templates);
    let (previous, states) = still_queued(c);
    let mut run = match RunDir::create(c.store, &pipeline.file, &spec) {
        Ok(r) => r,
        Err(e) => {
            for &i in to_run {
                if c.st[i] == St::ToRun {
                    c.fail(i, &format!("failed to record the submission: {e}"));
                }
            }
            return;
        }
    };
    let command = JobCommand::of(c, &run.id, worker, slurm);
    let mut adopted = BTreeSet::new();
    for &i in to_run {
        if crate::process::interrupt::requested().is_some() {
            // What was submitted is cancelled by the poll that follows; the rest never is.
            break;
        }
        if c.st[i] != St::ToRun {
            continue;
        }
        let digest = template_digest(&templates[&i]);
        let upstream: Vec<usize> = pipeline.instances[i]
            .deps()
            .into_iter()
            .filter(|u| c.jobs.contains_key(u))
            .collect();
        let adoptable = previous
            .get(&i)
            .filter(|s| s.template == digest && still_active(&states, s))
            .filter(|_| upstream.iter().all(|u| adopted.contains(u)));
        let submitted = if let Some(s) = adoptable {
            adopted.insert(i);
            s.clone()
        } else {
            match sbatch_one(c, i, &run.id, &upstream, digest, &command, slurm) {
                Ok(s) => s,
                Err(e) => {
                    c.fail(i, &format!("failed to submit it: {e}"));
                    if !keep_going {
                        c.stop(&HashMap::new());
                        return;
                    }
                    continue;
                }
            }
        };
        if let Err(e) = run.record(&submitted) {
            c.observer.on_event(&Event::Warning { message: &e });
        }
        c.st[i] = St::Queued;
        c.jobs.insert(i, submitted);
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
    states
        .get(&s.job)
        .is_some_and(|st| st.active() && !st.never_satisfied())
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

/// Jobs of the latest submission still in the queue under the same key are adopted, not
/// submitted twice (a client killed mid-run, then rerun): those jobs, and the queue's states.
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

/// One `sbatch` of instance `i` after the jobs of `upstream`.
/// What every job of submission `run` executes, but its instance number: `pipe __slurm-job`
/// on the frozen spec, and the worker it starts.
struct JobCommand {
    prefix: String,
    worker_env: String,
}

impl JobCommand {
    fn of(c: &Client<'_>, run: &str, worker: &std::path::Path, slurm: &SlurmOptions) -> Self {
        JobCommand {
            prefix: format!(
                "exec {} --cache {} {} {}",
                shell_quote(&slurm.program.display().to_string()),
                shell_quote(&c.store.cache_dir().display().to_string()),
                crate::backends::slurm::node::ARG,
                shell_quote(&state::spec_path(c.store, run).display().to_string()),
            ),
            worker_env: worker.display().to_string(),
        }
    }
}

fn sbatch_one(
    c: &Client<'_>,
    i: usize,
    run: &str,
    upstream: &[usize],
    template: Digest,
    command: &JobCommand,
    slurm: &SlurmOptions,
) -> Result<Submitted, String> {
    let deps: Vec<JobId> = upstream.iter().map(|u| c.jobs[u].job.clone()).collect();
    let args = c.sbatch_args(i, run, &deps, slurm);
    let job = queue::submit(
        &args,
        &format!("{} {i}", command.prefix),
        &[(crate::backends::worker::PROGRAM_ENV, &command.worker_env)],
    )
    .map_err(|e| e.to_string())?;
    Ok(Submitted {
        index: i,
        instance: c.pipeline.instances[i].name.clone(),
        job,
        run: run.to_string(),
        template,
    })
}
