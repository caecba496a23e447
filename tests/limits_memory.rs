//! The loader caps act while the document is parsed: a demonstration far beyond
//! `max_samples_per_demo` is refused having stored no more than the cap's worth of
//! rows. A global allocator records the peak of live heap bytes. (One test in this
//! binary, so nothing else allocates meanwhile.)

use btr::model::load_str_with_limits;
use btr::Limits;
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Peak;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Peak {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        PEAK.fetch_max(live, Ordering::Relaxed);
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static GLOBAL: Peak = Peak;

/// Peak of live heap bytes above the level at the start, while `f` runs.
fn peak_during<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let start = LIVE.load(Ordering::Relaxed);
    PEAK.store(start, Ordering::Relaxed);
    let value = f();
    (value, PEAK.load(Ordering::Relaxed) - start)
}

#[test]
fn a_huge_demonstration_is_refused_before_it_is_stored() {
    let rows = 1_000_000;
    let mut text = String::from(
        r#"{"channels": [{"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
                         {"name": "b", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
                         {"name": "v", "kind": "motor", "min": 0, "max": 1}],
            "demos": [{"sensors": ["#,
    );
    for t in 0..rows {
        text += if t == 0 { "[0.5,0.5]" } else { ",[0.5,0.5]" };
    }
    text += "]}]}"; // no "motors": the whole document is read before that is noticed
    let dir = Path::new(".");

    // Control: under the defaults the rows are stored (about 40 bytes each) before the
    // missing field is found.
    let (result, uncapped) =
        peak_during(|| load_str_with_limits(&text, None, dir, &Limits::default()));
    let error = result.unwrap_err();
    assert!(error.message().contains("motors"), "{error}");
    assert!(uncapped > 30 * rows, "peak {uncapped} bytes");

    // Capped at 1,000 samples: refused at the 1,001st row, a few tens of KiB stored.
    let capped_limits = Limits {
        max_samples_per_demo: 1_000,
        ..Limits::default()
    };
    let (result, capped) = peak_during(|| load_str_with_limits(&text, None, dir, &capped_limits));
    let error = result.unwrap_err();
    assert!(error.message().contains("max_samples_per_demo"), "{error}");
    assert!(capped < 256 * 1024, "peak {capped} bytes with the cap");
}
