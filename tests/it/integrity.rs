//! The cache never lies: inputs are private and checked, blobs immutable, non-regular files
//! refused, names from a file never become paths outside `reports/`, and every placeholder
//! that changes what runs is in the key. One test per way it used to go wrong.

use std::os::unix::fs::{MetadataExt as _, PermissionsExt as _};
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::support::{TestProject, finish, mkfifo, pipe_bin, sh, within};

/// `u` writes a file whose bytes each `c` instance also writes: publishing `c`'s output
/// must not disturb what the other instances are reading from `u`.
#[test]
fn identical_outputs_never_pull_inputs_from_under_readers() {
    let p = TestProject::new();
    p.pipeline(
        "same",
        r#"version: 1
stages:
  u:
    kind: command
    params:
      argv: [sh, -c, 'echo same > {out}/common.txt; echo own > {out}/own.txt']
  c:
    kind: command
    inputs: { u: u }
    matrix: { vars.i: [1, 2, 3, 4, 5, 6, 7, 8] }
    params:
      argv: [sh, -c, 'echo same > {out}/mine.txt; cd {inputs.u} && sleep 0.2 && ls | wc -l > {out}/count.txt; echo {vars.i} > {out}/i.txt']
"#,
    );
    let r = p.run("same", &["--jobs", "4"]).success();
    assert_eq!(r.ran().len(), 9);
    for i in 1..=8 {
        let show = p
            .pipe(&["show", "pipelines/same.yaml", &format!("c[vars.i={i}]")])
            .success();
        let dir = show
            .stdout
            .lines()
            .find_map(|l| l.strip_prefix("outputs   "))
            .and_then(|l| l.split_once(" (").map(|(_, d)| d.trim_end_matches(')')))
            .unwrap()
            .to_string();
        let count = std::fs::read_to_string(Path::new(&dir).join("count.txt")).unwrap();
        assert_eq!(count.trim(), "2", "c[vars.i={i}] saw {count}");
    }
    assert_eq!(p.pipe(&["cache", "verify"]).code, 0);
}

/// Runs `pipe args` against the project's cache mounted read-only (a bind mount in a mount
/// namespace of its own, as root), or made read-only by permissions otherwise.
fn read_only(p: &TestProject, args: &[&str]) -> crate::support::Ran {
    let exe = pipe_bin();
    let cache = p.path().join("cache");
    if is_root() {
        let script = format!(
            "mount --bind {c} {c} && mount -o remount,ro,bind {c} && exec {exe} \"$@\"",
            c = cache.display(),
            exe = exe.display()
        );
        let mut cmd = std::process::Command::new("unshare");
        cmd.args(["-m", "sh", "-c", &script, "pipe"])
            .args(args)
            .current_dir(p.path())
            .env_remove("PIPE_CACHE");
        within(cmd, 60)
    } else {
        let chmod = |mode: &str| {
            std::process::Command::new("chmod")
                .args(["-R", mode, &cache.display().to_string()])
                .status()
                .unwrap();
        };
        chmod("a-w");
        let r = within(p.command(args), 60);
        chmod("u+w");
        r
    }
}

fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status").is_ok_and(|s| {
        s.lines()
            .find(|l| l.starts_with("Uid:"))
            .is_some_and(|l| l.split_whitespace().nth(1) == Some("0"))
    })
}

#[test]
fn a_read_only_cache_serves_every_read_only_command() {
    let p = TestProject::new();
    p.pipeline(
        "ro",
        r#"version: 1
stages:
  a:
    kind: command
    params:
      argv: [sh, -c, 'echo one > {out}/a.txt']
  r:
    kind: command
    publish: true
    inputs: { a: a }
    params:
      argv: [sh, -c, 'cat {inputs.a}/a.txt > {out}/r.txt']
"#,
    );
    p.run("ro", &[]).success();
    std::fs::remove_dir_all(p.path().join("reports")).unwrap();
    let r = read_only(&p, &["run", "pipelines/ro.yaml", "--json"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.with_status("cached").len(), 2);
    assert_eq!(
        std::fs::read_to_string(p.path().join("reports/ro/r/r.txt")).unwrap(),
        "one\n"
    );
    for args in [
        &["plan", "pipelines/ro.yaml"][..],
        &["show", "pipelines/ro.yaml", "r"],
        &["cache", "ls"],
        &["cache", "du"],
        &["cache", "verify"],
        &["report", "pipelines/ro.yaml"],
    ] {
        let r = read_only(&p, args);
        assert_eq!(r.code, 0, "pipe {args:?}: {}", r.stderr);
    }
    // What must write says so.
    p.pipeline(
        "ro",
        &std::fs::read_to_string(p.pipeline_path("ro"))
            .unwrap()
            .replace("echo one", "echo two"),
    );
    let r = read_only(&p, &["run", "pipelines/ro.yaml"]);
    assert_eq!(r.code, 4, "{}", r.stderr);
    assert!(r.stderr.contains("read-only"), "{}", r.stderr);
}

#[test]
fn fifos_devices_and_folders_in_the_cache_are_corrupt_entries_not_hangs() {
    let p = TestProject::new();
    p.pipeline(
        "f",
        r#"version: 1
stages:
  a:
    kind: command
    params:
      argv: [sh, -c, 'echo a > {out}/a.txt']
  b:
    kind: command
    inputs: { a: a }
    params:
      argv: [sh, -c, 'cat {inputs.a}/a.txt > {out}/b.txt']
"#,
    );
    p.run("f", &[]).success();
    let records = p.cache_entries("ac");
    let blob = p
        .path()
        .join("cache/v1/cas")
        .join(pipe::engine::Digest::of(b"a\n").to_hex());
    // A FIFO where a record is, a folder where another record is, a FIFO where a blob is.
    std::fs::remove_file(&records[0]).unwrap();
    mkfifo(&records[0]);
    std::fs::remove_file(&records[1]).unwrap();
    std::fs::create_dir(&records[1]).unwrap();
    std::fs::remove_file(&blob).unwrap();
    mkfifo(&blob);
    let v = within(p.command(&["cache", "verify"]), 30);
    assert_eq!(v.code, 5, "{}", v.stderr);
    assert!(v.stderr.contains("not a regular file"), "{}", v.stderr);
    let r = within(p.command(&["run", "pipelines/f.yaml", "--json"]), 30).success();
    assert_eq!(r.ran(), ["a", "b"]);
    let r = within(p.command(&["run", "pipelines/f.yaml", "--json"]), 30).success();
    assert!(r.ran().is_empty(), "healed: {:?}", r.ran());
    assert_eq!(within(p.command(&["cache", "verify"]), 30).code, 0);

    // A lock path that is a folder heals too.
    let lock = p.path().join("cache/v1/locks").join(
        records[0]
            .file_name()
            .unwrap()
            .to_string_lossy()
            .to_string(),
    );
    let _ = std::fs::remove_file(&lock);
    std::fs::create_dir_all(lock.join("x")).unwrap();
    for r in p.cache_entries("ac") {
        std::fs::remove_file(r).unwrap();
    }
    within(p.command(&["run", "pipelines/f.yaml"]), 30).success();
}

#[test]
fn pipeline_files_that_are_fifos_devices_or_huge_are_refused_at_once() {
    let p = TestProject::new();
    let fifo = p.path().join("pipelines/fifo.yaml");
    mkfifo(&fifo);
    let r = within(p.command(&["plan", "pipelines/fifo.yaml"]), 10);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(r.stderr.contains("FIFO"), "{}", r.stderr);
    let r = within(p.command(&["plan", "/dev/zero"]), 10);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(r.stderr.contains("character device"), "{}", r.stderr);
    let big = p.path().join("pipelines/big.yaml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(pipe::engine::pipeline::MAX_FILE_BYTES + 1)
        .unwrap();
    let r = within(p.command(&["plan", "pipelines/big.yaml"]), 10);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(r.stderr.contains("limit"), "{}", r.stderr);
}

#[test]
fn names_from_a_pipeline_never_form_paths_outside_reports() {
    let p = TestProject::new();
    p.pipeline(
        "esc",
        r#"version: 1
stages:
  src:
    kind: command
    publish: true
    matrix: { vars.x: ['../../../../../escaped', '/abs', '..', 'a/b', 'a_b'] }
    params:
      argv: [sh, -c, 'echo {vars.x} > {out}/v.txt']
"#,
    );
    p.run("esc", &[]).success();
    let root = p.path().join("reports/esc/src");
    let mut names: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), 5, "{names:?}");
    for n in &names {
        assert!(root.join(n).join("v.txt").is_file(), "{n}");
    }
    assert!(!p.path().join("escaped").exists());
    assert!(!p.path().parent().unwrap().join("escaped").exists());

    // A file whose stem is `..` would publish into the project's own folder.
    std::fs::create_dir_all(p.path().join("src")).unwrap();
    std::fs::write(p.path().join("src/keep.rs"), "fn main() {}").unwrap();
    std::fs::write(
        p.path().join("reports/...yaml"),
        "version: 1\nstages:\n  src:\n    kind: command\n    publish: true\n    params:\n      argv: [sh, -c, 'echo x > {out}/x']\n",
    )
    .unwrap();
    let r = p.pipe(&["run", "reports/...yaml"]);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(r.stderr.contains("rename the file"), "{}", r.stderr);
    assert!(p.path().join("src/keep.rs").is_file());
}

#[test]
fn placeholders_that_change_what_runs_are_in_the_key() {
    let p = TestProject::new();
    p.pipeline(
        "inst",
        r#"version: 1
stages:
  a:
    kind: command
    publish: true
    params: { argv: [sh, -c, 'echo {instance} > {out}/name'], outputs: [name] }
  b:
    kind: command
    publish: true
    params: { argv: [sh, -c, 'echo {instance} > {out}/name'], outputs: [name] }
  c:
    kind: command
    publish: true
    params: { argv: [sh, -c, 'echo same > {out}/name'], outputs: [name] }
  d:
    kind: command
    publish: true
    params: { argv: [sh, -c, 'echo same > {out}/name'], outputs: [name] }
"#,
    );
    let r = p.run("inst", &[]).success();
    let read =
        |s: &str| std::fs::read_to_string(p.path().join(format!("reports/inst/{s}/name"))).unwrap();
    assert_eq!(read("a"), "a\n");
    assert_eq!(read("b"), "b\n");
    // Stages that do not name their instance still share one result.
    assert_eq!(r.ran().len() + r.with_status("cached").len(), 4);
    assert_eq!(r.ran().len(), 3, "{:?}", r.ran());
}

#[test]
fn a_first_run_in_a_subfolder_without_a_cache_gets_absolute_paths() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("sub")).unwrap();
    std::fs::write(
        dir.path().join("sub/p.yaml"),
        "version: 1\nstages:\n  a:\n    kind: command\n    params:\n      argv: [sh, -c, 'echo x > {out}/x.txt']\n      outputs: [x.txt]\n",
    )
    .unwrap();
    let out = std::process::Command::new(pipe_bin())
        .args(["run", "sub/p.yaml"])
        .current_dir(dir.path())
        .env_remove("PIPE_CACHE")
        .output()
        .unwrap();
    let r = finish(out);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        dir.path()
            .join("cache/v1/ac")
            .read_dir()
            .unwrap()
            .next()
            .is_some()
    );
}

#[test]
fn a_user_file_linked_into_outputs_is_left_alone() {
    let p = TestProject::new();
    let mine = p.path().join("mine.txt");
    std::fs::write(&mine, "my data\n").unwrap();
    std::fs::set_permissions(&mine, std::fs::Permissions::from_mode(0o640)).unwrap();
    p.pipeline(
        "link",
        &format!(
            "version: 1\nstages:\n  a:\n    kind: command\n    params:\n      argv: {}\n",
            sh(&format!("ln {} {{out}}/data.txt", mine.display()))
        ),
    );
    p.run("link", &[]).success();
    let meta = std::fs::metadata(&mine).unwrap();
    assert_eq!(meta.permissions().mode() & 0o777, 0o640);
    assert_eq!(meta.nlink(), 1, "the cache kept a link to the user's file");
    std::fs::write(&mine, "changed\n").unwrap();
    assert_eq!(p.pipe(&["cache", "verify"]).code, 0, "the blob is a copy");
}

#[test]
fn a_failed_stage_shows_its_stderr_and_keeps_its_log() {
    let p = TestProject::new();
    p.pipeline(
        "fail",
        "version: 1\nstages:\n  a:\n    kind: command\n    params:\n      argv: [sh, -c, 'echo first-line; echo diag-on-stderr >&2; exit 1']\n",
    );
    let r = p.run("fail", &[]);
    assert_eq!(r.code, 4);
    assert!(r.stderr.contains("diag-on-stderr"), "{}", r.stderr);
    let show = p.pipe(&["show", "pipelines/fail.yaml", "a"]).success();
    assert!(
        show.stdout.contains("last failed attempt"),
        "{}",
        show.stdout
    );
    assert!(show.stdout.contains("first-line"), "{}", show.stdout);
    assert!(show.stdout.contains("diag-on-stderr"), "{}", show.stdout);
}

fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
        !s.rsplit(')')
            .next()
            .unwrap_or("")
            .trim_start()
            .starts_with('Z')
    })
}

fn wait_for_pid(file: &Path) -> u32 {
    let start = Instant::now();
    loop {
        if let Ok(s) = std::fs::read_to_string(file)
            && let Ok(pid) = s.trim().parse()
        {
            return pid;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the stage never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A project whose one stage writes its pid to the returned file, then sleeps a minute.
fn long_stage() -> (TestProject, std::path::PathBuf) {
    let p = TestProject::new();
    let pidfile = p.path().join("pid");
    p.pipeline(
        "long",
        &format!(
            "version: 1\nstages:\n  a:\n    kind: command\n    params:\n      argv: {}\n",
            sh(&format!("echo $$ > {}; exec sleep 60", pidfile.display()))
        ),
    );
    (p, pidfile)
}

#[test]
fn stage_processes_die_with_pipe_and_a_signal_stops_the_run_cleanly() {
    for (signal, code) in [("KILL", None), ("TERM", Some(143)), ("INT", Some(130))] {
        let (p, pidfile) = long_stage();
        let child = p
            .command(&["run", "pipelines/long.yaml"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stage = wait_for_pid(&pidfile);
        std::process::Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        let r = finish(child.wait_with_output().unwrap());
        if let Some(code) = code {
            assert_eq!(r.code, code, "SIG{signal}: {}", r.stderr);
            assert!(r.stderr.contains("instances"), "a summary: {}", r.stderr);
        }
        let start = Instant::now();
        while alive(stage) {
            assert!(
                start.elapsed() < Duration::from_secs(10),
                "SIG{signal}: the stage process outlived pipe"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(
            p.cache_entries("ac").is_empty(),
            "SIG{signal} left a record"
        );
        // Nothing stays locked: the next run starts at once.
        std::fs::remove_file(&pidfile).unwrap();
        let again = p
            .command(&["run", "pipelines/long.yaml"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let stage = wait_for_pid(&pidfile);
        let mut again = again;
        again.kill().unwrap();
        again.wait().unwrap();
        let start = Instant::now();
        while alive(stage) {
            assert!(start.elapsed() < Duration::from_secs(10));
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// `pipe` SIGKILLed at every moment around its stage's start, 100 times, with both cores
/// busy: a stage that started never outlives it (it runs only once registered with the
/// watchdog: `src/process/watchdog.rs`), and one that had not yet started never does.
#[test]
fn a_stage_never_outlives_a_sigkilled_pipe_whenever_the_kill_lands() {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let load: Vec<_> = (0..2)
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect();
    let start_one = || {
        let (p, pidfile) = long_stage();
        let child = p
            .command(&["run", "pipelines/long.yaml"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        (p, pidfile, child, Instant::now())
    };
    // How long a stage takes to start here, now: the kills spread over 1.5 times that.
    let (_p, pidfile, mut child, at) = start_one();
    wait_for_pid(&pidfile);
    let to_start = at.elapsed();
    child.kill().unwrap();
    child.wait().unwrap();
    let mut outlived = Vec::new();
    for i in 0..100u32 {
        let (_p, pidfile, mut child, at) = start_one();
        let delay = to_start * 3 * i / 200;
        while at.elapsed() < delay {
            std::thread::sleep(Duration::from_micros(200));
        }
        child.kill().unwrap();
        child.wait().unwrap();
        // The watchdog kills what was registered once pipe is gone; a stage that started
        // unregistered would still be running (sleep 60) well after this.
        std::thread::sleep(Duration::from_millis(200));
        if let Ok(s) = std::fs::read_to_string(&pidfile)
            && let Ok(pid) = s.trim().parse::<u32>()
        {
            let dead = Instant::now();
            while alive(pid) && dead.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(20));
            }
            if alive(pid) {
                let _ = std::process::Command::new("kill")
                    .args(["-KILL", &pid.to_string()])
                    .status();
                outlived.push((i, delay));
            }
        }
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    for t in load {
        t.join().unwrap();
    }
    assert!(
        outlived.is_empty(),
        "stages outlived pipe (rep, kill delay): {outlived:?}"
    );
}

#[test]
fn stages_cannot_change_their_inputs_and_reports_get_ordinary_permissions() {
    let p = TestProject::new();
    p.pipeline(
        "w",
        r#"version: 1
stages:
  a:
    kind: command
    publish: true
    params:
      argv: [sh, -c, 'echo a > {out}/a.txt']
  bad:
    kind: command
    inputs: { a: a }
    params:
      argv: [sh, -c, 'echo junk > {inputs.a}/scratch.tmp && echo x > {out}/x.txt']
  good:
    kind: command
    inputs: { a: a }
    params:
      argv: [sh, -c, 'ls {inputs.a} > {out}/ls.txt']
"#,
    );
    let r = p.run("w", &["--keep-going"]);
    assert_eq!(r.code, 4, "{}", r.stderr);
    assert_eq!(r.with_status("failed"), ["bad"]);
    assert!(
        r.stderr.contains("scratch.tmp") || r.stderr.contains("Permission denied"),
        "{}",
        r.stderr
    );
    let show = p.pipe(&["show", "pipelines/w.yaml", "good"]).success();
    assert!(show.stdout.contains("ls.txt"), "{}", show.stdout);
    let mode = std::fs::metadata(p.path().join("reports/w/a/a.txt"))
        .unwrap()
        .permissions()
        .mode();
    assert_eq!(
        mode & 0o777,
        0o644,
        "reports are the user's, not the world's"
    );
    assert_eq!(p.pipe(&["cache", "verify"]).code, 0);
}

#[test]
fn gc_keeps_what_it_cannot_attribute() {
    let p = TestProject::new();
    p.pipeline(
        "g",
        "version: 1\nstages:\n  a:\n    kind: command\n    params:\n      argv: [sh, -c, 'echo a > {out}/a.txt']\n",
    );
    p.run("g", &[]).success();
    for j in p.cache_entries("runs") {
        std::fs::write(j, "{ not json").unwrap();
    }
    let r = p.pipe(&["cache", "gc"]).success();
    assert!(
        r.stderr.contains("unreadable") || r.stdout.contains("unreadable"),
        "{}{}",
        r.stdout,
        r.stderr
    );
    assert_eq!(p.cache_entries("ac").len(), 1, "gc dropped a result");
    let again = p.run("g", &[]).success();
    assert!(again.ran().is_empty());
}

#[test]
fn sweeps_beyond_the_budget_are_refused_with_their_count() {
    let p = TestProject::new();
    let list = |n: usize| (0..n).map(|i| i.to_string()).collect::<Vec<_>>().join(", ");
    p.pipeline(
        "huge",
        &format!(
            "version: 1\nstages:\n  a:\n    kind: command\n    matrix:\n      vars.x: [{l}]\n      vars.y: [{l}]\n      vars.z: [{l}]\n    params:\n      argv: [echo, '{{vars.x}}{{vars.y}}{{vars.z}}']\n",
            l = list(1000)
        ),
    );
    let r = within(p.command(&["plan", "pipelines/huge.yaml"]), 20);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(r.stderr.contains("1000000000 instances"), "{}", r.stderr);
    let r = within(
        {
            let mut c = p.command(&["plan", "pipelines/huge.yaml"]);
            c.env("PIPE_MAX_INSTANCES", "10");
            c
        },
        20,
    );
    assert_eq!(r.code, 3);
    // Fan-out multiplies too.
    p.pipeline(
        "fan",
        &format!(
            "version: 1\nstages:\n  a:\n    kind: command\n    matrix: {{ vars.x: [{l}] }}\n    params: {{ argv: [echo, '{{vars.x}}'] }}\n  b:\n    kind: command\n    inputs: {{ a: a }}\n    matrix: {{ vars.y: [{l}] }}\n    params: {{ argv: [echo, '{{vars.y}}'] }}\n",
            l = list(2000)
        ),
    );
    let r = within(p.command(&["plan", "pipelines/fan.yaml"]), 20);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(r.stderr.contains("4000000 instances"), "{}", r.stderr);
}

/// One axis of 200,000 values: loading is linear (it took 45 s when duplicate detection was
/// quadratic); the bound is loose, the benchmark holds the figure.
#[test]
fn one_large_axis_loads_in_linear_time() {
    let p = TestProject::new();
    let list = (0..200_000)
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    p.pipeline(
        "wide",
        &format!("version: 1\nstages:\n  a:\n    kind: command\n    matrix: {{ vars.x: [{list}] }}\n    params: {{ argv: [echo, '{{vars.x}}'] }}\n"),
    );
    let r = within(p.command(&["dag", "pipelines/wide.yaml", "--stages"]), 30);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[test]
fn duplicate_keys_sets_through_scalars_and_bad_env_names_are_errors() {
    let p = TestProject::new();
    p.pipeline(
        "dup",
        "version: 1\nstages:\n  a:\n    kind: command\n    params:\n      argv: [echo, '{vars.x}']\n      vars:\n        x: 1\n        x: 2\n      argv: [echo]\n",
    );
    let r = p.pipe(&["plan", "pipelines/dup.yaml"]);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(r.stderr.contains("duplicate key `x`"), "{}", r.stderr);
    assert!(r.stderr.contains("duplicate key `argv`"), "{}", r.stderr);
    assert!(
        r.stderr.contains(":9:"),
        "the second position: {}",
        r.stderr
    );
    assert!(
        r.stderr.contains("line 8"),
        "the first position: {}",
        r.stderr
    );

    p.pipeline(
        "set",
        "version: 1\nstages:\n  a:\n    kind: command\n    params:\n      argv: [echo, '{vars.x}']\n      vars: { x: hello }\n",
    );
    let r = p.pipe(&["plan", "pipelines/set.yaml", "--set", "a.vars.x.y.z=1"]);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(
        r.stderr.contains("`vars.x` is a string, not a mapping"),
        "{}",
        r.stderr
    );

    p.pipeline(
        "env",
        "version: 1\nstages:\n  a:\n    kind: command\n    params:\n      argv: [echo]\n      env: { 'A=B': x, '': y }\n",
    );
    let r = p.pipe(&["plan", "pipelines/env.yaml"]);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("`A=B` is not an environment variable name"),
        "{}",
        r.stderr
    );
}
