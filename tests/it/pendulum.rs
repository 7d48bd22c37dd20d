//! `pipelines/pendulum-quick.yaml` end to end (the CI smoke test of Table 1): the report's
//! files and columns exist and every number is finite and within [0, 500]; a second run is
//! fully cached; `pipe report` rebuilds the report from the cache alone (and refuses when
//! the cache lacks results); a new α runs only the instances of that α and the report.

use polars::prelude::{ParquetReader, SerReader as _};

use crate::support::{TestProject, pendulum_quick};

const COLUMNS: &[&str] = &[
    "design",
    "alpha",
    "risk_loss_mean",
    "risk_loss_se",
    "risk_loss_trials",
    "risk_loss_paper_mean",
    "risk_loss_paper_se",
    "risk_data_mean",
    "risk_data_se",
    "risk_data_trials",
    "risk_data_paper_mean",
    "risk_data_paper_se",
];

/// A pipeline head with a coarse solve (7 × 7 states, 3 × 3 errors) and its ρ_α table, as
/// stages `tables` and `rho`.
fn tiny_risk_function(alpha: f64) -> String {
    format!(
        "version: 1
stages:
  tables:
    kind: pendulum.risk_solve
    params: {{ half_points: 4, theta_errors: [-0.4, 0, 0.4], omega_errors: [-1, 0, 1] }}
  rho:
    kind: pendulum.risk_function
    inputs: {{ tables: tables }}
    params: {{ alpha: {alpha} }}"
    )
}

#[test]
fn quick_pendulum_pipeline_reports_table_one() {
    let text = pendulum_quick();
    let p = TestProject::new();
    p.pipeline("pendulum-quick", &text);
    let first = p.run("pendulum-quick", &["--jobs", "2"]).success();
    assert_eq!(first.ran().len(), 37, "{:?}", first.ran());

    let dir = p.path().join("reports/pendulum-quick/report");
    for f in [
        "table1.csv",
        "table1.parquet",
        "table1.png",
        "table1.svg",
        "trials.csv",
        "trials.parquet",
        "observation.png",
        "README.md",
        "index.html",
    ] {
        assert!(dir.join(f).is_file(), "missing {f}");
    }
    let csv = std::fs::read_to_string(dir.join("table1.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header, COLUMNS);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let designs: Vec<&str> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(designs, ["baseline", "α = 0", "α = 0.5"]);
    for r in &rows {
        for (name, cell) in COLUMNS.iter().zip(r).skip(2) {
            if name.ends_with("_mean") || name.ends_with("_se") {
                let v: f64 = cell.parse().unwrap();
                assert!(
                    v.is_finite() && (0.0..=500.0).contains(&v),
                    "{name} = {v} in {r:?}"
                );
            }
        }
        assert_eq!(r[4], "2.0", "two risk-loss trials per design");
        assert_eq!(r[9], "2.0", "two risk-data trials per design");
    }
    let pq = ParquetReader::new(std::fs::File::open(dir.join("table1.parquet")).unwrap())
        .finish()
        .unwrap();
    assert_eq!(pq.shape(), (3, COLUMNS.len()));
    let names: Vec<String> = pq
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    assert_eq!(names, COLUMNS);
    let trials = std::fs::read_to_string(dir.join("trials.csv")).unwrap();
    assert_eq!(trials.lines().count(), 1 + 12, "{trials}");
    for line in trials.lines().skip(1) {
        let mttf: f64 = line.split(',').nth(9).unwrap().parse().unwrap();
        assert!((0.0..=500.0).contains(&mttf), "{line}");
    }
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    assert!(
        readme.contains("| baseline |") && readme.contains("234 ± 62"),
        "{readme}"
    );
    assert!(readme.contains("loss_risk_eval[alpha=0.5,seed=2]"));
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(html.contains("<img src=\"table1.png\""));
    // Laid out by a browser at 1,280 px, no table runs past the text column.
    crate::support::browser::assert_tables_fit(&dir.join("index.html"));

    // Cached rerun; the report rebuilt from the cache alone.
    assert!(p.run("pendulum-quick", &[]).success().ran().is_empty());
    std::fs::remove_dir_all(p.path().join("reports")).unwrap();
    p.pipe(&["report", "pipelines/pendulum-quick.yaml"])
        .success();
    assert_eq!(
        std::fs::read_to_string(dir.join("table1.csv")).unwrap(),
        csv
    );

    // A new α: only its instances and the report.
    p.pipeline(
        "pendulum-quick",
        &text.replace("&alphas [0, 0.5]", "&alphas [0, 0.5, 0.8]"),
    );
    let r = p.run("pendulum-quick", &["--jobs", "2"]).success();
    let ran = r.ran();
    assert_eq!(ran.len(), 12, "{ran:?}");
    assert!(
        ran.iter().all(|n| n.contains("alpha=0.8") || n == "report"),
        "{ran:?}"
    );
}

#[test]
fn report_needs_the_cache_to_hold_every_result() {
    let p = TestProject::new();
    p.pipeline("pendulum-quick", &pendulum_quick());
    let r = p.pipe(&["report", "pipelines/pendulum-quick.yaml"]);
    assert_eq!(r.code, 5, "{}", r.stderr);
    assert!(
        r.stderr.contains("36 of 37 instances are not in the cache")
            && r.stderr.contains("pipe run pipelines/pendulum-quick.yaml"),
        "{}",
        r.stderr
    );
    assert!(!p.path().join("reports").exists());
    let demo = p.pipeline("demo", "version: 1\nstages:\n  s:\n    kind: demo.samples\n    params: { n: 10, noise: 0.1, seed: 1 }\n");
    let r = demo.pipe(&["report", "pipelines/demo.yaml"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("has no report stages"), "{}", r.stderr);
}

/// The paper's surrogate path: a table → a fitted `pendulum.risk_surrogate` → training with
/// it as the risk term, which the model and evaluation record.
#[test]
fn training_takes_the_nn_surrogate_as_its_risk_term() {
    let p = TestProject::new();
    p.pipeline(
        "surrogate",
        &(tiny_risk_function(0.5)
            + "
  surrogate:
    kind: pendulum.risk_surrogate
    inputs: { risk: rho }
    params: { epochs: 20, batch_size: 64, seed: 3 }
  data:
    kind: pendulum.dataset
    params: { samples: 64, pixel_noise: 0.2, seed: 1 }
  train:
    kind: pendulum.train
    inputs: { data: data, risk: surrogate }
    params: { epochs: 3, batch_size: 32, lambda: 0.5, seed: 1 }
  eval:
    kind: pendulum.evaluate
    inputs: { model: train }
    params: { episodes: 4, max_steps: 30, episode_seed: 1 }
"),
    );
    let r = p.run("surrogate", &["--jobs", "2"]).success();
    assert_eq!(r.ran().len(), 6, "{:?}", r.ran());
    // `eval` is neither read nor published: `pipe show` names a folder of its outputs anyway.
    let show = p
        .pipe(&["show", "pipelines/surrogate.yaml", "eval"])
        .success();
    let dir = show
        .stdout
        .lines()
        .find_map(|l| l.strip_prefix("outputs"))
        .and_then(|l| l.trim_end().strip_suffix(')')?.rsplit_once('('))
        .map(|(_, d)| p.path().join(d))
        .expect("an outputs line");
    let eval: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("evaluation.json")).unwrap()).unwrap();
    let risk = &eval["model"]["risk"];
    assert_eq!(risk["source"], "surrogate", "{eval}");
    assert_eq!(risk["alpha"], 0.5);
    assert!(risk["surrogate_mse"].as_f64().unwrap().is_finite());
    assert_eq!(eval["model"]["lambda"], 0.5);
    let returns = eval["returns"].as_array().unwrap();
    assert_eq!(returns.len(), 4);
    assert!(returns.iter().all(|r| r.as_u64().unwrap() <= 30));
}

/// A report input that gathers the wrong family of designs fails the report stage with a
/// message naming the input and the instance; the results upstream are kept.
#[test]
fn a_misbound_report_input_fails_naming_it() {
    let p = TestProject::new();
    p.pipeline(
        "misbound",
        &(tiny_risk_function(0.0)
            + "
  data:
    kind: pendulum.dataset
    params: { samples: 16, seed: 1 }
  train:
    kind: pendulum.train
    inputs: { data: data, risk: rho }
    params: { epochs: 1, batch_size: 8, seed: 1 }
  eval:
    kind: pendulum.evaluate
    inputs: { model: train }
    params: { episodes: 2, max_steps: 10, episode_seed: 1 }
  report:
    kind: pendulum.report
    inputs: { risk_loss_baseline: eval }
"),
    );
    let r = p.run("misbound", &[]);
    assert_eq!(r.code, 4, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("input `risk_loss_baseline` gathers `eval`, which is a risk-driven design"),
        "{}",
        r.stderr
    );
    assert_eq!(r.with_status("failed"), ["report"]);
    assert_eq!(r.ran().len(), 5);
}
