//! A software prefetch hint: asks the CPU to start loading a value's cache lines before the
//! code that reads them runs. A simulator that steps many agents touches each agent's edge
//! ends, links and in-flight packets once per step, scattered over the heap: each first touch
//! was a cache miss the hardware prefetcher cannot predict, but the simulator knows the next
//! node's blocks one node ahead. A hint changes no result; on targets without the
//! instruction it does nothing.

/// Bytes of one cache line (x86-64).
const LINE_BYTES: usize = 64;

/// Hints that the first `max_bytes` of `value` (all of it if smaller) will be read soon.
#[inline]
pub fn prefetch<T: ?Sized>(value: &T, max_bytes: usize) {
    let bytes = std::mem::size_of_val(value).min(max_bytes);
    prefetch_range((value as *const T).cast::<u8>(), bytes);
}

/// Hints that the `bytes` bytes from `start` will be read soon. `start` need not point to
/// anything live (a prefetch never faults), so an empty buffer's dangling pointer is fine.
#[inline]
pub fn prefetch_range(start: *const u8, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        for offset in (0..bytes).step_by(LINE_BYTES) {
            // SAFETY: a prefetch is a hint, not an access: it never faults, whatever the
            // address, and reads nothing into the program.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(start.wrapping_add(offset).cast::<i8>()) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (start, bytes);
}
