//! Talking to Slurm through its commands: `sbatch --parsable` to submit, `squeue` to poll,
//! `sacct` (where accounting exists) for jobs that left the queue, `scancel` to cancel.
//! Every argument is passed as one argv entry; only the job's own command line goes through
//! a shell (`--wrap`), and every path in it is quoted.

use std::collections::HashMap;
use std::process::{Command, Output};

/// A Slurm job id as `sbatch --parsable` prints it (without a cluster suffix).
pub(crate) type JobId = String;

/// Where a job stands, as far as the queue says.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum JobState {
    /// Waiting; with Slurm's reason (`Dependency`, `Resources`, `DependencyNeverSatisfied`, …).
    Pending(String),
    /// Running (or completing).
    Running,
    /// Over, in this state (`COMPLETED`, `FAILED`, `CANCELLED`, `TIMEOUT`, …).
    Ended(String),
}

impl JobState {
    /// Reads one `squeue -o '%i|%T|%r'` state and reason.
    pub(crate) fn parse(state: &str, reason: &str) -> JobState {
        match state {
            "PENDING" | "REQUEUED" | "REQUEUE_HOLD" | "REQUEUE_FED" | "SUSPENDED"
            | "RESV_DEL_HOLD" => JobState::Pending(reason.to_string()),
            "RUNNING" | "CONFIGURING" | "COMPLETING" | "STAGE_OUT" | "SIGNALING" | "RESIZING" => {
                JobState::Running
            }
            other => JobState::Ended(other.to_string()),
        }
    }

    /// Whether it is still in the queue.
    pub(crate) fn active(&self) -> bool {
        !matches!(self, JobState::Ended(_))
    }

    /// Whether Slurm says its dependency can never be satisfied (an upstream failed).
    pub(crate) fn never_satisfied(&self) -> bool {
        matches!(self, JobState::Pending(r) if r.contains("DependencyNeverSatisfied"))
    }
}

/// A Slurm command that failed.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// It could not be started.
    #[error(
        "failed to run `{command}`: {source} (is Slurm installed and on PATH? `bash scripts/slurm/up.sh` starts a local one)"
    )]
    Spawn {
        /// The command.
        command: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// It ran and said no.
    #[error("`{command}` failed ({status}): {stderr}")]
    Refused {
        /// The command.
        command: String,
        /// Its exit status.
        status: String,
        /// What it printed on stderr.
        stderr: String,
    },
}

fn run(mut cmd: Command) -> Result<Output, SlurmError> {
    let name = cmd.get_program().to_string_lossy().into_owned();
    let out = cmd.output().map_err(|source| SlurmError::Spawn {
        command: name.clone(),
        source,
    })?;
    if out.status.success() {
        Ok(out)
    } else {
        Err(SlurmError::Refused {
            command: name,
            status: out.status.to_string(),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        })
    }
}

impl SlurmError {
    /// Whether Slurm refused for a limit or a passing state (a per-user or QOS submission
    /// limit, a full job table, a busy controller): the same submission can succeed later.
    pub(crate) fn is_passing(&self) -> bool {
        const PASSING: [&str; 8] = [
            "job submit limit",
            "MaxSubmitJob",
            "MaxJobCount",
            "temporarily unavailable",
            "temporarily unable",
            "Socket timed out",
            "Unable to contact slurm controller",
            "queue full",
        ];
        matches!(self, SlurmError::Refused { stderr, .. }
            if PASSING.iter().any(|p| stderr.to_lowercase().contains(&p.to_lowercase())))
    }
}

/// The cluster's `MaxArraySize` (an array's task numbers stay below it); Slurm's default,
/// 1001, when `scontrol` does not say.
pub(crate) fn max_array_size() -> u32 {
    let mut cmd = Command::new("scontrol");
    cmd.args(["show", "config"]);
    run(cmd)
        .ok()
        .and_then(|out| parse_max_array_size(&String::from_utf8_lossy(&out.stdout)))
        .unwrap_or(1001)
}

fn parse_max_array_size(config: &str) -> Option<u32> {
    config.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == "MaxArraySize").then(|| v.trim().parse().ok())?
    })
}

/// Quotes `text` for a POSIX shell.
pub(crate) fn shell_quote(text: &str) -> String {
    format!("'{}'", text.replace('\'', r"'\''"))
}

/// Submits one job: `sbatch --parsable ARGS --wrap COMMAND`, with `env` added to the
/// environment it exports.
pub(crate) fn submit(
    args: &[String],
    command: &str,
    env: &[(&str, &str)],
) -> Result<JobId, SlurmError> {
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable").args(args).arg("--wrap").arg(command);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = run(cmd)?;
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text
        .trim()
        .split(';')
        .next()
        .unwrap_or_default()
        .to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit() || c == '_') {
        return Err(SlurmError::Refused {
            command: "sbatch".into(),
            status: "ok".into(),
            stderr: format!("printed no job id: `{}`", text.trim()),
        });
    }
    Ok(id)
}

/// The states of this user's jobs in the queue (ended ones stay listed for `MinJobAge`).
pub(crate) fn states() -> Result<HashMap<JobId, JobState>, SlurmError> {
    let mut cmd = Command::new("squeue");
    // `--array`: one line per element of an array (`123_4`), pending ones too.
    cmd.args([
        "--noheader",
        "--me",
        "--array",
        "--states=all",
        "--format=%i|%T|%r",
    ]);
    let out = run(cmd)?;
    Ok(parse_squeue(&String::from_utf8_lossy(&out.stdout)))
}

/// Where job `id` stands in `states`: its own line, or for an element of an array (`123_4`)
/// that has none, the array's (an array cancelled before any element started is one line).
pub(crate) fn state_of<'a>(states: &'a HashMap<JobId, JobState>, id: &str) -> Option<&'a JobState> {
    states.get(id).or_else(|| states.get(id.split_once('_')?.0))
}

pub(crate) fn parse_squeue(text: &str) -> HashMap<JobId, JobState> {
    text.lines()
        .filter_map(|line| {
            let mut f = line.trim().splitn(3, '|');
            let (id, state, reason) = (f.next()?, f.next()?, f.next().unwrap_or(""));
            Some((id.to_string(), JobState::parse(state, reason)))
        })
        .collect()
}

/// What accounting knows of jobs that left the queue, when there is accounting (`None`
/// when `sacct` cannot tell).
pub(crate) fn accounted(ids: &[JobId]) -> Option<HashMap<JobId, String>> {
    if ids.is_empty() {
        return Some(HashMap::new());
    }
    let mut cmd = Command::new("sacct");
    cmd.args([
        "--noheader",
        "--parsable2",
        "--allocations",
        "--format=JobID,State,ExitCode",
    ])
    .arg(format!("--jobs={}", ids.join(",")));
    let out = run(cmd).ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    Some(
        text.lines()
            .filter_map(|l| {
                let mut f = l.split('|');
                let (id, state, code) = (f.next()?, f.next()?, f.next().unwrap_or(""));
                Some((id.to_string(), format!("{state} (exit {code})")))
            })
            .collect(),
    )
}

/// Cancels `ids` (a job that already ended is not an error).
pub(crate) fn cancel(ids: &[JobId]) -> Result<(), SlurmError> {
    if ids.is_empty() {
        return Ok(());
    }
    for chunk in ids.chunks(500) {
        let mut cmd = Command::new("scancel");
        cmd.args(chunk);
        match run(cmd) {
            Ok(_) => {}
            Err(SlurmError::Refused { stderr, .. }) if stderr.contains("Invalid job id") => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squeue_lines_become_states() {
        let s = parse_squeue(
            "12|PENDING|Dependency\n13|PENDING|DependencyNeverSatisfied\n14|RUNNING|None\n15|COMPLETED|None\n16|FAILED|NonZeroExitCode\n17|COMPLETING|None\n",
        );
        assert_eq!(s["12"], JobState::Pending("Dependency".into()));
        assert!(s["13"].never_satisfied() && s["13"].active());
        assert!(!s["12"].never_satisfied());
        assert_eq!(s["14"], JobState::Running);
        assert_eq!(s["15"], JobState::Ended("COMPLETED".into()));
        assert!(!s["16"].active());
        assert_eq!(s["17"], JobState::Running);
    }

    #[test]
    fn limits_and_busy_controllers_pass_and_bad_jobs_do_not() {
        let refused = |stderr: &str| SlurmError::Refused {
            command: "sbatch".into(),
            status: "exit status: 1".into(),
            stderr: stderr.into(),
        };
        assert!(refused("sbatch: error: QOSMaxSubmitJobPerUserLimit\nsbatch: error: Batch job submission failed: Job violates accounting/QOS policy (job submit limit, user's size and/or time limits)").is_passing());
        assert!(
            refused("sbatch: error: Batch job submission failed: Resource temporarily unavailable")
                .is_passing()
        );
        assert!(
            !refused(
                "sbatch: error: Batch job submission failed: Invalid partition name specified"
            )
            .is_passing()
        );
        assert_eq!(
            parse_max_array_size("MaxArraySize            = 1001\nMaxJobCount = 10000\n"),
            Some(1001)
        );
        assert_eq!(parse_max_array_size("MaxJobCount = 10000\n"), None);
    }

    #[test]
    fn quoting_survives_quotes_and_spaces() {
        assert_eq!(shell_quote("/a b/it's"), r"'/a b/it'\''s'");
    }
}
