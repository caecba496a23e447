//! Real-time promise: after `btr_replay_new`, `btr_replay_step` allocates nothing.
//! A counting global allocator watches this thread's allocations.

use btr::ffi::*;

#[path = "../src/alloc_count.rs"]
mod alloc_count;

fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = alloc_count::this_thread();
    f();
    alloc_count::this_thread() - before
}

fn golden_replay(name: &str) -> *mut btr_replay {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    let c_path = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    let mut model = std::ptr::null_mut();
    let mut replay = std::ptr::null_mut();
    unsafe {
        assert_eq!(btr_model_from_file(c_path.as_ptr(), &mut model), BTR_OK);
        assert_eq!(btr_replay_new(model, &mut replay), BTR_OK);
        btr_model_free(model);
    }
    replay
}

#[test]
fn the_counter_sees_allocations() {
    // Positive control: the counter is live on this thread.
    let n = allocations_during(|| {
        let v: Vec<u64> = Vec::with_capacity(16);
        std::hint::black_box(v);
    });
    assert_eq!(n, 1);
    // And creating a replay does allocate (its state and buffers).
    let n = allocations_during(|| unsafe { btr_replay_free(golden_replay("case-2.json")) });
    assert!(n > 5, "replay creation allocated only {n} times");
}

#[test]
fn stepping_allocates_nothing() {
    // Gaussian and Cauchy, missing readings, several demonstrations.
    for (name, sensors, motors) in [
        ("case-2.json", 3, 2),
        ("case-4.json", 5, 2),
        ("case-22.json", 5, 1),
    ] {
        let replay = golden_replay(name);
        let mut command = vec![0.0; motors];
        let observations: Vec<Vec<f64>> = (0..200)
            .map(|t| {
                (0..sensors)
                    .map(|k| {
                        if (t + k) % 7 == 0 {
                            f64::NAN
                        } else {
                            ((t * 31 + k * 17) % 100) as f64 / 50.0 - 1.0
                        }
                    })
                    .collect()
            })
            .collect();
        let n = allocations_during(|| {
            for obs in &observations {
                let status = unsafe {
                    btr_replay_step(
                        replay,
                        obs.as_ptr(),
                        obs.len(),
                        command.as_mut_ptr(),
                        command.len(),
                    )
                };
                assert!(status >= 0, "step failed with {status}");
            }
        });
        assert_eq!(n, 0, "{name}: {n} allocations in 200 steps");
        unsafe { btr_replay_free(replay) };
    }
}
