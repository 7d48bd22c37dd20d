//! The keys of the committed pipelines, snapshotted: a change to hashing (or to a kind's
//! params or `VERSION`) shows up as a reviewed diff. Root instances get their full
//! fingerprint; the others, whose keys depend on what their inputs write, their own part.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use pipe::engine::{KeyComponents, load};

#[test]
fn committed_pipeline_fingerprints_are_stable() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/pipelines");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    let registry = pipe::stages::registry();
    let mut text = String::new();
    for file in files {
        let p = load(&file, &registry, &[]).unwrap();
        let _ = writeln!(text, "{}:", file.file_name().unwrap().to_string_lossy());
        for inst in &p.instances {
            let own = KeyComponents {
                kind: inst.kind.clone(),
                version: inst.version,
                params: inst.params.clone(),
                inputs: BTreeMap::new(),
                deps: BTreeMap::new(),
                context: BTreeMap::new(),
            }
            .fingerprint();
            let what = if inst.inputs.is_empty() { "key" } else { "own" };
            let _ = writeln!(text, "  {} {what} {}", inst.name, own.short());
        }
    }
    insta::assert_snapshot!(text);
}
