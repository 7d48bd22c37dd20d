//! `pipe-worker`'s allocator settings. glibc hands large buffers straight
//! back to the kernel (above its mmap threshold, at most 32 MiB by default, and from the
//! bounded heaps of the per-thread arenas a stage's worker thread allocates in), so each
//! training step's activations and gradients were fresh pages to fault in and zero: 30 % of
//! a detector epoch went to system time.

use std::sync::Once;

/// Once per process: one glibc arena (the main heap, which grows without bound), an mmap
/// threshold of 256 MiB and a trim threshold of 1 GiB, so freed tensor buffers are reused
/// instead of returned to the kernel. Call it first thing in `main`, before any thread is
/// started: a thread keeps the arena it first allocated in. One 1500-image detector epoch
/// in a pipeline: 19.9 → 13.7 s, system time 5.9 → 0.3 s.
pub fn tune() {
    static ONCE: Once = Once::new();
    ONCE.call_once(set_malloc_options);
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)]
fn set_malloc_options() {
    // SAFETY: `mallopt` only changes the allocator's tuning parameters; glibc takes the arena
    // locks itself, so calling it while other threads allocate is sound. A refused value (the
    // result 0) leaves glibc's default in place, which is merely slower.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 1);
        libc::mallopt(libc::M_MMAP_THRESHOLD, 256 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn set_malloc_options() {}
