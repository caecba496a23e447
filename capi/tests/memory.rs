//! Memory that cannot be had is an error, not an abort: under a lowered address-space
//! limit (`setrlimit(RLIMIT_AS)`, in a child process that reruns this test binary),
//! every constructor and adder that takes a count — `Replay::new` / `btr_replay_new`,
//! `Model::add_demo` / `btr_model_add_demo` (also when a replay shares the model's
//! demonstrations, which are then copied) — fails with `InvalidArgument` naming what
//! could not be allocated, changes nothing, and the process goes on; and counts that
//! no memory could hold (SIZE_MAX / 2, SIZE_MAX, counts whose byte sizes overflow) are
//! refused before anything is allocated or read. Each child must end with nothing on
//! its standard error: no panic, no backtrace.
#![cfg(target_os = "linux")]

use btr::{Channel, Demonstration, ErrorKind, Limits, Model, Params};
use btr_capi::*;
use std::ffi::CStr;
use std::process::Command;
use std::ptr::null_mut;

#[repr(C)]
struct Rlimit {
    current: u64,
    maximum: u64,
}

extern "C" {
    fn setrlimit(resource: i32, limit: *const Rlimit) -> i32;
    fn getrlimit(resource: i32, limit: *mut Rlimit) -> i32;
}

const RLIMIT_AS: i32 = 9;

/// The address space this process has mapped, in bytes (VmSize).
fn address_space() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmSize:")).unwrap();
    let kib: u64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    kib * 1024
}

/// Sets the address-space limit (the soft one) to what is mapped now plus `room`
/// bytes; `u64::MAX` lifts it (up to the hard limit).
fn leave_room(room: u64) {
    let mut rlimit = Rlimit {
        current: 0,
        maximum: 0,
    };
    assert_eq!(unsafe { getrlimit(RLIMIT_AS, &mut rlimit) }, 0);
    rlimit.current = address_space().saturating_add(room).min(rlimit.maximum);
    assert_eq!(unsafe { setrlimit(RLIMIT_AS, &rlimit) }, 0);
}

const MIB: u64 = 1 << 20;

/// Runs `scenario` in a child process (this binary, this test alone) and checks that
/// it passed with nothing on its standard error.
fn in_child(test: &str, scenario: fn()) {
    if std::env::var("BTR_MEMORY_CHILD").as_deref() == Ok(test) {
        scenario();
        println!("scenario passed");
        std::process::exit(0);
    }
    let output = Command::new(std::env::current_exe().unwrap())
        .args([test, "--exact", "--nocapture", "--test-threads=1"])
        .env("BTR_MEMORY_CHILD", test)
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr),
    );
    assert!(
        output.status.success() && stdout.contains("scenario passed"),
        "{test}: {:?}\n{stdout}\n{stderr}",
        output.status
    );
    assert!(stderr.is_empty(), "{test} wrote to stderr:\n{stderr}");
}

fn last_error() -> String {
    unsafe { CStr::from_ptr(btr_last_error()) }
        .to_string_lossy()
        .into_owned()
}

fn channels(sensors: usize) -> Vec<Channel> {
    let mut list: Vec<Channel> = (0..sensors)
        .map(|k| Channel::sensor(&format!("s{k}"), 0.0, 1.0, 0.1))
        .collect();
    list.push(Channel::motor("v", -1.0, 1.0));
    list
}

/// A demonstration of `samples` samples of `sensors` sensors and one motor.
fn demo(samples: usize, sensors: usize) -> Demonstration {
    Demonstration::new(
        (0..samples)
            .map(|t| vec![(t % 1000) as f64 / 1000.0; sensors])
            .collect(),
        vec![vec![0.0]; samples],
    )
}

/// The C model of one sensor and one motor.
fn c_model() -> *mut btr_model {
    let c = [
        btr_channel {
            name: c"d".as_ptr(),
            kind: BTR_CHANNEL_SENSOR,
            min: 0.0,
            max: 1.0,
            sigma: 0.1,
            weight: 1.0,
        },
        btr_channel {
            name: c"v".as_ptr(),
            kind: BTR_CHANNEL_MOTOR,
            min: -1.0,
            max: 1.0,
            sigma: 0.0,
            weight: 0.0,
        },
    ];
    let mut model = null_mut();
    assert_eq!(unsafe { btr_model_new(c.as_ptr(), 2, &mut model) }, BTR_OK);
    model
}

fn refused_for_memory(error: btr::Error, what: &str) {
    assert_eq!(error.kind(), ErrorKind::InvalidArgument, "{error}");
    assert!(error.message().contains("cannot allocate"), "{error}");
    assert!(error.message().contains(what), "{error}");
}

#[test]
fn a_replay_that_cannot_fit_is_an_error() {
    in_child("a_replay_that_cannot_fit_is_an_error", || {
        // Rust: 10^6 samples at oversampling 400, caps lifted: 3.2 GB of cells.
        for threads in [1, 2] {
            let mut model = Model::with_limits(
                channels(1),
                Params {
                    oversampling: 400,
                    threads,
                    ..Params::default()
                },
                Limits::unlimited(),
            )
            .unwrap();
            for _ in 0..4 {
                model.add_demo(demo(250_000, 1)).unwrap();
            }
            leave_room(256 * MIB);
            refused_for_memory(model.replay().unwrap_err(), "latent cells");
            leave_room(u64::MAX);
        }
        // C, under the default caps: 10^6 samples at oversampling 30, 240 MB of cells.
        let model = c_model();
        let sensors: Vec<f64> = (0..1_000_000).map(|t| (t % 1000) as f64 / 1e3).collect();
        let motors = vec![0.0; 1_000_000];
        unsafe {
            let status =
                btr_model_add_demo(model, sensors.as_ptr(), motors.as_ptr(), sensors.len());
            assert_eq!(status, BTR_OK, "{}", last_error());
            assert_eq!(
                btr_model_set_param(model, c"oversampling".as_ptr(), 30.0),
                BTR_OK
            );
        }
        leave_room(128 * MIB);
        let mut replay = null_mut();
        let status = unsafe { btr_replay_new(model, &mut replay) };
        assert_eq!(status, BTR_ERROR_INVALID_ARGUMENT);
        assert!(replay.is_null());
        let message = last_error();
        assert!(message.contains("cannot allocate"), "{message}");
        assert!(message.contains("latent cells"), "{message}");
        // the model is as it was, and a smaller replay of it can be made
        unsafe {
            assert_eq!(btr_model_demo_count(model), 1);
            assert_eq!(
                btr_model_set_param(model, c"oversampling".as_ptr(), 3.0),
                BTR_OK
            );
            assert_eq!(btr_replay_new(model, &mut replay), BTR_OK);
            btr_replay_free(replay);
            btr_model_free(model);
        }
    });
}

#[test]
fn a_demonstration_that_cannot_fit_is_an_error() {
    in_child("a_demonstration_that_cannot_fit_is_an_error", || {
        // Rust: 5 × 10^7 values (400 MB) to copy into the model, 16 MB of room. (The
        // sizes are well above what the allocator may hold freed but mapped.)
        let mut model =
            Model::with_limits(channels(500), Params::default(), Limits::unlimited()).unwrap();
        let big = demo(100_000, 500);
        leave_room(16 * MIB);
        refused_for_memory(model.add_demo(big).unwrap_err(), "recorded sensor values");
        assert_eq!(model.demo_count(), 0);
        model.add_demo(demo(100, 500)).unwrap();
        leave_room(u64::MAX);
        // The demonstrations shared with a replay are copied to add one: 160 MB of them.
        let mut model =
            Model::with_limits(channels(1), Params::default(), Limits::unlimited()).unwrap();
        let samples = 10_000_000;
        let sensors: Vec<f64> = (0..samples).map(|t| (t % 1000) as f64 / 1e3).collect();
        model
            .add_demo_row_major(&sensors, &vec![0.0; samples], samples)
            .unwrap();
        drop(sensors);
        let mut replay = model.replay().unwrap();
        leave_room(16 * MIB);
        refused_for_memory(model.add_demo(demo(10, 1)).unwrap_err(), "recorded");
        assert_eq!(model.demo_count(), 1);
        assert!(replay.step(&[0.5]).is_ok());
        leave_room(u64::MAX);
        // C: 10^6 samples of 16 sensors (128 MB), 16 MB of room.
        let c = c_model_of(16);
        let sensors = vec![0.5; 16_000_000];
        let motors = vec![0.0; 1_000_000];
        leave_room(16 * MIB);
        let status = unsafe { btr_model_add_demo(c, sensors.as_ptr(), motors.as_ptr(), 1_000_000) };
        assert_eq!(status, BTR_ERROR_INVALID_ARGUMENT);
        let message = last_error();
        assert!(message.contains("cannot allocate"), "{message}");
        assert!(message.contains("recorded sensor values"), "{message}");
        unsafe {
            assert_eq!(btr_model_demo_count(c), 0);
            assert_eq!(
                btr_model_add_demo(c, sensors.as_ptr(), motors.as_ptr(), 2),
                BTR_OK
            );
            btr_model_free(c);
        }
    });
}

/// The C model of `sensors` sensors and one motor.
fn c_model_of(sensors: usize) -> *mut btr_model {
    let names: Vec<std::ffi::CString> = (0..=sensors)
        .map(|k| std::ffi::CString::new(format!("c{k}")).unwrap())
        .collect();
    let list: Vec<btr_channel> = names
        .iter()
        .enumerate()
        .map(|(k, name)| btr_channel {
            name: name.as_ptr(),
            kind: if k < sensors {
                BTR_CHANNEL_SENSOR
            } else {
                BTR_CHANNEL_MOTOR
            },
            min: 0.0,
            max: 1.0,
            sigma: 0.1,
            weight: 1.0,
        })
        .collect();
    let mut model = null_mut();
    assert_eq!(
        unsafe { btr_model_new(list.as_ptr(), list.len(), &mut model) },
        BTR_OK
    );
    model
}

#[test]
fn counts_no_memory_holds_are_refused_before_anything_is_allocated() {
    in_child(
        "counts_no_memory_holds_are_refused_before_anything_is_allocated",
        || {
            let model = c_model();
            let one = [0.5f64; 4];
            let channel = [btr_channel {
                name: c"d".as_ptr(),
                kind: BTR_CHANNEL_SENSOR,
                min: 0.0,
                max: 1.0,
                sigma: 0.1,
                weight: 1.0,
            }];
            // Room for the messages only: a count that reached an allocation would fail.
            leave_room(8 * MIB);
            let huge = [
                usize::MAX,
                usize::MAX / 2,
                usize::MAX / 2 + 1,
                usize::MAX / 8 + 1,  // × 8 bytes overflows
                usize::MAX / 40 + 1, // × the size of btr_channel overflows
                1 << 40,
            ];
            for count in huge {
                let mut out = null_mut();
                let status = unsafe { btr_model_new(channel.as_ptr(), count, &mut out) };
                assert_eq!(status, BTR_ERROR_INVALID_ARGUMENT, "btr_model_new({count})");
                assert!(last_error().contains("max_channels"), "{}", last_error());
                assert!(out.is_null());
                let status =
                    unsafe { btr_model_add_demo(model, one.as_ptr(), one.as_ptr(), count) };
                assert_eq!(status, BTR_ERROR_INVALID_ARGUMENT, "add_demo({count})");
                assert!(
                    last_error().contains("max_samples_per_demo"),
                    "{}",
                    last_error()
                );
                let status = unsafe { btr_model_from_json(c"{}".as_ptr(), count, &mut out) };
                assert!(status < 0, "from_json({count})");
                assert!(out.is_null());
                let mut p = [0.0];
                let replay = null_mut();
                let status =
                    unsafe { btr_replay_trajectory_probabilities(replay, p.as_mut_ptr(), count) };
                assert_eq!(status, BTR_ERROR_NULL_ARGUMENT);
                // Rust: a count with arrays that do not hold it is a size mismatch
                let mut rust =
                    Model::with_limits(channels(1), Params::default(), Limits::unlimited())
                        .unwrap();
                let error = rust.add_demo_row_major(&one, &one, count).unwrap_err();
                assert_eq!(error.kind(), ErrorKind::SizeMismatch, "{error}");
            }
            // Within the sample caps but beyond max_model_bytes (10^6 samples of 300
            // sensors and a motor: 2.4 GB of values): refused before the arrays are read.
            let wide = c_model_of(300);
            let status = unsafe { btr_model_add_demo(wide, one.as_ptr(), one.as_ptr(), 1_000_000) };
            assert_eq!(status, BTR_ERROR_INVALID_ARGUMENT);
            assert!(
                last_error().contains("max_model_bytes ="),
                "{}",
                last_error()
            );
            unsafe {
                assert_eq!(btr_model_demo_count(wide), 0);
                btr_model_free(wide);
                assert_eq!(btr_model_demo_count(model), 0);
                btr_model_free(model);
            }
        },
    );
}
