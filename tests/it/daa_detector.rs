//! The DAA detector end to end on a tiny budget: a world, a training set and a validation
//! set, training, precision/recall, and the detector in the closed loop. Checks the artifacts and their ranges, that a rerun
//! executes nothing, and that asking for CUDA where there is none fails naming the param.

use crate::support::TestProject;

const PIPELINE: &str = r#"version: 1
stages:
  world:
    kind: daa.world
    params: { seed: 1, scene: { width: 160, height: 96 } }
  data:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: fov, size: 64, seed: 3, mosaic: 1 }
  validation:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: fov, size: 32, seed: 4, mosaic: 1 }
  train:
    kind: daa.train
    inputs: { world: world, data: data }
    params: { epochs: 2, batch_size: 16, seed: 1 }
  pr:
    kind: daa.precision_recall
    publish: true
    inputs: { world: world, model: train, data: validation }
  controller:
    kind: daa.controller
    params: { hmax: 500 }
  encounters:
    kind: daa.encounters
    params: { count: 20, seed: 13 }
  loop:
    kind: daa.simulate
    publish: true
    inputs: { encounters: encounters, controller: controller, model: train, world: world }
"#;

#[test]
fn a_tiny_detector_trains_and_is_scored() {
    let p = TestProject::new();
    p.pipeline("det", PIPELINE);
    let r = p.run("det", &[]).success();
    assert_eq!(r.ran().len(), 8);
    let s: serde_json::Value = serde_json::from_slice(
        &std::fs::read(p.path().join("reports/det/pr/summary.json")).unwrap(),
    )
    .unwrap();
    for k in ["precision", "recall"] {
        let v = s[k].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&v), "{k} = {v}");
    }
    assert_eq!(s["images"], 32);
    // The detector in the closed loop: every encounter flown, frames perceived only where
    // the true-state advisory alerts.
    let l: serde_json::Value = serde_json::from_slice(
        &std::fs::read(p.path().join("reports/det/loop/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(l["encounters"], 20);
    assert!(l["nmacs"].as_u64().unwrap() <= 20);
    assert!(l["perceived_frames"].as_u64().unwrap() > 0);
    assert!(p.run("det", &[]).success().ran().is_empty());

    let cuda = p.run("det", &["--set", "train.device=cuda"]);
    if !std::path::Path::new("/dev/nvidia0").exists() {
        assert_eq!(cuda.code, 4, "{}", cuda.stderr);
        assert!(cuda.stderr.contains("param `device`"), "{}", cuda.stderr);
        assert!(cuda.stderr.contains("`train`"), "{}", cuda.stderr);
    }
}
