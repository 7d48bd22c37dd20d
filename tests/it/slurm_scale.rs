//! `--executor slurm` at a cluster's scale, on the single-node Slurm of the tests: a stage's
//! instances go out as one job array, chains of per-point stages wait element by element
//! (`aftercorr`), `max_queued` bounds the run's jobs in the queue, and submissions the cluster
//! refuses for a limit are tried again. Every `sbatch` goes through a shim that logs it.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use crate::slurm::{job_field, on_slurm, slurm, submissions};
use crate::support::{Ran, TestProject, finish, sh};

/// A folder with an `sbatch` that logs each call to `calls` (one line of arguments), then
/// refuses like a QOS `MaxSubmitJobsPerUser` of `n` would (array elements count) for the
/// stage's jobs (named `pipe:<stage>` as arrays, `pipe:<stage>[…]` alone), else hands it
/// to the real one.
fn sbatch_shim(p: &TestProject, refuse_at: Option<(usize, &str)>) -> PathBuf {
    let dir = p.path().join("shim");
    std::fs::create_dir_all(&dir).unwrap();
    let real = String::from_utf8(
        Command::new("sh")
            .args(["-c", "command -v sbatch"])
            .output()
            .unwrap()
            .stdout,
    )
    .unwrap();
    let limit = match refuse_at {
        Some((n, stage)) => format!(
            "q=$(squeue -h --me --array -o %j -t PENDING,RUNNING,CONFIGURING | grep -c '^pipe:{stage}')\n\
             new=$(printf '%s\\n' \"$@\" | sed -n 's/^--array=//p' | tr , '\\n' \
             | awk -F- 'NF {{ n += (NF == 2 ? $2 - $1 + 1 : 1) }} END {{ print n ? n : 1 }}')\n\
             if [ $((q + new)) -gt {n} ]; then\n\
             echo 'sbatch: error: QOSMaxSubmitJobPerUserLimit' >&2\n\
             echo \"sbatch: error: Batch job submission failed: Job violates accounting/QOS policy (job submit limit, user's size and/or time limits)\" >&2\n\
             echo refused >> '{calls}'\n\
             exit 1\nfi\n",
            calls = dir.join("refused").display()
        ),
        None => String::new(),
    };
    let script = format!(
        "#!/bin/sh\necho \"$*\" >> '{}'\n{limit}exec '{}' \"$@\"\n",
        dir.join("calls").display(),
        real.trim()
    );
    let shim = dir.join("sbatch");
    std::fs::write(&shim, script).unwrap();
    Command::new("chmod").arg("+x").arg(&shim).status().unwrap();
    dir
}

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(str::to_string)
        .collect()
}

fn run_through(p: &TestProject, shim: &Path, name: &str, extra: &[&str]) -> Ran {
    let file = format!("pipelines/{name}.yaml");
    let mut args = vec!["run", file.as_str(), "--json", "--executor", "slurm"];
    args.extend_from_slice(extra);
    let path = format!("{}:{}", shim.display(), std::env::var("PATH").unwrap());
    finish(on_slurm(p, &args).env("PATH", path).output().unwrap())
}

fn matrix(stage: &str, n: usize) -> String {
    let values: Vec<String> = (0..n).map(|i| i.to_string()).collect();
    format!(
        "version: 1\nstages:\n  {stage}:\n    kind: command\n    matrix: {{ vars.i: [{}] }}\n    params: {{ argv: {}, outputs: [x] }}\n",
        values.join(", "),
        sh("echo {vars.i} > {out}/x")
    )
}

#[test]
fn a_thousand_instances_go_out_as_one_array_and_a_finished_matrix_submits_nothing() {
    if !slurm() {
        return;
    }
    // 1,000 instances, held so that they never take the test cluster's two CPUs.
    let p = TestProject::new();
    p.pipeline("wide", &matrix("wide", 1000));
    let shim = sbatch_shim(&p, None);
    let r = run_through(&p, &shim, "wide", &["--detach", "--sbatch=--hold"]).success();
    assert_eq!(r.summary()["counts"]["submitted"], 1000);
    let calls = lines(&shim.join("calls"));
    assert_eq!(calls.len(), 1, "{calls:?}");
    assert!(calls[0].contains("--array=0-999"), "{}", calls[0]);
    let jobs = submissions(&p);
    assert_eq!(jobs.len(), 1000);
    let array = jobs[0].2.split('_').next().unwrap().to_string();
    assert!(jobs.iter().all(|j| j.2.starts_with(&format!("{array}_"))));
    Command::new("scancel").arg(&array).status().unwrap();
    // A smaller matrix runs to the end as one array; the rerun submits nothing.
    let q = TestProject::new();
    q.pipeline("narrow", &matrix("narrow", 24));
    let shim = sbatch_shim(&q, None);
    let r = run_through(&q, &shim, "narrow", &[]).success();
    assert_eq!(r.ran().len(), 24, "{}", r.stderr);
    assert_eq!(lines(&shim.join("calls")).len(), 1);
    let again = run_through(&q, &shim, "narrow", &[]).success();
    assert_eq!(again.summary()["counts"]["cached"], 24);
    assert_eq!(
        lines(&shim.join("calls")).len(),
        1,
        "a cached rerun submitted"
    );
    // Each element has its own log, named by its job id.
    let (run, _, job) = submissions(&q).pop().unwrap();
    let log = q
        .path()
        .join("cache/v1/slurm")
        .join(run)
        .join("logs")
        .join(format!("{job}.log"));
    assert!(
        std::fs::read_to_string(&log).unwrap().contains("narrow"),
        "{}",
        log.display()
    );
}

/// Ten chains of four per-point stages; the chain at `vars.c = 3` fails at its second stage.
fn chains() -> String {
    let mut text = String::from("version: 1\nstages:\n");
    for k in 1..=4 {
        text += &format!(
            "  s{k}:\n    kind: command\n    matrix: {{ vars.c: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9] }}\n"
        );
        let script = match k {
            1 => sh("echo {vars.c} > {out}/x"),
            2 => sh(
                "if [ {vars.c} = 3 ]; then echo chain 3 broke >&2; exit 1; fi; cat {inputs.prev}/x > {out}/x",
            ),
            _ => sh("cat {inputs.prev}/x > {out}/x; echo {vars.c} >> {out}/x"),
        };
        if k > 1 {
            text += &format!("    inputs: {{ prev: s{} }}\n", k - 1);
        }
        text += &format!("    params: {{ argv: {script}, outputs: [x] }}\n");
    }
    text
}

#[test]
fn a_failed_element_cancels_its_own_chain_and_the_other_chains_complete() {
    if !slurm() {
        return;
    }
    let p = TestProject::new();
    p.pipeline("chains", &chains());
    let shim = sbatch_shim(&p, None);
    let r = run_through(&p, &shim, "chains", &["--keep-going"]);
    assert_eq!(r.code, 4, "{}", r.stderr);
    assert_eq!(r.with_status("failed"), ["s2[vars.c=3]"]);
    assert_eq!(r.with_status("skipped"), ["s3[vars.c=3]", "s4[vars.c=3]"]);
    assert_eq!(r.ran().len(), 37);
    let calls = lines(&shim.join("calls"));
    assert_eq!(calls.len(), 4, "one array per stage: {calls:?}");
    for call in &calls[1..] {
        assert!(call.contains("--dependency=aftercorr:"), "{call}");
        assert!(call.contains("--array=0-9"), "{call}");
    }
    for (_, instance, job) in submissions(&p) {
        let state = job_field(&job, "JobState");
        let want = match instance.as_str() {
            "s2[vars.c=3]" => "FAILED",
            "s3[vars.c=3]" | "s4[vars.c=3]" => "CANCELLED",
            _ => "COMPLETED",
        };
        assert_eq!(state, want, "{instance} ({job})");
    }
    let show = p
        .pipe(&["show", "pipelines/chains.yaml", "s2[vars.c=3]"])
        .success();
    assert!(show.stdout.contains("chain 3 broke"), "{}", show.stdout);
}

/// The most jobs of `stage` (named `pipe:<stage>` as arrays, `pipe:<stage>[…]` alone) of
/// this user seen pending or running while `busy`.
fn sample_queue(stage: &str, busy: &AtomicBool) -> usize {
    let mut most = 0;
    let name = format!("pipe:{stage}");
    let alone = format!("{name}[");
    while busy.load(Ordering::Relaxed) {
        let out = Command::new("squeue")
            .args(["-h", "--me", "--array", "-o", "%j"])
            .args(["-t", "PENDING,RUNNING,CONFIGURING"])
            .output()
            .unwrap();
        let ours = String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter(|j| *j == name || j.starts_with(&alone))
            .count();
        most = most.max(ours);
        std::thread::sleep(Duration::from_millis(100));
    }
    most
}

#[test]
fn max_queued_bounds_the_queue_and_submits_the_rest_as_jobs_end() {
    if !slurm() {
        return;
    }
    let p = TestProject::new();
    p.pipeline("bounded", &matrix("bounded", 40));
    std::fs::write(p.path().join("pipe.toml"), "[slurm]\nmax_queued = 6\n").unwrap();
    let shim = sbatch_shim(&p, None);
    let busy = AtomicBool::new(true);
    let (r, most) = std::thread::scope(|s| {
        let sampler = s.spawn(|| sample_queue("bounded", &busy));
        let r = run_through(&p, &shim, "bounded", &[]);
        busy.store(false, Ordering::Relaxed);
        (r, sampler.join().unwrap())
    });
    let r = r.success();
    assert_eq!(r.ran().len(), 40);
    assert!(most <= 6, "{most} jobs queued at once");
    assert!(most >= 2, "the sampler saw nothing ({most})");
    assert!(lines(&shim.join("calls")).len() >= 7);
    // `--max-queued` overrides the file; 0 is refused.
    let r = p.pipe(&[
        "run",
        "pipelines/bounded.yaml",
        "--executor",
        "slurm",
        "--max-queued",
        "0",
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}

#[test]
fn submissions_refused_for_a_limit_are_retried_and_the_run_completes() {
    if !slurm() {
        return;
    }
    let p = TestProject::new();
    p.pipeline("limited", &matrix("limited", 24));
    let shim = sbatch_shim(&p, Some((5, "limited")));
    let r = run_through(&p, &shim, "limited", &[]);
    let r = r.success();
    assert_eq!(r.ran().len(), 24, "{}", r.stderr);
    assert!(
        !lines(&shim.join("refused")).is_empty(),
        "the limit never refused"
    );
    assert!(r.stderr.contains("Slurm refused"), "{}", r.stderr);
    assert!(r.stderr.contains("trying again"), "{}", r.stderr);
}

#[test]
fn nodes_that_share_only_a_remote_write_the_local_reports_and_never_the_clients_cache() {
    if !slurm() {
        return;
    }
    let Some(remote) = crate::remote::http_remote() else {
        return;
    };
    let text = crate::support::pendulum_quick();
    let local = TestProject::new();
    local.pipeline("pendulum-quick", &text);
    let node = tempfile::tempdir().unwrap();
    let cluster = TestProject::new().with_env(&remote.env);
    cluster.pipeline("pendulum-quick", &text);
    std::fs::write(
        cluster.path().join("pipe.toml"),
        format!(
            "[remotes.team]\n{}\n[slurm]\nnode_cache = \"{}\"\n",
            remote.toml,
            node.path().display()
        ),
    )
    .unwrap();
    let shim = sbatch_shim(&cluster, None);
    std::thread::scope(|s| {
        s.spawn(|| local.run("pendulum-quick", &["--jobs", "2"]).success());
        let r = run_through(&cluster, &shim, "pendulum-quick", &["--remote", "team"]).success();
        assert_eq!(r.ran().len(), 37, "{}", r.stderr);
    });
    crate::slurm::assert_same_reports(&local, &cluster, "pendulum-quick");
    // The jobs knew only the node's cache: their commands never name the client's, Slurm
    // wrote no log into it, and the node's cache holds the results and the logs.
    let client_cache = cluster.path().join("cache").display().to_string();
    let calls = lines(&shim.join("calls"));
    assert!(!calls.is_empty());
    for call in &calls {
        assert!(!call.contains(&client_cache), "{call}");
        assert!(call.contains("--output=/dev/null"), "{call}");
    }
    for run in cluster.cache_entries("slurm") {
        let logs = std::fs::read_dir(run.join("logs"))
            .map(|d| d.count())
            .unwrap_or(0);
        assert_eq!(
            logs,
            0,
            "Slurm wrote logs into the client's cache: {}",
            run.display()
        );
    }
    let node_logs = std::fs::read_dir(node.path().join("slurm-logs"))
        .unwrap()
        .count();
    assert_eq!(node_logs, 37);
    assert!(node.path().join("v1").is_dir());
    // A rerun finds everything in the client's cache and submits nothing.
    let again = run_through(&cluster, &shim, "pendulum-quick", &["--remote", "team"]).success();
    assert_eq!(again.summary()["counts"]["cached"], 37);
    assert_eq!(lines(&shim.join("calls")).len(), calls.len());
    // A fresh client takes every result from the remote without a job.
    let fresh = TestProject::new().with_env(&remote.env);
    fresh.pipeline("pendulum-quick", &text);
    std::fs::copy(
        cluster.path().join("pipe.toml"),
        fresh.path().join("pipe.toml"),
    )
    .unwrap();
    let shim = sbatch_shim(&fresh, None);
    let pulled = run_through(&fresh, &shim, "pendulum-quick", &["--remote", "team"]).success();
    assert_eq!(
        pulled.summary()["counts"]["pulled"],
        37,
        "{}",
        pulled.stderr
    );
    assert!(lines(&shim.join("calls")).is_empty());
}

/// The `sbatch` lines of `pipe plan pipelines/chains.yaml --executor slurm --json`.
fn plan_lines(p: &TestProject, extra: &[&str]) -> Vec<String> {
    let mut args = vec![
        "plan",
        "pipelines/chains.yaml",
        "--executor",
        "slurm",
        "--json",
    ];
    args.extend_from_slice(extra);
    let v: serde_json::Value = serde_json::from_str(&p.pipe(&args).success().stdout).unwrap();
    v["sbatch"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap().to_string())
        .collect()
}

#[test]
fn plan_lists_the_sbatch_calls_a_slurm_run_would_make() {
    // No cluster needed: the plan submits nothing.
    let p = TestProject::new();
    p.pipeline("chains", &chains());
    let plan = p
        .pipe(&["plan", "pipelines/chains.yaml", "--executor", "slurm"])
        .success();
    assert!(
        plan.stdout.contains("on Slurm: 4 sbatch call(s)"),
        "{}",
        plan.stdout
    );
    assert!(
        plan.stdout.contains("--dependency=aftercorr:$J1"),
        "{}",
        plan.stdout
    );
    assert!(plan.stdout.contains("--array=0-9"), "{}", plan.stdout);
    let lines = plan_lines(&p, &["--sbatch=--qos=low"]);
    assert_eq!(lines.len(), 4);
    assert!(lines.iter().all(|l| l.contains("--qos=low")));
    // What is cached is not submitted.
    p.run("chains", &["--keep-going"]);
    let lines = plan_lines(&p, &[]);
    assert_eq!(lines.len(), 3, "{lines:?}");
    assert!(lines.iter().all(|l| !l.contains("--array")), "{lines:?}");
}

#[test]
fn a_stage_that_holds_the_gpu_computes_on_cuda_unless_the_file_says_otherwise() {
    let registry = pipe::stages::registry();
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("pipelines/daa-quick.yaml"),
    )
    .unwrap();
    let device = |text: &str| {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("q.yaml");
        std::fs::write(&file, text).unwrap();
        let p = pipe::engine::load(&file, &registry, &[]).unwrap();
        let i = p.instances.iter().find(|i| i.kind == "daa.train").unwrap();
        (i.params["device"].clone(), i.resources.gpu)
    };
    assert_eq!(device(&text), (serde_json::json!("cpu"), false));
    let gpu = text.replacen(
        "    kind: daa.train\n    resources: { ",
        "    kind: daa.train\n    resources: { gpu: true, ",
        1,
    );
    assert_ne!(gpu, text);
    assert_eq!(device(&gpu), (serde_json::json!("cuda"), true));
    let chosen = gpu.replace("batch_size: 16,", "batch_size: 16, device: cpu,");
    assert_ne!(chosen, gpu);
    assert_eq!(device(&chosen), (serde_json::json!("cpu"), true));
}
