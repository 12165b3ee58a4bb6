//! Timestamps for the instrumented render that splits its time into phases
//! (`render::phase`): the CPU's time-stamp counter, and the ticks a thread's BVH queries
//! spent in leaf tests, which the walk adds up only when its scratch asks it to.

use std::cell::Cell;

thread_local! {
    static LEAF_TICKS: Cell<u64> = const { Cell::new(0) };
}

/// A timestamp in ticks of a constant-rate clock.
#[inline(always)]
pub fn ticks() -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: RDTSC reads a counter and has no preconditions; every x86-64 CPU has
        // it. It is read here rather than `Instant::now` because it costs 10 ns against
        // 28 ns on this machine, and an instrumented render reads it twice per ray.
        unsafe { std::arch::x86_64::_rdtsc() }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        use std::sync::OnceLock;
        use std::time::Instant;
        static START: OnceLock<Instant> = OnceLock::new();
        START.get_or_init(Instant::now).elapsed().as_nanos() as u64
    }
}

/// Adds the ticks since `start` (a [`ticks`] reading) to this thread's leaf-test ticks.
#[inline]
pub(crate) fn add_leaf_ticks_since(start: u64) {
    let t = ticks().wrapping_sub(start);
    LEAF_TICKS.with(|c| c.set(c.get().wrapping_add(t)));
}

/// This thread's leaf-test ticks since the last call.
#[inline]
pub fn take_leaf_ticks() -> u64 {
    LEAF_TICKS.with(|c| c.replace(0))
}
