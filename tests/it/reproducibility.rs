//! Results that do not depend on whose machine computed them, and the check that catches a
//! cache holding bytes its keys do not produce: the default pin of libtorch's CPU dispatch
//! against a narrower machine, and `pipe cache verify --recompute`.

use pipe::engine::Digest;

use crate::support::{TestProject, files_under, fingerprint_of, pendulum_quick, sh, writable};

#[test]
fn the_default_pin_writes_the_same_bytes_whatever_the_machine_offers_beyond_avx2() {
    let text = pendulum_quick();
    // The default pins every library at AVX2; a machine with more (AVX-512) is stood in for
    // by MKL told to use at most AVX2 (on an AVX2 machine both are its widest path). The
    // baseline pin on a narrower machine (MKL limited to SSE4.2, as on a CPU without AVX)
    // runs other kernels (ATen's scalar ones), so some of its bytes must differ: else the
    // pin would choose nothing.
    let settings: [&[(&str, &str)]; 3] = [
        &[],
        &[("MKL_ENABLE_INSTRUCTIONS", "AVX2")],
        &[
            ("PIPE_ISA", "baseline"),
            ("MKL_ENABLE_INSTRUCTIONS", "SSE4_2"),
        ],
    ];
    let projects: Vec<TestProject> = settings.iter().map(|_| TestProject::new()).collect();
    std::thread::scope(|s| {
        for (p, env) in projects.iter().zip(settings) {
            p.pipeline("pendulum-quick", &text);
            s.spawn(move || {
                let mut c = p.command(&["run", "pipelines/pendulum-quick.yaml", "--jobs", "1"]);
                c.envs(env.iter().copied());
                let out = c.output().unwrap();
                assert!(
                    out.status.success(),
                    "{}",
                    String::from_utf8_lossy(&out.stderr)
                );
            });
        }
    });
    let reports: Vec<_> = projects
        .iter()
        .map(|p| files_under(&p.path().join("reports/pendulum-quick")))
        .collect();
    assert!(reports[0].len() >= 4);
    let table = |r: &Vec<(String, Vec<u8>)>| {
        r.iter()
            .find(|f| f.0.ends_with("table1.csv"))
            .unwrap()
            .1
            .clone()
    };
    // Every result below the report (which lists fingerprints), and the table, must have
    // the same bytes under the default; the baseline's results must differ somewhere.
    let outputs = |p: &TestProject| {
        let mut v: Vec<String> = p
            .cache_entries("ac")
            .iter()
            .map(|f| {
                serde_json::from_slice::<serde_json::Value>(&std::fs::read(f).unwrap()).unwrap()
            })
            .filter(|r| !r["key"]["kind"].as_str().unwrap().ends_with("report"))
            .map(|r| format!("{} {} {}", r["key"]["kind"], r["instance"], r["outputs"]))
            .collect();
        v.sort();
        v
    };
    let (pinned, wider, baseline) = (
        outputs(&projects[0]),
        outputs(&projects[1]),
        outputs(&projects[2]),
    );
    assert!(pinned.len() >= 30, "{pinned:?}");
    assert!(
        pinned == wider,
        "the pinned bytes depend on how wide the machine's MKL may go"
    );
    assert!(
        table(&reports[0]) == table(&reports[1]),
        "the pinned table1.csv depends on the machine"
    );
    assert_eq!(pinned.len(), baseline.len());
    assert!(
        pinned.iter().zip(&baseline).any(|(a, b)| a != b),
        "the baseline pin gave the default's bytes: the pin would choose no kernels"
    );
    // Each trained result says what decided its bytes.
    let show = projects[0]
        .pipe(&[
            "show",
            "pipelines/pendulum-quick.yaml",
            "loss_baseline[seed=1]",
        ])
        .success();
    assert!(show.stdout.contains("isa=portable"), "{}", show.stdout);
    assert!(show.stdout.contains("libtorch=2."), "{}", show.stdout);
    assert!(show.stdout.contains("cpu="), "{}", show.stdout);
    // The pin is part of the key: a result of the baseline pin is found under it only.
    let show_baseline = |isa: &str| {
        let mut c = projects[2].command(&[
            "show",
            "pipelines/pendulum-quick.yaml",
            "loss_baseline[seed=1]",
        ]);
        c.env("PIPE_ISA", isa);
        crate::support::finish(c.output().unwrap())
    };
    let shown = show_baseline("baseline").success();
    assert!(shown.stdout.contains("isa=baseline"), "{}", shown.stdout);
    let other = show_baseline("portable");
    assert!(
        other.stdout.contains("its `numerics` changed"),
        "{}",
        other.stdout
    );
}

#[test]
fn a_worker_instance_runs_on_the_threads_it_declares_which_join_its_key() {
    // Two libtorch threads sum in another order than one (a DAA detector trained on two has
    // other bytes), so a worker instance's thread count above one is in its key, and it
    // gets that many threads even under `--jobs 1`. An in-process kind's do not matter.
    let p = TestProject::new();
    let file = |threads: usize| {
        format!(
            "version: 1\nstages:\n  samples:\n    kind: demo.samples\n    params: {{ n: 50, noise: 0.1, seed: 1 }}\n    resources: {{ threads: {threads} }}\n  fit:\n    kind: demo.fit\n    inputs: {{ samples: samples }}\n    params: {{ epochs: 5, lr: 0.01, hidden: 4, seed: 1 }}\n    resources: {{ threads: {threads} }}\n"
        )
    };
    p.pipeline("t", &file(1));
    assert_eq!(
        p.run("t", &["--jobs", "1"]).success().ran(),
        ["fit", "samples"]
    );
    p.pipeline("t", &file(2));
    let why = p.pipe(&["why", "pipelines/t.yaml", "fit"]).success();
    assert!(
        why.stdout.contains("its `threads` changed"),
        "{}",
        why.stdout
    );
    assert_eq!(p.run("t", &["--jobs", "1"]).success().ran(), ["fit"]);
    let record = |threads: usize| {
        p.cache_entries("ac")
            .iter()
            .map(|f| {
                serde_json::from_slice::<serde_json::Value>(&std::fs::read(f).unwrap()).unwrap()
            })
            .find(|r| {
                r["instance"] == "fit"
                    && r["key"]["context"].get("threads").and_then(|t| t.as_str())
                        == (threads > 1).then(|| threads.to_string()).as_deref()
            })
            .is_some()
    };
    assert!(record(1) && record(2), "one result per thread count");
}

#[test]
fn recompute_finds_a_result_altered_consistently() {
    let p = TestProject::new();
    p.pipeline(
        "two",
        &format!(
            "version: 1\nstages:\n  a:\n    kind: command\n    params: {{ argv: {}, outputs: [x] }}\n  b:\n    kind: command\n    inputs: {{ x: a }}\n    params: {{ argv: {}, outputs: [x] }}\n",
            sh("echo honest > {out}/x"),
            sh("cat {inputs.x}/x > {out}/x")
        ),
    );
    p.run("two", &[]).success();
    let all = || {
        p.pipe(&[
            "cache",
            "verify",
            "--recompute",
            "10",
            "--pipeline",
            "pipelines/two.yaml",
        ])
    };
    let clean = all();
    assert_eq!(clean.code, 0, "{}{}", clean.stdout, clean.stderr);
    assert_eq!(clean.stdout.matches("same").count(), 2, "{}", clean.stdout);

    // Poison `a` consistently: a new blob, a manifest naming it, the record pointing at it.
    let fp = fingerprint_of(&p, "two", "a");
    let v1 = p.path().join("cache/v1");
    let put = |bytes: &[u8]| {
        let d = Digest::of(bytes);
        std::fs::write(v1.join("cas").join(d.to_hex()), bytes).unwrap();
        d
    };
    let evil = b"poisoned\n";
    let blob = put(evil);
    let manifest = put(format!(
        r#"{{"files":{{"x":{{"digest":"{blob}","size":{},"executable":false}}}}}}"#,
        evil.len()
    )
    .as_bytes());
    let record_path = v1.join("ac").join(&fp);
    let mut record: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&record_path).unwrap()).unwrap();
    record["outputs"] = serde_json::Value::String(manifest.to_hex());
    writable(&record_path);
    std::fs::write(&record_path, serde_json::to_vec(&record).unwrap()).unwrap();

    // Every digest agrees, so the plain check passes and a run serves the poison…
    assert_eq!(p.pipe(&["cache", "verify"]).code, 0);
    let served = p.run("two", &[]).success();
    assert_eq!(
        served.ran(),
        ["b"],
        "b reads the poisoned bytes as `a`'s result"
    );
    // …but recomputing it does not give those bytes.
    let caught = all();
    assert_eq!(caught.code, 5, "{}{}", caught.stdout, caught.stderr);
    assert!(caught.stdout.contains("DIFFERS  a"), "{}", caught.stdout);
    assert!(
        caught.stderr.contains("differ from the cache"),
        "{}",
        caught.stderr
    );
    // The real cache is untouched by the check.
    assert_eq!(
        std::fs::read(v1.join("cas").join(blob.to_hex())).unwrap(),
        evil
    );
    assert!(std::fs::read_dir(v1.join("tmp")).unwrap().next().is_none());
}
