//! Links the binary, tests and benches against the libtorch that `torch-sys` found.
//!
//! `torch-sys` embeds no rpath, so without one every binary fails at start with
//! `libtorch_cpu.so: cannot open shared object file`. And rustc links with `--as-needed`,
//! which drops `libtorch_cuda.so` (nothing references it by symbol), so CUDA would never
//! register on a GPU machine: force-link it when the library folder has it.

use std::path::Path;

fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    let Ok(lib) = std::env::var("DEP_TCH_LIBTORCH_LIB") else {
        println!("cargo:rustc-env=PIPE_LIBTORCH_VERSION=unknown");
        return;
    };
    println!("cargo:rustc-link-arg=-Wl,-rpath,{lib}");
    // The version results record (`numerics`): the wheel's `build-version` beside `lib/`.
    let version = Path::new(&lib)
        .parent()
        .and_then(|root| std::fs::read_to_string(root.join("build-version")).ok())
        .map_or_else(|| "unknown".to_string(), |v| v.trim().to_string());
    println!("cargo:rustc-env=PIPE_LIBTORCH_VERSION={version}");
    let cuda = Path::new(&lib).join("libtorch_cuda.so");
    if cuda.exists() {
        println!(
            "cargo:rustc-link-arg=-Wl,--no-as-needed,{},--as-needed",
            cuda.display()
        );
    }
}
