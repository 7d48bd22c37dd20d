//! `pipelines/daa-references.yaml` end to end: the closed loop's reference perceptions on
//! 1000 encounters land in the bounds of the spec's reproduction check (§5.9): no alerts
//! 975–995 NMACs, perfect perception 0, i.i.d. Bernoulli 245–295 per detection seed; a
//! second run is fully cached and more encounters rerun only the encounters and the loops.

use crate::support::TestProject;

fn nmacs(p: &TestProject, instance: &str) -> u64 {
    let dir = p
        .path()
        .join("reports/daa-references/references")
        .join(instance);
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["encounters"], 1000);
    s["nmacs"].as_u64().unwrap()
}

#[test]
fn reference_perceptions_bracket_the_spec() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/pipelines/daa-references.yaml"
    ))
    .unwrap();
    let p = TestProject::new();
    p.pipeline("daa-references", &text);
    let first = p.run("daa-references", &["--jobs", "2"]).success();
    assert_eq!(first.ran().len(), 7, "{:?}", first.ran());
    let none = nmacs(&p, "references[detect_seed=1,reference=none]");
    assert!((975..=995).contains(&none), "no alerts: {none}");
    assert_eq!(nmacs(&p, "references[detect_seed=1,reference=perfect]"), 0);
    for seed in 1..=3 {
        let b = nmacs(
            &p,
            &format!("references[detect_seed={seed},reference=bernoulli]"),
        );
        assert!((245..=295).contains(&b), "Bernoulli seed {seed}: {b}");
    }
    assert!(p.run("daa-references", &[]).success().ran().is_empty());
    let more = p
        .run("daa-references", &["--set", "encounters.count=1200"])
        .success();
    let mut ran = more.ran();
    ran.retain(|n| !n.starts_with("references["));
    assert_eq!(ran, ["encounters"], "the controller is reused");
    assert_eq!(more.ran().len(), 6);
}
