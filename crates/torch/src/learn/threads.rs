//! libtorch's CPU threads and memory. Its OpenMP threads spin-wait, so on a shared 2-core
//! machine the default count makes small models 3–100× slower: every stage that runs
//! libtorch sets the count explicitly from its thread reservation. The allocator settings
//! that keep tensor buffers in the heap are [`crate::allocator`]'s.

/// Sets libtorch's intra-op threads to `n` (at least 1), and keeps tensor buffers in the
/// heap between steps ([`crate::allocator::tune`]). The thread setting is process-wide, so stages
/// running side by side should each hold a reservation of their own size.
pub fn use_threads(n: usize) {
    crate::allocator::tune();
    tch::set_num_threads(i32::try_from(n.max(1)).unwrap_or(i32::MAX));
}
