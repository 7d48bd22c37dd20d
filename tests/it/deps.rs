//! `deps:`: the project files a stage reads join its key by content. Edits rerun exactly
//! what reads them, reverts and touches rerun nothing, folders notice added and removed
//! files, paths out of the project are refused, undeclared reads are flagged, and clones at
//! other paths share results through a remote.

use std::path::Path;

use crate::support::{TestProject, dir_remote_toml, mkfifo};

/// `a` copies its script's output, `b` reads `a`, `c` hashes a folder; `d` is independent.
const PIPELINE: &str = r#"version: 1
stages:
  a:
    kind: command
    deps: { script: a.sh }
    params: { argv: [sh, "{deps.script}", "{out}/a.txt"], outputs: [a.txt] }
  b:
    kind: command
    inputs: { a: a }
    params: { argv: [sh, -c, "cat {inputs.a}/a.txt > {out}/b.txt"], outputs: [b.txt] }
  c:
    kind: command
    deps: [data/]
    params: { argv: [sh, -c, "ls data > {out}/c.txt"], outputs: [c.txt] }
  d:
    kind: command
    params: { argv: [sh, -c, "echo d > {out}/d.txt"], outputs: [d.txt] }
"#;

fn project() -> TestProject {
    let p = TestProject::new();
    p.pipeline("t", PIPELINE);
    write(&p, "pipelines/a.sh", "echo one > \"$1\"\n");
    write(&p, "pipelines/data/x.csv", "1\n");
    p
}

fn write(p: &TestProject, rel: &str, text: &str) {
    let path = p.path().join(rel);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

fn plan_text(p: &TestProject) -> String {
    p.pipe(&["plan", "pipelines/t.yaml", "-v"]).success().stdout
}

#[test]
fn editing_a_dep_reruns_its_stage_and_descendants_and_reverting_it_is_a_hit() {
    let p = project();
    assert_eq!(p.run("t", &[]).success().ran(), ["a", "b", "c", "d"]);
    write(&p, "pipelines/a.sh", "echo two > \"$1\"\n");
    let plan = plan_text(&p);
    assert!(plan.contains("dep `script`: `a.sh` changed"), "{plan}");
    assert_eq!(p.run("t", &[]).success().ran(), ["a", "b"]);
    // Back to the first version: both results are in the cache.
    write(&p, "pipelines/a.sh", "echo one > \"$1\"\n");
    assert!(p.run("t", &[]).success().ran().is_empty());
    // New mtime, same bytes: nothing reruns.
    std::thread::sleep(std::time::Duration::from_millis(20));
    write(&p, "pipelines/a.sh", "echo one > \"$1\"\n");
    assert!(p.run("t", &[]).success().ran().is_empty());
}

#[test]
fn a_folder_dep_notices_added_removed_and_changed_files() {
    let p = project();
    p.run("t", &[]).success();
    write(&p, "pipelines/data/y.csv", "2\n");
    let plan = plan_text(&p);
    assert!(plan.contains("dep `data/`: `data/y.csv` added"), "{plan}");
    assert_eq!(p.run("t", &[]).success().ran(), ["c"]);
    write(&p, "pipelines/data/y.csv", "3\n");
    assert!(plan_text(&p).contains("`data/y.csv` changed"));
    assert_eq!(p.run("t", &[]).success().ran(), ["c"]);
    std::fs::remove_file(p.path().join("pipelines/data/x.csv")).unwrap();
    assert!(plan_text(&p).contains("`data/x.csv` removed"));
    assert_eq!(p.run("t", &[]).success().ran(), ["c"]);
    // Back to the first contents: a hit.
    std::fs::remove_file(p.path().join("pipelines/data/y.csv")).unwrap();
    write(&p, "pipelines/data/x.csv", "1\n");
    assert!(p.run("t", &[]).success().ran().is_empty());
    // Python's bytecode cache beside the files is not part of the folder.
    write(&p, "pipelines/data/__pycache__/m.pyc", "junk");
    assert!(p.run("t", &[]).success().ran().is_empty());
}

#[test]
fn deps_out_of_the_project_or_not_files_are_refused_where_they_are_written() {
    let p = project();
    let outside = tempfile::tempdir().unwrap();
    std::fs::write(outside.path().join("secret.txt"), "s").unwrap();
    std::os::unix::fs::symlink(
        outside.path().join("secret.txt"),
        p.path().join("pipelines/link.txt"),
    )
    .unwrap();
    mkfifo(&p.path().join("pipelines/fifo"));
    let abs = outside.path().join("secret.txt");
    for (dep, says) in [
        ("link.txt".to_string(), "outside the project folder"),
        ("../../x.txt".to_string(), "leaves the project folder"),
        (abs.display().to_string(), "is an absolute path"),
        ("fifo".to_string(), "is a FIFO"),
        (
            "missing.py".to_string(),
            "does not exist in the pipeline's folder",
        ),
    ] {
        let text = format!(
            "version: 1\nstages:\n  s:\n    kind: command\n    deps: [\"{dep}\"]\n    params: {{ argv: [\"true\"] }}\n"
        );
        p.pipeline("bad", &text);
        let r = p.pipe(&["plan", "pipelines/bad.yaml"]);
        assert_eq!(r.code, 3, "{dep}: {}", r.stderr);
        assert!(r.stderr.contains(says), "{dep}: {}", r.stderr);
        assert!(
            r.stderr.contains("pipelines/bad.yaml:5:12: error: dep"),
            "{dep}: not located: {}",
            r.stderr
        );
    }
}

#[test]
fn an_undeclared_script_is_flagged_and_strict_deps_refuses_it() {
    let p = TestProject::new();
    write(&p, "pipelines/train.py", "print(1)\n");
    p.pipeline(
        "u",
        "version: 1\nstages:\n  train:\n    kind: command\n    params: { argv: [python3, train.py] }\n  inline:\n    kind: command\n    params: { argv: [python3, -c, \"print(2)\"] }\n",
    );
    let r = p.pipe(&["plan", "pipelines/u.yaml"]).success();
    let warning = "`train.py` is read by the command of stage `train` but not declared in deps: editing it will not rerun the stage";
    assert!(r.stderr.contains(warning), "{}", r.stderr);
    assert!(r.stderr.contains("pipelines/u.yaml:5:"), "{}", r.stderr);
    assert_eq!(r.stderr.matches("warning:").count(), 1, "{}", r.stderr);
    let r = p.run("u", &["--strict-deps"]);
    assert_eq!(r.code, 3, "{}", r.stderr);
    assert!(
        r.stderr.contains("error: `train.py` is read"),
        "{}",
        r.stderr
    );
    // Declared: no warning.
    p.pipeline(
        "u",
        "version: 1\nstages:\n  train:\n    kind: command\n    deps: [train.py]\n    params: { argv: [python3, train.py] }\n",
    );
    let r = p.pipe(&["plan", "pipelines/u.yaml"]).success();
    assert!(!r.stderr.contains("warning"), "{}", r.stderr);
}

#[test]
fn matrix_values_choose_a_dep_and_a_glob_expands_to_its_files() {
    let p = TestProject::new();
    write(&p, "pipelines/configs/small.yaml", "n: 1\n");
    write(&p, "pipelines/configs/big.yaml", "n: 2\n");
    p.pipeline(
        "m",
        r#"version: 1
stages:
  fit:
    kind: command
    matrix: { vars.model: [small, big] }
    deps: { config: "configs/{vars.model}.yaml", all: "configs/*.yaml" }
    params:
      vars: {}
      argv: [sh, -c, "cat $0 > {out}/cfg.txt; echo $@ >> {out}/cfg.txt", "{deps.config}", "{deps.all}"]
      outputs: [cfg.txt]
"#,
    );
    let r = p.run("m", &[]).success();
    assert_eq!(r.ran(), ["fit[vars.model=big]", "fit[vars.model=small]"]);
    write(&p, "pipelines/configs/big.yaml", "n: 3\n");
    // The glob reads both files, so both rerun; only big's own config changed.
    let plan = p.pipe(&["plan", "pipelines/m.yaml", "-v"]).success().stdout;
    assert!(
        plan.contains("dep `config`: `configs/big.yaml` changed"),
        "{plan}"
    );
    assert!(
        plan.contains("dep `all`: `configs/big.yaml` changed"),
        "{plan}"
    );
    let r = p.run("m", &[]).success();
    assert_eq!(r.ran().len(), 2);
}

#[test]
fn a_set_list_replaces_a_matrix_axis() {
    let p = TestProject::new();
    p.pipeline(
        "s",
        "version: 1\nstages:\n  g:\n    kind: command\n    matrix: { vars.n: [1, 2] }\n    params: { vars: {}, argv: [\"true\"] }\n",
    );
    let r = p.run("s", &["--set", "g.vars.n=[1, 5, 7]"]).success();
    assert_eq!(r.ran(), ["g[vars.n=1]", "g[vars.n=5]", "g[vars.n=7]"]);
    let r = p.pipe(&["plan", "pipelines/s.yaml", "--set", "g.vars.n=3"]);
    assert_eq!(r.code, 3);
    assert!(r.stderr.contains("give a list to replace"), "{}", r.stderr);
}

/// Copies the files of a project (its pipelines and scripts, no cache) to `to`.
fn clone_into(from: &Path, to: &Path) {
    for rel in ["pipelines/t.yaml", "pipelines/a.sh", "pipelines/data/x.csv"] {
        let dest = to.join(rel);
        std::fs::create_dir_all(dest.parent().unwrap()).unwrap();
        std::fs::copy(from.join(rel), dest).unwrap();
    }
}

#[test]
fn two_clones_at_different_paths_share_results_through_a_remote() {
    let remote = tempfile::tempdir().unwrap();
    let toml = dir_remote_toml(remote.path());
    let first = project();
    // A stage that names its folder: it joins the key relative to the project.
    let text = PIPELINE.to_string()
        + "  e:\n    kind: command\n    params: { argv: [sh, -c, \"ls {pipeline_dir} > {out}/e.txt\"], outputs: [e.txt] }\n";
    first.pipeline("t", &text);
    std::fs::write(first.path().join("pipe.toml"), &toml).unwrap();
    assert_eq!(first.run("t", &["--push"]).success().ran().len(), 5);
    let second = TestProject::new();
    clone_into(first.path(), second.path());
    std::fs::write(second.path().join("pipe.toml"), &toml).unwrap();
    assert_ne!(first.path(), second.path());
    let r = second.run("t", &[]).success();
    assert!(
        r.ran().is_empty(),
        "the second clone computed {:?}",
        r.ran()
    );
}

#[test]
fn a_dep_edited_while_its_stage_runs_fails_the_instance_and_records_nothing() {
    let p = TestProject::new();
    write(&p, "pipelines/self.sh", "echo x > \"$1\"\n");
    // The command rewrites its own script after reading it, with other bytes.
    p.pipeline(
        "e",
        r#"version: 1
stages:
  s:
    kind: command
    deps: { script: self.sh }
    params: { argv: [sh, -c, "sh {deps.script} {out}/f; echo '# edited' >> {deps.script}"], outputs: [f] }
"#,
    );
    let r = p.run("e", &[]);
    assert_eq!(r.code, 4, "{}", r.stderr);
    assert!(
        r.stderr.contains("changed while the stage ran"),
        "{}",
        r.stderr
    );
    assert!(p.cache_entries("ac").is_empty(), "nothing recorded");
    // The edit stays; the next run hashes the new script and fails again, never serving.
    let r = p.run("e", &[]);
    assert_eq!(r.code, 4, "{}", r.stderr);
}
