//! A cache hint shared by the traversals and the kernel's ray loop.

/// Asks the CPU to load the cache line holding `p` (no effect on results; a no-op off
/// x86-64). Any address will do: a prefetch never faults, so `p` need not be valid.
#[inline(always)]
pub fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // SAFETY: a prefetch only hints the cache and never faults or reads memory into
        // the program, and SSE (which it needs) is part of every x86-64 target.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(p.cast()) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}
