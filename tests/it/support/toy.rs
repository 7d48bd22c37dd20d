//! A registry of toy stages for engine tests that need no domain: `toy.mix` hashes its
//! params and whatever inputs it is bound to into one file, and logs when it started and
//! ended on a clock shared by every test stage of the process.

use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use pipe::engine::{Run, Stage, StageContext, StageRegistry};
use serde::{Deserialize, Serialize};

static CLOCK: AtomicU64 = AtomicU64::new(0);
static LOG: Mutex<Vec<Ran>> = Mutex::new(Vec::new());

/// One execution of a toy stage.
#[derive(Clone, Debug)]
pub(crate) struct Ran {
    pub(crate) dir: PathBuf,
    pub(crate) instance: String,
    pub(crate) start: u64,
    pub(crate) end: u64,
}

/// What toy stages of the pipeline in `dir` ran, in order of start.
pub(crate) fn ran_in(dir: &std::path::Path) -> Vec<Ran> {
    let log = LOG.lock().unwrap();
    let mut v: Vec<Ran> = log.iter().filter(|r| r.dir == dir).cloned().collect();
    v.sort_by_key(|r| r.start);
    v
}

/// `toy.mix`: `v` = blake3 of its params and the `v` of every input, in input order.
#[derive(Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub(crate) struct Mix {
    #[serde(default)]
    salt: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    a: Option<serde_json::Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    b: Option<serde_json::Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    c: Option<serde_json::Value>,
}

impl Stage for Mix {
    const KIND: &'static str = "toy.mix";
    const VERSION: u32 = 1;
    const DOC: &'static str = "hashes its params and inputs into `v`";
    const ANY_INPUTS: bool = true;
}

impl Run for Mix {
    fn run(&self, ctx: &mut StageContext<'_>) -> anyhow::Result<()> {
        let start = CLOCK.fetch_add(1, Ordering::SeqCst);
        let mut h = blake3::Hasher::new();
        h.update(serde_json::to_string(self)?.as_bytes());
        let names: Vec<String> = ctx.input_names().map(String::from).collect();
        for name in names {
            for a in ctx.inputs(&name)? {
                let v = std::fs::read(a.dir.join("v"))?;
                h.update(name.as_bytes());
                h.update(&v);
            }
        }
        std::fs::write(ctx.out_dir().join("v"), h.finalize().to_hex().as_bytes())?;
        let end = CLOCK.fetch_add(1, Ordering::SeqCst);
        LOG.lock().unwrap().push(Ran {
            dir: ctx.pipeline_dir().to_path_buf(),
            instance: ctx.instance().to_string(),
            start,
            end,
        });
        Ok(())
    }
}

/// A registry holding the toy kinds only.
pub(crate) fn registry() -> StageRegistry {
    let mut r = StageRegistry::new();
    r.register::<Mix>();
    r
}
