//! The libtorch worker built on first need: `scripts/pipe` builds only the planner and names
//! a build command in `$PIPE_WORKER_BUILD`, which `pipe` runs once when a stage needs the
//! worker and it is missing.

use crate::support::{TestProject, pipe_bin};

const DEMO: &str = "version: 1\nstages:\n  samples:\n    kind: demo.samples\n    params: { n: 50, noise: 0.1, seed: 1 }\n  fit:\n    kind: demo.fit\n    inputs: { samples: samples }\n    params: { epochs: 5, lr: 0.01, seed: 1 }\n    matrix: { hidden: [4, 8] }\n";

#[test]
fn a_missing_worker_is_built_once_by_the_named_command_then_used() {
    let p = TestProject::new();
    p.pipeline("demo", DEMO);
    let real = pipe_bin().with_file_name("pipe-worker");
    let bin = p.path().join("bin");
    let worker = bin.join("pipe-worker");
    let count = p.path().join("builds");
    let build = format!(
        "echo built >> '{}' && mkdir -p '{}' && cp '{}' '{}'",
        count.display(),
        bin.display(),
        real.display(),
        worker.display()
    );
    let mut c = p.command(&["run", "pipelines/demo.yaml", "--jobs", "2", "--json"]);
    c.env("PIPE_WORKER", &worker)
        .env("PIPE_WORKER_BUILD", &build);
    let ran = crate::support::finish(c.output().unwrap()).success();
    assert_eq!(ran.ran().len(), 3, "{}", ran.stdout);
    assert!(
        ran.stderr.contains("is not built yet: building it now"),
        "{}",
        ran.stderr
    );
    // Two fits started workers at once: one build.
    assert_eq!(std::fs::read_to_string(&count).unwrap(), "built\n");
}

#[test]
fn a_failed_worker_build_fails_the_worker_instances_with_its_last_lines() {
    let p = TestProject::new();
    p.pipeline("demo", DEMO);
    let mut c = p.command(&["run", "pipelines/demo.yaml", "--jobs", "2", "--json"]);
    c.env("PIPE_WORKER", p.path().join("bin/pipe-worker")).env(
        "PIPE_WORKER_BUILD",
        "echo 'error: linker exploded' >&2; exit 3",
    );
    let ran = crate::support::finish(c.output().unwrap());
    assert_ne!(ran.code, 0);
    let all = format!("{}{}", ran.stdout, ran.stderr);
    assert!(all.contains("linker exploded"), "{all}");
    assert!(all.contains("PIPE_WORKER_BUILD"), "{all}");
    assert_eq!(ran.ran(), ["samples"], "in-process kinds still run: {all}");
}
