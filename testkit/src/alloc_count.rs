//! A global allocator that counts heap allocations (`alloc` and `realloc`), on all
//! threads and on the calling thread. A program installs it with
//!
//! ```ignore
//! #[global_allocator]
//! static ALLOCATOR: btr_testkit::alloc_count::CountingAllocator =
//!     btr_testkit::alloc_count::CountingAllocator;
//! ```
//!
//! `btr-dev bench` and `btr-dev soak` use it to show that a step allocates nothing, and so do
//! the allocation tests. The counts stay 0 in a program that does not install it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

/// The system allocator, counting.
pub struct CountingAllocator;

static ALL_THREADS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    // const-initialised and without a destructor: usable inside the allocator
    static THIS_THREAD: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    ALL_THREADS.fetch_add(1, Ordering::SeqCst);
    THIS_THREAD.with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        System.realloc(ptr, layout, new_size)
    }
}

/// Heap allocations so far, all threads.
pub fn all_threads() -> u64 {
    ALL_THREADS.load(Ordering::SeqCst)
}

/// Heap allocations so far by the calling thread.
pub fn this_thread() -> u64 {
    THIS_THREAD.with(Cell::get)
}
