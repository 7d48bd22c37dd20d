//! Dependencies point one way: the engine names no domain module, no UI crate and no
//! numerics or ML crate; the pure numerics name neither the engine nor libtorch.

fn sources(dir: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut stack =
        vec![std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/src")).join(dir)];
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
    forbid(
        "risk",
        &["crate::engine", "crate::stages", "tch::", "polars"],
    );
    forbid(
        "systems",
        &["crate::engine", "crate::stages", "tch::", "polars"],
    );
}
