//! A killed run leaves no partial entry; two runs at once compute each instance once; a
//! corrupt blob is detected and recomputed, never served.

use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::support::{TestProject, finish, writable};

const SLOW: &str = r#"version: 1
stages:
  slow:
    kind: command
    params:
      argv: [sh, -c, 'echo partial > {out}/x.txt; if [ -n "$PIPE_TEST_SLOW" ]; then sleep 30; fi; echo done >> {out}/x.txt']
  after:
    kind: command
    publish: true
    inputs: { s: slow }
    params:
      argv: [sh, -c, 'cat {inputs.s}/x.txt > {out}/y.txt']
"#;

#[test]
fn sigkill_mid_stage_leaves_no_entry_and_the_rerun_completes() {
    let p = TestProject::new();
    p.pipeline("slow", SLOW);
    let mut child = p
        .command(&["run", "pipelines/slow.yaml"])
        .env("PIPE_TEST_SLOW", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the stage has written its partial output into staging.
    let start = Instant::now();
    loop {
        let staged = p
            .cache_entries("tmp")
            .iter()
            .any(|d| d.join("out/x.txt").exists());
        if staged {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the stage never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(
        p.cache_entries("ac").is_empty(),
        "a killed run left a record"
    );

    let r = p.run("slow", &[]).success();
    assert_eq!(r.ran(), ["after", "slow"]);
    assert_eq!(
        std::fs::read_to_string(p.path().join("reports/slow/after/y.txt")).unwrap(),
        "partial\ndone\n"
    );
}

#[test]
fn two_concurrent_runs_both_succeed_and_compute_each_instance_once() {
    let p = TestProject::new();
    let counter = p.path().join("count.txt");
    p.pipeline(
        "conc",
        &format!(
            r#"version: 1
stages:
  work:
    kind: command
    matrix: {{ vars.i: [1, 2, 3, 4] }}
    params:
      argv: [sh, -c, 'echo {{vars.i}} >> {}; sleep 0.3; echo {{vars.i}} > {{out}}/w.txt']
  total:
    kind: command
    inputs: {{ w: {{ gather: work }} }}
    params:
      argv: [sh, -c, 'echo total >> {}; echo $# > {{out}}/t.txt', total, '{{inputs.w}}']
"#,
            counter.display(),
            counter.display()
        ),
    );
    let spawn = || {
        p.command(&["run", "pipelines/conc.yaml", "--json", "--jobs", "2"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let a = spawn();
    let b = spawn();
    let a = finish(a.wait_with_output().unwrap()).success();
    let b = finish(b.wait_with_output().unwrap()).success();
    let lines = std::fs::read_to_string(&counter).unwrap();
    assert_eq!(
        lines.lines().count(),
        5,
        "computed more than once:\n{lines}"
    );
    assert_eq!(a.ran().len() + b.ran().len(), 5);
}

#[test]
fn corrupt_blob_is_detected_and_recomputed_not_served() {
    let p = TestProject::new();
    p.pipeline(
        "c",
        r#"version: 1
stages:
  make:
    kind: command
    params:
      argv: [sh, -c, 'echo precious > {out}/data.txt']
  use:
    kind: command
    publish: true
    inputs: { m: make }
    params:
      argv: [sh, -c, 'cat {inputs.m}/data.txt > {out}/copy.txt']
"#,
    );
    p.run("c", &[]).success();
    assert_eq!(p.pipe(&["cache", "verify"]).code, 0);
    let blob = p
        .cache_entries("cas")
        .into_iter()
        .find(|b| std::fs::read_to_string(b).is_ok_and(|s| s == "precious\n"))
        .unwrap();
    writable(&blob);
    std::fs::write(&blob, "tampered\n").unwrap();

    let v = p.pipe(&["cache", "verify"]);
    assert_eq!(v.code, 5, "{}", v.stderr);
    assert!(
        v.stderr.contains("does not match its digest"),
        "{}",
        v.stderr
    );

    let r = p.run("c", &[]).success();
    assert!(r.ran().contains(&"make".to_string()), "{:?}", r.ran());
    assert!(r.stderr.contains("corrupt"), "{}", r.stderr);
    assert_eq!(p.pipe(&["cache", "verify"]).code, 0);
    let copy = std::fs::read_to_string(p.path().join("reports/c/use/copy.txt")).unwrap();
    assert_eq!(copy, "precious\n");
}

/// A hit trusts a blob whose (device, inode, size, mtime) are what they were when it last
/// verified, and rehashes one whose stat changed; `pipe cache verify` rehashes everything.
#[test]
fn hits_rehash_only_blobs_whose_stat_changed_and_verify_rehashes_all() {
    let p = TestProject::new();
    p.pipeline(
        "s",
        r#"version: 1
stages:
  make:
    kind: command
    params:
      argv: [sh, -c, 'yes precious | head -c 100000 > {out}/data.txt']
"#,
    );
    p.run("s", &[]).success();
    assert!(
        !p.cache_entries("stamps").is_empty(),
        "a large blob is stamped"
    );
    let blob = p
        .cache_entries("cas")
        .into_iter()
        .find(|b| std::fs::metadata(b).is_ok_and(|m| m.len() == 100_000))
        .unwrap();
    // Same length, same inode, the old mtime put back: only a rehash can tell.
    let mtime = std::fs::metadata(&blob).unwrap().modified().unwrap();
    writable(&blob);
    let f = std::fs::OpenOptions::new().write(true).open(&blob).unwrap();
    use std::io::Write as _;
    (&f).write_all(b"tampered\n").unwrap(); // over the first of its 100,000 bytes
    f.set_modified(mtime).unwrap();
    drop(f);
    assert_eq!(std::fs::metadata(&blob).unwrap().len(), 100_000);

    let r = p.run("s", &[]).success();
    assert!(
        r.ran().is_empty(),
        "an unchanged stat is trusted: {:?}",
        r.ran()
    );
    let v = p.pipe(&["cache", "verify"]);
    assert_eq!(v.code, 5, "verify rehashes every blob: {}", v.stderr);

    // Once the stat moves, the next hit rehashes, finds the damage and recomputes.
    let f = std::fs::OpenOptions::new().write(true).open(&blob).unwrap();
    f.set_modified(std::time::SystemTime::now()).unwrap();
    drop(f);
    let r = p.run("s", &[]).success();
    assert_eq!(r.ran(), ["make"], "{}", r.stderr);
}
