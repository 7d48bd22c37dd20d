//! `pipelines/pendulum-quick.yaml` end to end (the CI smoke test of Table 1): the report's
//! files and columns exist and every number is finite and within [0, 500]; a second run is
//! fully cached; `pipe report` rebuilds the report from the cache alone (and refuses when
//! the cache lacks results); a new α runs only the instances of that α and the report.

use polars::prelude::{ParquetReader, SerReader as _};

use crate::support::TestProject;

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

fn quick() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/pipelines/pendulum-quick.yaml"
    ))
    .unwrap()
}

#[test]
fn quick_pendulum_pipeline_reports_table_one() {
    let text = quick();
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
    p.pipeline("pendulum-quick", &quick());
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
