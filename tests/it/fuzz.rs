//! Parser fuzzing on the stable toolchain: generated pipeline files (structure-aware:
//! random stages of real and made-up kinds, inputs that may form cycles, matrices with
//! zip/include/exclude, gathers, anchors and aliases, scalars of every type, unicode, deep
//! nesting), mutations of them, and raw bytes. Every input must load or be refused with
//! located problems — never a panic, never a hang.
//!
//! `PIPE_FUZZ_CASES` sets the count (20,000 here); the long form is
//! `PIPE_FUZZ_CASES=1000000 cargo nextest run --release -E 'test(fuzz)'`.

use std::fmt::Write as _;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};

use pipe::engine::{PipelineError, load};
use rand::{Rng, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

const KINDS: &[&str] = &[
    "command",
    "demo.samples",
    "demo.fit",
    "demo.summary",
    "pendulum.dataset",
    "daa.controller",
    "nope.kind",
    "",
];

fn scalar(rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..16) {
        0 => rng.random_range(-5i64..100).to_string(),
        1 => format!("{}", rng.random::<f64>() * 10.0 - 2.0),
        2 => ["true", "false", "null", "~", "yes", "on"][rng.random_range(0..6)].to_string(),
        3 => ".nan".into(),
        4 => "-.inf".into(),
        5 => "'{out}/x'".into(),
        6 => "\"{inputs.a} {vars.x} {{lit}}\"".into(),
        7 => "'日本語 ✓ ü'".into(),
        8 => "\"\\u0000\\t\"".into(),
        9 => "'../../etc'".into(),
        10 => "9999999999999999999999".into(),
        11 => "1e400".into(),
        12 => "*a".into(),
        13 => "'{'".into(),
        14 => "0x1F".into(),
        _ => ["a", "seed", "x", "n", "epochs"][rng.random_range(0..5)].into(),
    }
}

fn value(rng: &mut ChaCha8Rng, depth: usize) -> String {
    if depth > 6 || rng.random_bool(0.6) {
        return scalar(rng);
    }
    let n = rng.random_range(0..4);
    if rng.random_bool(0.5) {
        let items: Vec<String> = (0..n).map(|_| value(rng, depth + 1)).collect();
        format!("[{}]", items.join(", "))
    } else {
        let items: Vec<String> = (0..n)
            .map(|_| format!("{}: {}", key(rng), value(rng, depth + 1)))
            .collect();
        format!("{{{}}}", items.join(", "))
    }
}

fn key(rng: &mut ChaCha8Rng) -> String {
    [
        "argv", "vars", "n", "seed", "noise", "epochs", "lr", "outputs", "env", "x", "x", "ü",
        "a.b", "[k]",
    ][rng.random_range(0..14)]
    .to_string()
}

fn generated(rng: &mut ChaCha8Rng) -> String {
    let mut y = String::new();
    if rng.random_bool(0.9) {
        y.push_str("version: 1\n");
    }
    y.push_str("stages:\n");
    let n = rng.random_range(0..6);
    let ids: Vec<String> = (0..n)
        .map(|i| {
            if rng.random_bool(0.05) {
                "bad id!".to_string()
            } else {
                format!("s{i}")
            }
        })
        .collect();
    for (i, id) in ids.iter().enumerate() {
        let _ = writeln!(y, "  {id}:");
        let _ = writeln!(y, "    kind: {}", KINDS[rng.random_range(0..KINDS.len())]);
        if rng.random_bool(0.7) {
            let anchor = if i == 0 && rng.random_bool(0.3) {
                " &a"
            } else {
                ""
            };
            y.push_str(&format!("    params:{anchor}\n"));
            for _ in 0..rng.random_range(0..4) {
                let _ = writeln!(y, "      {}: {}", key(rng), value(rng, 0));
            }
            if rng.random_bool(0.5) {
                let _ = writeln!(y, "      argv: [sh, -c, {}]", scalar(rng));
            }
        }
        if rng.random_bool(0.5) && !ids.is_empty() {
            let up = &ids[rng.random_range(0..ids.len())];
            let bind = match rng.random_range(0..4) {
                0 => format!("{{ gather: {up} }}"),
                1 => format!("{{ gather: {up}, over: [{}] }}", scalar(rng)),
                2 => "[1, 2]".to_string(),
                _ => up.clone(),
            };
            let _ = writeln!(y, "    inputs: {{ {}: {bind} }}", key(rng));
        }
        if rng.random_bool(0.4) {
            y.push_str("    matrix:\n");
            for _ in 0..rng.random_range(0..3) {
                let vals: Vec<String> = (0..rng.random_range(0..5)).map(|_| scalar(rng)).collect();
                let _ = writeln!(y, "      {}: [{}]", key(rng), vals.join(", "));
            }
            if rng.random_bool(0.3) {
                let _ = writeln!(
                    y,
                    "      zip: {{ seed: [1, 2], n: [{}, {}] }}",
                    scalar(rng),
                    scalar(rng)
                );
            }
            if rng.random_bool(0.2) {
                let _ = writeln!(y, "      include: [{}]", value(rng, 3));
            }
            if rng.random_bool(0.2) {
                let _ = writeln!(y, "      exclude: [{{ seed: {} }}]", scalar(rng));
            }
        }
        if rng.random_bool(0.2) {
            let _ = writeln!(
                y,
                "    resources: {{ threads: {}, gpu: {} }}",
                scalar(rng),
                scalar(rng)
            );
        }
        if rng.random_bool(0.1) {
            let _ = writeln!(y, "    publish: {}", scalar(rng));
        }
        if rng.random_bool(0.05) {
            let _ = writeln!(y, "    {}: {}", key(rng), value(rng, 0));
        }
    }
    if rng.random_bool(0.05) {
        // Deep nesting.
        let d = rng.random_range(10..200);
        let _ = writeln!(y, "x: {}{}", "[".repeat(d), "]".repeat(d));
    }
    y
}

/// A pipeline that is valid more often than not (command stages over earlier stages, with
/// sweeps, gathers and anchors), so that mutations reach the deeper checks.
fn plausible(rng: &mut ChaCha8Rng) -> String {
    let mut y = String::from("version: 1\nstages:\n");
    let n = rng.random_range(1..7);
    for i in 0..n {
        let _ = writeln!(y, "  s{i}:\n    kind: command");
        if i > 0 && rng.random_bool(0.7) {
            let up = rng.random_range(0..i);
            if rng.random_bool(0.4) {
                let _ = writeln!(y, "    inputs: {{ a: {{ gather: s{up} }} }}");
            } else {
                let _ = writeln!(y, "    inputs: {{ a: s{up} }}");
            }
        }
        let axis = rng.random_bool(0.5);
        if axis {
            let k = rng.random_range(1..5);
            let vals: Vec<String> = (0..k)
                .map(|v| format!("{}", v * rng.random_range(1..3)))
                .collect();
            let name = ["y", "z"][rng.random_range(0..2)];
            let _ = writeln!(y, "    matrix: {{ vars.{name}: [{}] }}", vals.join(", "));
        }
        let anchor = if i == 0 { " &p" } else { "" };
        let pick = |rng: &mut ChaCha8Rng| {
            if rng.random_bool(0.8) {
                ["1", "2.5", "name", "ü ✓", "true"][rng.random_range(0..5)].to_string()
            } else {
                scalar(rng)
            }
        };
        let (arg, x) = (pick(rng), pick(rng));
        let _ = writeln!(
            y,
            "    params:\n      argv: [echo, '{{vars.x}}', '{arg}']\n      vars:{anchor} {{ x: {x} }}"
        );
        if rng.random_bool(0.2) {
            let _ = writeln!(y, "    publish: true");
        }
        if rng.random_bool(0.2) {
            let _ = writeln!(
                y,
                "    resources: {{ threads: {} }}",
                rng.random_range(0..4)
            );
        }
    }
    y
}

fn mutated(rng: &mut ChaCha8Rng, text: String) -> Vec<u8> {
    let mut b = text.into_bytes();
    for _ in 0..rng.random_range(1..6) {
        if b.is_empty() {
            break;
        }
        let at = rng.random_range(0..b.len());
        match rng.random_range(0..4) {
            0 => b[at] = rng.random(),
            1 => {
                b.remove(at);
            }
            2 => b.insert(at, b" :-[]{}&*!|>'\"#\n\t"[rng.random_range(0..17)]),
            _ => b.truncate(at),
        }
    }
    b
}

fn raw(rng: &mut ChaCha8Rng) -> Vec<u8> {
    (0..rng.random_range(0..200))
        .map(|_| rng.random())
        .collect()
}

#[expect(clippy::print_stderr, reason = "its figures are its report")]
#[test]
fn fuzz_pipeline_files_load_or_fail_located_never_panic() {
    let cases: usize = std::env::var("PIPE_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000);
    let registry = pipe::stages::registry();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("fuzz.yaml");
    let mut rng = ChaCha8Rng::seed_from_u64(2022);
    let (mut ok, mut invalid, mut unreadable) = (0usize, 0usize, 0usize);
    let clock = Instant::now();
    let mut slowest = Duration::ZERO;
    for case in 0..cases {
        let bytes = match case % 10 {
            0..=2 => generated(&mut rng).into_bytes(),
            3..=5 => plausible(&mut rng).into_bytes(),
            6 => {
                let t = generated(&mut rng);
                mutated(&mut rng, t)
            }
            7 | 8 => {
                let t = plausible(&mut rng);
                mutated(&mut rng, t)
            }
            _ => raw(&mut rng),
        };
        std::fs::write(&file, &bytes).unwrap();
        let start = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| load(&file, &registry, &[])));
        let took = start.elapsed();
        slowest = slowest.max(took);
        let text = String::from_utf8_lossy(&bytes);
        assert!(
            took < Duration::from_secs(5),
            "case {case} took {took:?}:\n{text}"
        );
        match result {
            Err(_) => panic!("case {case} panicked:\n{text}"),
            Ok(Ok(_)) => ok += 1,
            Ok(Err(PipelineError::Invalid { problems, .. })) => {
                invalid += 1;
                assert!(
                    !problems.is_empty(),
                    "case {case}: no problem named:\n{text}"
                );
                for p in &problems {
                    assert!(!p.message.is_empty(), "case {case}: an empty message");
                    assert!(
                        p.loc.line >= 1,
                        "case {case}: `{}` has no location:\n{text}",
                        p.message
                    );
                }
            }
            Ok(Err(PipelineError::Read { .. })) => unreadable += 1,
        }
    }
    eprintln!(
        "fuzz: {cases} inputs in {:.1}s: {ok} loaded, {invalid} invalid, {unreadable} unreadable (not UTF-8); slowest {slowest:?}",
        clock.elapsed().as_secs_f64()
    );
    assert!(ok > 0 && invalid > 0, "the generator reaches both outcomes");
}
