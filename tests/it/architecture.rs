//! Dependencies point one way: the engine names no domain module, no UI crate and no
//! numerics or ML crate, and none of its backends; the pure numerics name neither the engine
//! nor libtorch. An import scan finds no circle between the modules of the crate, and no
//! room (top-level folder) holds more than 30 % of the lines.

use std::collections::{BTreeMap, BTreeSet};

fn sources(dir: &str) -> Vec<(String, String)> {
    walk(std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/src")).join(dir))
}

/// Every `.rs` file under `root`: (path, text).
fn walk(root: impl AsRef<std::path::Path>) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut stack = vec![root.as_ref().to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push((
                    p.display().to_string(),
                    std::fs::read_to_string(&p).unwrap(),
                ));
            }
        }
    }
    out
}

fn forbid(dir: &str, words: &[&str]) {
    for (path, text) in sources(dir) {
        for w in words {
            assert!(!text.contains(w), "{path} mentions `{w}`");
        }
    }
}

#[test]
fn the_engine_knows_no_domain_and_the_numerics_no_engine() {
    forbid(
        "engine",
        &[
            "crate::stages",
            "crate::cli",
            "crate::risk",
            "crate::systems",
            "crate::learn",
            "indicatif",
            "polars",
            "tch::",
            "plotters",
        ],
    );
    forbid("engine", &["crate::backends"]);
    forbid(
        "backends",
        &[
            "crate::stages",
            "crate::cli",
            "crate::risk",
            "crate::systems",
        ],
    );
    forbid(
        "process",
        &[
            "crate::engine",
            "crate::backends",
            "crate::stages",
            "crate::cli",
        ],
    );
    forbid(
        "risk",
        &["crate::engine", "crate::stages", "tch::", "polars"],
    );
    forbid(
        "systems",
        &["crate::engine", "crate::stages", "tch::", "polars"],
    );
}

/// The shared libraries an ELF file asks the loader for (`DT_NEEDED`), read with `readelf`.
fn needed(binary: &std::path::Path) -> Vec<String> {
    let out = std::process::Command::new("readelf")
        .arg("--dynamic")
        .arg(binary)
        .output()
        .expect("readelf (binutils) runs");
    assert!(
        out.status.success(),
        "readelf failed on {}",
        binary.display()
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| l.contains("(NEEDED)"))
        .filter_map(|l| Some(l.split('[').nth(1)?.trim_end_matches(']').to_string()))
        .collect()
}

#[test]
fn the_cli_binary_does_not_link_libtorch_and_the_worker_does() {
    let pipe = crate::support::pipe_bin();
    let libs = needed(&pipe);
    assert!(libs.iter().any(|l| l.starts_with("libc.so")), "{libs:?}");
    for l in &libs {
        assert!(
            !l.contains("torch") && !l.contains("c10") && !l.contains("stdc++"),
            "{} links {l}: only pipe-worker may load libtorch ({libs:?})",
            pipe.display()
        );
    }
    // The worker is the other half of the same contract: it is the one that links it.
    let worker = pipe.with_file_name("pipe-worker");
    let libs = needed(&worker);
    assert!(
        libs.iter().any(|l| l.starts_with("libtorch_cpu")),
        "{} does not link libtorch: {libs:?}",
        worker.display()
    );
}

#[test]
fn nothing_in_the_pipe_crate_names_tch() {
    forbid("", &["tch::", "use tch", "torch_sys"]);
}

/// The folders of `src/` whose subfolders and files are modules of their own in the scan.
const FLOORS: [&str; 8] = [
    "backends", "cli", "engine", "process", "report", "risk", "stages", "systems",
];

/// The module a source file belongs to: `engine/store` for `src/engine/store/local.rs`,
/// `engine/plan` for `src/engine/plan.rs`, `cli` for `src/cli.rs`.
fn unit_of(rel: &[&str]) -> String {
    let mut parts: Vec<&str> = rel.to_vec();
    if let Some(last) = parts.last_mut() {
        *last = last.trim_end_matches(".rs");
    }
    if parts.last() == Some(&"mod") {
        parts.pop();
    }
    let depth = if FLOORS.contains(&parts[0]) { 2 } else { 1 };
    parts[..parts.len().min(depth)].join("/")
}

/// The modules each module of `src/` names (`crate::a::b`, and `super::b` in a file of a floor).
fn import_graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/src"));
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (path, text) in sources("") {
        let rel = std::path::Path::new(&path)
            .strip_prefix(&src)
            .unwrap()
            .to_owned();
        let rel: Vec<&str> = rel.iter().map(|c| c.to_str().unwrap()).collect();
        let unit = unit_of(&rel);
        let mut names = Vec::new();
        for (at, _) in text.match_indices("crate::") {
            let path: String = text[at + 7..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let parts: Vec<&str> = path.split("::").filter(|p| !p.is_empty()).collect();
            if let Some(first) = parts.first() {
                let depth = if FLOORS.contains(first) { 2 } else { 1 };
                names.push(parts[..parts.len().min(depth)].join("/"));
            }
        }
        // In `src/engine/scheduler.rs`, `super::store` is `engine/store` (deeper down, `super`
        // stays inside the module).
        if rel.len() == 2 && rel[1] != "mod.rs" && FLOORS.contains(&rel[0]) {
            for (at, _) in text.match_indices("super::") {
                let name: String = text[at + 7..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                names.push(format!("{}/{name}", rel[0]));
            }
        }
        let entry = graph.entry(unit.clone()).or_default();
        for n in names {
            // `crate::engine::Foo` (a re-export) names the floor itself.
            if n != unit && !unit.starts_with(&format!("{n}/")) {
                entry.insert(n);
            }
        }
    }
    graph
}

/// Every circle of `graph`, as the strongly connected components of more than one module.
fn circles(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    // Kosaraju: finish order on the graph, then components on its reverse.
    fn finish<'a>(
        g: &'a BTreeMap<String, BTreeSet<String>>,
        v: &'a str,
        seen: &mut BTreeSet<&'a str>,
        order: &mut Vec<&'a str>,
    ) {
        if !seen.insert(v) {
            return;
        }
        for w in g.get(v).into_iter().flatten() {
            finish(g, w, seen, order);
        }
        order.push(v);
    }
    let mut reverse: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (v, ws) in graph {
        for w in ws {
            reverse.entry(w.clone()).or_default().insert(v.clone());
        }
    }
    let (mut seen, mut order) = (BTreeSet::new(), Vec::new());
    for v in graph.keys() {
        finish(graph, v, &mut seen, &mut order);
    }
    let mut placed = BTreeSet::new();
    let mut out = Vec::new();
    for v in order.into_iter().rev() {
        let mut component = Vec::new();
        finish(&reverse, v, &mut placed, &mut component);
        if component.len() > 1 {
            component.sort_unstable();
            out.push(component.into_iter().map(String::from).collect());
        }
    }
    out
}

/// The longest a source file may be (its tests apart: `tests.rs` files and `tests/`
/// folders); functions are held at 80 lines by clippy (`clippy.toml`).
const MAX_FILE_LINES: usize = 500;

#[test]
fn no_source_file_of_any_crate_is_over_500_lines() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut roots = vec![root.join("src")];
    for e in std::fs::read_dir(root.join("crates")).unwrap() {
        roots.push(e.unwrap().path().join("src"));
    }
    let mut long = Vec::new();
    let mut scanned = 0;
    for r in &roots {
        for (path, text) in walk(r) {
            let p = std::path::Path::new(&path);
            if p.file_name().is_some_and(|n| n == "tests.rs")
                || p.components().any(|c| c.as_os_str() == "tests")
            {
                continue;
            }
            scanned += 1;
            let n = text.lines().count();
            if n > MAX_FILE_LINES {
                long.push(format!(
                    "{} ({n} lines)",
                    p.strip_prefix(root).unwrap().display()
                ));
            }
        }
    }
    assert!(scanned > 100, "the scan found {scanned} files");
    assert!(
        long.is_empty(),
        "files over {MAX_FILE_LINES} lines (split them by what they hold, not by line count): {long:#?}"
    );
}

#[test]
fn no_module_imports_another_that_imports_it_back() {
    let graph = import_graph();
    let found = circles(&graph);
    let shown: Vec<String> = found
        .iter()
        .map(|c| {
            let arrows: Vec<String> = c
                .iter()
                .flat_map(|v| {
                    graph[v]
                        .iter()
                        .filter(|w| c.contains(w))
                        .map(move |w| format!("{v} → {w}"))
                })
                .collect();
            arrows.join(", ")
        })
        .collect();
    assert!(found.is_empty(), "import circles: {shown:#?}");
    // The scan sees real arrows (so an empty answer means something).
    assert!(graph["backends/slurm"].contains("engine/ledger"));
    assert!(graph["cli/run"].contains("backends"));
}

#[test]
fn a_circle_is_found_when_there_is_one() {
    let g = |edges: &[(&str, &str)]| {
        let mut m: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (a, b) in edges {
            m.entry((*a).into()).or_default().insert((*b).into());
            m.entry((*b).into()).or_default();
        }
        m
    };
    assert!(circles(&g(&[("a", "b"), ("b", "c")])).is_empty());
    assert_eq!(
        circles(&g(&[("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")])),
        vec![vec!["a".to_string(), "b".into(), "c".into()]]
    );
}

#[test]
fn no_room_holds_more_than_thirty_percent_of_the_lines() {
    let mut rooms: BTreeMap<String, usize> = BTreeMap::new();
    let torch = concat!(env!("CARGO_MANIFEST_DIR"), "/crates/torch/src");
    let torch_lines: usize = walk(torch).iter().map(|(_, t)| t.lines().count()).sum();
    rooms.insert("crates/torch".into(), torch_lines);
    let src = concat!(env!("CARGO_MANIFEST_DIR"), "/src/");
    for (path, text) in sources("") {
        let rel = path.strip_prefix(src).unwrap();
        let room = rel
            .split('/')
            .next()
            .unwrap()
            .trim_end_matches(".rs")
            .to_string();
        *rooms.entry(room).or_default() += text.lines().count();
    }
    let total: usize = rooms.values().sum();
    for (room, lines) in &rooms {
        assert!(
            *lines * 100 <= total * 30,
            "{room} holds {lines} of {total} lines ({:.1} %)",
            100.0 * *lines as f64 / total as f64
        );
    }
}
