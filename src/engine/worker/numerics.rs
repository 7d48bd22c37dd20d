//! The same bytes on every x86-64 machine. libtorch picks CPU kernels by instruction set at
//! run time — ATen's vectorized kernels (`ATEN_CPU_CAPABILITY`), MKL's BLAS code paths
//! (`MKL_CBWR`, its conditional numerical reproducibility) and oneDNN's primitives
//! (`ONEDNN_MAX_CPU_ISA`) — and kernels of different widths sum in different orders, so a
//! training on an AVX-512 machine writes other bytes than the same training on an AVX2 one.
//! `PIPE_ISA=baseline` starts workers with all three pinned to the x86-64 baseline
//! ([`BASELINE_PIN`]), which every such machine has: what a worker computes then does not
//! depend on whose machine it ran on. `PIPE_ISA=native` (the default for now) leaves
//! libtorch's own dispatch. Each result of a worker records what decided its bytes
//! ([`observed`]: the libtorch version and the pin in effect), which `pipe show` prints.
use std::collections::BTreeMap;
use std::process::Command;
use std::sync::OnceLock;

/// Selects the pin: `native` (the default) or `baseline`.
pub const ISA_ENV: &str = "PIPE_ISA";

/// The variables a worker is started with under `PIPE_ISA=baseline`.
pub const BASELINE_PIN: [(&str, &str); 3] = [
    ("ATEN_CPU_CAPABILITY", "default"),
    ("MKL_CBWR", "COMPATIBLE"),
    ("ONEDNN_MAX_CPU_ISA", "SSE41"),
];

/// Which kernels a worker may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// The x86-64 baseline: the same bytes on every machine.
    Baseline,
    /// Whatever libtorch picks for this machine.
    Native,
}

/// The pin `PIPE_ISA` asks for.
pub fn requested() -> Result<Isa, String> {
    match std::env::var(ISA_ENV).as_deref() {
        Ok("baseline") => Ok(Isa::Baseline),
        Err(_) | Ok("" | "native") => Ok(Isa::Native),
        Ok(other) => Err(format!(
            "{ISA_ENV}=`{other}`: use `baseline` (the same bytes on every x86-64 machine) or `native` (the default: libtorch's own dispatch)"
        )),
    }
}

/// Sets the pin on a worker's command line (under `native`, the caller's environment stays).
pub(crate) fn pin(cmd: &mut Command, isa: Isa) {
    if isa == Isa::Baseline {
        for (k, v) in BASELINE_PIN {
            cmd.env(k, v);
        }
    }
}

static FACTS: OnceLock<BTreeMap<String, String>> = OnceLock::new();

/// Declares, once per process (`pipe-worker` at start), what decides the bytes of what it
/// computes; every record it commits carries them.
pub fn declare(facts: BTreeMap<String, String>) {
    let _ = FACTS.set(facts);
}

/// What this process declared (nothing in `pipe` itself, whose kinds do not use libtorch).
pub(crate) fn facts() -> BTreeMap<String, String> {
    FACTS.get().cloned().unwrap_or_default()
}

/// The facts of a process started with the environment it has: `libtorch` (given), `isa`
/// (`baseline` when every variable of the pin has its pinned value, else `native`) and the
/// value of each variable of the pin.
pub fn observed(libtorch: &str) -> BTreeMap<String, String> {
    let mut facts = BTreeMap::from([("libtorch".to_string(), libtorch.to_string())]);
    let mut pinned = true;
    for (k, v) in BASELINE_PIN {
        let got = std::env::var(k).unwrap_or_default();
        pinned &= got == v;
        facts.insert(
            k.to_ascii_lowercase(),
            if got.is_empty() { "unset".into() } else { got },
        );
    }
    facts.insert(
        "isa".into(),
        if pinned { "baseline" } else { "native" }.into(),
    );
    facts
}
