//! Instances never run nested: a stage that waits on a rayon pool of its own (as
//! `StageContext::parallel` and polars do) must not have its thread lend itself to another
//! instance meanwhile. Each test stage marks its thread while it runs; an instance that
//! starts on a marked thread is recorded. (Under a rayon-pool executor the waiting worker
//! would race the idle one for the next spawned instance and sometimes win it.)

use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use pipe::backends::{RunOptions, run};
use pipe::engine::{InputDecl, LocalStore, Run, Silent, Stage, StageContext, StageRegistry, load};
use serde::{Deserialize, Serialize};

thread_local! {
    static IN_STAGE: Cell<bool> = const { Cell::new(false) };
}
static NESTED: AtomicUsize = AtomicUsize::new(0);

fn enter() {
    if IN_STAGE.with(|f| f.replace(true)) {
        NESTED.fetch_add(1, Ordering::SeqCst);
    }
}

fn leave() {
    IN_STAGE.with(|f| f.set(false));
}

/// Waits `ms` inside a rayon pool of its own.
#[derive(Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct Wait {
    ms: u64,
    round: u64,
}

impl Stage for Wait {
    const KIND: &'static str = "t.wait";
    const VERSION: u32 = 1;
    const DOC: &'static str = "waits in a pool";
}

impl Run for Wait {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        enter();
        let ms = self.ms;
        ctx.parallel(|| std::thread::sleep(Duration::from_millis(ms)))?;
        std::fs::write(ctx.out_dir().join("v"), self.round.to_string())?;
        leave();
        Ok(())
    }
}

/// Sleeps `ms` (after an optional input).
#[derive(Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct Sleep {
    ms: u64,
    #[serde(default)]
    round: u64,
}

impl Stage for Sleep {
    const KIND: &'static str = "t.sleep";
    const VERSION: u32 = 1;
    const DOC: &'static str = "sleeps";
    const INPUTS: &'static [InputDecl] = &[InputDecl::one("after", "anything").optional()];
}

impl Run for Sleep {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        enter();
        std::thread::sleep(Duration::from_millis(self.ms));
        std::fs::write(ctx.out_dir().join("v"), self.round.to_string())?;
        leave();
        Ok(())
    }
}

#[test]
fn an_instance_waiting_on_its_own_pool_never_runs_another_inside_it() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("nest.yaml");
    // Per round: `wait` blocks in its pool while `quick` ends and frees the other slot;
    // `long` (after `quick`) is then spawned while `wait` still waits.
    std::fs::write(
        &file,
        "version: 1\nstages:\n  wait:\n    kind: t.wait\n    params: { ms: 400 }\n    matrix: { round: { range: 6 } }\n  quick:\n    kind: t.sleep\n    params: { ms: 10 }\n    matrix: { round: { range: 6 } }\n  long:\n    kind: t.sleep\n    inputs: { after: quick }\n    params: { ms: 300 }\n",
    )
    .unwrap();
    let mut registry = StageRegistry::new();
    registry.register::<Wait>();
    registry.register::<Sleep>();
    let store = LocalStore::open(&dir.path().join("cache")).unwrap();
    let p = load(&file, &registry, &[]).unwrap();
    let summary = run(
        &p,
        &store,
        &Silent,
        RunOptions {
            jobs: 2,
            keep_going: false,
            ..RunOptions::default()
        },
        None,
    )
    .unwrap();
    assert_eq!(summary.counts.ran, 18);
    assert_eq!(NESTED.load(Ordering::SeqCst), 0, "an instance ran nested");
}
