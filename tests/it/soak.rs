//! The cache under kills and concurrent runs, from outside, through the real binary: a
//! pipeline of 46 `command` instances (matrices, fan-outs, many readers of one result,
//! chains, gathers; outputs written in chunks, inputs read slowly, many stages writing
//! identical bytes, some readers that swallow a missing input as a shell would) is
//! - SIGKILLed at random moments, `PIPE_SOAK_KILLS` times (30 here; the long form is 200),
//!   with `pipe cache verify` clean after every kill, then run to the end: every output
//!   must equal a clean run's in a fresh cache;
//! - run `PIPE_SOAK_RUNS` times at once (4 here; the long form is 8) on one cache, half of
//!   them as a second pipeline sharing most stages, with `pipe cache gc` tried meanwhile:
//!   every run exits 0, every instance is computed once, and every output equals the
//!   clean run's.
//!
//! Long form: `PIPE_SOAK_KILLS=200 PIPE_SOAK_RUNS=8 cargo nextest run -E 'test(soak)'`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use rand::{Rng as _, SeedableRng as _};
use serde_json::Value;

use crate::support::{TestProject, finish};

fn env_count(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The soak pipeline; `chain` labels the stages only this pipeline has, `log` is where every
/// execution appends a line.
fn pipeline(chain: &str, log: &Path) -> String {
    let log = log.display();
    let mut y = format!(
        r#"version: 1
stages:
  gen:
    kind: command
    matrix: {{ vars.i: [1, 2, 3, 4, 5, 6, 7, 8] }}
    params:
      vars: {{ log: '{log}' }}
      argv: [sh, -c, 'echo gen >> {{vars.log}}; for k in 1 2 3; do echo "gen {{vars.i}} part $k" >> {{out}}/data.txt; sleep 0.02; done; echo same > {{out}}/common.txt']
  double:
    kind: command
    inputs: {{ g: gen }}
    params:
      vars: {{ log: '{log}' }}
      argv: [sh, -c, 'echo double >> {{vars.log}}; cd {{inputs.g}} && sleep 0.05 && cat data.txt data.txt > {{out}}/data.txt && ls > {{out}}/listing.txt && echo same > {{out}}/common.txt']
  sum:
    kind: command
    inputs: {{ d: {{ gather: double }} }}
    params:
      vars: {{ log: '{log}' }}
      argv: [sh, -c, 'echo sum >> "$0"; for d in "$@"; do cat "$d/data.txt" "$d/listing.txt" || exit 1; sleep 0.01; done > {{out}}/all.txt; echo same > {{out}}/common.txt', '{{vars.log}}', '{{inputs.d}}']
  probe:
    kind: command
    inputs: {{ s: sum }}
    matrix: {{ vars.k: [1, 2, 3, 4, 5, 6] }}
    params:
      vars: {{ log: '{log}' }}
      argv: [sh, -c, 'echo probe >> {{vars.log}}; echo same > {{out}}/common.txt; cd {{inputs.s}}; sleep 0.0{{vars.k}}; ls > {{out}}/seen.txt; cat all.txt 2>/dev/null | wc -l > {{out}}/lines.txt; echo {{vars.k}} > {{out}}/k.txt']
  twin:
    kind: command
    matrix: {{ vars.j: [1, 2, 3, 4, 5, 6, 7, 8] }}
    params:
      vars: {{ log: '{log}' }}
      argv: [sh, -c, 'echo twin >> {{vars.log}}; echo twin $(( {{vars.j}} % 2 )) > {{out}}/t.txt; sleep 0.03; echo same > {{out}}/common.txt']
"#
    );
    let mut prev = "sum".to_string();
    for k in 1..=14 {
        let id = format!("c{k}");
        y.push_str(&format!(
            r#"  {id}:
    kind: command
    inputs: {{ p: {prev} }}
    params:
      vars: {{ log: '{log}' }}
      argv: [sh, -c, 'echo {id} >> {{vars.log}}; sleep 0.03; cd {{inputs.p}} && test -s all.txt && (cat all.txt; echo {chain}-{id}) > {{out}}/all.txt && ls > {{out}}/seen.txt && echo same > {{out}}/common.txt']
"#
        ));
        prev = id;
    }
    y.push_str(&format!(
        r#"  final:
    kind: command
    publish: true
    inputs: {{ last: {prev}, t: {{ gather: twin }}, pr: {{ gather: probe }} }}
    params:
      vars: {{ log: '{log}' }}
      argv: [sh, -c, 'echo final >> "$0"; cat "$1/all.txt" > {{out}}/final.txt || exit 1; shift; for t in "$@"; do cat "$t"/*.txt || exit 1; done >> {{out}}/final.txt', '{{vars.log}}', '{{inputs.last}}', '{{inputs.t}}', '{{inputs.pr}}']
"#
    ));
    y
}

/// Instance → output digest, from a `--json` run summary.
fn outputs(summary: &Value) -> BTreeMap<String, String> {
    summary["instances"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| {
            (
                i["name"].as_str().unwrap().to_string(),
                i["outputs"].as_str().unwrap_or("none").to_string(),
            )
        })
        .collect()
}

fn clean_outputs(name: &str, chain: &str) -> BTreeMap<String, String> {
    let clean = TestProject::new();
    let log = clean.path().join("exec.log");
    clean.pipeline(name, &pipeline(chain, &log));
    // One at a time: the reference cannot race with itself.
    let r = clean.run(name, &["--jobs", "1"]).success();
    outputs(&r.summary())
}

/// Every lock in the cache can be taken at once: no killed run left one held.
fn no_lock_held(p: &TestProject) {
    for lock in p.cache_entries("locks") {
        let f = std::fs::File::open(&lock).unwrap();
        assert!(f.try_lock().is_ok(), "a stale lock: {}", lock.display());
    }
}

fn verify_clean(p: &TestProject, after: &str) {
    let v = p.pipe(&["cache", "verify"]);
    assert_eq!(v.code, 0, "after {after}: {}\n{}", v.stdout, v.stderr);
}

#[expect(clippy::print_stderr, reason = "its figures are its report")]
#[test]
fn soak_random_kills_never_leave_a_wrong_result() {
    let kills = env_count("PIPE_SOAK_KILLS", 30);
    let p = TestProject::new();
    let log = p.path().join("exec.log");
    p.pipeline("soak", &pipeline("A", &log));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
    let clock = Instant::now();
    let mut completed = 0;
    for k in 0..kills {
        let jobs = ["1", "2", "4"][k % 3];
        let before: BTreeSet<_> = p.cache_entries("ac").into_iter().collect();
        let mut child = p
            .command(&["run", "pipelines/soak.yaml", "--jobs", jobs])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(rng.random_range(0..1200)));
        let finished = child.try_wait().unwrap().is_some();
        let _ = child.kill();
        child.wait().unwrap();
        verify_clean(&p, &format!("kill {k} (--jobs {jobs})"));
        let after: BTreeSet<_> = p.cache_entries("ac").into_iter().collect();
        assert!(before.is_subset(&after), "kill {k} lost a finished result");
        // A run that finished first, and every fifth kill, drop half the results, so that
        // kills keep landing in the middle of work.
        completed += usize::from(finished);
        if finished || k % 5 == 4 {
            for r in p.cache_entries("ac").iter().step_by(2) {
                std::fs::remove_file(r).unwrap();
            }
        }
    }
    let end = p.run("soak", &["--jobs", "4"]).success();
    let soaked = outputs(&end.summary());
    assert_eq!(
        soaked,
        clean_outputs("soak", "A"),
        "a wrong result was served"
    );
    verify_clean(&p, "the final run");
    no_lock_held(&p);
    eprintln!(
        "soak: {kills} kills ({completed} runs had finished first), {:.1}s",
        clock.elapsed().as_secs_f64()
    );
}

#[test]
fn soak_concurrent_runs_all_succeed_and_compute_each_instance_once() {
    let runs = env_count("PIPE_SOAK_RUNS", 4);
    let p = TestProject::new();
    let log = p.path().join("exec.log");
    p.pipeline("a", &pipeline("A", &log));
    p.pipeline("b", &pipeline("B", &log));
    let children: Vec<_> = (0..runs)
        .map(|k| {
            let file = if k % 2 == 0 {
                "pipelines/a.yaml"
            } else {
                "pipelines/b.yaml"
            };
            let jobs = ["2", "4"][k % 2];
            p.command(&["run", file, "--json", "--jobs", jobs])
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    // gc while they run: refused as busy, or (between runs) harmless.
    std::thread::sleep(Duration::from_millis(300));
    let gc = p.pipe(&["cache", "gc"]);
    assert!(gc.code == 0 || gc.code == 5, "{}", gc.stderr);
    let mut ran = 0;
    let mut keys = BTreeSet::new();
    let mut results: Vec<(usize, BTreeMap<String, String>)> = Vec::new();
    for (k, c) in children.into_iter().enumerate() {
        let r = finish(c.wait_with_output().unwrap());
        assert_eq!(r.code, 0, "concurrent run {k} failed:\n{}", r.stderr);
        ran += r.ran().len();
        for i in r.summary()["instances"].as_array().unwrap() {
            keys.insert(i["fingerprint"].as_str().unwrap().to_string());
        }
        results.push((k, outputs(&r.summary())));
    }
    let executions = std::fs::read_to_string(&log).unwrap().lines().count();
    assert_eq!(
        executions, ran,
        "executions against instances reported as ran"
    );
    assert_eq!(
        executions,
        keys.len(),
        "an instance was computed more than once"
    );
    let (clean_a, clean_b) = (clean_outputs("a", "A"), clean_outputs("b", "B"));
    for (k, got) in results {
        let want = if k % 2 == 0 { &clean_a } else { &clean_b };
        assert_eq!(&got, want, "run {k} was served a wrong result");
    }
    verify_clean(&p, "the concurrent runs");
    no_lock_held(&p);
}
