//! Results that do not depend on whose machine computed them, and the check that catches a
//! cache holding bytes its keys do not produce: the default pin of libtorch's CPU dispatch
//! against a narrower machine, and `pipe cache verify --recompute`.

use pipe::engine::Digest;

use crate::support::{TestProject, files_under, fingerprint_of, pendulum_quick, sh, writable};

#[test]
fn the_default_pin_writes_the_same_bytes_on_a_narrower_machine() {
    let text = pendulum_quick();
    // A narrower machine stands in for a second one: oneDNN capped at SSE4.1 and MKL limited
    // to SSE4.2, as on a CPU without AVX (ATen runs its scalar kernels under both pins).
    let settings: [&[(&str, &str)]; 3] = [
        &[],
        &[
            ("PIPE_ISA", "baseline"),
            ("MKL_ENABLE_INSTRUCTIONS", "SSE4_2"),
        ],
        &[("PIPE_ISA", "native")],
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
    // The pin joins the keys, so the reports (which list fingerprints) differ; every result
    // below the report, and the table, must have the same bytes.
    let outputs = |p: &TestProject| {
        let mut v: Vec<String> = p
            .cache_entries("ac")
            .iter()
            .map(|f| {
                serde_json::from_slice::<serde_json::Value>(&std::fs::read(f).unwrap()).unwrap()
            })
            .filter(|r| !r["key"]["kind"].as_str().unwrap().ends_with("report"))
            .map(|r| format!("{} {}", r["key"]["kind"], r["outputs"]))
            .collect();
        v.sort();
        v
    };
    let (pinned, narrower) = (outputs(&projects[0]), outputs(&projects[1]));
    assert!(pinned.len() >= 30, "{pinned:?}");
    assert!(
        pinned == narrower,
        "the pinned bytes depend on the machine's MKL and oneDNN dispatch"
    );
    assert!(
        table(&reports[0]) == table(&reports[1]),
        "the pinned table1.csv depends on the machine"
    );
    assert_ne!(
        table(&reports[0]),
        table(&reports[2]),
        "libtorch's native dispatch gave the pinned bytes: the pin would prove nothing"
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
    // The pin is part of the key: the native result is found under the native pin only.
    let show_native = |isa: &str| {
        let mut c = projects[2].command(&[
            "show",
            "pipelines/pendulum-quick.yaml",
            "loss_baseline[seed=1]",
        ]);
        c.env("PIPE_ISA", isa);
        crate::support::finish(c.output().unwrap())
    };
    let native = show_native("native").success();
    assert!(native.stdout.contains("isa=native"), "{}", native.stdout);
    let other = show_native("portable");
    assert!(
        other.stdout.contains("its `numerics` changed"),
        "{}",
        other.stdout
    );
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
