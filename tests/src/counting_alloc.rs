//! A counting global allocator for "allocates nothing" tests (after copper-rs): counts the
//! allocations (and reallocations) made on the calling thread while a closure runs, so that the
//! test harness's own threads never make a test flaky.
//!
//! Included into each test crate with
//! `#[path = "../../tests/src/counting_alloc.rs"] mod counting_alloc;` and installed with
//! `#[global_allocator] static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

pub struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    if ARMED.with(|a| a.get()) {
        COUNT.with(|c| c.set(c.get() + 1));
        // `COOP_ALLOC_TRACE=1`: where the first counted allocation came from (disarmed while
        // the backtrace, which allocates, is taken and printed).
        if COUNT.with(|c| c.get()) == 1 && std::env::var_os("COOP_ALLOC_TRACE").is_some() {
            ARMED.with(|a| a.set(false));
            eprintln!("{}", std::backtrace::Backtrace::force_capture());
            ARMED.with(|a| a.set(true));
        }
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Runs `f` and returns how many allocations it made on this thread.
#[allow(dead_code)]
pub fn allocations_during<R>(f: impl FnOnce() -> R) -> (u64, R) {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    let r = f();
    ARMED.with(|a| a.set(false));
    (COUNT.with(|c| c.get()), r)
}
