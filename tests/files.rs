//! What the loaders do with files that are not plain data: FIFOs, devices, kernel
//! files, `file` entries outside the demo set's folder, overlong lines, and file content
//! in messages; and the caps a replay is made under after its parameters change.

use btr::model::load_file_with_limits;
use btr::{ErrorKind, Limits, Model, Params};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

fn channels() -> Value {
    json!([
        {"name": "a", "kind": "sensor", "min": 0.0, "max": 1.0, "sigma": 0.1},
        {"name": "v", "kind": "motor", "min": -1.0, "max": 1.0}
    ])
}

const RUN: &str = "a,v\n0.1,0.5\n0.5,0\n0.9,-0.5\n";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn demo_set(dir: &Path, demos: Value) -> PathBuf {
    let set = json!({"channels": channels(), "demos": demos});
    write(dir, "demos.json", &set.to_string())
}

fn mkfifo(path: &Path) {
    let status = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo runs");
    assert!(status.success());
}

/// Runs `f` on another thread and fails if it takes more than 10 s (a regression that
/// blocks must not hang the tests).
fn within_timeout<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    let (done, result) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = done.send(f());
    });
    result
        .recv_timeout(Duration::from_secs(10))
        .expect("returned within 10 s")
}

fn load_error(path: PathBuf, limits: Limits) -> btr::Error {
    within_timeout(move || load_file_with_limits(&path, &limits).map(|m| m.demo_count()))
        .unwrap_err()
}

#[test]
fn a_fifo_or_stdin_as_a_demonstration_file_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    mkfifo(&dir.path().join("run.csv"));
    let path = demo_set(dir.path(), json!([{"file": "run.csv"}]));
    let error = load_error(path, Limits::default());
    assert_eq!(error.kind(), ErrorKind::Io, "{error}");
    assert!(error.message().contains("FIFO"), "{error}");
    assert!(error.message().contains("demos[0]"), "{error}");
    let path = demo_set(dir.path(), json!([{"file": "/dev/stdin"}]));
    let error = load_error(path, Limits::default());
    assert_eq!(error.kind(), ErrorKind::Io, "{error}");
    assert!(error.message().contains("not a regular file"), "{error}");
}

/// Up to `count` regular files at most two folders below `dir`.
fn regular_files(dir: &Path, count: usize) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut folders = vec![(dir.to_path_buf(), 0)];
    while let Some((folder, depth)) = folders.pop() {
        let Ok(entries) = std::fs::read_dir(&folder) else {
            continue;
        };
        for entry in entries.flatten() {
            let Ok(kind) = entry.file_type() else {
                continue;
            };
            if kind.is_file() && found.len() < count {
                found.push(entry.path());
            } else if kind.is_dir() && depth < 2 {
                folders.push((entry.path(), depth + 1));
            }
        }
    }
    found
}

/// Every pseudo file system mounted on this machine (from /proc/self/mountinfo): files
/// of each are refused as a demo set, a demonstration CSV and an observation log,
/// before anything is parsed, without waiting.
#[test]
fn the_files_of_every_pseudo_file_system_mounted_here_are_refused() {
    let pseudo = [
        "proc",
        "sysfs",
        "cgroup",
        "cgroup2",
        "debugfs",
        "tracefs",
        "securityfs",
        "configfs",
        "bpf",
        "pstore",
        "efivarfs",
        "selinuxfs",
        "mqueue",
        "fusectl",
    ];
    let mounts = std::fs::read_to_string("/proc/self/mountinfo").unwrap();
    let mut tried = std::collections::BTreeMap::new();
    for line in mounts.lines() {
        let fields: Vec<&str> = line.split(' ').collect();
        let Some(dash) = fields.iter().position(|f| *f == "-") else {
            continue;
        };
        let (point, kind) = (fields[4], fields[dash + 1]);
        if !pseudo.contains(&kind) || tried.get(kind).is_some_and(|n| *n >= 6) {
            continue;
        }
        for file in regular_files(Path::new(point), 3) {
            if std::fs::File::open(&file).is_err() {
                continue;
            }
            *tried.entry(kind).or_insert(0) += 1;
            let dir = tempfile::tempdir().unwrap();
            let set = demo_set(dir.path(), json!([{"file": file.display().to_string()}]));
            for error in [
                load_error(file.clone(), Limits::default()),
                load_error(set, Limits::default()),
            ] {
                assert_eq!(
                    error.kind(),
                    ErrorKind::Io,
                    "{kind} {}: {error}",
                    file.display()
                );
                assert!(
                    error.message().contains("file system")
                        || error.message().contains("not a plain data file"),
                    "{kind} {}: {error}",
                    file.display()
                );
            }
            let log = file.clone();
            let error =
                within_timeout(move || btr::io::csv::read_observations(&log, &["a"])).unwrap_err();
            assert_eq!(
                error.kind(),
                ErrorKind::Io,
                "{kind} {}: {error}",
                file.display()
            );
        }
    }
    for kind in ["proc", "sysfs"] {
        assert!(tried.contains_key(kind), "no {kind} file tried: {tried:?}");
    }
    eprintln!("pseudo files tried, by file system: {tried:?}");
}

#[test]
fn devices_and_kernel_files_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    for (file, reason) in [
        ("/dev/zero", "character device"),
        ("/dev/null", "character device"),
        ("/proc/self/mem", "kernel's proc file system"),
        ("/proc/self/status", "kernel's proc file system"),
        (
            "/sys/kernel/mm/transparent_hugepage/enabled",
            "kernel's sysfs file system",
        ),
    ] {
        if !Path::new(file).exists() {
            continue;
        }
        let path = demo_set(dir.path(), json!([{"file": file}]));
        let error = load_error(path, Limits::default());
        assert_eq!(error.kind(), ErrorKind::Io, "{file}: {error}");
        assert!(error.message().contains(reason), "{file}: {error}");
        // The same as the demo set itself and as an observation log.
        let error = load_error(PathBuf::from(file), Limits::default());
        assert_eq!(error.kind(), ErrorKind::Io, "{file}: {error}");
        write(dir.path(), "run.csv", RUN);
        let model = Model::from_file(demo_set(dir.path(), json!([{"file": "run.csv"}]))).unwrap();
        let error =
            btr::io::csv::read_observations(Path::new(file), &model.sensor_names()).unwrap_err();
        assert_eq!(error.kind(), ErrorKind::Io, "{file}: {error}");
    }
}

fn confined() -> Limits {
    Limits {
        confine_files: true,
        ..Limits::default()
    }
}

/// The rule of `confine_files`: a relative path, through real folders (no symbolic
/// link, even one that points inside), whose `..` never climbs above the folder.
#[test]
fn confined_file_entries_stay_in_the_demo_set_folder() {
    let outer = tempfile::tempdir().unwrap();
    let dir = outer.path().join("set");
    std::fs::create_dir(&dir).unwrap();
    std::fs::create_dir(dir.join("runs")).unwrap();
    write(&dir, "runs/inside.csv", RUN);
    let outside = write(outer.path(), "outside.csv", RUN);
    std::os::unix::fs::symlink(&outside, dir.join("link-out.csv")).unwrap();
    std::os::unix::fs::symlink(dir.join("runs/inside.csv"), dir.join("link-in.csv")).unwrap();
    std::os::unix::fs::symlink("runs/inside.csv", dir.join("relative-link-in.csv")).unwrap();
    std::os::unix::fs::symlink("runs", dir.join("link-dir")).unwrap();
    let inside = [
        "runs/inside.csv",
        "./runs/../runs/inside.csv",
        "runs/./inside.csv",
        "runs//inside.csv",
    ];
    for file in inside {
        let path = demo_set(&dir, json!([{"file": file}]));
        let model = load_file_with_limits(&path, &confined()).unwrap();
        assert_eq!(model.demo_count(), 1, "{file}");
    }
    let inside_absolute = dir.join("runs/inside.csv").display().to_string();
    let refused = [
        (
            "../outside.csv".to_string(),
            "outside the demo set's folder",
        ),
        (
            "runs/../../outside.csv".to_string(),
            "outside the demo set's folder",
        ),
        (
            "runs/../../set/runs/inside.csv".to_string(),
            "outside the demo set's folder",
        ),
        (outside.display().to_string(), "an absolute path"),
        (inside_absolute, "an absolute path"),
        ("link-out.csv".to_string(), "symbolic link"),
        ("link-in.csv".to_string(), "symbolic link"),
        ("relative-link-in.csv".to_string(), "symbolic link"),
        ("link-dir/inside.csv".to_string(), "symbolic link"),
    ];
    for (file, reason) in &refused {
        let path = demo_set(&dir, json!([{"file": file}]));
        // Not confined (the default): relative to the folder, absolute paths and
        // links followed.
        assert_eq!(Model::from_file(&path).unwrap().demo_count(), 1, "{file}");
        let error = load_file_with_limits(&path, &confined()).unwrap_err();
        assert_eq!(error.kind(), ErrorKind::Io, "{file}: {error}");
        assert!(error.message().contains("confine_files"), "{file}: {error}");
        assert!(error.message().contains(reason), "{file}: {error}");
        assert!(error.message().contains("demos[0]"), "{file}: {error}");
    }
    // The folder itself, or a path ending above a name, is a folder, not a file.
    for file in ["runs", "runs/..", "."] {
        let path = demo_set(&dir, json!([{"file": file}]));
        let error = load_file_with_limits(&path, &confined()).unwrap_err();
        assert_eq!(error.kind(), ErrorKind::Io, "{file}: {error}");
        assert!(error.message().contains("directory"), "{file}: {error}");
    }
    // The demo-set file itself may be reached through a link: its folder is the link's.
    std::os::unix::fs::symlink(dir.join("demos.json"), dir.join("linked.json")).unwrap();
    demo_set(&dir, json!([{"file": "runs/inside.csv"}]));
    let model = load_file_with_limits(&dir.join("linked.json"), &confined()).unwrap();
    assert_eq!(model.demo_count(), 1);
}

/// A folder swapped for a symbolic link to another one, over and over, while a
/// confined demo set is loaded again and again: no load reads the other folder's file
/// (the folder is held open and every file opened beneath it by the kernel), and no
/// message quotes it.
#[test]
fn a_folder_swapped_for_a_link_while_loading_confined_is_never_followed() {
    let outer = tempfile::tempdir().unwrap();
    let dir = outer.path().join("set");
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    std::fs::create_dir_all(outer.path().join("secret")).unwrap();
    write(&dir, "runs/run.csv", RUN);
    // Outside: a file of the same name, whose first line is not a header of the set.
    write(
        &outer.path().join("secret"),
        "run.csv",
        "root:x:0:0:SECRET-LINE:/root:/bin/sh\n",
    );
    std::os::unix::fs::symlink(outer.path().join("secret"), dir.join("runs-link")).unwrap();
    let path = demo_set(&dir, json!([{"file": "runs/run.csv"}]));
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let swapper = {
        let stop = stop.clone();
        let (a, b) = (
            std::ffi::CString::new(dir.join("runs").as_os_str().as_encoded_bytes()).unwrap(),
            std::ffi::CString::new(dir.join("runs-link").as_os_str().as_encoded_bytes()).unwrap(),
        );
        std::thread::spawn(move || {
            let mut swaps = 0u64;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                // SAFETY: two NUL-terminated paths; RENAME_EXCHANGE swaps them atomically.
                let done = unsafe {
                    libc::renameat2(
                        libc::AT_FDCWD,
                        a.as_ptr(),
                        libc::AT_FDCWD,
                        b.as_ptr(),
                        libc::RENAME_EXCHANGE,
                    )
                };
                assert_eq!(done, 0, "{}", std::io::Error::last_os_error());
                swaps += 1;
            }
            swaps
        })
    };
    let (mut loaded, mut refused, mut escapes) = (0, 0, 0);
    for _ in 0..20_000 {
        match load_file_with_limits(&path, &confined()) {
            Ok(model) => {
                loaded += 1;
                if model.demo_lengths() != [3] {
                    escapes += 1;
                }
            }
            Err(error) => {
                refused += 1;
                if error.message().contains("SECRET") || error.message().contains("root:") {
                    escapes += 1;
                }
            }
        }
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let swaps = swapper.join().unwrap();
    assert_eq!(
        escapes, 0,
        "{loaded} loaded, {refused} refused, {swaps} swaps"
    );
    assert!(swaps > 1000, "{swaps} swaps");
    assert!(
        loaded > 0 && refused > 0,
        "{loaded} loaded, {refused} refused"
    );
}

#[test]
fn messages_quote_at_most_a_short_sanitised_excerpt_of_a_file() {
    let dir = tempfile::tempdir().unwrap();
    // A first line like a password file's, long, with control characters.
    let secret = format!("root:$6$x\u{1b}[31m\u{7}:{}\n", "s".repeat(10_000));
    write(dir.path(), "secret", &secret);
    let path = demo_set(dir.path(), json!([{"file": "secret"}]));
    let error = Model::from_file(&path).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Parse, "{error}");
    let message = error.message();
    assert!(message.contains("no column 'a'"), "{message}");
    assert!(message.len() < 400, "{} bytes: {message}", message.len());
    assert!(!message.chars().any(char::is_control), "{message:?}");
    assert!(message.contains("\\u{1b}"), "{message}");
    assert!(message.contains('…'), "{message}");
    // A field that is not a number.
    let csv = format!("a,v\n0.1,0.5\n{},0\n", "9".repeat(5000) + "x\u{0}");
    write(dir.path(), "bad.csv", &csv);
    let path = demo_set(dir.path(), json!([{"file": "bad.csv"}]));
    let message = Model::from_file(&path).unwrap_err().message().to_string();
    assert!(message.contains("is not a number"), "{message}");
    assert!(message.len() < 400, "{} bytes", message.len());
    // A JSON string where a number belongs.
    let set = json!({"channels": [{"name": "a", "kind": "sensor", "min": "x".repeat(5000),
                     "max": 1, "sigma": 0.1}], "demos": []});
    let path = write(dir.path(), "demos.json", &set.to_string());
    let message = Model::from_file(&path).unwrap_err().message().to_string();
    assert!(message.len() < 400, "{} bytes: {message}", message.len());
}

#[test]
fn numbers_in_messages_are_in_shortest_round_trip_form() {
    let mut model = Model::new(
        vec![
            btr::Channel::sensor("a", 0.0, 1.0, 0.1),
            btr::Channel::motor("v", -1.0, 1.0),
        ],
        Params::default(),
    )
    .unwrap();
    let error = model
        .set_params(Params {
            theta_tau: 1e-300,
            ..Params::default()
        })
        .unwrap_err();
    assert!(error.message().contains("theta_tau = 1e-300"), "{error}");
    assert!(error.message().len() < 200, "{error}");
    let error = btr::Channel::sensor("a", 0.0, 1e-300, -1e-300)
        .validate()
        .unwrap_err();
    assert!(error.message().contains("sigma"), "{error}");
    assert!(error.message().contains("-1e-300"), "{error}");
    let error = model
        .set_params(Params {
            end_probability: 1.000_000_000_000_000_2e300,
            ..Params::default()
        })
        .unwrap_err();
    assert!(
        error.message().contains("1.0000000000000002e300"),
        "{error}"
    );
}

#[test]
fn a_line_or_string_longer_than_max_line_bytes_is_refused_early() {
    let dir = tempfile::tempdir().unwrap();
    let small = Limits {
        max_line_bytes: 1000,
        ..Limits::default()
    };
    write(
        dir.path(),
        "long.csv",
        &format!("a,v\n0.1,0.5\n{},0\n", "1".repeat(2000)),
    );
    let path = demo_set(dir.path(), json!([{"file": "long.csv"}]));
    let error = load_file_with_limits(&path, &small).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Parse, "{error}");
    assert!(error.message().contains("line 3"), "{error}");
    assert!(error.message().contains("max_line_bytes = 1000"), "{error}");
    // A header line too.
    write(
        dir.path(),
        "wide.csv",
        &format!("a,v,{}\n0.1,0.5,1\n", "c".repeat(2000)),
    );
    let path = demo_set(dir.path(), json!([{"file": "wide.csv"}]));
    let error = load_file_with_limits(&path, &small).unwrap_err();
    assert!(error.message().contains("line 1"), "{error}");
    // A JSON string and a JSON number.
    for long in [
        json!("n".repeat(2000)),
        json!(format!("{}", "1".repeat(2000))),
    ] {
        let mut set = json!({"channels": channels(), "demos": [], "description": long});
        let text = if long.as_str().is_some_and(|s| s.starts_with('1')) {
            set["description"] = json!(0);
            set.to_string().replace(
                "\"description\":0",
                &format!("\"description\":{}", "1".repeat(2000)),
            )
        } else {
            set.to_string()
        };
        let path = write(dir.path(), "demos.json", &text);
        let error = load_file_with_limits(&path, &small).unwrap_err();
        assert_eq!(error.kind(), ErrorKind::Parse, "{error}");
        assert!(error.message().contains("max_line_bytes"), "{error}");
    }
    // A file of NULs (no line ends) stops at the first max_line_bytes.
    let path = dir.path().join("zeros.csv");
    let file = std::fs::File::create(&path).unwrap();
    file.set_len(64 << 20).unwrap();
    let set = demo_set(dir.path(), json!([{"file": path.display().to_string()}]));
    let error = load_file_with_limits(&set, &small).unwrap_err();
    assert!(error.message().contains("max_line_bytes"), "{error}");
    assert!(!error.message().contains('\0'), "{error:?}");
}

#[test]
fn observation_logs_have_a_row_cap() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "run.csv", RUN);
    let model = Model::from_file(demo_set(dir.path(), json!([{"file": "run.csv"}]))).unwrap();
    let log = write(dir.path(), "log.csv", &format!("a\n{}", "0.5\n".repeat(11)));
    let ten = Limits {
        max_samples_per_demo: 10,
        ..Limits::default()
    };
    let error =
        btr::io::csv::read_observations_with_limits(&log, &model.sensor_names(), &ten).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Parse, "{error}");
    assert!(
        error.message().contains("max_samples_per_demo = 10"),
        "{error}"
    );
    let eleven = Limits {
        max_samples_per_demo: 11,
        ..Limits::default()
    };
    let rows =
        btr::io::csv::read_observations_with_limits(&log, &model.sensor_names(), &eleven).unwrap();
    assert_eq!(rows.len(), 11);
    // A case file's observations, the same.
    let case = json!({"channels": channels(), "demos": [{"file": "run.csv"}],
                      "observations": vec![json!([0.5]); 11]});
    let path = write(dir.path(), "case.json", &case.to_string());
    let error = btr::Case::from_file_with_limits(&path, &ten).unwrap_err();
    assert!(error.message().contains("max_samples_per_demo"), "{error}");
    assert_eq!(
        btr::Case::from_file_with_limits(&path, &eleven)
            .unwrap()
            .observations
            .len(),
        11
    );
}

// ---------------------------------------------------------------- replay caps

fn long_model(samples: usize) -> Model {
    let mut model = Model::new(
        vec![
            btr::Channel::sensor("a", 0.0, 1.0, 0.1),
            btr::Channel::motor("v", -1.0, 1.0),
        ],
        Params::default(),
    )
    .unwrap();
    let sensors = (0..samples)
        .map(|t| vec![t as f64 / samples as f64])
        .collect();
    let motors = (0..samples).map(|_| vec![0.5]).collect();
    model
        .add_demo(btr::Demonstration::new(sensors, motors))
        .unwrap();
    model
}

#[test]
fn a_replay_checks_its_latent_cells_after_the_parameters_change() {
    let mut model = long_model(100_000);
    model
        .set_params(Params {
            oversampling: 100_000,
            ..Params::default()
        })
        .unwrap();
    let error = model.replay().unwrap_err();
    assert_eq!(error.kind(), ErrorKind::InvalidArgument, "{error}");
    for part in [
        "max_latent_cells = 100000000",
        "10000000000 latent cells",
        "100000 samples",
    ] {
        assert!(error.message().contains(part), "no '{part}': {error}");
    }
}

#[test]
fn a_replay_checks_its_worst_case_work_per_step() {
    let model = long_model(1000);
    let work = model.step_cost().unwrap().work();
    let mut at = model.clone();
    at.set_limits(Limits {
        max_step_work: work,
        ..Limits::default()
    });
    assert!(at.replay().is_ok());
    let mut below = model.clone();
    below.set_limits(Limits {
        max_step_work: work - 1,
        ..Limits::default()
    });
    let error = below.replay().unwrap_err();
    assert_eq!(error.kind(), ErrorKind::InvalidArgument, "{error}");
    assert!(
        error
            .message()
            .contains(&format!("max_step_work = {}", work - 1)),
        "{error}"
    );
    assert!(
        error.message().contains(&format!("does {work} ns of work")),
        "{error}"
    );
    // The corridor example at oversampling 3000 (1.9 M cells, W ≈ 6,000: 1.2 × 10^10
    // multiply-adds of the prediction): refused by the defaults, through the loader's
    // model and through a case file.
    let dir = tempfile::tempdir().unwrap();
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/corridor");
    let mut set: Value =
        serde_json::from_str(&std::fs::read_to_string(example.join("demos.json")).unwrap())
            .unwrap();
    set["params"]["oversampling"] = json!(3000);
    for entry in set["demos"].as_array_mut().unwrap() {
        let file = entry["file"].as_str().unwrap().to_string();
        entry["file"] = json!(example.join(file).display().to_string());
    }
    let path = write(dir.path(), "demos.json", &set.to_string());
    let model = Model::from_file(&path).unwrap();
    let error = model.replay().unwrap_err();
    assert!(
        error.message().contains("max_step_work = 2000000000"),
        "{error}"
    );
    let case = btr::Case::from_file(&path).unwrap();
    assert!(case.model.replay().is_err());
    // The loader's limits travel with the model: unlimited, it replays.
    let unlimited = load_file_with_limits(&path, &Limits::unlimited()).unwrap();
    assert_eq!(unlimited.limits().max_step_work, u64::MAX);
}
