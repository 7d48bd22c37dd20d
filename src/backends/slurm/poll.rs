//! Waiting on a Slurm run: one `squeue` per poll for all its jobs (less often while nothing
//! changes), submitting what is left as room frees, and taking in what ended.

use std::collections::HashMap;
use std::time::Duration;

use crate::backends::slurm::client::{Client, SlurmOptions, St};
use crate::backends::slurm::queue::{self, JobId, JobState};
use crate::backends::slurm::submit::Submission;
use crate::engine::events::Event;

/// Polls until every job has ended (with `detach`, until everything is submitted): one
/// `squeue` per poll, less often while nothing changes.
pub(super) fn poll(
    c: &mut Client<'_>,
    submission: &mut Submission,
    keep_going: bool,
    slurm: &SlurmOptions,
) {
    let most = (slurm.poll * 16)
        .min(Duration::from_secs(60))
        .max(slurm.poll);
    let mut every = slurm.poll;
    let mut failures = 0u32;
    let mut stopped = false;
    loop {
        let mut changed = !stopped && submission.submit_ready(c, keep_going, slurm);
        let waiting = c.waiting();
        if (slurm.detach || c.jobs.is_empty()) && !waiting {
            return;
        }
        if crate::process::interrupt::requested().is_some() {
            let all: Vec<JobId> = c.jobs.values().map(|s| s.job.clone()).collect();
            c.cancel(&all);
            for i in 0..c.st.len() {
                if matches!(c.st[i], St::Queued | St::ToRun) {
                    c.st[i] = St::NotRun;
                }
            }
            c.jobs.clear();
            return;
        }
        std::thread::sleep(every);
        let states = match queue::states() {
            Ok(s) => {
                failures = 0;
                s
            }
            Err(e) => {
                failures += 1;
                if failures == 1 || failures.is_multiple_of(30) {
                    c.observer.on_event(&Event::Warning {
                        message: &format!(
                            "failed to ask Slurm about the run's jobs (retrying): {e}"
                        ),
                    });
                }
                continue;
            }
        };
        changed |= observe(c, &states);
        if !keep_going && !stopped && c.st.contains(&St::Failed) {
            stopped = true;
            changed = true;
            c.stop(&states);
        }
        every = if changed {
            slurm.poll
        } else {
            every.mul_f64(1.5).min(most)
        };
    }
}

/// Takes in what the queue says of the run's jobs; whether any of them moved.
fn observe(c: &mut Client<'_>, states: &HashMap<JobId, JobState>) -> bool {
    let left: Vec<JobId> = c
        .jobs
        .values()
        .filter(|s| queue::state_of(states, &s.job).is_none())
        .map(|s| s.job.clone())
        .collect();
    let accounted = if left.is_empty() {
        HashMap::new()
    } else {
        queue::accounted(&left).unwrap_or_default()
    };
    let mut changed = false;
    let ids: Vec<usize> = c.jobs.keys().copied().collect();
    for i in ids {
        let Some(s) = c.jobs.get(&i).cloned() else {
            continue;
        };
        match queue::state_of(states, &s.job) {
            Some(st) if st.never_satisfied() => {
                changed = true;
                c.cancel(std::slice::from_ref(&s.job));
                let because = c.failed_upstream(i);
                c.jobs.remove(&i);
                match because {
                    Some(b) => c.skip(i, b),
                    None => c.fail(
                        i,
                        &format!(
                            "Slurm job {} can never start: an upstream job failed outside this run",
                            s.job
                        ),
                    ),
                }
            }
            Some(JobState::Pending(_)) => {}
            Some(JobState::Running) => {
                if c.started.insert(i) {
                    changed = true;
                    let name = c.name(i).to_string();
                    c.observer.on_event(&Event::Started { instance: &name });
                }
            }
            Some(JobState::Ended(state)) => {
                changed = true;
                c.ended(i, state);
            }
            None => {
                changed = true;
                let state = accounted
                    .get(&s.job)
                    .cloned()
                    .unwrap_or_else(|| "and left the queue".to_string());
                c.ended(i, &state);
            }
        }
    }
    changed
}
