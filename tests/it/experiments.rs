//! Experiments: a run with `--set` (or `--name`) keeps its own journal and reports, so `gc`
//! never collects the file's own results for it; journals keyed by the pipeline's path in
//! its project, so a moved or copied project keeps `why`, estimates and gc roots.

use std::path::Path;

use crate::support::{TestProject, files_under, sh};

/// Three values swept, gathered into a published report.
fn mine() -> String {
    format!(
        "version: 1\nstages:\n  gen:\n    kind: command\n    matrix: {{ vars.n: [1, 2, 3] }}\n    params: {{ argv: {}, outputs: [x] }}\n  sum:\n    kind: command\n    publish: true\n    inputs: {{ xs: {{ gather: gen }} }}\n    params:\n      argv: [sh, -c, 'for d in \"$@\"; do cat \"$d/x\"; done > {{out}}/all.txt', sum, '{{inputs.xs}}']\n      outputs: [all.txt]\n",
        sh("echo {vars.n} > {out}/x")
    )
}

#[test]
fn a_set_run_then_gc_keeps_both_and_its_reports_apart() {
    let p = TestProject::new();
    p.pipeline("mine", &mine());
    p.run("mine", &[]).success();
    let own = files_under(&p.path().join("reports/mine"));
    assert_eq!(own, [("sum/all.txt".to_string(), b"1\n2\n3\n".to_vec())]);
    let exp = p.run("mine", &["--set", "gen.vars.n=[1,2]"]).success();
    assert!(exp.stderr.contains("experiment `set-"), "{}", exp.stderr);
    let gc = p.pipe(&["cache", "gc"]).success();
    assert!(gc.stdout.contains("removed 0 records"), "{}", gc.stdout);
    // The file as written: everything cached, its report unchanged.
    let plan = p.pipe(&["plan", "pipelines/mine.yaml"]).success();
    assert!(
        plan.stdout.contains("4 instances: 4 cached"),
        "{}",
        plan.stdout
    );
    assert_eq!(files_under(&p.path().join("reports/mine")), own);
    // The experiment: its own folder, naming its overrides; cached too.
    let folders: Vec<String> = std::fs::read_dir(p.path().join("reports"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("mine@set-"))
        .collect();
    assert_eq!(folders.len(), 1, "{folders:?}");
    let folder = p.path().join("reports").join(&folders[0]);
    assert_eq!(
        std::fs::read(folder.join("sum/all.txt")).unwrap(),
        b"1\n2\n"
    );
    let note: serde_json::Value =
        serde_json::from_slice(&std::fs::read(folder.join("experiment.json")).unwrap()).unwrap();
    assert_eq!(note["overrides"], serde_json::json!(["gen.vars.n=[1,2]"]));
    assert_eq!(note["pipeline"], "pipelines/mine.yaml");
    let again = p.pipe(&["plan", "pipelines/mine.yaml", "--set", "gen.vars.n=[1,2]"]);
    assert!(
        again.stdout.contains("3 instances: 3 cached"),
        "{}",
        again.stdout
    );
    // Listed, then removed: gc then collects what only it used (its `sum`), and says why
    // on a dry run.
    let name = folders[0].trim_start_matches("mine@").to_string();
    let list = p.pipe(&["exp", "list", "pipelines/mine.yaml"]).success();
    assert!(
        list.stdout.contains(&name) && list.stdout.contains("--set gen.vars.n=[1,2]"),
        "{}",
        list.stdout
    );
    p.pipe(&["exp", "rm", "pipelines/mine.yaml", &name])
        .success();
    assert!(!folder.exists());
    let dry = p.pipe(&["cache", "gc", "--dry-run"]).success();
    assert!(
        dry.stdout
            .contains("would remove `sum`: no journal names it")
            && dry.stdout.contains("would remove 1 records"),
        "{}",
        dry.stdout
    );
    let gone = p.pipe(&["exp", "rm", "pipelines/mine.yaml", &name]);
    assert_eq!(gone.code, 2, "{}", gone.stderr);
    assert!(
        p.pipe(&["plan", "pipelines/mine.yaml"])
            .stdout
            .contains("4 cached")
    );
}

#[test]
fn a_named_experiment_keeps_its_name_and_bad_names_are_refused() {
    let p = TestProject::new();
    p.pipeline("mine", &mine());
    p.run("mine", &["--set", "gen.vars.n=[7]", "--name", "seven"])
        .success();
    assert_eq!(
        std::fs::read(p.path().join("reports/mine@seven/sum/all.txt")).unwrap(),
        b"7\n"
    );
    assert!(
        !p.path().join("reports/mine").exists(),
        "the file's own reports were written"
    );
    for bad in ["../x", "a/b", "", ".hidden", &"x".repeat(65)] {
        let r = p.pipe(&["run", "pipelines/mine.yaml", "--name", bad]);
        assert_eq!(r.code, 2, "{bad}: {}", r.stderr);
        assert!(
            r.stderr.contains("cannot name an experiment"),
            "{}",
            r.stderr
        );
    }
}

fn copy_tree(from: &Path, to: &Path) {
    let ok = std::process::Command::new("cp")
        .arg("-a")
        .arg(from)
        .arg(to)
        .status()
        .unwrap()
        .success();
    assert!(ok);
}

/// A stage whose script is a declared dep.
fn scaled() -> &'static str {
    "version: 1\nstages:\n  a:\n    kind: command\n    deps: { script: scale.py }\n    params: { argv: [sh, -c, 'python3 {deps.script} > {out}/x'], outputs: [x] }\n"
}

#[test]
fn a_copied_project_keeps_its_history_and_gc_names_journals_of_gone_pipelines() {
    let p = TestProject::new();
    p.pipeline("dep", scaled());
    std::fs::write(p.path().join("pipelines/scale.py"), "print(2)\n").unwrap();
    p.run("dep", &[]).success();
    let elsewhere = tempfile::tempdir().unwrap();
    let copy = elsewhere.path().join("copy");
    copy_tree(p.path(), &copy);
    std::fs::write(copy.join("pipelines/scale.py"), "print(3)\n").unwrap();
    let pipe = |args: &[&str]| {
        let out = std::process::Command::new(crate::support::pipe_bin())
            .args(args)
            .current_dir(&copy)
            .env_remove("PIPE_CACHE")
            .env("PIPE_USER_CONFIG", "/nonexistent")
            .output()
            .unwrap();
        crate::support::finish(out)
    };
    let why = pipe(&["why", "pipelines/dep.yaml", "a"]).success();
    assert!(
        why.stdout.contains("dep `script`: `scale.py` changed"),
        "{}",
        why.stdout
    );
    let plan = pipe(&["plan", "pipelines/dep.yaml"]).success();
    assert!(
        plan.stdout.contains("from the durations of earlier runs")
            && !plan.stdout.contains("unknown"),
        "{}",
        plan.stdout
    );
    // The pipeline goes: gc names its journal and keeps its results, unless asked.
    std::fs::remove_file(copy.join("pipelines/dep.yaml")).unwrap();
    let kept = pipe(&["cache", "gc"]).success();
    assert!(
        kept.stderr.contains("`pipelines/dep.yaml` no longer exist")
            && kept.stdout.contains("removed 0 records"),
        "{}{}",
        kept.stdout,
        kept.stderr
    );
    let dropped = pipe(&["cache", "gc", "--drop-missing"]).success();
    assert!(
        dropped.stdout.contains("removed 1 records"),
        "{}",
        dropped.stdout
    );
}

#[test]
fn a_journal_named_by_an_older_pipe_is_still_read() {
    let p = TestProject::new();
    p.pipeline("dep", scaled());
    std::fs::write(p.path().join("pipelines/scale.py"), "print(2)\n").unwrap();
    p.run("dep", &[]).success();
    // Rename the journal as an older pipe named it: the stem and the start of the digest of
    // the file's absolute path.
    let runs = p.path().join("cache/v1/runs");
    let journal = std::fs::read_dir(&runs)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let abs = std::fs::canonicalize(p.pipeline_path("dep")).unwrap();
    let old = format!(
        "dep-{}.json",
        &blake3::hash(abs.to_string_lossy().as_bytes()).to_hex()[..12]
    );
    std::fs::rename(&journal, runs.join(&old)).unwrap();
    std::fs::write(p.path().join("pipelines/scale.py"), "print(3)\n").unwrap();
    let why = p.pipe(&["why", "pipelines/dep.yaml", "a"]).success();
    assert!(why.stdout.contains("`scale.py` changed"), "{}", why.stdout);
    // The next run writes the new name and removes the old one.
    p.run("dep", &[]).success();
    let names: Vec<String> = std::fs::read_dir(&runs)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    assert_ne!(names[0], old);
}
