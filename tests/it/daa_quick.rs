//! `pipelines/daa-quick.yaml` end to end (the CI smoke test of `pipelines/daa.yaml`): the
//! four designs, every report file with its columns, perfect perception gives 0 NMACs, every
//! number is finite and in range, the paired counts add up, the risk CDF is a CDF; a rerun
//! executes nothing and `pipe report` rebuilds the same bytes; one more block of encounters
//! runs only that block's closed loops and the report; one more λ runs only its trainings,
//! their evaluations and the report; a risk data set bound to the evaluation tables fails
//! naming the stage and the param.

use crate::support::TestProject;

fn quick() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/pipelines/daa-quick.yaml"
    ))
    .unwrap()
}

/// The cells of one CSV line (double-quoted cells may hold commas; no embedded quotes).
fn cells(line: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut quoted = false;
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(String::new()),
            c => out.last_mut().unwrap().push(c),
        }
    }
    out
}

/// The rows of a CSV file as header → cell maps.
fn rows(path: &std::path::Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = cells(lines.next().unwrap());
    lines
        .map(|l| {
            let row = cells(l);
            assert_eq!(row.len(), header.len(), "{l}");
            header.iter().cloned().zip(row).collect()
        })
        .collect()
}

fn number(cell: &str) -> f64 {
    cell.parse()
        .unwrap_or_else(|_| panic!("`{cell}` is not a number"))
}

fn sorted(mut v: Vec<String>) -> Vec<String> {
    v.sort();
    v
}

#[test]
fn quick_daa_pipeline_reports_the_four_designs_and_reruns_only_what_changed() {
    let p = TestProject::new();
    let text = quick();
    p.pipeline("daa-quick", &text);
    let first = p.run("daa-quick", &["--jobs", "2"]).success();
    assert_eq!(first.ran().len(), 63, "{:?}", first.ran());

    let dir = p.path().join("reports/daa-quick/report");
    for stem in [
        "designs",
        "trials",
        "references",
        "detection_range",
        "paired",
        "risk_cdf",
    ] {
        for ext in ["csv", "parquet"] {
            assert!(dir.join(format!("{stem}.{ext}")).is_file(), "{stem}.{ext}");
        }
    }
    for stem in [
        "detection_range",
        "nmacs",
        "precision_recall",
        "risk_cdf",
        "p_detect",
    ] {
        for ext in ["png", "svg"] {
            assert!(dir.join(format!("{stem}.{ext}")).is_file(), "{stem}.{ext}");
        }
    }
    for f in ["examples.png", "README.md", "index.html"] {
        assert!(dir.join(f).is_file(), "missing {f}");
    }

    let designs = rows(&dir.join("designs.csv"));
    let names: Vec<&str> = designs.iter().map(|d| d["design"].as_str()).collect();
    assert_eq!(
        names,
        [
            "baseline",
            "risk loss (λ = 0.1)",
            "risk data",
            "both (λ = 0.1)"
        ]
    );
    for (d, paper) in designs.iter().zip([504.0, 443.0, 337.0, 317.0]) {
        assert_eq!(number(&d["trials"]), 2.0, "{d:?}");
        assert_eq!(number(&d["encounters"]), 60.0, "{d:?}");
        assert_eq!(number(&d["nmac_per_1000_paper_mean"]), paper);
        let nmacs = number(&d["nmac_per_1000_mean"]);
        assert!((0.0..=1000.0).contains(&nmacs), "{nmacs}");
        for k in ["precision_mean", "recall_mean"] {
            let v = number(&d[k]);
            assert!((0.0..=1.0).contains(&v), "{k} = {v}");
        }
        if d["kind"] == "baseline" {
            assert_eq!(d["paired_encounters"], "NaN");
        } else {
            let (n, saved, lost) = (
                number(&d["paired_encounters"]),
                number(&d["saved_vs_baseline"]),
                number(&d["lost_vs_baseline"]),
            );
            assert_eq!(n, 60.0, "{d:?}");
            assert!(saved + lost <= n, "{d:?}");
            let p_value = number(&d["encounter_sign_flip_p"]);
            assert!((0.0..=1.0).contains(&p_value), "{d:?}");
        }
    }
    let paired = rows(&dir.join("paired.csv"));
    assert_eq!(
        paired.len(),
        6 + 3,
        "a row per paired model, one pooled per design"
    );

    let cdf = rows(&dir.join("risk_cdf.csv"));
    let mut series: Vec<String> = cdf.iter().map(|r| r["series"].clone()).collect();
    series.dedup();
    assert_eq!(
        series.len(),
        4 + 2,
        "one per design and reference: {series:?}"
    );
    for s in &series {
        let f: Vec<f64> = cdf
            .iter()
            .filter(|r| &r["series"] == s)
            .map(|r| number(&r["fraction"]))
            .collect();
        assert_eq!(f.len(), 151);
        assert_eq!(f[0], 0.0, "{s}: no risk is below 0");
        assert!(f.windows(2).all(|w| w[0] <= w[1]), "{s}: {f:?}");
        assert!(f.iter().all(|v| (0.0..=1.0).contains(v)));
    }

    let refs = rows(&dir.join("references.csv"));
    assert_eq!(refs.len(), 5);
    for r in &refs {
        let n = number(&r["nmacs"]);
        assert!(n.is_finite() && (0.0..=30.0).contains(&n), "{r:?}");
        assert_eq!(number(&r["encounters"]), 30.0, "two blocks of 15 pooled");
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
    assert_eq!(trials.len(), 8);
    // A model that never detected the intruder in the loop flies the no-alerts reference
    // exactly: the same encounters, the same vertical noise, no advisory.
    let no_alerts = of("no alerts")[0] / 30.0 * 1000.0;
    let silent: Vec<_> = trials
        .iter()
        .filter(|t| t["median_first_detection_m"] == "NaN")
        .collect();
    for t in &silent {
        assert_eq!(number(&t["nmac_per_1000"]), no_alerts, "{t:?}");
    }
    // In the quick pipeline's easier world the detectors find the intruder: the baselines'
    // recall is well above a silent model's 0, and their detections reach the controller in
    // the closed loop (a first detection range on record).
    let baselines: Vec<_> = trials
        .iter()
        .filter(|t| t["design"] == "baseline")
        .collect();
    let recall = baselines.iter().map(|t| number(&t["recall"])).sum::<f64>() / 2.0;
    assert!(recall > 0.2, "baseline recall {recall}: {baselines:?}");
    assert!(
        baselines
            .iter()
            .all(|t| number(&t["median_first_detection_m"]).is_finite()),
        "{baselines:?}"
    );
    // The i.i.d. Bernoulli reference (spec §5.9: 0.26, 0.255, 0.279 per encounter) lies in
    // its binomial band on 30 encounters: p ± 3·√(p(1 − p)/n).
    for n in of("i.i.d. Bernoulli p_detect") {
        let (p, sd) = (0.265, (0.265f64 * 0.735 / 30.0).sqrt());
        let rate = n / 30.0;
        assert!((rate - p).abs() <= 3.0 * sd, "{n} NMACs of 30");
    }
    // The designs' mean ± s.e. are those of their models' rows.
    for d in &designs {
        let xs: Vec<f64> = trials
            .iter()
            .filter(|t| t["design"] == d["design"])
            .map(|t| number(&t["nmac_per_1000"]))
            .collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() - 1) as f64;
        let se = (var / xs.len() as f64).sqrt();
        assert!(
            (number(&d["nmac_per_1000_mean"]) - mean).abs() < 1e-9,
            "{d:?}"
        );
        assert!((number(&d["nmac_per_1000_se"]) - se).abs() < 1e-9, "{d:?}");
    }
    for t in &trials {
        for k in ["precision", "recall"] {
            assert!((0.0..=1.0).contains(&number(&t[k])), "{t:?}");
        }
        assert!(
            (0.0..=1000.0).contains(&number(&t["nmac_per_1000"])),
            "{t:?}"
        );
        assert_eq!(number(&t["data_size"]), 400.0);
        assert!(["fov", "risk"].contains(&t["data_sampler"].as_str()));
    }
    for r in rows(&dir.join("detection_range.csv")) {
        let rate = number(&r["detection_rate"]);
        assert!((0.0..=1.0).contains(&rate), "{r:?}");
        assert!(number(&r["range_from_m"]) < number(&r["range_to_m"]));
    }
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    for want in [
        "504.0 ± 9.6",
        "317.0 ± 8.3",
        "`detector[lambda=0,sampler=fov,seed=2]`",
        "30 encounters in 2 blocks (encounter seed 13",
        "A small-budget run: 400 training images and 30 encounters per model",
        "encounter-stratified sign-flip test",
        "Paired comparison with the baseline",
        "Risk of each perception error",
        "The error model refit to our detector",
    ] {
        assert!(readme.contains(want), "no `{want}` in {readme}");
    }
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(html.contains("<img src=\"nmacs.png\""));
    // Laid out by a browser at 1,280 px, no table runs past the text column.
    crate::support::browser::assert_tables_fit(&dir.join("index.html"));

    // The design tables solved with the refit error model differ from the authors'.
    let tables = |instance: &str| {
        let dir = crate::support::outputs_of(&p, "daa-quick", instance);
        std::fs::read(dir.join("expected_cost.csv")).unwrap()
    };
    assert_ne!(tables("risk_tables_refit"), tables("risk_tables_300"));

    // Cached rerun; the report rebuilt from the cache alone, byte for byte.
    assert!(p.run("daa-quick", &[]).success().ran().is_empty());
    let before: Vec<(String, Vec<u8>)> = [
        "designs.csv",
        "paired.parquet",
        "risk_cdf.csv",
        "README.md",
        "nmacs.png",
    ]
    .iter()
    .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
    .collect();
    std::fs::remove_dir_all(p.path().join("reports")).unwrap();
    p.pipe(&["report", "pipelines/daa-quick.yaml"]).success();
    for (f, bytes) in before {
        assert_eq!(std::fs::read(dir.join(&f)).unwrap(), bytes, "{f} differs");
    }

    // One more block of encounters: that block, its closed loops and the report.
    let more = text.replace("block: { range: 2 }", "block: { range: 3 }");
    assert_ne!(more, text);
    p.pipeline("daa-quick", &more);
    let ran = sorted(p.run("daa-quick", &["--jobs", "2"]).success().ran());
    assert_eq!(ran.len(), 1 + 8 + 5 + 1, "{ran:?}");
    assert!(ran.contains(&"encounters[block=2]".to_string()), "{ran:?}");
    assert!(ran.contains(&"report".to_string()), "{ran:?}");
    assert!(
        ran.iter()
            .filter(|n| *n != "report" && *n != "encounters[block=2]")
            .all(|n| (n.starts_with("loop[") || n.starts_with("references["))
                && n.contains("block=2")),
        "{ran:?}"
    );
    let designs = rows(&dir.join("designs.csv"));
    assert_eq!(number(&designs[0]["encounters"]), 90.0);

    // One more λ: its 4 trainings, their scores and closed loops (3 blocks), the report.
    let lambdas = more.replace("lambda: [0, 0.1]", "lambda: [0, 0.1, 1]");
    assert_ne!(lambdas, more);
    p.pipeline("daa-quick", &lambdas);
    let ran = sorted(p.run("daa-quick", &["--jobs", "2"]).success().ran());
    assert_eq!(ran.len(), 4 + 4 + 4 * 3 + 1, "{ran:?}");
    assert!(
        ran.iter()
            .filter(|n| *n != "report")
            .all(|n| n.contains("lambda=1,")),
        "{ran:?}"
    );
    let designs = rows(&dir.join("designs.csv"));
    assert_eq!(designs.len(), 6);

    // A risk data set bound to the evaluation (hmax 500) tables: the stage and the param.
    let wrong = lambdas.replace(
        "tables: risk_tables_300, weights: risk_weights_300 }\n    params: { size: 400, max_depth: 400 }",
        "tables: risk_tables, weights: risk_weights_300 }\n    params: { size: 400, max_depth: 400 }",
    );
    assert_ne!(wrong, lambdas);
    p.pipeline("daa-quick", &wrong);
    let failed = p.run("daa-quick", &["--jobs", "2"]);
    assert_ne!(failed.code, 0);
    let err = &failed.stderr;
    assert!(
        err.contains("data[sampler=risk,seed=1]") && err.contains("param `hmax` is 300"),
        "{err}"
    );
}
