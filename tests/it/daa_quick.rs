//! `pipelines/daa-quick.yaml` end to end (the CI smoke test of `pipelines/daa.yaml`): every
//! report file exists, perfect perception gives 0 NMACs, every number is finite and in
//! range, a rerun executes nothing and `pipe report` rebuilds the same bytes; more
//! encounters rerun only the encounters, the closed loops and the report; a world param
//! reruns the perception chain but not the controllers, the risk tables or the references.

use crate::support::TestProject;

fn quick() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/pipelines/daa-quick.yaml"
    ))
    .unwrap()
}

/// The rows of a CSV file as header → cell maps.
fn rows(path: &std::path::Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn number(cell: &str) -> f64 {
    cell.parse()
        .unwrap_or_else(|_| panic!("`{cell}` is not a number"))
}

#[test]
fn quick_daa_pipeline_reports_the_baseline_and_reruns_only_what_changed() {
    let p = TestProject::new();
    p.pipeline("daa-quick", &quick());
    let first = p.run("daa-quick", &["--jobs", "2"]).success();
    assert_eq!(first.ran().len(), 21, "{:?}", first.ran());

    let dir = p.path().join("reports/daa-quick/report");
    for stem in ["designs", "trials", "references", "detection_range"] {
        for ext in ["csv", "parquet"] {
            assert!(dir.join(format!("{stem}.{ext}")).is_file(), "{stem}.{ext}");
        }
    }
    for f in [
        "detection_range.png",
        "detection_range.svg",
        "examples.png",
        "README.md",
        "index.html",
    ] {
        assert!(dir.join(f).is_file(), "missing {f}");
    }

    let designs = rows(&dir.join("designs.csv"));
    assert_eq!(designs.len(), 1);
    let d = &designs[0];
    assert_eq!(d["design"], "baseline");
    assert_eq!(number(&d["trials"]), 2.0);
    assert_eq!(number(&d["encounters"]), 60.0);
    assert_eq!(number(&d["nmac_per_1000_paper_mean"]), 504.0);
    let nmacs = number(&d["nmac_per_1000_mean"]);
    assert!((0.0..=1000.0).contains(&nmacs), "{nmacs}");
    for k in ["precision_mean", "recall_mean"] {
        let v = number(&d[k]);
        assert!((0.0..=1.0).contains(&v), "{k} = {v}");
    }

    let refs = rows(&dir.join("references.csv"));
    assert_eq!(refs.len(), 5);
    for r in &refs {
        let n = number(&r["nmacs"]);
        assert!(n.is_finite() && (0.0..=30.0).contains(&n), "{r:?}");
        assert_eq!(number(&r["encounters"]), 30.0);
    }
    let of = |name: &str| -> Vec<f64> {
        refs.iter()
            .filter(|r| r["reference"] == name)
            .map(|r| number(&r["nmacs"]))
            .collect()
    };
    assert_eq!(of("perfect perception"), [0.0]);
    assert!(of("no alerts")[0] >= 27.0);
    assert_eq!(of("i.i.d. Bernoulli p_detect").len(), 3);

    let trials = rows(&dir.join("trials.csv"));
    assert_eq!(trials.len(), 2);
    for t in &trials {
        for k in ["precision", "recall"] {
            assert!((0.0..=1.0).contains(&number(&t[k])), "{t:?}");
        }
        assert!(
            (0.0..=1000.0).contains(&number(&t["nmac_per_1000"])),
            "{t:?}"
        );
        assert_eq!(number(&t["data_size"]), 96.0);
    }
    for r in rows(&dir.join("detection_range.csv")) {
        let frames = number(&r["frames"]);
        assert!(frames >= 1.0, "{r:?}");
        let rate = number(&r["detection_rate"]);
        assert!((0.0..=1.0).contains(&rate), "{r:?}");
        assert!(number(&r["range_from_m"]) < number(&r["range_to_m"]));
    }
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    assert!(readme.contains("504.0 ± 9.6"), "{readme}");
    assert!(readme.contains("`baseline[seed=2]`"), "{readme}");
    assert!(
        readme.contains("30 encounters (encounter seed 13"),
        "{readme}"
    );
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(html.contains("<img src=\"examples.png\""));

    // Cached rerun; the report rebuilt from the cache alone, byte for byte.
    assert!(p.run("daa-quick", &[]).success().ran().is_empty());
    let before: Vec<(String, Vec<u8>)> =
        ["designs.csv", "trials.parquet", "README.md", "examples.png"]
            .iter()
            .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
            .collect();
    std::fs::remove_dir_all(p.path().join("reports")).unwrap();
    p.pipe(&["report", "pipelines/daa-quick.yaml"]).success();
    for (f, bytes) in before {
        assert_eq!(std::fs::read(dir.join(&f)).unwrap(), bytes, "{f} differs");
    }

    // More encounters: the encounter set, every closed loop and the report; nothing else.
    let r = p
        .run(
            "daa-quick",
            &["--jobs", "2", "--set", "encounters.count=32"],
        )
        .success();
    let mut ran = r.ran();
    ran.sort();
    let mut expected: Vec<String> = [
        "encounters",
        "loop[seed=1]",
        "loop[seed=2]",
        "references[detect_seed=1,reference=bernoulli]",
        "references[detect_seed=1,reference=none]",
        "references[detect_seed=1,reference=perfect]",
        "references[detect_seed=2,reference=bernoulli]",
        "references[detect_seed=3,reference=bernoulli]",
        "report",
    ]
    .map(String::from)
    .to_vec();
    expected.sort();
    assert_eq!(ran, expected);

    // A world param: the perception chain, not the controllers, risk tables or references.
    let r = p
        .run(
            "daa-quick",
            &["--jobs", "2", "--set", "world.params.sigma=0.02"],
        )
        .success();
    let ran = r.ran();
    for kept in ["controller", "risk_tables", "references", "encounters"] {
        assert!(
            !ran.iter().any(|n| n.starts_with(kept)),
            "{kept} reran: {ran:?}"
        );
    }
    for rerun in [
        "world",
        "baseline[seed=1]",
        "baseline[seed=2]",
        "scores[seed=1]",
        "loop[seed=2]",
        "report",
    ] {
        assert!(
            ran.iter().any(|n| n == rerun),
            "{rerun} did not rerun: {ran:?}"
        );
    }
}
