//! `pipe plan --executor slurm`: the `sbatch` calls a run would make, without making them.
//! Job ids it cannot know are written `$J1`, `$J2`, … in the order of the calls, the
//! submission's folder `<run>`, a remote's spec `<spec-digest>`.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

use crate::backends::slurm::arrays;
use crate::backends::slurm::client::{Client, SlurmOptions, St, now_unix};
use crate::backends::slurm::queue::{self, shell_quote};
use crate::backends::slurm::state::Submitted;
use crate::backends::slurm::submit::{JobCommand, classes, ready};
use crate::engine::events::Silent;
use crate::engine::fingerprint::Digest;
use crate::engine::ledger::Ledger;
use crate::engine::pipeline::Pipeline;
use crate::engine::store::LocalStore;

/// `arg` as a shell word: bare where nothing in it needs quoting (`$J1` and `<run>` stay
/// placeholders to fill).
fn word(arg: &str) -> String {
    let bare = |c: char| c.is_ascii_alphanumeric() || "-_=:,./%+@$<>".contains(c);
    if arg.chars().all(bare) {
        arg.to_string()
    } else {
        shell_quote(arg)
    }
}

/// The sbatch command lines for the instances marked in `submit`, in the order a run
/// without `max_queued` would make them.
pub fn sbatch_lines(
    pipeline: &Pipeline,
    store: &LocalStore,
    submit: &[bool],
    slurm: &SlurmOptions,
    worker: &Path,
) -> Vec<String> {
    let mut c = Client {
        ledger: Ledger::new(pipeline, &Silent),
        pipeline,
        store,
        observer: &Silent,
        worker,
        st: submit
            .iter()
            .map(|&s| if s { St::ToRun } else { St::Done })
            .collect(),
        jobs: BTreeMap::new(),
        started: BTreeSet::new(),
        submitted_unix: now_unix(),
        remote: slurm.remote.as_ref(),
    };
    let spec = slurm.remote.as_ref().map(|_| "<spec-digest>".to_string());
    let command = JobCommand::of(&c, "<run>", slurm, spec);
    let max_array = queue::max_array_size();
    let mut arrays_of: HashMap<String, usize> = HashMap::new();
    let mut lines = Vec::new();
    let to_run: Vec<usize> = (0..submit.len()).filter(|&i| submit[i]).collect();
    let classes = classes(&c, &to_run);
    loop {
        let waiting = ready(&c, &classes);
        if waiting.is_empty() {
            return lines;
        }
        let groups = arrays::group(&waiting, |j| arrays_of.get(j).copied(), max_array);
        for g in groups {
            let job = format!("$J{}", lines.len() + 1);
            let mut args: Vec<String> = c
                .sbatch_args(&g, "<run>", slurm)
                .iter()
                .map(|a| word(a))
                .collect();
            args.push("--wrap".into());
            args.push(shell_quote(&command.line(&g)));
            lines.push(format!("sbatch --parsable {}", args.join(" ")));
            if g.is_array() {
                arrays_of.insert(job.clone(), g.elements.len());
            }
            for &(task, i) in &g.elements {
                c.st[i] = St::Queued;
                c.jobs.insert(
                    i,
                    Submitted {
                        index: i,
                        instance: pipeline.instances[i].name.clone(),
                        job: g.element_job(&job, task),
                        run: String::new(),
                        template: Digest::of(b""),
                    },
                );
            }
        }
    }
}
