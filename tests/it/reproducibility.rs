//! Results that do not depend on whose machine computed them, and the check that catches a
//! cache holding bytes its keys do not produce: `PIPE_ISA=baseline` (libtorch's CPU dispatch
//! pinned to the x86-64 baseline) against a narrower machine, and
//! `pipe cache verify --recompute`.

use pipe::engine::Digest;

use crate::support::{TestProject, files_under, fingerprint_of, pendulum_quick, sh, writable};

#[test]
fn the_baseline_pin_writes_the_same_bytes_on_a_narrower_machine() {
    let text = pendulum_quick();
    // A narrower machine stands in for a second one: MKL limited to SSE4.2, as on a CPU
    // without AVX (ATen and oneDNN are under the pin already).
    let settings: [&[(&str, &str)]; 3] = [
        &[("PIPE_ISA", "baseline")],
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
    assert_eq!(
        reports[0], reports[1],
        "the pinned bytes depend on the machine's MKL dispatch"
    );
    let table = |r: &Vec<(String, Vec<u8>)>| {
        r.iter()
            .find(|f| f.0.ends_with("table1.csv"))
            .unwrap()
            .1
            .clone()
    };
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
    assert!(show.stdout.contains("isa=baseline"), "{}", show.stdout);
    assert!(show.stdout.contains("libtorch=2."), "{}", show.stdout);
    let native = projects[2]
        .pipe(&[
            "show",
            "pipelines/pendulum-quick.yaml",
            "loss_baseline[seed=1]",
        ])
        .success();
    assert!(native.stdout.contains("isa=native"), "{}", native.stdout);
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
