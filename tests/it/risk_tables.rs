//! `pipelines/risk-tables.yaml` end to end: figures and tables land under
//! `reports/risk-tables/`, a second run is fully cached, and a new α runs only its cheap
//! CVaR instance (the solved distributions are reused).

use crate::support::TestProject;

#[test]
fn risk_tables_pipeline_writes_figures_and_sweeps_alpha_cheaply() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/pipelines/risk-tables.yaml"
    ))
    .unwrap();
    let p = TestProject::new();
    p.pipeline("risk-tables", &text);
    let first = p.run("risk-tables", &["--jobs", "2"]).success();
    assert_eq!(first.ran().len(), 8, "{:?}", first.ran());
    let reports = p.path().join("reports/risk-tables");
    for file in [
        "pendulum_maps/pendulum_maps[alpha=0.5]/cvar_slice.png",
        "pendulum_maps/pendulum_maps[alpha=0.5]/cvar_slice.svg",
        "pendulum_maps/pendulum_maps[alpha=0]/weight.png",
        "pendulum_maps/pendulum_maps[alpha=0]/max_risk.svg",
        "pendulum_maps/pendulum_maps[alpha=0]/zero_error_risk.png",
        "pendulum_maps/pendulum_maps[alpha=0]/risk_map.parquet",
        "daa_controller/policy_slice.png",
        "daa_detection/p_detect.svg",
        "daa_weights/weight.png",
        "daa_weights/marginal_risk.parquet",
    ] {
        assert!(reports.join(file).is_file(), "missing {file}");
    }
    // The slice at α = 0.5 peaks at the spec's 0.661217 (paper colour max 0.66).
    let csv = std::fs::read_to_string(
        reports.join("pendulum_maps/pendulum_maps[alpha=0.5]/cvar_slice.csv"),
    )
    .unwrap();
    let max = csv
        .lines()
        .skip(1)
        .filter_map(|l| l.rsplit(',').next()?.parse::<f64>().ok())
        .fold(0.0, f64::max);
    assert!((max - 0.661217).abs() < 1e-5, "slice max {max}");

    assert!(p.run("risk-tables", &[]).success().ran().is_empty());
    p.pipeline(
        "risk-tables",
        &text.replace("alpha: [0, 0.2, 0.5]", "alpha: [0, 0.2, 0.5, 0.8]"),
    );
    let r = p.run("risk-tables", &[]).success();
    assert_eq!(r.ran(), ["pendulum_maps[alpha=0.8]"]);
}
