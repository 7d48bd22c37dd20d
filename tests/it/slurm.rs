//! `pipe run --executor slurm` on the real single-node Slurm that `scripts/slurm/up.sh`
//! starts (`scripts/test` brings it up and sets `PIPE_TEST_SLURM=1`, which makes these tests
//! mandatory; without it and without `SLURM_CONF` they say they are skipped).

use std::collections::BTreeSet;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::support::{Ran, TestProject, files_under, finish, pendulum_quick, sh};

/// Whether a Slurm cluster is there to test against.
pub(crate) fn slurm() -> bool {
    let up = std::env::var_os("SLURM_CONF").is_some();
    assert!(
        up || std::env::var_os("PIPE_TEST_SLURM").is_none(),
        "PIPE_TEST_SLURM is set but SLURM_CONF is not: `eval \"$(bash scripts/slurm/up.sh)\"`"
    );
    if !up {
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "skipped: no Slurm (SLURM_CONF is unset; scripts/test brings one up)"
        );
    }
    up
}

pub(crate) fn on_slurm(p: &TestProject, args: &[&str]) -> Command {
    let mut c = p.command(args);
    c.env("PIPE_SLURM_POLL_S", "0.2");
    c
}

fn run_slurm(p: &TestProject, name: &str, extra: &[&str]) -> Ran {
    let file = format!("pipelines/{name}.yaml");
    let mut args = vec!["run", file.as_str(), "--json", "--executor", "slurm"];
    args.extend_from_slice(extra);
    finish(on_slurm(p, &args).output().unwrap())
}

/// Every job line of every submission of the project, as (run, instance, job).
pub(crate) fn submissions(p: &TestProject) -> Vec<(String, String, String)> {
    let mut out = Vec::new();
    for dir in p.cache_entries("slurm") {
        let Ok(text) = std::fs::read_to_string(dir.join("jobs.jsonl")) else {
            continue;
        };
        let run = dir.file_name().unwrap().to_string_lossy().into_owned();
        for line in text.lines() {
            let v: Value = serde_json::from_str(line).unwrap();
            out.push((
                run.clone(),
                v["instance"].as_str().unwrap().to_string(),
                v["job"].as_str().unwrap().to_string(),
            ));
        }
    }
    out
}

/// Field `field` of `job` as `scontrol` shows it (for an element of an array that has no
/// record of its own — the array was cancelled before it started — the array's).
pub(crate) fn job_field(job: &str, field: &str) -> String {
    let own = job_field_of(job, field);
    match job.split_once('_') {
        Some((array, _)) if own.is_empty() => job_field_of(array, field),
        _ => own,
    }
}

fn job_field_of(job: &str, field: &str) -> String {
    let out = Command::new("scontrol")
        .args(["show", "job", "-o", job])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    text.split_whitespace()
        .find_map(|kv| kv.strip_prefix(&format!("{field}=")))
        .unwrap_or_default()
        .to_string()
}

/// `reports/<name>/` of the local run and of the Slurm run hold the same files, byte for byte.
pub(crate) fn assert_same_reports(local: &TestProject, cluster: &TestProject, name: &str) {
    let report = |p: &TestProject| files_under(&p.path().join("reports").join(name));
    let (a, b) = (report(local), report(cluster));
    assert!(
        a.len() >= 4,
        "{:?}",
        a.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    assert_eq!(
        a.iter().map(|f| &f.0).collect::<Vec<_>>(),
        b.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for (x, y) in a.iter().zip(&b) {
        assert!(
            x.1 == y.1,
            "{} differs between the local and the Slurm run",
            x.0
        );
    }
}

#[test]
fn pendulum_quick_on_slurm_writes_the_local_reports_and_a_rerun_submits_nothing() {
    if !slurm() {
        return;
    }
    let text = pendulum_quick();
    let local = TestProject::new();
    local.pipeline("pendulum-quick", &text);
    let cluster = TestProject::new();
    cluster.pipeline("pendulum-quick", &text);
    std::thread::scope(|s| {
        s.spawn(|| local.run("pendulum-quick", &["--jobs", "2"]).success());
        let first = run_slurm(&cluster, "pendulum-quick", &[]).success();
        assert_eq!(first.ran().len(), 37, "{}", first.stderr);
    });
    assert_same_reports(&local, &cluster, "pendulum-quick");
    let jobs = submissions(&cluster).len();
    assert_eq!(jobs, 37);
    let again = run_slurm(&cluster, "pendulum-quick", &[]).success();
    assert!(again.ran().is_empty());
    assert_eq!(again.summary()["counts"]["cached"], 37);
    assert_eq!(
        submissions(&cluster).len(),
        jobs,
        "a cached rerun submitted jobs"
    );
}

const BRANCHES: &str = r#"version: 1
slurm: { partition: debug }
stages:
  bad:
    kind: command
    params: { argv: SHBAD, outputs: [x] }
  after_bad:
    kind: command
    inputs: { x: bad }
    params: { argv: SHCOPY, outputs: [x] }
  last:
    kind: command
    inputs: { x: after_bad }
    params: { argv: SHCOPY, outputs: [x] }
  good:
    kind: command
    resources: { memory: 300M, time: 5m }
    params: { argv: SHGOOD, outputs: [x] }
  after_good:
    kind: command
    inputs: { x: good }
    params: { argv: SHCOPY, outputs: [x] }
"#;

fn branches() -> String {
    BRANCHES
        .replace("SHBAD", &sh("echo boom from bad >&2; exit 3"))
        .replace("SHCOPY", &sh("cp {inputs.x}/x {out}/x"))
        .replace("SHGOOD", &sh("sleep 1; echo good > {out}/x"))
}

#[test]
fn a_failed_job_cancels_what_reads_it_and_independent_jobs_complete() {
    if !slurm() {
        return;
    }
    let p = TestProject::new();
    p.pipeline("branches", &branches());
    let r = run_slurm(&p, "branches", &["--keep-going"]);
    assert_eq!(r.code, 4, "{}", r.stderr);
    assert_eq!(r.with_status("failed"), ["bad"]);
    assert_eq!(r.with_status("skipped"), ["after_bad", "last"]);
    assert_eq!(r.ran(), ["after_good", "good"]);
    let s = r.summary();
    let bad = &s["instances"][0];
    assert!(
        bad["error"].as_str().unwrap().contains("boom from bad"),
        "{bad}"
    );
    // The skipped instances' jobs were cancelled, not left pending.
    let jobs = submissions(&p);
    assert_eq!(jobs.len(), 5);
    for (_, instance, job) in &jobs {
        let state = job_field(job, "JobState");
        match instance.as_str() {
            "after_bad" | "last" => assert_eq!(state, "CANCELLED", "{instance}"),
            "bad" => assert_eq!(state, "FAILED"),
            _ => assert_eq!(state, "COMPLETED", "{instance}"),
        }
        assert_eq!(job_field(job, "Partition"), "debug");
    }
    let good = jobs.iter().find(|j| j.1 == "good").unwrap();
    assert_eq!(job_field(&good.2, "TimeLimit"), "00:05:00");
    assert_eq!(job_field(&good.2, "MinMemoryNode"), "300M");
    // `pipe show` finds the failure's log.
    let show = p
        .pipe(&["show", "pipelines/branches.yaml", "bad"])
        .success();
    assert!(show.stdout.contains("boom from bad"), "{}", show.stdout);
    // Without --keep-going the rerun stops at the failure again; nothing else reruns.
    let again = run_slurm(&p, "branches", &[]);
    assert_eq!(again.code, 4);
    assert_eq!(again.summary()["counts"]["cached"], 2);
    // gc keeps the latest submission (its spec, jobs and logs), not the one before.
    let runs = |p: &TestProject| -> Vec<String> {
        p.cache_entries("slurm")
            .iter()
            .map(|d| d.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    };
    let before = runs(&p);
    assert_eq!(before.len(), 3, "{before:?}");
    p.pipe(&["cache", "gc"]).success();
    let after = runs(&p);
    assert_eq!(
        after,
        [before[1].clone(), "latest".to_string()],
        "{before:?}"
    );
    let show = p
        .pipe(&["show", "pipelines/branches.yaml", "bad"])
        .success();
    assert!(show.stdout.contains("Slurm job"), "{}", show.stdout);
}

fn status(p: &TestProject, name: &str) -> Vec<(String, String)> {
    let file = format!("pipelines/{name}.yaml");
    let r = finish(on_slurm(p, &["status", &file, "--json"]).output().unwrap()).success();
    let v: Value = serde_json::from_str(&r.stdout).unwrap();
    v.as_array()
        .unwrap()
        .iter()
        .map(|l| {
            (
                l["instance"].as_str().unwrap().to_string(),
                l["state"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

#[test]
fn detach_returns_after_submission_and_status_follows_the_jobs_to_the_end() {
    if !slurm() {
        return;
    }
    let p = TestProject::new();
    p.pipeline("branches", &branches());
    let clock = Instant::now();
    let r = run_slurm(&p, "branches", &["--detach"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.summary()["counts"]["submitted"], 5);
    assert!(r.stderr.contains("pipe status"), "{}", r.stderr);
    let first = status(&p, "branches");
    assert!(
        first.iter().all(|(_, s)| ["pending", "running", "done", "failed", "skipped"].contains(&s.as_str())),
        "{first:?}"
    );
    // Nobody polls for it: Slurm itself must not leave `after_bad` pending forever.
    let fin = loop {
        let now = status(&p, "branches");
        if now.iter().all(|(_, s)| s != "pending" && s != "running") {
            break now;
        }
        assert!(
            clock.elapsed() < Duration::from_secs(90),
            "still going: {now:?}"
        );
        std::thread::sleep(Duration::from_millis(300));
    };
    let want = [
        ("bad", "failed"),
        ("after_bad", "skipped"),
        ("last", "skipped"),
        ("good", "done"),
        ("after_good", "done"),
    ];
    for (instance, state) in want {
        assert!(
            fin.contains(&(instance.to_string(), state.to_string())),
            "{instance} should be {state}: {fin:?}"
        );
    }
}

#[test]
fn a_rerun_after_the_client_was_killed_adopts_the_queued_jobs() {
    if !slurm() {
        return;
    }
    let p = TestProject::new();
    let slow = sh("sleep 2; echo {vars.n} > {out}/x");
    let chain = sh("sleep 1; cat {inputs.x}/x > {out}/x");
    p.pipeline(
        "chain",
        &format!(
            "version: 1\nstages:\n  a:\n    kind: command\n    matrix: {{ vars.n: [1, 2] }}\n    params: {{ argv: {slow}, outputs: [x] }}\n  b:\n    kind: command\n    inputs: {{ x: a }}\n    params: {{ argv: {chain}, outputs: [x] }}\n"
        ),
    );
    let mut child = on_slurm(&p, &["run", "pipelines/chain.yaml", "--executor", "slurm"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let clock = Instant::now();
    while submissions(&p).len() < 4 {
        assert!(clock.elapsed() < Duration::from_secs(30), "not submitted");
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().unwrap(); // SIGKILL: nothing cancels its jobs
    child.wait().unwrap();
    let first: BTreeSet<String> = submissions(&p).into_iter().map(|s| s.2).collect();
    let r = run_slurm(&p, "chain", &[]).success();
    assert_eq!(r.summary()["counts"]["failed"], 0);
    assert!(
        r.stderr.contains("still queued"),
        "nothing was adopted: {}",
        r.stderr
    );
    let all = submissions(&p);
    let jobs: BTreeSet<String> = all.iter().map(|s| s.2.clone()).collect();
    assert_eq!(jobs, first, "a job was submitted twice: {all:?}");
    for (_, _, job) in &all {
        assert_eq!(job_field(job, "JobState"), "COMPLETED");
    }
    assert!(run_slurm(&p, "chain", &[]).success().ran().is_empty());
}

#[test]
fn sigterm_cancels_what_the_run_submitted() {
    if !slurm() {
        return;
    }
    let p = TestProject::new();
    let slow = sh("sleep 30; echo {vars.n} > {out}/x");
    p.pipeline(
        "slow",
        &format!(
            "version: 1\nstages:\n  a:\n    kind: command\n    matrix: {{ vars.n: [1, 2, 3] }}\n    params: {{ argv: {slow}, outputs: [x] }}\n"
        ),
    );
    let child = on_slurm(&p, &["run", "pipelines/slow.yaml", "--executor", "slurm"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let clock = Instant::now();
    while submissions(&p).len() < 3 {
        assert!(clock.elapsed() < Duration::from_secs(30), "not submitted");
        std::thread::sleep(Duration::from_millis(50));
    }
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(143),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        clock.elapsed() < Duration::from_secs(20),
        "the client waited for its jobs"
    );
    for (_, instance, job) in submissions(&p) {
        assert_eq!(job_field(&job, "JobState"), "CANCELLED", "{instance}");
    }
}

#[test]
fn cluster_settings_change_no_key_and_need_no_slurm_locally() {
    let p = TestProject::new();
    let stage = format!(
        "version: 1\nstages:\n  a:\n    kind: command\n    params: {{ argv: {}, outputs: [x] }}\n",
        sh("echo a > {out}/x")
    );
    p.pipeline("plain", &stage);
    assert_eq!(p.run("plain", &[]).success().ran(), ["a"]);
    let with_cluster = stage.replace(
        "version: 1\n",
        "version: 1\nslurm: { partition: gpu, account: lab, options: [\"--exclusive\"] }\n",
    ) + "    resources: { memory: 2G, time: 1-00:00:00 }\n    slurm: { qos: high }\n";
    p.pipeline("plain", &with_cluster);
    let again = p.run("plain", &[]).success();
    assert!(again.ran().is_empty(), "cluster settings changed a key");
    // `--detach` and `--sbatch` belong to the Slurm executor.
    let r = p.pipe(&["run", "pipelines/plain.yaml", "--detach"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = p.pipe(&[
        "run",
        "pipelines/plain.yaml",
        "--executor",
        "slurm",
        "--sbatch",
        "--nice 10",
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("--sbatch"), "{}", r.stderr);
    // Nothing was ever submitted: `pipe status` answers from the cache alone.
    let s = p
        .pipe(&["status", "pipelines/plain.yaml", "--json"])
        .success();
    let v: Value = serde_json::from_str(&s.stdout).unwrap();
    assert_eq!(v[0]["state"], "done", "{v}");
}
