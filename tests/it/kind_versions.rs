//! Every registered kind runs on small fixed inputs (pendulum-quick, daa-quick, demo and
//! `tests/fixtures/kinds/kinds-extra.yaml` in one cache), and its output digests are held
//! against `tests/it/snapshots/kind_outputs.txt`, next to its `VERSION`: a change that
//! moves a kind's bytes for the same params and inputs without a bump of `VERSION` fails
//! here, with the kind's name — otherwise every cache would go on serving the old bytes.
//!
//! To accept a deliberate change: bump the kind's `VERSION`, then rerun this test with
//! `PIPE_UPDATE_SNAPSHOTS=1` and commit the snapshot.

use std::collections::{BTreeMap, BTreeSet};

use pipe::engine::KeyComponents;

use crate::support::TestProject;

const SNAPSHOT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/it/snapshots/kind_outputs.txt"
);

/// One result: its kind, `VERSION`, what it was computed from (its key with the version
/// left out), its output digest and instance name.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Row {
    kind: String,
    version: u32,
    from: String,
    outputs: String,
    instance: String,
}

fn rows_of_cache(p: &TestProject) -> Vec<Row> {
    let mut rows = BTreeSet::new();
    for path in p.cache_entries("ac") {
        let record: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        let mut key: KeyComponents = serde_json::from_value(record["key"].clone()).unwrap();
        let version = key.version;
        key.version = 0;
        rows.insert(Row {
            kind: key.kind.clone(),
            version,
            from: key.fingerprint().short(),
            outputs: record["outputs"].as_str().unwrap()[..16].to_string(),
            instance: record["instance"].as_str().unwrap().to_string(),
        });
    }
    rows.into_iter().collect()
}

fn parse(text: &str) -> Vec<Row> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.splitn(5, ' ').collect();
            Row {
                kind: f[0].into(),
                version: f[1].parse().unwrap(),
                from: f[2].into(),
                outputs: f[3].into(),
                instance: f[4].into(),
            }
        })
        .collect()
}

fn render(rows: &[Row]) -> String {
    let mut text = String::from(
        "# kind VERSION key-without-version outputs instance (tests/it/kind_versions.rs)\n",
    );
    for r in rows {
        text.push_str(&format!(
            "{} {} {} {} {}\n",
            r.kind, r.version, r.from, r.outputs, r.instance
        ));
    }
    text
}

/// What is wrong between the snapshot and this run: bytes moved without a bump first.
fn compare(snapshot: &[Row], now: &[Row]) -> Vec<String> {
    let by_from: BTreeMap<(&str, &str), &Row> = snapshot
        .iter()
        .map(|r| ((r.kind.as_str(), r.from.as_str()), r))
        .collect();
    let (mut unbumped, mut stale) = (Vec::new(), Vec::new());
    for r in now {
        match by_from.get(&(r.kind.as_str(), r.from.as_str())) {
            Some(s) if s.version == r.version && s.outputs != r.outputs => unbumped.push(format!(
                "kind `{}` wrote other bytes for `{}` (same params and inputs, outputs {} → {}) without a bump of its VERSION ({}): bump `VERSION` of `{}`, then rerun with PIPE_UPDATE_SNAPSHOTS=1",
                r.kind, r.instance, s.outputs, r.outputs, r.version, r.kind
            )),
            Some(s) if s.version == r.version => {}
            Some(_) | None => stale.push(format!(
                "`{}` of kind `{}` (VERSION {}) is not in the snapshot as it ran (its VERSION, params or inputs changed): rerun with PIPE_UPDATE_SNAPSHOTS=1",
                r.instance, r.kind, r.version
            )),
        }
    }
    unbumped.extend(stale);
    unbumped
}

#[test]
fn no_kind_changes_its_bytes_without_a_version_bump() {
    let p = TestProject::new();
    let root = env!("CARGO_MANIFEST_DIR");
    for name in ["pendulum-quick", "daa-quick", "demo"] {
        let text = std::fs::read_to_string(format!("{root}/pipelines/{name}.yaml")).unwrap();
        p.pipeline(name, &text);
    }
    let extra =
        std::fs::read_to_string(format!("{root}/tests/fixtures/kinds/kinds-extra.yaml")).unwrap();
    p.pipeline("kinds-extra", &extra);
    std::fs::copy(
        format!("{root}/tests/fixtures/kinds/chain_mdp.py"),
        p.path().join("pipelines/chain_mdp.py"),
    )
    .unwrap();
    for name in ["pendulum-quick", "daa-quick", "demo", "kinds-extra"] {
        p.run(name, &[]).success();
    }
    let now = rows_of_cache(&p);
    // Every registered kind ran.
    let stages = p.pipe(&["stages", "--json"]).success();
    let kinds: Vec<serde_json::Value> = serde_json::from_str(&stages.stdout).unwrap();
    let ran: BTreeSet<&str> = now.iter().map(|r| r.kind.as_str()).collect();
    for k in &kinds {
        let kind = k["kind"].as_str().unwrap();
        assert!(
            ran.contains(kind),
            "kind `{kind}` ran nowhere: add it to tests/fixtures/kinds/kinds-extra.yaml"
        );
    }
    if std::env::var_os("PIPE_UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(SNAPSHOT, render(&now)).unwrap();
        return;
    }
    let snapshot = parse(&std::fs::read_to_string(SNAPSHOT).unwrap_or_default());
    let wrong = compare(&snapshot, &now);
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn the_comparison_tells_an_unbumped_change_from_a_stale_snapshot() {
    let row = |version, outputs: &str| Row {
        kind: "k".into(),
        version,
        from: "f".into(),
        outputs: outputs.into(),
        instance: "i".into(),
    };
    assert!(compare(&[row(1, "a")], &[row(1, "a")]).is_empty());
    let e = compare(&[row(1, "a")], &[row(1, "b")]);
    assert!(e[0].contains("without a bump of its VERSION"), "{e:?}");
    let e = compare(&[row(1, "a")], &[row(2, "b")]);
    assert!(e[0].contains("rerun with PIPE_UPDATE_SNAPSHOTS=1"), "{e:?}");
    assert_eq!(parse(&render(&[row(3, "x")])), [row(3, "x")]);
}
