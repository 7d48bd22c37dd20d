//! `pipe-worker` as the planner sees it: instances it runs give exactly the bytes the same
//! kinds give run in-process, it refuses what it was not built for, and a planner with no
//! worker says how to get one.

use std::io::{BufRead as _, BufReader, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use pipe::backends::worker::{Reply, Request};
use pipe::backends::{RunOptions, run};
use pipe::engine::{LocalStore, RunSummary, Silent, StageRegistry, Status, load};

const DEMO: &str = "version: 1
stages:
  samples:
    kind: demo.samples
    params: { n: 64, noise: 0.1, seed: 1 }
  fit:
    kind: demo.fit
    inputs: { samples: samples }
    params: { epochs: 20, lr: 0.01, hidden: 4 }
    matrix: { seed: [1, 2] }
  summary:
    kind: demo.summary
    inputs: { fits: fit }
";

fn worker() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_pipe-worker"))
}

fn run_demo(dir: &Path, registry: &StageRegistry, worker: PathBuf, jobs: usize) -> RunSummary {
    let file = dir.join("demo.yaml");
    std::fs::write(&file, DEMO).unwrap();
    let pipeline = load(&file, registry, &[]).expect("the demo loads");
    let store = LocalStore::open(&dir.join("cache")).unwrap();
    let options = RunOptions {
        jobs,
        worker,
        ..RunOptions::default()
    };
    run(&pipeline, &store, &Silent, options, None).expect("the run completes")
}

fn outputs(s: &RunSummary) -> Vec<(String, String)> {
    s.instances
        .iter()
        .map(|i| {
            let digest = i.outputs.map(|d| d.to_string()).unwrap_or_default();
            (i.name.clone(), digest)
        })
        .collect()
}

#[test]
fn a_worker_gives_the_bytes_of_an_in_process_run() {
    pipe_torch::learn::threads::use_threads(1);
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    // The planner's registry: `demo.fit` is declared, and runs in the worker.
    let planned = pipe::stages::registry();
    assert_eq!(
        planned.get("demo.fit").unwrap().runs_in,
        pipe::engine::RunsIn::Worker
    );
    // Workers start pinned (`PIPE_ISA`, default `portable`); this process is not, and its
    // environment cannot change once libtorch is loaded: the worker runs unpinned here too.
    let unpinned = a.path().join("unpinned-worker");
    std::fs::write(
        &unpinned,
        format!(
            "#!/bin/sh\nunset ATEN_CPU_CAPABILITY MKL_CBWR ONEDNN_MAX_CPU_ISA\nexec '{}' \"$@\"\n",
            worker().display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(
        &unpinned,
        std::os::unix::fs::PermissionsExt::from_mode(0o755),
    )
    .unwrap();
    let by_worker = run_demo(a.path(), &planned, unpinned, 2);
    assert!(by_worker.ok, "{by_worker:?}");
    assert!(by_worker.instances.iter().all(|i| i.status == Status::Ran));
    // The worker's own registry runs the same kinds in this process, one at a time:
    // `demo.fit` seeds libtorch's process-wide generator, so two fits in one process race
    // on it (which one process per concurrent training, as the workers give, rules out).
    let in_process = run_demo(
        b.path(),
        &pipe_torch::registry(),
        PathBuf::from("/nonexistent"),
        1,
    );
    assert!(in_process.ok, "{in_process:?}");
    assert_eq!(outputs(&by_worker), outputs(&in_process));
    // And a second planned run finds everything in the cache, starting no worker.
    let again = run_demo(a.path(), &planned, PathBuf::from("/nonexistent"), 2);
    assert!(again.instances.iter().all(|i| i.status == Status::Cached));
}

#[test]
fn a_planner_without_a_worker_fails_the_worker_kinds_and_says_how_to_build_one() {
    let dir = tempfile::tempdir().unwrap();
    let s = run_demo(
        dir.path(),
        &pipe::stages::registry(),
        dir.path().join("no-worker"),
        2,
    );
    let fit = s.instances.iter().find(|i| i.kind == "demo.fit").unwrap();
    assert_eq!(fit.status, Status::Failed);
    let error = fit.error.as_deref().unwrap();
    assert!(
        error.contains("no-worker") && error.contains("cargo build"),
        "{error}"
    );
    let samples = s
        .instances
        .iter()
        .find(|i| i.kind == "demo.samples")
        .unwrap();
    assert_eq!(samples.status, Status::Ran, "in-process kinds still run");
}

#[test]
fn a_worker_refuses_a_key_of_another_build_and_a_malformed_request() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let mut child = Command::new(worker())
        .args(["serve", "--cache"])
        .arg(&cache)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut to = child.stdin.take().unwrap();
    let mut from = BufReader::new(child.stdout.take().unwrap());
    let mut key = pipe::engine::KeyComponents {
        kind: "demo.fit".into(),
        version: 999,
        params: serde_json::json!({ "hidden": 4, "epochs": 1, "lr": 0.01, "seed": 1 }),
        inputs: Default::default(),
        deps: Default::default(),
        context: Default::default(),
    };
    let mut ask = |key: &pipe::engine::KeyComponents| {
        let request = Request {
            instance: "fit".into(),
            axes: Default::default(),
            key: key.clone(),
            inputs: Default::default(),
            threads: 1,
            pipeline_dir: dir.path().to_path_buf(),
            deps: Default::default(),
        };
        writeln!(to, "{}", serde_json::to_string(&request).unwrap()).unwrap();
        let mut line = String::new();
        from.read_line(&mut line).unwrap();
        serde_json::from_str::<Reply>(&line).unwrap()
    };
    match ask(&key) {
        Reply::Failed { message } => assert!(message.contains("different builds"), "{message}"),
        other => panic!("expected a refusal, got {other:?}"),
    }
    key.kind = "no.such_kind".into();
    match ask(&key) {
        Reply::Failed { message } => assert!(message.contains("does not know"), "{message}"),
        other => panic!("expected a refusal, got {other:?}"),
    }
    // Still serving after refusals; a line that is not a request ends it with an error.
    writeln!(to, "not json").unwrap();
    drop(to);
    let status = child.wait().unwrap();
    assert!(!status.success());
}
