//! Engine overhead on a generated pipeline of 10,000 instances (a 100×50 matrix and a stage
//! fanning out over it), with a trivial stage kind so only the engine is measured:
//! - `load`: parse, validate and expand the file;
//! - `plan`: key and check every instance against a fully populated cache;
//! - `cached rerun`: a whole `run` in which nothing executes.
//!
//! Run: `cargo bench --bench engine` (prints wall and CPU seconds; set `PIPE_BENCH_N` to
//! change the size, e.g. 1000 for the comparison with DVC and Snakemake in
//! `tests/benches/compare.sh`).

use std::fmt::Write as _;
use std::time::Instant;

#[path = "clock.rs"]
mod clock;
use clock::cpu_seconds;

use pipe::backends::{RunOptions, run};
use pipe::engine::{
    InputDecl, LocalStore, Run, Silent, Stage, StageContext, StageRegistry, load, plan,
};
use serde::{Deserialize, Serialize};

/// Writes one small file.
#[derive(Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct Touch {
    i: u64,
    j: u64,
}

impl Stage for Touch {
    const KIND: &'static str = "bench.touch";
    const VERSION: u32 = 1;
    const DOC: &'static str = "writes i*j";
}

impl Run for Touch {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        std::fs::write(ctx.out_dir().join("v"), (self.i * self.j).to_string())?;
        Ok(())
    }
}

/// Copies its input.
#[derive(Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct Copy {}

impl Stage for Copy {
    const KIND: &'static str = "bench.copy";
    const VERSION: u32 = 1;
    const DOC: &'static str = "copies v";
    const INPUTS: &'static [InputDecl] = &[InputDecl::one("x", "a touch")];
}

impl Run for Copy {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        std::fs::copy(ctx.input("x")?.join("v"), ctx.out_dir().join("v"))?;
        Ok(())
    }
}

fn timed<T>(label: &str, per: usize, f: impl FnOnce() -> T) -> T {
    let (w, c) = (Instant::now(), cpu_seconds());
    let out = f();
    let wall = w.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - c;
    #[expect(clippy::cast_precision_loss, reason = "instance counts are small")]
    let per_ms = wall * 1e3 / per as f64;
    #[expect(clippy::print_stdout, reason = "a benchmark reports on stdout")]
    {
        println!("{label:<28} {wall:>8.3} s wall {cpu:>8.3} s CPU   {per_ms:.4} ms/instance");
    }
    out
}

fn main() {
    let n: usize = std::env::var("PIPE_BENCH_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000);
    let cols = 50.min(n / 2).max(1);
    let rows = (n / 2 / cols).max(1);
    let dir = tempfile::tempdir().expect("a temp dir");
    let file = dir.path().join("gen.yaml");
    let mut text = String::from("version: 1\nstages:\n  a:\n    kind: bench.touch\n    matrix:\n");
    let list = |k: usize| (0..k).map(|v| v.to_string()).collect::<Vec<_>>().join(", ");
    let _ = writeln!(text, "      i: [{}]\n      j: [{}]", list(rows), list(cols));
    text.push_str("  b:\n    kind: bench.copy\n    inputs: { x: a }\n");
    std::fs::write(&file, text).expect("write the pipeline");
    let mut registry = StageRegistry::new();
    registry.register::<Touch>();
    registry.register::<Copy>();
    let store = LocalStore::open(&dir.path().join("cache")).expect("a store");
    let total = 2 * rows * cols;
    #[expect(clippy::print_stdout, reason = "a benchmark reports on stdout")]
    {
        println!("generated pipeline: {total} instances ({rows}×{cols} matrix + fan-out)");
    }
    let options = RunOptions {
        jobs: 2,
        keep_going: false,
        ..RunOptions::default()
    };
    let p = timed("load (parse+validate+expand)", total, || {
        load(&file, &registry, &[]).expect("valid")
    });
    let first = timed("first run (executes all)", total, || {
        run(&p, &store, &Silent, options.clone(), None).expect("runs")
    });
    // Instances of `b` whose inputs hold the same bytes share one key: computed once.
    assert_eq!(first.counts.ran + first.counts.cached, total);
    let journal = store
        .journal(&pipe::backends::journal_name(&p, None))
        .expect("journal");
    let planned = timed("plan (all cached)", total, || {
        plan(&p, &store, journal.as_ref(), &|_| None).expect("plans")
    });
    assert_eq!(planned.count(pipe::engine::PlanStatus::Cached), total);
    let again = timed("cached rerun (load + run)", total, || {
        let p = load(&file, &registry, &[]).expect("valid");
        run(&p, &store, &Silent, options.clone(), None).expect("runs")
    });
    assert_eq!(again.counts.cached, total);
}
