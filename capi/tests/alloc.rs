//! Real-time promise: after `btr_replay_new`, `btr_replay_step` allocates nothing.
//! A counting global allocator watches this thread's allocations.

use btr_capi::*;

use btr_testkit::alloc_count;

#[global_allocator]
static ALLOCATOR: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = alloc_count::this_thread();
    f();
    alloc_count::this_thread() - before
}

fn golden_replay(name: &str) -> *mut btr_replay {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/golden")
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

/// A model of two sensors ("lidar" with weight `weight` and σ the whole range, "sonar")
/// and one motor, two demonstrations, made through the C ABI.
fn weighted_replay(weight: f64) -> *mut btr_replay {
    let names = [c"lidar", c"sonar", c"speed"];
    let channels = [
        btr_channel {
            name: names[0].as_ptr(),
            kind: BTR_CHANNEL_SENSOR,
            min: 0.0,
            max: 1.0,
            sigma: 1.0,
            weight,
        },
        btr_channel {
            name: names[1].as_ptr(),
            kind: BTR_CHANNEL_SENSOR,
            min: 0.0,
            max: 1.0,
            sigma: 0.1,
            weight: 1.0,
        },
        btr_channel {
            name: names[2].as_ptr(),
            kind: BTR_CHANNEL_MOTOR,
            min: -1.0,
            max: 1.0,
            sigma: 0.0,
            weight: 0.0,
        },
    ];
    let mut model = std::ptr::null_mut();
    let mut replay = std::ptr::null_mut();
    unsafe {
        assert_eq!(btr_model_new(channels.as_ptr(), 3, &mut model), BTR_OK);
        for (name, value) in [("alpha", 0.0), ("obs_epsilon", 0.0), ("theta_i", 0.01)] {
            let name = std::ffi::CString::new(name).unwrap();
            assert_eq!(btr_model_set_param(model, name.as_ptr(), value), BTR_OK);
        }
        assert_eq!(
            btr_model_set_param_string(model, c"normalization".as_ptr(), c"none".as_ptr()),
            BTR_OK
        );
        for shift in [0.0, 0.3] {
            let sensors: Vec<f64> = (0..10)
                .flat_map(|t| {
                    let t = t as f64;
                    [0.09 * t + shift / 3.0, (0.5 * t + shift).sin().abs()]
                })
                .collect();
            let motors: Vec<f64> = (0..10).map(|t| 0.5 - 0.1 * t as f64).collect();
            assert_eq!(
                btr_model_add_demo(model, sensors.as_ptr(), motors.as_ptr(), 10),
                BTR_OK
            );
        }
        assert_eq!(btr_replay_new(model, &mut replay), BTR_OK);
        btr_model_free(model);
    }
    replay
}

fn last_error() -> String {
    unsafe { std::ffi::CStr::from_ptr(btr_last_error()) }
        .to_str()
        .unwrap()
        .to_string()
}

#[test]
fn failed_steps_allocate_nothing() {
    let replay = weighted_replay(1.0);
    let mut command = [0.0];
    let step = |observation: *const f64, sensors: usize, command: *mut f64, motors: usize| unsafe {
        btr_replay_step(replay, observation, sensors, command, motors)
    };
    // (what, observation, sensors, motors, NULL observation, status, message part)
    type Case = (
        &'static str,
        [f64; 2],
        usize,
        usize,
        bool,
        i32,
        &'static str,
    );
    let cases: [Case; 7] = [
        (
            "+inf",
            [f64::INFINITY, 0.5],
            2,
            1,
            false,
            BTR_ERROR_INVALID_ARGUMENT,
            "is inf",
        ),
        (
            "-inf",
            [0.5, f64::NEG_INFINITY],
            2,
            1,
            false,
            BTR_ERROR_INVALID_ARGUMENT,
            "is -inf",
        ),
        (
            "too few sensors",
            [0.5, 0.5],
            1,
            1,
            false,
            BTR_ERROR_SIZE_MISMATCH,
            "got 1 sensors",
        ),
        (
            "too many motors",
            [0.5, 0.5],
            2,
            2,
            false,
            BTR_ERROR_SIZE_MISMATCH,
            "2 motors",
        ),
        (
            "NULL observation",
            [0.5, 0.5],
            2,
            1,
            true,
            BTR_ERROR_NULL_ARGUMENT,
            "'observation'",
        ),
        (
            "NULL command",
            [0.5, 0.5],
            2,
            1,
            false,
            BTR_ERROR_NULL_ARGUMENT,
            "'command'",
        ),
        ("ok", [0.5, 0.5], 2, 1, false, BTR_OK, ""),
    ];
    for (what, observation, sensors, motors, null_observation, expected, message) in cases {
        let obs = if null_observation {
            std::ptr::null()
        } else {
            observation.as_ptr()
        };
        let out = if what == "NULL command" {
            std::ptr::null_mut()
        } else {
            command.as_mut_ptr()
        };
        // The first call, then the same failure repeated (the message replaced in place).
        for round in 0..3 {
            let mut status = 0;
            let n = allocations_during(|| status = step(obs, sensors, out, motors));
            if expected == BTR_OK {
                assert!(status >= 0, "{what}, round {round}: {status}");
            } else {
                assert_eq!(status, expected, "{what}, round {round}");
            }
            assert_eq!(n, 0, "{what}, round {round}: {n} allocations");
            if expected != BTR_OK {
                let text = last_error();
                assert!(text.starts_with("btr_replay_step: "), "{what}: {text}");
                assert!(text.contains(message), "{what}: {text}");
            }
        }
    }
    // NULL replay.
    let n = allocations_during(|| {
        let status = unsafe {
            btr_replay_step(
                std::ptr::null_mut(),
                std::ptr::null(),
                0,
                std::ptr::null_mut(),
                0,
            )
        };
        assert_eq!(status, BTR_ERROR_NULL_ARGUMENT);
    });
    assert_eq!(n, 0, "NULL replay: {n} allocations");
    assert!(last_error().contains("'replay'"), "{}", last_error());
    unsafe { btr_replay_free(replay) };
}

#[test]
fn a_degenerate_step_allocates_nothing() {
    // σ = the whole range and a weight of 1e300 with α = ε = 0: every likelihood
    // underflows to 0 on a reading of the lidar (see tests/numerics.rs).
    let replay = weighted_replay(1e300);
    let mut command = [0.0];
    unsafe {
        for t in 0..4 {
            let obs = [f64::NAN, 0.2 + 0.1 * t as f64];
            assert!(btr_replay_step(replay, obs.as_ptr(), 2, command.as_mut_ptr(), 1) >= 0);
        }
    }
    for round in 0..3 {
        let mut status = 0;
        let obs = [0.5, 0.4];
        let n = allocations_during(|| {
            status = unsafe { btr_replay_step(replay, obs.as_ptr(), 2, command.as_mut_ptr(), 1) };
        });
        assert_eq!(
            status,
            BTR_ERROR_DEGENERATE,
            "round {round}: {}",
            last_error()
        );
        assert_eq!(n, 0, "degenerate step, round {round}: {n} allocations");
        assert!(
            last_error().contains("degenerate posterior"),
            "{}",
            last_error()
        );
    }
    unsafe { btr_replay_free(replay) };
}

#[test]
fn a_long_last_error_is_cut_at_a_character_boundary() {
    // A path of 5,000 'é' (2 bytes each): the message quotes its end only, cut at a
    // character boundary after "…", and stays UTF-8.
    let path = format!("/nonexistent/{}.json", "é".repeat(5000));
    let c_path = std::ffi::CString::new(path).unwrap();
    let mut model = std::ptr::null_mut();
    let status = unsafe { btr_model_from_file(c_path.as_ptr(), &mut model) };
    assert_eq!(status, BTR_ERROR_IO);
    let text = unsafe { std::ffi::CStr::from_ptr(btr_last_error()) };
    let text = text.to_str().expect("the cut message is UTF-8");
    assert!(text.len() < 4096, "{} bytes", text.len());
    assert!(text.starts_with("…éé"), "{text}");
    assert!(text.contains("é.json: cannot read"), "{text}");
}
