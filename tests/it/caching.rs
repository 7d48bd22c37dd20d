//! A second run executes nothing; a param edit reruns exactly its descendants; a rename
//! reruns nothing; identical upstream bytes stop the cascade; `--jobs` does not change
//! outputs.

use crate::support::{TestProject, sh};

/// a → b → d, c independent. `a` writes `x mod 2`, so x: 1 → 3 changes a's key but not
/// its bytes.
fn chain(x: i64, a_id: &str) -> String {
    format!(
        r#"version: 1
stages:
  {a_id}:
    kind: command
    params:
      argv: {}
      vars: {{ x: {x} }}
  b:
    kind: command
    inputs: {{ a: {a_id} }}
    params:
      argv: {}
      vars: {{ y: 1 }}
  c:
    kind: command
    params:
      argv: {}
  d:
    kind: command
    inputs: {{ b: b }}
    params:
      argv: {}
"#,
        sh("echo $(( {vars.x} % 2 )) > {out}/a.txt"),
        sh("cat {inputs.a}/a.txt > {out}/b.txt; echo {vars.y} >> {out}/b.txt"),
        sh("echo c > {out}/c.txt"),
        sh("cat {inputs.b}/b.txt {inputs.b}/b.txt > {out}/d.txt"),
    )
}

#[test]
fn second_run_executes_nothing() {
    let p = TestProject::new();
    p.pipeline("chain", &chain(1, "a"));
    let first = p.run("chain", &[]).success();
    assert_eq!(first.ran(), ["a", "b", "c", "d"]);
    let second = p.run("chain", &[]).success();
    assert!(second.ran().is_empty(), "{:?}", second.ran());
    assert_eq!(second.with_status("cached").len(), 4);
}

#[test]
fn param_edit_reruns_exactly_the_descendants() {
    let p = TestProject::new();
    p.pipeline("chain", &chain(1, "a"));
    p.run("chain", &[]).success();
    // b's own param: b and d rerun, a and c do not.
    let r = p.run("chain", &["--set", "b.vars.y=2"]).success();
    assert_eq!(r.ran(), ["b", "d"]);
    // x: 1 → 2 changes a's output: a, b, d rerun (b with y back at 1 is new too).
    p.pipeline("chain", &chain(2, "a"));
    let r = p.run("chain", &[]).success();
    assert_eq!(r.ran(), ["a", "b", "d"]);
}

#[test]
fn renaming_a_stage_reruns_nothing() {
    let p = TestProject::new();
    p.pipeline("chain", &chain(1, "a"));
    p.run("chain", &[]).success();
    p.pipeline("chain", &chain(1, "renamed"));
    let r = p.run("chain", &[]).success();
    assert!(r.ran().is_empty(), "{:?}", r.ran());
}

#[test]
fn identical_upstream_bytes_stop_the_cascade() {
    let p = TestProject::new();
    p.pipeline("chain", &chain(1, "a"));
    p.run("chain", &[]).success();
    // 3 mod 2 == 1 mod 2: a reruns (new key) and writes the same bytes.
    p.pipeline("chain", &chain(3, "a"));
    let r = p.run("chain", &[]).success();
    assert_eq!(r.ran(), ["a"]);
    assert_eq!(r.with_status("cached"), ["b", "c", "d"]);
}

#[test]
fn jobs_do_not_change_outputs() {
    let text = r#"version: 1
stages:
  gen:
    kind: command
    matrix: { vars.i: [1, 2, 3, 4, 5, 6, 7, 8] }
    params:
      argv: [sh, -c, 'seq 1 {vars.i} > {out}/n.txt; sleep 0.05']
  sum:
    kind: command
    inputs: { all: { gather: gen } }
    params:
      argv: [sh, -c, 'for d in "$@"; do cat "$d/n.txt"; done > {out}/all.txt', sum, '{inputs.all}']
"#;
    let digests = |jobs: &str| {
        let p = TestProject::new();
        p.pipeline("fan", text);
        let s = p.run("fan", &["--jobs", jobs]).success().summary();
        s["instances"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| {
                (
                    i["name"].as_str().unwrap().to_string(),
                    i["outputs"].clone(),
                )
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(digests("1"), digests("4"));
}
