//! The DAA detector end to end on a small budget in an easy world (a dark intruder, no
//! clouds, half resolution), where 1000 images and 6 epochs (≈ 15 s on one thread) learn to
//! find it: precision and recall are well above zero, and in the closed loop its detections
//! reach the controller, which saves encounters the no-alerts reference loses. Also that a
//! rerun executes nothing, and that asking for CUDA where there is none fails naming the param.

use crate::support::TestProject;

const PIPELINE: &str = r#"version: 1
stages:
  world:
    kind: daa.world
    params:
      seed: 1
      scene:
        { width: 160, height: 96, shade_top: 0.15, shade_bottom: 0.1, shade_side: 0.12, cloud_cover: 0.0, cloud_detail: 0.0 }
  data:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: fov, size: 1000, seed: 1 }
  validation:
    kind: daa.dataset
    inputs: { world: world }
    params: { sampler: fov, size: 100, seed: 7 }
  train:
    kind: daa.train
    inputs: { world: world, data: data }
    params: { epochs: 6, batch_size: 16, max_lr: 0.005, seed: 1 }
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
  silent:
    kind: daa.simulate
    publish: true
    inputs: { encounters: encounters, controller: controller }
    params: { reference: none, detect_seed: 1 }
"#;

#[test]
fn a_small_detector_finds_the_intruder_and_its_detections_reach_the_controller() {
    let p = TestProject::new();
    p.pipeline("det", PIPELINE);
    let r = p.run("det", &[]).success();
    assert_eq!(r.ran().len(), 9);
    let s: serde_json::Value = serde_json::from_slice(
        &std::fs::read(p.path().join("reports/det/pr/summary.json")).unwrap(),
    )
    .unwrap();
    let (precision, recall) = (
        s["precision"].as_f64().unwrap(),
        s["recall"].as_f64().unwrap(),
    );
    assert!((0.5..=1.0).contains(&precision), "precision {precision}");
    // Learned recall is 0.19 under the AVX2 pin (0.25 under the old scalar-kernel one): the
    // bar is what no untrained or silent detector reaches (0), not one run's figure.
    assert!((0.1..=1.0).contains(&recall), "recall {recall}");
    assert_eq!(s["images"], 100);
    // The detector in the closed loop: every encounter flown, frames perceived only where
    // the true-state advisory alerts.
    let l: serde_json::Value = serde_json::from_slice(
        &std::fs::read(p.path().join("reports/det/loop/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(l["encounters"], 20);
    assert!(l["perceived_frames"].as_u64().unwrap() > 0);
    // Its detections reach the controller: it detects, and flies fewer NMACs than no alerts
    // on the same encounters and noise.
    assert!(l["median_first_detection"].is_number(), "{l}");
    let silent: serde_json::Value = serde_json::from_slice(
        &std::fs::read(p.path().join("reports/det/silent/summary.json")).unwrap(),
    )
    .unwrap();
    let (ours, none) = (
        l["nmacs"].as_u64().unwrap(),
        silent["nmacs"].as_u64().unwrap(),
    );
    assert!(
        ours < none,
        "{ours} NMACs with the detector, {none} with no alerts"
    );
    assert!(p.run("det", &[]).success().ran().is_empty());

    let cuda = p.run("det", &["--set", "train.device=cuda"]);
    if !std::path::Path::new("/dev/nvidia0").exists() {
        assert_eq!(cuda.code, 4, "{}", cuda.stderr);
        assert!(cuda.stderr.contains("param `device`"), "{}", cuda.stderr);
        assert!(cuda.stderr.contains("`train`"), "{}", cuda.stderr);
    }
}
