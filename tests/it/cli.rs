//! Commands and exit codes as a user meets them.

use crate::support::{TestProject, dir_remote_toml, sh};

fn two_stage() -> String {
    format!(
        r#"version: 1
stages:
  gen:
    kind: command
    matrix: {{ vars.n: [1, 2] }}
    params:
      argv: {}
  use:
    kind: command
    inputs: {{ g: gen }}
    params:
      argv: {}
"#,
        sh("seq 1 {vars.n} > {out}/n.txt; echo generated {vars.n}"),
        sh("wc -l < {inputs.g}/n.txt > {out}/count.txt"),
    )
}

#[test]
fn help_and_version_exit_ok_and_bad_usage_exits_2() {
    let p = TestProject::new();
    assert_eq!(p.pipe(&["--help"]).code, 0);
    assert_eq!(p.pipe(&["--version"]).code, 0);
    assert_eq!(p.pipe(&["frobnicate"]).code, 2);
    let r = p.pipe(&["run", "pipelines/none.yaml"]);
    assert_eq!(r.code, 3, "a missing file is an invalid pipeline");
    assert!(r.stderr.contains("failed to read pipeline"), "{}", r.stderr);
}

#[test]
fn a_failure_skips_only_its_descendants_and_exits_4() {
    let p = TestProject::new();
    p.pipeline(
        "f",
        &format!(
            r#"version: 1
stages:
  bad:
    kind: command
    params: {{ argv: {} }}
  child:
    kind: command
    inputs: {{ b: bad }}
    params: {{ argv: ['true'] }}
  good:
    kind: command
    params: {{ argv: {} }}
"#,
            sh("echo boom >&2; exit 3"),
            sh("sleep 0.2; echo ok > {out}/ok.txt"),
        ),
    );
    let r = p.run("f", &["--keep-going"]);
    assert_eq!(r.code, 4, "{}", r.stderr);
    assert_eq!(r.with_status("failed"), ["bad"]);
    assert_eq!(r.with_status("skipped"), ["child"]);
    assert_eq!(r.ran(), ["good"]);
    assert!(r.stderr.contains("exited with"), "{}", r.stderr);
    // Fix nothing, rerun: `good` is kept.
    let r = p.run("f", &["--keep-going"]);
    assert_eq!(r.with_status("cached"), ["good"]);
}

#[test]
fn plan_why_show_and_dag_explain_the_pipeline() {
    let p = TestProject::new();
    p.pipeline("t", &two_stage());
    let table = p.pipe(&["plan", "pipelines/t.yaml"]).success().stdout;
    // stage, kind, instances, cached, will run, waiting.
    for row in [
        ["gen", "command", "2", "0", "2", "0"],
        ["use", "command", "2", "0", "0", "2"],
    ] {
        let line = table
            .lines()
            .find(|l| l.starts_with(&format!("{} ", row[0])));
        let cells: Vec<&str> = line.unwrap_or_default().split_whitespace().collect();
        assert_eq!(cells[..6], row, "{table}");
    }
    let plan = p.pipe(&["plan", "pipelines/t.yaml", "-v"]).success();
    assert!(
        plan.stdout.contains("will run  gen[vars.n=1]"),
        "{}",
        plan.stdout
    );
    assert!(
        plan.stdout.contains("waiting  use[vars.n=2]"),
        "{}",
        plan.stdout
    );
    p.run("t", &[]).success();
    let plan = p.pipe(&["plan", "pipelines/t.yaml"]).success();
    assert!(
        plan.stdout.contains("4 cached, 0 will run"),
        "{}",
        plan.stdout
    );

    let why = p
        .pipe(&[
            "why",
            "pipelines/t.yaml",
            "gen[vars.n=1]",
            "--set",
            "gen.argv=[echo]",
        ])
        .success();
    assert!(
        why.stdout.contains("`params.argv` changed"),
        "{}",
        why.stdout
    );
    let why = p
        .pipe(&[
            "why",
            "pipelines/t.yaml",
            "use[vars.n=1]",
            "--set",
            "gen.argv=[echo]",
        ])
        .success();
    assert!(
        why.stdout.contains("waits for `gen[vars.n=1]`"),
        "{}",
        why.stdout
    );

    let show = p
        .pipe(&["show", "pipelines/t.yaml", "gen[vars.n=2]"])
        .success();
    assert!(show.stdout.contains("n.txt"), "{}", show.stdout);
    assert!(
        show.stdout.contains("generated 2"),
        "the log is kept: {}",
        show.stdout
    );
    assert_eq!(p.pipe(&["show", "pipelines/t.yaml", "nope"]).code, 2);

    let dot = p.pipe(&["dag", "pipelines/t.yaml"]).success();
    assert!(dot.stdout.starts_with("digraph"), "{}", dot.stdout);
    assert_eq!(dot.stdout.matches("->").count(), 2);
    let mermaid = p
        .pipe(&["dag", "pipelines/t.yaml", "--format", "mermaid", "--stages"])
        .success();
    assert!(
        mermaid.stdout.contains("flowchart LR"),
        "{}",
        mermaid.stdout
    );
    assert_eq!(mermaid.stdout.matches("-->").count(), 1);
}

#[test]
fn stages_lists_every_kind_with_its_params() {
    let p = TestProject::new();
    let r = p.pipe(&["stages"]).success();
    assert!(r.stdout.contains("command (v1)"), "{}", r.stdout);
    assert!(r.stdout.contains("params: n, noise, seed"), "{}", r.stdout);
    let json: serde_json::Value =
        serde_json::from_str(&p.pipe(&["stages", "--json"]).success().stdout).unwrap();
    assert!(
        json.as_array()
            .unwrap()
            .iter()
            .any(|k| k["kind"] == "demo.fit")
    );
    // One kind: its inputs and the kinds each reads.
    let one = p.pipe(&["stages", "daa.train"]).success().stdout;
    assert!(one.starts_with("daa.train (v"), "{one}");
    assert_eq!(one.matches(" (v").count(), 1, "{one}");
    assert!(one.contains("[reads daa.risk_labels]"), "{one}");
    // Each param in words: its type, default or required, and its doc comment.
    assert!(
        one.contains("param `epochs`: integer ≥ 0, default 5 — Passes over the data."),
        "{one}"
    );
    assert!(one.contains("param `seed`: integer ≥ 0, required"), "{one}");
    assert!(
        one.contains("param `device`: one of `cpu`, `cuda`"),
        "{one}"
    );
    assert!(one.contains("resources: 1 thread slot"), "{one}");
    let solve = p.pipe(&["stages", "pendulum.risk_solve"]).success().stdout;
    assert!(solve.contains("resources: 2 thread slots"), "{solve}");
    let r = p.pipe(&["stages", "daa.trian"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("unknown stage kind `daa.trian`"),
        "{}",
        r.stderr
    );
}

#[test]
fn cache_ls_du_gc_keep_what_the_latest_runs_use() {
    let p = TestProject::new();
    p.pipeline("t", &two_stage());
    p.run("t", &[]).success();
    p.run("t", &["--set", "use.argv=[echo]"]).success();
    let ls = p.pipe(&["cache", "ls"]).success();
    assert_eq!(ls.stdout.lines().count(), 6, "{}", ls.stdout);
    assert!(
        p.pipe(&["cache", "du"])
            .success()
            .stdout
            .contains("6 records")
    );
    // The `--set` run is an experiment: gc keeps it and the file's own results alike.
    let dry = p.pipe(&["cache", "gc", "--dry-run"]).success();
    assert!(
        dry.stdout.contains("would remove 0 records"),
        "{}",
        dry.stdout
    );
    // Removed, it leaves what only it used to gc.
    let name = p
        .pipe(&["exp", "list", "pipelines/t.yaml"])
        .success()
        .stdout;
    let name = name.split_whitespace().next().unwrap().to_string();
    p.pipe(&["exp", "rm", "pipelines/t.yaml", &name]).success();
    let dry = p.pipe(&["cache", "gc", "--dry-run"]).success();
    assert!(
        dry.stdout.contains("would remove 2 records"),
        "{}",
        dry.stdout
    );
    p.pipe(&["cache", "gc"]).success();
    assert_eq!(p.pipe(&["cache", "ls"]).success().stdout.lines().count(), 4);
    // What the file's latest run used is still cached.
    let r = p.run("t", &[]).success();
    assert!(r.ran().is_empty(), "{:?}", r.ran());
    assert_eq!(p.pipe(&["cache", "verify"]).code, 0);
}

#[test]
fn reports_are_published_and_summary_file_written() {
    let p = TestProject::new();
    p.pipeline(
        "r",
        &format!(
            "version: 1\nstages:\n  report:\n    kind: command\n    publish: true\n    params: {{ argv: {} }}\n",
            sh("echo '# hello' > {out}/index.md")
        ),
    );
    let summary = p.path().join("summary.json");
    p.pipe(&[
        "run",
        "pipelines/r.yaml",
        "--summary",
        summary.to_str().unwrap(),
    ])
    .success();
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&summary).unwrap()).unwrap();
    assert_eq!(s["counts"]["ran"], 1);
    let page = std::fs::read_to_string(p.path().join("reports/r/report/index.md")).unwrap();
    assert_eq!(page, "# hello\n");
}

#[test]
fn plan_estimates_what_will_run_from_earlier_runs() {
    let p = TestProject::new();
    p.pipeline("t", &two_stage());
    let first = p.pipe(&["plan", "pipelines/t.yaml"]).success();
    assert!(
        first.stdout.contains("no earlier run of these stages"),
        "{}",
        first.stdout
    );
    p.run("t", &[]).success();
    // A new sweep value: no history of its own, so its stage's mean stands in.
    let text = two_stage().replace("[1, 2]", "[1, 2, 3]");
    p.pipeline("t", &text);
    let plan = p.pipe(&["plan", "pipelines/t.yaml", "--json"]).success();
    let v: serde_json::Value = serde_json::from_str(&plan.stdout).unwrap();
    let entry = |name: &str| {
        v["entries"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["name"] == name)
            .unwrap()
            .clone()
    };
    let new = entry("gen[vars.n=3]");
    assert_eq!(new["status"], "will_run");
    assert!(new["estimate_s"].as_f64().is_some_and(|s| s > 0.0), "{new}");
    assert_eq!(new["reasons"][0]["reason"], "new");
    assert!(
        entry("gen[vars.n=1]")["estimate_s"].is_null(),
        "cached: no estimate"
    );
    let text = p.pipe(&["plan", "pipelines/t.yaml", "-v"]).success().stdout;
    assert!(text.contains("estimated: "), "{text}");
    assert!(text.contains("of wall time at --jobs"), "{text}");
    let totals = &v["totals"];
    assert!(
        totals["wall_s"].as_f64().is_some_and(|w| w > 0.0),
        "{totals}"
    );
    assert!(
        totals["wall_s"].as_f64() <= totals["stage_s"].as_f64(),
        "{totals}"
    );
    assert_eq!(v["stages"][0]["stage"], "gen");
    // One slot: the instances run one after another, so the wall time is their sum.
    let one = p
        .pipe(&["plan", "pipelines/t.yaml", "--json", "--jobs", "1"])
        .success();
    let one: serde_json::Value = serde_json::from_str(&one.stdout).unwrap();
    let (wall, sum) = (
        one["totals"]["wall_s"].as_f64().unwrap(),
        one["totals"]["stage_s"].as_f64().unwrap(),
    );
    assert!((wall - sum).abs() < 1e-9, "{}", one["totals"]);
    assert!(text.contains("will run  gen[vars.n=3]  (~"), "{text}");
}

#[test]
fn a_fresh_clone_plans_what_it_would_pull_and_estimates_the_rest_from_the_remote() {
    let remote = tempfile::tempdir().unwrap();
    let toml = dir_remote_toml(remote.path());
    let first = TestProject::new();
    first.pipeline("t", &two_stage());
    std::fs::write(first.path().join("pipe.toml"), &toml).unwrap();
    first.run("t", &["--push"]).success();
    // A colleague's clone: no journal, no local results; everything is on the remote.
    let second = TestProject::new();
    second.pipeline("t", &two_stage());
    std::fs::write(second.path().join("pipe.toml"), &toml).unwrap();
    let offline = second
        .pipe(&["plan", "pipelines/t.yaml", "--offline"])
        .success()
        .stdout;
    assert!(
        offline.contains("0 cached, 2 will run, 2 waiting") && !offline.contains("pull"),
        "{offline}"
    );
    let plan = second
        .pipe(&["plan", "pipelines/t.yaml", "--json"])
        .success();
    let v: serde_json::Value = serde_json::from_str(&plan.stdout).unwrap();
    for e in v["entries"].as_array().unwrap() {
        assert_eq!(e["status"], "will_pull", "{e}");
        assert!(e["pull_bytes"].as_u64().unwrap() > 0, "{e}");
    }
    assert_eq!(v["totals"]["will_pull"], 4, "{}", v["totals"]);
    assert_eq!(v["totals"]["will_run"], 0, "{}", v["totals"]);
    let text = second.pipe(&["plan", "pipelines/t.yaml"]).success().stdout;
    assert!(
        text.contains("4 will pull (") && text.contains("0 will run"),
        "{text}"
    );
    assert!(
        text.contains("will pull"),
        "the table has no pull column: {text}"
    );
    let run = second.run("t", &[]).success();
    assert_eq!(run.summary()["counts"]["pulled"], 4, "{}", run.stderr);
    assert!(run.stderr.contains("4 pulled, 0 ran"), "{}", run.stderr);
    // A third clone adds a point: two pulls each, and the new instances are estimated from
    // the durations the remote's records of their stages hold.
    let third = TestProject::new();
    third.pipeline("t", &two_stage().replace("[1, 2]", "[1, 2, 3]"));
    std::fs::write(third.path().join("pipe.toml"), &toml).unwrap();
    let plan = third
        .pipe(&["plan", "pipelines/t.yaml", "--json"])
        .success();
    let v: serde_json::Value = serde_json::from_str(&plan.stdout).unwrap();
    assert_eq!(v["totals"]["will_pull"], 4, "{}", v["totals"]);
    for e in v["entries"].as_array().unwrap() {
        if e["status"] != "will_pull" {
            assert!(e["estimate_s"].as_f64().is_some(), "no estimate: {e}");
        }
    }
    assert_eq!(v["totals"]["unestimated"], 0, "{}", v["totals"]);
    let text = third.pipe(&["plan", "pipelines/t.yaml"]).success().stdout;
    assert!(
        text.contains("2 of the estimates from the durations the remote"),
        "{text}"
    );
}

#[test]
fn run_and_plan_json_give_each_instance_its_matrix_values_typed() {
    let p = TestProject::new();
    p.pipeline(
        "m",
        "version: 1\nstages:\n  g:\n    kind: command\n    matrix: { vars.n: [1, 2], vars.tag: [a] }\n    params: { vars: {}, argv: [\"true\"] }\n",
    );
    let run = p.run("m", &[]).success().summary();
    let first = &run["instances"][0];
    assert_eq!(
        first["axes"],
        serde_json::json!({ "vars.n": 1, "vars.tag": "a" })
    );
    let plan = p.pipe(&["plan", "pipelines/m.yaml", "--json"]).success();
    let plan: serde_json::Value = serde_json::from_str(&plan.stdout).unwrap();
    assert_eq!(
        plan["entries"][1]["axes"],
        serde_json::json!({ "vars.n": 2, "vars.tag": "a" })
    );
}

#[test]
fn show_json_gives_axes_deps_the_output_folder_and_a_human_time() {
    let p = TestProject::new();
    std::fs::write(p.path().join("pipelines/scale.txt"), "2\n").unwrap();
    p.pipeline(
        "s",
        "version: 1\nstages:\n  g:\n    kind: command\n    matrix: { vars.n: [1, 2] }\n    deps: { scale: scale.txt }\n    params: { argv: [sh, -c, 'cat {deps.scale} > {out}/x; echo {vars.n} >> {out}/x'], outputs: [x] }\n",
    );
    p.run("s", &[]).success();
    let shown = p
        .pipe(&["show", "pipelines/s.yaml", "g[vars.n=2]", "--json"])
        .success();
    let v: serde_json::Value = serde_json::from_str(&shown.stdout).unwrap();
    assert_eq!(v["axes"], serde_json::json!({ "vars.n": 2 }));
    assert_eq!(v["status"], "cached");
    assert!(v["deps"]["scale"].is_string(), "{}", v["deps"]);
    let folder = std::path::PathBuf::from(v["result"]["folder"].as_str().unwrap());
    assert_eq!(std::fs::read(folder.join("x")).unwrap(), b"2\n2\n");
    assert_eq!(v["result"]["files"]["x"]["size"], 4);
    let started = v["result"]["started"].as_str().unwrap();
    assert!(
        started.ends_with(" UTC") && started.starts_with("20"),
        "{started}"
    );
    let text = p
        .pipe(&["show", "pipelines/s.yaml", "g[vars.n=2]"])
        .success();
    assert!(
        text.stdout.contains(&format!("started {started}")),
        "{}",
        text.stdout
    );
    // Not run yet: the instance and why, no result.
    p.pipeline(
        "s",
        &std::fs::read_to_string(p.pipeline_path("s"))
            .unwrap()
            .replace("[1, 2]", "[3]"),
    );
    let v: serde_json::Value = serde_json::from_str(
        &p.pipe(&["show", "pipelines/s.yaml", "g[vars.n=3]", "--json"])
            .success()
            .stdout,
    )
    .unwrap();
    assert_eq!(v["status"], "will_run");
    assert!(v.get("result").is_none());
}
