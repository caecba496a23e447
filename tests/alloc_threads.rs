//! Real-time promise with worker threads (`threads` ≥ 2): a step allocates nothing on
//! any thread. A counting global allocator watches the whole process (this file holds
//! a single test, so nothing else runs meanwhile).

use btr::Params;
use btr_testkit::synthetic;

use btr_testkit::alloc_count;

#[global_allocator]
static ALLOCATOR: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = alloc_count::all_threads();
    f();
    alloc_count::all_threads() - before
}

#[test]
fn stepping_with_worker_threads_allocates_nothing_on_any_thread() {
    // Positive control: an allocation on another thread is counted.
    let n = allocations_during(|| {
        std::thread::scope(|s| {
            s.spawn(|| std::hint::black_box(Vec::<u64>::with_capacity(8)));
        })
    });
    assert!(n >= 1, "the counter missed another thread's allocation");
    for threads in [2, 3, 4] {
        let params = Params {
            threads,
            ..Params::default()
        };
        let model = synthetic::model(24, 400, 4, params, 3).unwrap();
        let observations = synthetic::observations(400, 4, 5);
        let mut replay = model.replay().unwrap();
        let mut command = vec![0.0; replay.motor_count()];
        // Counted from the first step: the worker threads have started by now.
        let n = allocations_during(|| {
            for obs in observations.iter().cycle().take(2000) {
                replay.step_into(obs, &mut command).unwrap();
            }
            replay.reset();
        });
        assert_eq!(n, 0, "threads = {threads}: {n} allocations in 2000 steps");
    }
}
