//! The same bytes on every x86-64 machine. libtorch picks CPU kernels by instruction set at
//! run time — ATen's vectorized kernels (`ATEN_CPU_CAPABILITY`), MKL's BLAS code paths
//! (`MKL_CBWR`, its conditional numerical reproducibility) and oneDNN's primitives
//! (`ONEDNN_MAX_CPU_ISA`) — and kernels of different widths sum in different orders, so a
//! training on an AVX-512 machine writes other bytes than the same training on an AVX2 one.
//! Workers start with these pinned ([`Isa`], chosen by `PIPE_ISA`):
//!
//! - `portable` (the default): every library at the common vector width — ATen's AVX2
//!   kernels, MKL's AVX2 code path (`MKL_CBWR=AVX2`) and oneDNN capped at AVX2 — the same
//!   kernels on every x86-64 machine with AVX2 and FMA (every server CPU since 2015), at
//!   native speed on such a machine, and AVX2 kernels on one with AVX-512;
//! - `baseline`: ATen's scalar kernels, MKL's compatible (SSE2) path and oneDNN capped at
//!   SSE4.1, for machines without AVX2 or FMA: `portable` falls back to it there, said once on
//!   the terminal ([`effective`]), so such a machine computes under its own key;
//! - `native`: libtorch's own dispatch (fastest; bytes depend on the machine).
//!
//! What else decides the bytes: the thread count, which is fixed — a worker instance runs
//! on exactly the threads it declares (`resources: { threads }`, one by default) whatever
//! `--jobs` is, and a count above one joins its key (`instance_key`); and oneDNN's blocking,
//! which it derives from the CPU's cache sizes and which no variable fixes — hence the CPU
//! model in every record.
//!
//! The pin joins the key of every kind that runs in a worker ([`key_value`]), so results of
//! different pins never stand for each other in a shared cache. Each result of a worker
//! records what decided its bytes ([`observed`]: the libtorch version, the pin in effect, the
//! CPU), which `pipe show` prints.
use std::collections::BTreeMap;
use std::process::Command;
use std::sync::OnceLock;

/// Selects the pin: `portable` (the default), `baseline` or `native`.
pub const ISA_ENV: &str = "PIPE_ISA";

/// The variables a worker is started with under `PIPE_ISA=portable`.
pub const PORTABLE_PIN: [(&str, &str); 3] = [
    ("ATEN_CPU_CAPABILITY", "avx2"),
    ("MKL_CBWR", "AVX2"),
    ("ONEDNN_MAX_CPU_ISA", "AVX2"),
];

/// The variables a worker is started with under `PIPE_ISA=baseline`.
pub const BASELINE_PIN: [(&str, &str); 3] = [
    ("ATEN_CPU_CAPABILITY", "default"),
    ("MKL_CBWR", "COMPATIBLE"),
    ("ONEDNN_MAX_CPU_ISA", "SSE41"),
];

/// Which kernels a worker may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// Pinned to what every x86-64 machine with AVX2 and FMA runs alike (the default).
    Portable,
    /// Pinned to the x86-64 baseline (scalar ATen, SSE2 MKL, SSE4.1 oneDNN).
    Baseline,
    /// Whatever libtorch picks for this machine.
    Native,
}

impl Isa {
    /// Its `PIPE_ISA` spelling.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Baseline => "baseline",
            Isa::Native => "native",
        }
    }

    fn pin(self) -> &'static [(&'static str, &'static str)] {
        match self {
            Isa::Portable => &PORTABLE_PIN,
            Isa::Baseline => &BASELINE_PIN,
            Isa::Native => &[],
        }
    }
}

/// The pin `PIPE_ISA` asks for.
pub fn requested() -> Result<Isa, String> {
    match std::env::var(ISA_ENV).as_deref() {
        Err(_) | Ok("" | "portable") => Ok(Isa::Portable),
        Ok("baseline") => Ok(Isa::Baseline),
        Ok("native") => Ok(Isa::Native),
        Ok(other) => Err(format!(
            "{ISA_ENV}=`{other}`: use `portable` (the default: the same bytes on every x86-64 machine with AVX2), `baseline` (the same on every x86-64 machine) or `native` (libtorch's own dispatch)"
        )),
    }
}

/// The pin workers start with: the one `PIPE_ISA` asks for, except that `portable` on a CPU
/// without AVX2 or FMA is `baseline` (the commands say so once, [`FALLBACK_NOTICE`]).
pub fn effective() -> Result<Isa, String> {
    let isa = requested()?;
    Ok(if isa == Isa::Portable && !has_avx2_fma() {
        Isa::Baseline
    } else {
        isa
    })
}

/// What a command says when [`effective`] falls back to `baseline`.
pub const FALLBACK_NOTICE: &str = "this CPU lacks AVX2 or FMA, so libtorch's kernels are pinned to `baseline` instead of `portable` (PIPE_ISA): its results are cached under keys of their own";

/// Whether this CPU runs the `portable` pin's kernels (AVX2 and FMA on x86-64).
fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// What joins the key of a kind that runs in a worker: the effective pin's name and every
/// variable it sets (`portable:ATEN_CPU_CAPABILITY=avx2,…`), so a pin whose kernels change
/// under the same name never serves the results of the old one; `native` alone under
/// `native`. Commands check `PIPE_ISA` before they compute keys; a bad value counts as the
/// default here.
/// Worked out once per process: every worker instance's key reads it.
pub(crate) fn key_value() -> &'static str {
    static KEY: OnceLock<String> = OnceLock::new();
    KEY.get_or_init(|| {
        let isa = effective().unwrap_or(Isa::Portable);
        let vars: Vec<String> = isa.pin().iter().map(|(k, v)| format!("{k}={v}")).collect();
        if vars.is_empty() {
            isa.name().to_string()
        } else {
            format!("{}:{}", isa.name(), vars.join(","))
        }
    })
}

/// Sets the pin on a worker's command line (under `native`, the caller's environment stays).
pub(crate) fn pin(cmd: &mut Command, isa: Isa) {
    for (k, v) in isa.pin() {
        cmd.env(k, v);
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
/// (the pin whose every variable has its pinned value, else `native`), the value of each
/// variable of the pins, the CPU (`cpu`: its model name, which a result computed under
/// `native` depends on) and the platform (`x86_64-linux`).
pub fn observed(libtorch: &str) -> BTreeMap<String, String> {
    let mut facts = BTreeMap::from([("libtorch".to_string(), libtorch.to_string())]);
    let value = |k: &str| std::env::var(k).unwrap_or_default();
    for (k, _) in BASELINE_PIN {
        let got = value(k);
        facts.insert(
            k.to_ascii_lowercase(),
            if got.is_empty() { "unset".into() } else { got },
        );
    }
    let isa = [Isa::Portable, Isa::Baseline]
        .into_iter()
        .find(|isa| isa.pin().iter().all(|(k, v)| value(k) == *v))
        .unwrap_or(Isa::Native);
    facts.insert("isa".into(), isa.name().into());
    if let Some(cpu) = cpu_model() {
        facts.insert("cpu".into(), cpu);
    }
    facts.insert(
        "platform".into(),
        format!("{}-{}", std::env::consts::ARCH, std::env::consts::OS),
    );
    facts
}

/// The CPU's model name, from `/proc/cpuinfo`.
fn cpu_model() -> Option<String> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    info.lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, v)| v.trim().to_string())
}
