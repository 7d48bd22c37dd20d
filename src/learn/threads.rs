//! libtorch's CPU threads and memory. Its OpenMP threads spin-wait, so on a shared 2-core
//! machine the default count makes small models 3–100× slower: every stage that runs
//! libtorch sets the count explicitly from its thread reservation. And glibc hands buffers
//! above its mmap threshold (at most 32 MiB by default) straight back to the kernel, so each
//! training step's activations and gradients were fresh pages to fault in and zero: a
//! quarter of a detector epoch went to system time.

use std::sync::Once;

/// Sets libtorch's intra-op threads to `n` (at least 1), and keeps tensor buffers in the
/// heap between steps. The thread setting is process-wide, so stages running side by side
/// should each hold a reservation of their own size.
pub fn use_threads(n: usize) {
    keep_tensor_memory();
    tch::set_num_threads(i32::try_from(n.max(1)).unwrap_or(i32::MAX));
}

/// Raises glibc's mmap threshold to 256 MiB and its trim threshold to 1 GiB, once per
/// process (one detector epoch on 3000 images: 16.5 → 12.0 s wall, 11.9 → 1.0 s system).
fn keep_tensor_memory() {
    static ONCE: Once = Once::new();
    ONCE.call_once(set_malloc_thresholds);
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)]
fn set_malloc_thresholds() {
    // SAFETY: `mallopt` only changes the allocator's tuning parameters; glibc takes the arena
    // locks itself, so calling it while other threads allocate is sound. Its result (0 when a
    // value is refused) leaves the defaults in place, which is merely slower.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 256 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn set_malloc_thresholds() {}
