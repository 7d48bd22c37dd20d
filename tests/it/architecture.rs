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
