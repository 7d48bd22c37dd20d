//! The DAA world and data sets: geometries and labels (not pixels) with a mosaic a person
//! can look at, deterministic, rerun by a world change, and bad params refused by name.

use crate::support::TestProject;

const PIPELINE: &str = r#"version: 1
stages:
  world:
    kind: daa.world
    params: { seed: 1 }
  fov:
    kind: daa.dataset
    publish: true
    inputs: { world: world }
    params: { sampler: fov, size: 50, seed: 3, mosaic: 4 }
  state:
    kind: daa.dataset
    publish: true
    inputs: { world: world }
    params: { sampler: state, size: 50, seed: 4, mosaic: 2 }
"#;

/// Each instance's output digest.
fn outputs(r: &crate::support::Ran) -> Vec<(String, String)> {
    r.summary()["instances"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| (i["name"].to_string(), i["outputs"].to_string()))
        .collect()
}

#[test]
fn data_sets_store_geometries_labels_and_a_mosaic() {
    let p = TestProject::new();
    p.pipeline("data", PIPELINE);
    let first = p.run("data", &[]).success();
    assert_eq!(first.ran(), ["fov", "state", "world"]);
    for set in ["fov", "state"] {
        let dir = p.path().join("reports/data").join(set);
        assert!(dir.join("mosaic.png").is_file());
        let labels = std::fs::read_to_string(dir.join("labels.csv")).unwrap();
        assert_eq!(labels.lines().count(), 51, "a header and 50 rows");
        let data: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("dataset.json")).unwrap()).unwrap();
        assert_eq!(data["images"].as_array().unwrap().len(), 50);
    }
    // FOV-uniform centres are all in view (but for the ~1 % vertical sliver of §4.2).
    let fov = std::fs::read_to_string(p.path().join("reports/data/fov/labels.csv")).unwrap();
    let in_view = fov
        .lines()
        .skip(1)
        .filter(|l| l.ends_with(",1.0") || l.ends_with(",1"))
        .count();
    assert!(in_view >= 45, "{in_view} of 50 in view");

    // The same params in a fresh cache give the same bytes.
    let q = TestProject::new();
    q.pipeline("data", PIPELINE);
    let again = q.run("data", &[]).success();
    assert_eq!(outputs(&first), outputs(&again));

    assert!(p.run("data", &[]).success().ran().is_empty());
    let world = p
        .run("data", &["--set", "world.scene.shade_side=0.45"])
        .success();
    assert_eq!(world.ran(), ["fov", "state", "world"]);
}

#[test]
fn bad_world_and_data_params_are_refused_by_name() {
    let p = TestProject::new();
    p.pipeline(
        "bad",
        r#"version: 1
stages:
  world:
    kind: daa.world
    params: { seed: 1, scene: { width: 0 }, sensor: { sigma: -0.5 } }
  empty:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: fov, size: 0, seed: 1 }
  odd:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: sideways, size: 5, seed: 1 }
"#,
    );
    let r = p.pipe(&["plan", "pipelines/bad.yaml"]);
    assert_eq!(r.code, 3, "{}", r.stderr);
    for needle in ["scene.width", "sensor.sigma", "`size`", "sideways"] {
        assert!(r.stderr.contains(needle), "{needle}: {}", r.stderr);
    }
    for stage in ["world", "empty", "odd"] {
        assert!(
            r.stderr.contains(&format!("`{stage}`")),
            "{stage}: {}",
            r.stderr
        );
    }
}
