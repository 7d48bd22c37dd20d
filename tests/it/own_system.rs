//! Risk-driven design of a user's own system from files: `pipelines/taxi-quick.yaml` end to
//! end (numpy writes the MDP, pipe solves and exports it, numpy trains and flies the
//! designs); the Python reader of an exported risk against known values; a damaged MDP gives
//! a located message and caches nothing. The Python side needs numpy (`scripts/test` makes a
//! virtual environment with `scripts/python/up.sh` and sets `PIPE_TEST_PYTHON=1`, which
//! makes its absence an error; without it these tests say they are skipped).

use std::path::Path;
use std::process::Command;

use crate::support::TestProject;

/// Whether `python3` on PATH has numpy (an error when `PIPE_TEST_PYTHON` says it must).
fn numpy() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        ok || std::env::var_os("PIPE_TEST_PYTHON").is_none(),
        "PIPE_TEST_PYTHON is set but python3 has no numpy: `eval \"$(bash scripts/python/up.sh)\"`"
    );
    if !ok {
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "skipped: python3 has no numpy (scripts/test makes a virtual environment with it)"
        );
    }
    ok
}

fn repo(path: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// A project with the taxi scripts, the Python reader and the quick pipeline.
fn taxi_project() -> TestProject {
    let p = TestProject::new();
    let scripts = p.path().join("pipelines/taxi");
    std::fs::create_dir_all(&scripts).unwrap();
    for e in std::fs::read_dir(repo("pipelines/taxi")).unwrap() {
        let e = e.unwrap();
        if e.path().extension().is_some_and(|x| x == "py") {
            std::fs::copy(e.path(), scripts.join(e.file_name())).unwrap();
        }
    }
    std::fs::create_dir_all(p.path().join("python")).unwrap();
    std::fs::copy(
        repo("python/pipe_risk.py"),
        p.path().join("python/pipe_risk.py"),
    )
    .unwrap();
    p.pipeline(
        "taxi-quick",
        &std::fs::read_to_string(repo("pipelines/taxi-quick.yaml")).unwrap(),
    );
    p
}

fn csv_rows(path: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(|c| c.trim_matches('"').to_string()))
                .collect()
        })
        .collect()
}

fn sorted(mut v: Vec<String>) -> Vec<String> {
    v.sort();
    v
}

#[test]
fn the_quick_taxi_pipeline_designs_a_third_system_and_reruns_only_what_an_edit_feeds() {
    if !numpy() {
        return;
    }
    let p = taxi_project();
    let first = p.run("taxi-quick", &["--jobs", "2"]).success();
    // mdp, risk, rho, 3 proposals, 3 risk data sets, 12 trainings, 12 evaluations, perfect,
    // summary, report.
    assert_eq!(first.ran().len(), 36, "{:?}", first.ran());
    let dir = p.path().join("reports/taxi-quick/report");
    for f in [
        "designs.csv",
        "designs.parquet",
        "paired.csv",
        "paired.parquet",
        "references.csv",
        "failures.svg",
        "index.html",
        "README.md",
    ] {
        assert!(dir.join(f).is_file(), "no {f}");
    }
    let designs = csv_rows(&dir.join("designs.csv"));
    let names: Vec<&str> = designs.iter().map(|d| d["design"].as_str()).collect();
    assert_eq!(
        names,
        ["baseline", "risk loss (λ = 1)", "risk data", "both (λ = 1)"]
    );
    for d in &designs {
        assert_eq!(d["trials"], "3", "{d:?}");
        assert_eq!(d["episodes"], "300", "{d:?}");
        let rate: f64 = d["failure_rate_mean"].parse().unwrap();
        assert!((0.0..=1.0).contains(&rate), "{d:?}");
        if d["design"] != "baseline" {
            let pv: f64 = d["sign_flip_p"].parse().unwrap();
            assert!((0.0..=1.0).contains(&pv), "{d:?}");
        }
    }
    let perfect: f64 = csv_rows(&dir.join("references.csv"))[0]["failure_rate"]
        .parse()
        .unwrap();
    let baseline: f64 = designs[0]["failure_rate_mean"].parse().unwrap();
    assert!(
        perfect <= baseline,
        "perfect perception fails {perfect}, the baseline {baseline}"
    );
    crate::support::browser::assert_tables_fit(&dir.join("index.html"));
    // The risk-driven data set follows the risk weight: the states it kept weigh more, on
    // average, than the proposals it drew them from.
    for seed in 1..=3 {
        let out =
            crate::support::outputs_of(&p, "taxi-quick", &format!("risk_data[vars.seed={seed}]"));
        let s: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        let (kept, drawn) = (
            s["mean_weight_of_accepted"].as_f64().unwrap(),
            s["mean_weight_of_proposals_used"].as_f64().unwrap(),
        );
        assert!(kept > 1.5 * drawn, "seed {seed}: {s}");
        assert_eq!(s["accepted"], 400);
    }

    assert!(p.run("taxi-quick", &[]).success().ran().is_empty());
    // Editing the dynamics reruns the MDP, the solve and everything after it, never the
    // proposals (which do not read it).
    let dynamics = p.path().join("pipelines/taxi/dynamics.py");
    let text = std::fs::read_to_string(&dynamics).unwrap();
    std::fs::write(
        &dynamics,
        text.replace("OMEGA_MAX = 8.0", "OMEGA_MAX = 7.0"),
    )
    .unwrap();
    let ran = sorted(p.run("taxi-quick", &["--jobs", "2"]).success().ran());
    assert_eq!(ran.len(), 36 - 3, "{ran:?}");
    assert!(!ran.iter().any(|n| n.starts_with("proposals")), "{ran:?}");
    assert!(ran.contains(&"mdp".to_string()) && ran.contains(&"risk".to_string()));
}

/// The chain of `src/risk/mdp_files` tests, written by numpy: x ∈ {0, 1}, ε ∈ {0, 1} with
/// p 0.7 / 0.3; from layer 1 a state moves to x' = ε; layer 0 ends with cost x.
const CHAIN: &str = r#"
import json, os, sys
import numpy as np
out = sys.argv[1]
os.makedirs(os.path.join(out, "transitions"))
json.dump({"format": 1, "state": [{"name": "x", "cuts": [0.0, 1.0]}],
           "error": [{"name": "eps", "cuts": [0.0, 1.0]}], "layers": 2,
           "atoms": {"min": 0.0, "max": 1.0, "count": 3}, "cost": "x at the end"},
          open(os.path.join(out, "mdp.json"), "w"))
np.save(os.path.join(out, "error_model.npy"), np.array([[0.7, 0.3], [0.7, 0.3]]))
layer, state, error = (np.array(v) for v in zip(*[(l, s, e) for l in (0, 1) for s in (0, 1) for e in (0, 1)]))
prob = np.ones(8) * float(os.environ.get("CHAIN_PROB", "1"))
cols = dict(layer=layer, state=state, error=error, prob=prob, terminal=layer == 0,
            cost=np.where(layer == 0, state, np.nan), x0=np.where(layer == 0, np.nan, error * 1.0))
for k, v in cols.items():
    np.save(os.path.join(out, "transitions", k + ".npy"), v)
"#;

const CHECK: &str = r#"
import sys
import numpy as np
import pipe_risk
r = pipe_risk.load(sys.argv[1])
print(r.rho[0, 1], r.rho_at([0.0], [0.5]), r.rho_at([0.0], [0.5], 0.0), r.rho_at_queries[0], r.weight[0])
"#;

fn chain_pipeline(prob: &str) -> String {
    format!(
        r#"version: 1
stages:
  chain:
    kind: command
    deps: {{ code: chain.py }}
    params:
      argv: [python3, "{{deps.code}}", "{{out}}"]
      env: {{ CHAIN_PROB: "{prob}" }}
      outputs: [mdp.json]
  queries:
    kind: command
    params:
      argv: [python3, -c, "import numpy, sys; numpy.save(sys.argv[1] + '/queries.npy', numpy.array([[0.0, 0.5]]))", "{{out}}"]
      outputs: [queries.npy]
  risk:
    kind: risk.mdp_solve
    inputs: {{ mdp: chain }}
    params: {{ keep: all }}
  rho:
    kind: risk.export
    publish: true
    inputs: {{ tables: risk, queries: queries }}
    params: {{ alpha: 0.5, distributions: true }}
"#
    )
}

#[test]
fn python_reads_the_exported_risk_of_a_numpy_mdp_as_pipe_computes_it() {
    if !numpy() {
        return;
    }
    let p = TestProject::new();
    std::fs::write(p.path().join("pipelines/chain.py"), CHAIN).unwrap();
    std::fs::write(p.path().join("pipelines/check.py"), CHECK).unwrap();
    p.pipeline("chain", &chain_pipeline("1"));
    p.run("chain", &[]).success();
    let out = Command::new("python3")
        .arg(p.path().join("pipelines/check.py"))
        .arg(p.path().join("reports/chain/rho"))
        .env("PYTHONPATH", repo("python"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Vec<f64> = String::from_utf8(out.stdout)
        .unwrap()
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    // ρ_0.5(x = 0, ε = 1) = 1: the error sends it to x' = 1 surely. At ε = 0.5 the mixture
    // is {0: ½, 1: ½}: CVaR_0.5 includes the atom 0 whole (cumulative mass must exceed
    // ½), so ½, as is the mean; pipe's own value at the query point agrees.
    assert_eq!(v[0], 1.0);
    assert_eq!(v[1], 0.5);
    assert_eq!(v[2], 0.5);
    assert_eq!(v[3], 0.5);
    // w(x = 0) = max_ε ρ − ρ(x, 0) = 1 − 0.
    assert_eq!(v[4], 1.0);
}

#[test]
fn a_damaged_mdp_names_the_group_and_caches_nothing() {
    if !numpy() {
        return;
    }
    let p = TestProject::new();
    std::fs::write(p.path().join("pipelines/chain.py"), CHAIN).unwrap();
    p.pipeline("chain", &chain_pipeline("0.9"));
    let failed = p.run("chain", &[]);
    assert_eq!(failed.code, 4, "{}", failed.stderr);
    assert!(
        failed.stderr.contains("the MDP of input `mdp`")
            && failed
                .stderr
                .contains("layer 0, state 0 (x = 0), error 0 (eps = 0)")
            && failed.stderr.contains("sum to 0.9"),
        "{}",
        failed.stderr
    );
    // Nothing was cached for the solve or after it: the plan runs the solve again (the MDP
    // itself, a valid command result, stays cached), and a rerun fails it again.
    let plan = p
        .pipe(&["plan", "pipelines/chain.yaml", "--json"])
        .success();
    let v: serde_json::Value = serde_json::from_str(&plan.stdout).unwrap();
    let status = |name: &str| {
        v["entries"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["name"] == name)
            .unwrap_or_else(|| panic!("no `{name}` in {v}"))["status"]
            .clone()
    };
    assert_eq!(status("chain"), "cached", "{v}");
    assert_eq!(status("risk"), "will_run", "{v}");
    assert_ne!(status("rho"), "cached", "{v}");
    let again = p.run("chain", &[]);
    assert_eq!(again.code, 4);
    assert_eq!(again.with_status("failed"), ["risk"], "{}", again.stdout);
}
