//! Properties of the engine alone (toy stages, an in-memory store): over random DAGs and
//! `--jobs`, every instance runs once, after its inputs, with the same digests at any
//! parallelism, and a rerun runs nothing; a fingerprint never depends on a stage id; a
//! matrix expands to exactly its product.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use pipe::backends::{RunOptions, run_in};
use pipe::engine::{MemoryStore, RunSummary, Silent, Status, load};
use proptest::prelude::*;

use crate::support::toy;

/// One stage of a generated DAG: the earlier stages it reads, and whether it fans out.
#[derive(Clone, Debug)]
struct Node {
    inputs: Vec<usize>,
    matrix: bool,
}

fn dags() -> impl Strategy<Value = Vec<Node>> {
    (1usize..9).prop_flat_map(|n| {
        (0..n)
            .map(|i| {
                (
                    prop::collection::btree_set(0..i.max(1), 0..=i.min(3)),
                    any::<bool>(),
                )
                    .prop_map(move |(ins, matrix)| Node {
                        inputs: if i == 0 {
                            Vec::new()
                        } else {
                            ins.into_iter().collect()
                        },
                        matrix,
                    })
            })
            .collect::<Vec<_>>()
    })
}

fn yaml(dag: &[Node], id: impl Fn(usize) -> String) -> String {
    let mut y = String::from("version: 1\nstages:\n");
    for (i, n) in dag.iter().enumerate() {
        y += &format!("  {}:\n    kind: toy.mix\n", id(i));
        if n.matrix {
            // An axis of its own (`a.s3`), so fan-outs never conflict.
            y += &format!("    params: {{ salt: {i} }}\n    matrix: {{ a.s{i}: [0, 1] }}\n");
        } else {
            y += &format!("    params: {{ salt: {i} }}\n");
        }
        if !n.inputs.is_empty() {
            let ins: Vec<String> = n
                .inputs
                .iter()
                .map(|u| format!("in{u}: {}", id(*u)))
                .collect();
            y += &format!("    inputs: {{ {} }}\n", ins.join(", "));
        }
    }
    y
}

fn run_yaml(dir: &Path, text: &str, store: &MemoryStore, jobs: usize) -> RunSummary {
    let file = dir.join("p.yaml");
    std::fs::write(&file, text).unwrap();
    let pipeline = load(&file, &toy::registry(), &[]).expect("generated pipelines load");
    let options = RunOptions {
        jobs,
        ..RunOptions::default()
    };
    run_in(&pipeline, store, &Silent, options)
}

fn digests(s: &RunSummary) -> Vec<(String, Option<String>, Option<String>)> {
    s.instances
        .iter()
        .map(|i| {
            (
                i.name.clone(),
                i.fingerprint.map(|f| f.to_string()),
                i.outputs.map(|d| d.to_string()),
            )
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn every_instance_runs_once_after_its_inputs_with_the_same_digests_at_any_jobs(dag in dags()) {
        let text = yaml(&dag, |i| format!("s{i}"));
        let mut reference = None;
        for jobs in [1, 2, 3, 8] {
            let dir = tempfile::tempdir().unwrap();
            let dir = std::fs::canonicalize(dir.path()).unwrap();
            let store = MemoryStore::new().unwrap();
            let first = run_yaml(&dir, &text, &store, jobs);
            prop_assert!(first.ok, "{first:?}");
            let ran = toy::ran_in(&dir);
            // Exactly once each.
            let names: BTreeSet<&str> = ran.iter().map(|r| r.instance.as_str()).collect();
            prop_assert_eq!(names.len(), ran.len());
            prop_assert_eq!(ran.len(), first.instances.len());
            // After its inputs: every upstream instance ended before it started.
            let file = dir.join("p.yaml");
            let pipeline = load(&file, &toy::registry(), &[]).unwrap();
            let at: BTreeMap<&str, &toy::Ran> = ran.iter().map(|r| (r.instance.as_str(), r)).collect();
            for inst in &pipeline.instances {
                for d in inst.deps() {
                    let up = at[pipeline.instances[d].name.as_str()];
                    prop_assert!(up.end < at[inst.name.as_str()].start, "{} ran before {}", inst.name, pipeline.instances[d].name);
                }
            }
            // The same digests at any parallelism.
            let d = digests(&first);
            match &reference {
                None => reference = Some(d),
                Some(r) => prop_assert_eq!(r, &d),
            }
            // A rerun runs nothing.
            let again = run_yaml(&dir, &text, &store, jobs);
            prop_assert!(again.instances.iter().all(|i| i.status == Status::Cached));
            prop_assert_eq!(toy::ran_in(&dir).len(), ran.len());
        }
    }

    #[test]
    fn a_fingerprint_never_depends_on_a_stage_id(dag in dags(), prefix in "[a-z]{1,6}") {
        let store = MemoryStore::new().unwrap();
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let first = run_yaml(a.path(), &yaml(&dag, |i| format!("s{i}")), &store, 2);
        let renamed = run_yaml(b.path(), &yaml(&dag, |i| format!("{prefix}_{}", 99 - i)), &store, 2);
        prop_assert!(first.ok && renamed.ok);
        let keys = |s: &RunSummary| -> BTreeSet<String> {
            s.instances.iter().map(|i| i.fingerprint.unwrap().to_string()).collect()
        };
        prop_assert_eq!(keys(&first), keys(&renamed));
        // Renamed, everything is found in the cache the first names filled.
        prop_assert!(renamed.instances.iter().all(|i| i.status == Status::Cached));
    }

    #[test]
    fn a_matrix_expands_to_exactly_its_product(
        axes in prop::collection::btree_map(
            prop::sample::select(vec!["a", "b", "c"]),
            prop::collection::btree_set(-50i64..50, 1..5),
            1..=3,
        )
    ) {
        let dir = tempfile::tempdir().unwrap();
        let matrix: Vec<String> = axes
            .iter()
            .map(|(k, vs)| format!("{k}: [{}]", vs.iter().map(i64::to_string).collect::<Vec<_>>().join(", ")))
            .collect();
        let text = format!("version: 1\nstages:\n  m:\n    kind: toy.mix\n    matrix: {{ {} }}\n", matrix.join(", "));
        let file = dir.path().join("p.yaml");
        std::fs::write(&file, text).unwrap();
        let p = load(&file, &toy::registry(), &[]).unwrap();
        let product: usize = axes.values().map(BTreeSet::len).product();
        prop_assert_eq!(p.instances.len(), product);
        let combos: BTreeSet<String> = p.instances.iter().map(|i| serde_json::to_string(&i.axes).unwrap()).collect();
        prop_assert_eq!(combos.len(), product);
        let names: BTreeSet<&str> = p.instances.iter().map(|i| i.name.as_str()).collect();
        prop_assert_eq!(names.len(), product);
        for i in &p.instances {
            for (k, values) in &axes {
                let v = i.axes[*k].as_i64().unwrap();
                prop_assert!(values.contains(&v));
                prop_assert_eq!(&i.params[*k], &i.axes[*k]);
            }
        }
    }
}

#[test]
fn a_corrupt_blob_in_memory_is_recomputed_not_served() {
    let dir = tempfile::tempdir().unwrap();
    let store = MemoryStore::new().unwrap();
    let text = "version: 1\nstages:\n  a:\n    kind: toy.mix\n    params: { salt: 1 }\n  b:\n    kind: toy.mix\n    inputs: { x: a }\n";
    let first = run_yaml(dir.path(), text, &store, 2);
    assert!(first.ok);
    let a = &first.instances[0];
    // The manifest blob of `a`'s result, replaced.
    store.tamper(&a.outputs.unwrap(), b"{}".to_vec());
    let again = run_yaml(dir.path(), text, &store, 2);
    assert_eq!(again.instances[0].status, Status::Ran, "{again:?}");
    assert_eq!(again.instances[1].status, Status::Cached);
    assert_eq!(digests(&first), digests(&again));
}
