//! Loader caps (`btr::Limits`): each cap refuses one past it with a Parse error naming
//! the file and the cap, and accepts exactly at it; the defaults hold the documented
//! size; files that are not regular files (devices, pipes) are refused before reading.

use btr::model::{load_file_with_limits, load_str_with_limits};
use btr::{Error, ErrorKind, Limits, Model};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use tempfile::TempDir;

/// Channels `a`, `b` (sensors) and `v` (motor).
fn channels() -> Value {
    json!([
        {"name": "a", "kind": "sensor", "min": 0.0, "max": 1.0, "sigma": 0.1},
        {"name": "b", "kind": "sensor", "min": 0.0, "max": 1.0, "sigma": 0.1},
        {"name": "v", "kind": "motor", "min": -1.0, "max": 1.0}
    ])
}

/// An inline demonstration of `samples` samples.
fn inline(samples: usize) -> Value {
    let sensors: Vec<Value> = (0..samples)
        .map(|t| json!([t as f64 / samples as f64, 0.5]))
        .collect();
    let motors: Vec<Value> = (0..samples).map(|_| json!([0.1])).collect();
    json!({"sensors": sensors, "motors": motors})
}

/// A demonstration CSV of `samples` rows with a timestamp column.
fn csv(samples: usize) -> String {
    let mut text = String::from("t,a,b,v\n");
    for t in 0..samples {
        text += &format!("{t},{},0.5,0.1\n", t as f64 / samples as f64);
    }
    text
}

struct Files(TempDir);

impl Files {
    fn new() -> Self {
        Files(tempfile::tempdir().unwrap())
    }

    fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.0.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    fn demo_set(&self, demos: Vec<Value>) -> PathBuf {
        let set = json!({"channels": channels(), "demos": demos});
        self.write("demos.json", &set.to_string())
    }
}

fn limits() -> Limits {
    Limits::default()
}

/// A refusal: Parse, naming every one of `parts`.
fn refused(result: btr::Result<Model>, parts: &[&str]) -> Error {
    let error = match result {
        Ok(model) => panic!("accepted ({} demonstrations)", model.demo_count()),
        Err(error) => error,
    };
    assert_eq!(error.kind(), ErrorKind::Parse, "{error}");
    for part in parts {
        assert!(error.message().contains(part), "no '{part}' in: {error}");
    }
    error
}

#[test]
fn defaults_hold_ten_thousand_demonstrations_of_a_thousand_samples_with_eight_sensors() {
    let d = Limits::default();
    assert!(d.max_demos >= 10_000);
    assert!(d.max_samples_per_demo >= 1_000);
    assert!(d.max_total_samples >= 10_000 * 1_000);
    assert!(d.max_channels >= 8 + 2);
    // At the default oversampling of 3.
    assert!(d.max_latent_cells >= 10_000 * 1_000 * btr::Params::default().oversampling);
    // The same set inline in one JSON file: bytes per sample as `to_json_string` writes
    // it (8 sensors and 2 motors with full-precision values), times 10^7 samples.
    let channels: Vec<btr::Channel> = (0..8)
        .map(|k| btr::Channel::sensor(&format!("s{k}"), -1.0, 1.0, 0.1))
        .chain([
            btr::Channel::motor("left", -1.0, 1.0),
            btr::Channel::motor("right", -1.0, 1.0),
        ])
        .collect();
    let mut model = Model::new(channels, btr::Params::default()).unwrap();
    let samples = 1_000;
    let row = |t: usize| -> Vec<f64> {
        (0..8)
            .map(|k| -0.123_456_789_012_345_6 + (t * 8 + k) as f64 * 1e-9)
            .collect()
    };
    model
        .add_demo(btr::Demonstration::new(
            (0..samples).map(row).collect(),
            (0..samples)
                .map(|t| vec![-0.987_654_321_098_765_4, t as f64 * 1e-7])
                .collect(),
        ))
        .unwrap();
    let per_sample = model.to_json_string().len() as f64 / samples as f64;
    let inline_bytes = per_sample * 1e7;
    assert!(
        inline_bytes < d.max_file_bytes as f64,
        "{inline_bytes:.3e} bytes inline, cap {}",
        d.max_file_bytes
    );
    // And it does not take that much for a CSV of one run.
    assert!(per_sample * 1e3 < 1e6);
}

#[test]
fn from_file_applies_the_defaults() {
    let files = Files::new();
    let many: Vec<Value> = (0..1025)
        .map(|k| json!({"name": format!("s{k}"), "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1}))
        .collect();
    let path = files.write(
        "demos.json",
        &json!({"channels": many, "demos": []}).to_string(),
    );
    refused(
        Model::from_file(&path),
        &["demos.json", "max_channels = 1024", "channels"],
    );
    // The same check through the string loader and the C entry point's path.
    let text = std::fs::read_to_string(&path).unwrap();
    refused(Model::from_json(&text), &["max_channels"]);
}

#[test]
fn file_size() {
    let files = Files::new();
    let path = files.demo_set(vec![inline(3)]);
    let size = std::fs::metadata(&path).unwrap().len();
    let at = Limits {
        max_file_bytes: size,
        ..limits()
    };
    assert_eq!(load_file_with_limits(&path, &at).unwrap().demo_count(), 1);
    let below = Limits {
        max_file_bytes: size - 1,
        ..limits()
    };
    refused(
        load_file_with_limits(&path, &below),
        &[
            "demos.json",
            "max_file_bytes",
            &format!("= {} bytes", size - 1),
            &format!("is {size} bytes"),
        ],
    );
    // A string document is held to the same cap.
    let text = std::fs::read_to_string(&path).unwrap();
    refused(
        load_str_with_limits(&text, Some(&path), files.0.path(), &below),
        &["demos.json", "max_file_bytes"],
    );
}

#[test]
fn file_size_of_a_demonstration_csv() {
    let files = Files::new();
    files.write("run.csv", &csv(50));
    let path = files.demo_set(vec![json!({"file": "run.csv"})]);
    let json_size = std::fs::metadata(&path).unwrap().len();
    let csv_size = std::fs::metadata(files.0.path().join("run.csv"))
        .unwrap()
        .len();
    assert!(csv_size > json_size);
    let small = Limits {
        max_file_bytes: csv_size - 1,
        ..limits()
    };
    refused(
        load_file_with_limits(&path, &small),
        &["demos.json", "demos[0]", "run.csv", "max_file_bytes"],
    );
    let fits = Limits {
        max_file_bytes: csv_size,
        ..limits()
    };
    assert_eq!(
        load_file_with_limits(&path, &fits).unwrap().demo_lengths(),
        [50]
    );
}

#[test]
fn a_device_is_refused_before_it_is_read() {
    // /dev/zero has no size and no end: it is not a regular file, so it is not read.
    let error = load_file_with_limits(Path::new("/dev/zero"), &limits()).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Io, "{error}");
    assert!(error.message().contains("/dev/zero"), "{error}");
    assert!(error.message().contains("character device"), "{error}");
}

#[test]
fn a_named_pipe_is_refused_without_waiting_for_a_writer() {
    // Nothing ever writes: opening it to read would wait forever. Run under a timeout
    // so that a regression fails instead of hanging.
    let files = Files::new();
    let fifo = files.0.path().join("demos.json");
    let status = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo runs");
    assert!(status.success());
    let (done, result) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = done.send(load_file_with_limits(&fifo, &limits()).map(|m| m.demo_count()));
    });
    let error = result
        .recv_timeout(std::time::Duration::from_secs(10))
        .expect("the loader returned within 10 s")
        .unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Io, "{error}");
    assert!(error.message().contains("FIFO"), "{error}");
}

#[test]
fn number_of_demonstrations() {
    let files = Files::new();
    files.write("run.csv", &csv(4));
    let path = files.demo_set(vec![inline(3), json!({"file": "run.csv"}), inline(3)]);
    let at = Limits {
        max_demos: 3,
        ..limits()
    };
    assert_eq!(load_file_with_limits(&path, &at).unwrap().demo_count(), 3);
    let below = Limits {
        max_demos: 2,
        ..limits()
    };
    refused(
        load_file_with_limits(&path, &below),
        &[
            "demos.json",
            "more than 2 demonstrations",
            "max_demos = 2",
            "(at demos",
        ],
    );
}

#[test]
fn samples_of_one_inline_demonstration() {
    let files = Files::new();
    let path = files.demo_set(vec![inline(3), inline(10)]);
    let at = Limits {
        max_samples_per_demo: 10,
        ..limits()
    };
    assert_eq!(
        load_file_with_limits(&path, &at).unwrap().demo_lengths(),
        [3, 10]
    );
    let below = Limits {
        max_samples_per_demo: 9,
        ..limits()
    };
    refused(
        load_file_with_limits(&path, &below),
        &["demos.json", "max_samples_per_demo = 9", "(at demos[1]."],
    );
    // Motor rows are counted as well, even when the sensor rows are few.
    let mut lopsided = inline(3);
    lopsided["motors"] = json!(vec![[0.0]; 12]);
    let path = files.demo_set(vec![lopsided]);
    refused(
        load_file_with_limits(&path, &below),
        &["max_samples_per_demo", "demos[0].motors"],
    );
}

#[test]
fn samples_of_one_csv_demonstration() {
    let files = Files::new();
    files.write("run.csv", &csv(10));
    let path = files.demo_set(vec![json!({"file": "run.csv"})]);
    let at = Limits {
        max_samples_per_demo: 10,
        ..limits()
    };
    assert_eq!(
        load_file_with_limits(&path, &at).unwrap().demo_lengths(),
        [10]
    );
    let below = Limits {
        max_samples_per_demo: 9,
        ..limits()
    };
    // Row 10 of the data is on line 11 (after the header).
    refused(
        load_file_with_limits(&path, &below),
        &[
            "demos.json",
            "demos[0]",
            "run.csv",
            "line 11",
            "max_samples_per_demo = 9",
        ],
    );
}

#[test]
fn samples_of_all_demonstrations_inline_and_csv() {
    let files = Files::new();
    files.write("run.csv", &csv(6));
    let path = files.demo_set(vec![inline(5), json!({"file": "run.csv"}), inline(4)]);
    let at = Limits {
        max_total_samples: 15,
        ..limits()
    };
    assert_eq!(
        load_file_with_limits(&path, &at).unwrap().demo_lengths(),
        [5, 6, 4]
    );
    // Counted in the document's order: 5 + 6 fit, then the last inline one does not.
    let below = Limits {
        max_total_samples: 14,
        ..limits()
    };
    refused(
        load_file_with_limits(&path, &below),
        &["demos.json", "max_total_samples = 14", "(at demos[2]."],
    );
    // A CSV file after inline ones: its rows are counted after theirs.
    let path = files.demo_set(vec![inline(5), inline(4), json!({"file": "run.csv"})]);
    refused(
        load_file_with_limits(&path, &below),
        &[
            "demos.json",
            "demos[2]",
            "run.csv",
            "line 7",
            "max_total_samples = 14",
            "the 9 of the demonstrations before",
        ],
    );
    // Inline alone.
    let below = Limits {
        max_total_samples: 8,
        ..limits()
    };
    let path = files.demo_set(vec![inline(5), inline(4)]);
    refused(
        load_file_with_limits(&path, &below),
        &["demos.json", "max_total_samples = 8", "(at demos[1]."],
    );
}

#[test]
fn channels_row_width_and_csv_columns() {
    let files = Files::new();
    let path = files.demo_set(vec![inline(3)]);
    let at = Limits {
        max_channels: 3,
        ..limits()
    };
    assert_eq!(load_file_with_limits(&path, &at).unwrap().demo_count(), 1);
    let below = Limits {
        max_channels: 2,
        ..limits()
    };
    refused(
        load_file_with_limits(&path, &below),
        &["demos.json", "more than 2 channels", "max_channels = 2"],
    );
    // A row wider than the cap is refused while it is read, before it is checked
    // against the channels.
    let mut wide = inline(3);
    wide["sensors"][1] = json!(vec![0.5; 40]);
    let path = files.demo_set(vec![wide]);
    let cap = Limits {
        max_channels: 16,
        ..limits()
    };
    refused(
        load_file_with_limits(&path, &cap),
        &[
            "values in a row",
            "max_channels = 16",
            "demos[0].sensors[1]",
        ],
    );
    // A CSV header with more columns than the cap.
    let mut text = String::from("a,b,v");
    for k in 0..20 {
        text += &format!(",extra{k}");
    }
    text += "\n";
    for _ in 0..3 {
        text += "0.5,0.5,0.1";
        text += &",0".repeat(20);
        text += "\n";
    }
    files.write("wide.csv", &text);
    let path = files.demo_set(vec![json!({"file": "wide.csv"})]);
    refused(
        load_file_with_limits(&path, &cap),
        &["wide.csv", "header", "more than 16 columns", "max_channels"],
    );
    assert_eq!(
        load_file_with_limits(&path, &limits())
            .unwrap()
            .demo_lengths(),
        [3]
    );
}

#[test]
fn observation_logs_and_case_files() {
    let files = Files::new();
    let model_path = files.demo_set(vec![inline(3)]);
    let model = Model::from_file(&model_path).unwrap();
    let log = files.write("obs.csv", "a,b\n0.1,0.5\n,0.6\n");
    let small = Limits {
        max_file_bytes: 10,
        ..limits()
    };
    let error = btr::io::csv::read_observations_with_limits(&log, &model.sensor_names(), &small)
        .unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Parse);
    assert!(error.message().contains("obs.csv"), "{error}");
    assert!(error.message().contains("max_file_bytes"), "{error}");
    let rows = btr::io::csv::read_observations(&log, &model.sensor_names()).unwrap();
    assert_eq!(rows.len(), 2);
    assert!(rows[1][0].is_nan());
    // A case file goes through the same loader.
    let case = files.write(
        "case.json",
        &json!({"channels": channels(), "demos": [inline(3), inline(3)],
                "observations": [[0.1, null]]})
        .to_string(),
    );
    let one = Limits {
        max_demos: 1,
        ..limits()
    };
    let error = btr::Case::from_file_with_limits(&case, &one).unwrap_err();
    assert!(error.message().contains("max_demos"), "{error}");
    let loaded = btr::Case::from_file(&case).unwrap();
    assert_eq!(loaded.observations.len(), 1);
}

#[test]
fn in_memory_csv_readers_follow_the_same_rules() {
    let files = Files::new();
    let model = Model::from_file(files.demo_set(vec![])).unwrap();
    let (sensors, motors) = (model.sensor_names(), model.motor_names());
    let demo =
        btr::io::csv::parse_demonstration(csv(5).as_bytes(), "run", &sensors, &motors, &limits())
            .unwrap();
    assert_eq!(demo.samples(), 5);
    assert_eq!(demo.motors[4], [0.1]);
    let few = Limits {
        max_samples_per_demo: 4,
        ..limits()
    };
    let error =
        btr::io::csv::parse_demonstration(csv(5).as_bytes(), "run", &sensors, &motors, &few)
            .unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Parse);
    assert!(error.message().contains("max_samples_per_demo"), "{error}");
    let obs = btr::io::csv::parse_observations(b"b,a\n1,\n", "log", &sensors, &limits()).unwrap();
    assert!(obs[0][0].is_nan() && obs[0][1] == 1.0);
}

#[test]
fn text_after_the_document_is_refused() {
    let files = Files::new();
    let path = files.demo_set(vec![inline(2)]);
    let mut text = std::fs::read_to_string(&path).unwrap();
    text += "\n  \n";
    assert!(
        Model::from_json(&text).is_ok(),
        "trailing white space is fine"
    );
    text += "{\"demos\": []}";
    let error = Model::from_json(&text).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Parse);
    assert!(error.message().contains("trailing characters"), "{error}");
    assert!(error.message().contains("line 3"), "{error}");
}

#[test]
fn duplicate_keys_are_refused() {
    let text = format!(
        "{{\"channels\": {0}, \"channels\": {0}, \"demos\": []}}",
        channels()
    );
    let error = Model::from_json(&text).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::Parse);
    assert!(
        error.message().contains("duplicate field `channels`"),
        "{error}"
    );
    let text = format!(
        "{{\"channels\": {}, \"demos\": [{{\"file\": \"a.csv\", \"file\": \"b.csv\"}}]}}",
        channels()
    );
    let error = Model::from_json(&text).unwrap_err();
    assert!(
        error.message().contains("duplicate field `file`"),
        "{error}"
    );
    assert!(error.message().contains("demos[0]"), "{error}");
}

#[test]
fn unlimited_accepts_what_the_defaults_refuse() {
    let many: Vec<Value> = (0..1100)
        .map(|k| json!({"name": format!("s{k}"), "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1}))
        .chain([json!({"name": "v", "kind": "motor", "min": 0, "max": 1})])
        .collect();
    let text = json!({"channels": many}).to_string();
    assert!(Model::from_json(&text).is_err());
    let model = load_str_with_limits(&text, None, Path::new("."), &Limits::unlimited()).unwrap();
    assert_eq!(model.sensor_count(), 1100);
}

#[test]
fn latent_cells() {
    let files = Files::new();
    let set = |oversampling: u64, demos: Vec<Value>| {
        let set = json!({"channels": channels(), "params": {"oversampling": oversampling},
                         "demos": demos});
        files.write("demos.json", &set.to_string())
    };
    // 3 + 4 samples at C_r = 5: 35 cells.
    let path = set(5, vec![inline(3), inline(4)]);
    let at = Limits {
        max_latent_cells: 35,
        ..limits()
    };
    assert_eq!(load_file_with_limits(&path, &at).unwrap().demo_count(), 2);
    let below = Limits {
        max_latent_cells: 34,
        ..limits()
    };
    refused(
        load_file_with_limits(&path, &below),
        &[
            "demos.json",
            "demos[1]",
            "7 samples × oversampling 5",
            "max_latent_cells = 34",
        ],
    );
    // An oversampling that no demonstration could afford is refused before the model
    // (and its time window, as long as oversampling) is built: a file of a few hundred
    // bytes must not ask for terabytes.
    let path = set(1_000_000_000_000, vec![]);
    refused(
        Model::from_file(&path),
        &[
            "demos.json",
            "parameter 'oversampling'",
            "max_latent_cells = 100000000",
        ],
    );
}

// ------------------------------------------------------------- max_model_bytes

/// What a model of `lengths` demonstrations named `names` over `channels` holds, by
/// the documented measure: 8 bytes a value, the names, 128 a demonstration.
fn expected_bytes(channels: &[&str], values: usize, demos: &[(usize, usize)]) -> u64 {
    let names: usize = channels.iter().map(|n| n.len()).sum();
    demos
        .iter()
        .map(|&(samples, name)| Limits::demo_bytes(samples, values, name))
        .sum::<u64>()
        + names as u64
}

#[test]
fn model_bytes_are_counted_as_documented() {
    assert_eq!(Limits::demo_bytes(1000, 10, 5), 80_000 + 5 + 128);
    assert_eq!(Limits::default().max_model_bytes, 2 << 30);
    // The documented set (10,000 demonstrations of 1,000 samples, 8 sensors and 2
    // motors) fits with room.
    let set = 10_000 * Limits::demo_bytes(1000, 10, 8);
    assert!(set * 2 < Limits::default().max_model_bytes, "{set}");
}

#[test]
fn a_file_named_by_many_entries_counts_once_per_entry() {
    let files = Files::new();
    files.write("run.csv", &csv(50));
    let path = files.demo_set(vec![json!({"file": "run.csv"}); 7]);
    let model = Model::from_file(&path).unwrap();
    let held = expected_bytes(&["a", "b", "v"], 3, &[(50, 3); 7]);
    assert_eq!(model.held_bytes(), held);
    let at = Limits {
        max_model_bytes: held,
        ..limits()
    };
    assert_eq!(load_file_with_limits(&path, &at).unwrap().demo_count(), 7);
    let below = Limits {
        max_model_bytes: held - 1,
        ..limits()
    };
    // The seventh reference is refused while it is read, at its 50th row.
    refused(
        load_file_with_limits(&path, &below),
        &[
            "demos.json",
            "demos[6]",
            "run.csv",
            "line 51",
            "max_model_bytes",
        ],
    );
}

/// A check goes on past a cap on all the demonstrations, but does not read the files
/// after the one the cap stopped: a file named by many entries would be read again
/// and again, each time up to the cap (minutes of work for a small demo set). The
/// entries after it name files that do not exist: they are not even opened.
#[test]
fn a_check_reads_no_file_after_a_cap_on_all_demonstrations_is_reached() {
    for (cap, reached_at) in [("max_total_samples", 2usize), ("max_model_bytes", 3)] {
        let files = Files::new();
        files.write("run.csv", &csv(50));
        let mut demos = vec![json!({"file": "run.csv"}); reached_at + 1];
        demos.extend((0..40).map(|i| json!({"file": format!("missing-{i}.csv")})));
        demos.push(json!({"name": "inline", "sensors": [[0.1, 0.2], [0.3, 0.4]], "motors": [[0.0], [0.1]]}));
        let path = files.demo_set(demos.clone());
        let held = expected_bytes(&["a", "b", "v"], 3, &[(50, 3); 3]);
        let limits = match cap {
            "max_total_samples" => Limits {
                max_total_samples: 120,
                ..limits()
            },
            _ => Limits {
                max_model_bytes: held + 200,
                ..limits()
            },
        };
        let checked = btr::model::check_file_with_limits(&path, &limits).unwrap();
        let messages: Vec<String> = checked.problems.iter().map(|e| e.to_string()).collect();
        assert!(
            messages[0].contains(&format!("demos[{reached_at}]")) && messages[0].contains(cap),
            "{cap}: {messages:?}"
        );
        for (k, message) in messages[1..=40].iter().enumerate() {
            let at = format!("demos[{}]", reached_at + 1 + k);
            assert!(
                message.contains(&at) && message.contains("not read") && message.contains(cap),
                "{cap}: {message}"
            );
        }
        // An inline demonstration is in the document already: still checked (and kept
        // when the cap allows it).
        assert!(messages.len() <= 42, "{cap}: {messages:?}");
        let model = checked
            .model
            .expect("the channels and parameters make a model");
        assert!(model.demo_count() >= reached_at, "{cap}");
    }
}

#[test]
fn add_demo_holds_a_model_to_its_cap_and_a_refusal_changes_nothing() {
    let mut model = Model::new(
        vec![
            btr::Channel::sensor("a", 0.0, 1.0, 0.1),
            btr::Channel::motor("v", -1.0, 1.0),
        ],
        btr::Params::default(),
    )
    .unwrap();
    let demo = |samples: usize| {
        btr::Demonstration::new(vec![vec![0.5]; samples], vec![vec![0.0]; samples]).with_name("run")
    };
    let cap = expected_bytes(&["a", "v"], 2, &[(10, 3), (20, 3)]);
    model.set_limits(Limits {
        max_model_bytes: cap,
        ..limits()
    });
    model.add_demo(demo(10)).unwrap();
    model.add_demo(demo(20)).unwrap();
    assert_eq!(model.held_bytes(), cap);
    let error = model.add_demo(demo(2)).unwrap_err();
    assert_eq!(error.kind(), ErrorKind::InvalidArgument, "{error}");
    assert!(error.message().contains("demonstration 2"), "{error}");
    assert!(error.message().contains("max_model_bytes"), "{error}");
    assert_eq!(model.demo_lengths(), [10, 20]);
    assert_eq!(model.held_bytes(), cap);
}

#[test]
fn an_observation_log_keeps_at_most_max_model_bytes() {
    let files = Files::new();
    let log = files.write("log.csv", &format!("a,b\n{}", "0.5,0.5\n".repeat(100)));
    let row = 2 * 8 + std::mem::size_of::<Vec<f64>>() as u64;
    let at = Limits {
        max_model_bytes: 100 * row,
        ..limits()
    };
    let rows = btr::io::csv::read_observations_with_limits(&log, &["a", "b"], &at).unwrap();
    assert_eq!(rows.len(), 100);
    let below = Limits {
        max_model_bytes: 100 * row - 1,
        ..limits()
    };
    let error = btr::io::csv::read_observations_with_limits(&log, &["a", "b"], &below).unwrap_err();
    assert!(error.message().contains("max_model_bytes"), "{error}");
    assert!(error.message().contains("line 101"), "{error}");
}

mod generated {
    use super::*;
    use proptest::prelude::*;

    /// One demonstration: inline, or a CSV file (one of two, named by several entries).
    #[derive(Clone, Debug)]
    enum Demo {
        Inline { samples: usize, name: String },
        File(usize),
    }

    fn demo() -> impl Strategy<Value = Demo> {
        prop_oneof![
            (2usize..40, "[a-z]{0,12}").prop_map(|(samples, name)| Demo::Inline { samples, name }),
            (0usize..2).prop_map(Demo::File),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 60, ..ProptestConfig::default() })]

        /// Any shape: what a load holds is the documented measure; a cap at it loads,
        /// a byte less is refused, as a parse error naming the cap.
        #[test]
        fn the_cap_holds_for_any_shape(
            sensors in 1usize..6,
            motors in 1usize..4,
            demos in prop::collection::vec(demo(), 1..8),
            file_lengths in (2usize..30, 2usize..30),
        ) {
            let files = Files::new();
            let mut names: Vec<String> = (0..sensors).map(|k| format!("sensor{k}")).collect();
            names.extend((0..motors).map(|m| format!("m{m}")));
            let channels: Vec<Value> = names.iter().enumerate().map(|(i, n)| {
                if i < sensors {
                    json!({"name": n, "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1})
                } else {
                    json!({"name": n, "kind": "motor", "min": -1, "max": 1})
                }
            }).collect();
            let width = sensors + motors;
            let file = |rows: usize| {
                let mut text = names.join(",") + "\n";
                for t in 0..rows {
                    text += &vec![format!("{}", t as f64 / rows as f64); width].join(",");
                    text += "\n";
                }
                text
            };
            let lengths = [file_lengths.0, file_lengths.1];
            files.write("f0.csv", &file(lengths[0]));
            files.write("f1.csv", &file(lengths[1]));
            let mut entries = Vec::new();
            let mut shapes = Vec::new();
            for d in &demos {
                match d {
                    Demo::Inline { samples, name } => {
                        let rows = |w: usize| vec![vec![0.5; w]; *samples];
                        entries.push(json!({"name": name, "sensors": rows(sensors), "motors": rows(motors)}));
                        shapes.push((*samples, name.len()));
                    }
                    Demo::File(f) => {
                        entries.push(json!({"file": format!("f{f}.csv")}));
                        shapes.push((lengths[*f], 2)); // named by the stem, "f0"
                    }
                }
            }
            let set = json!({"channels": channels, "demos": entries});
            let path = files.write("demos.json", &set.to_string());
            let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
            let held = expected_bytes(&name_refs, width, &shapes);
            let model = Model::from_file(&path).unwrap();
            prop_assert_eq!(model.held_bytes(), held);
            let at = Limits { max_model_bytes: held, ..limits() };
            prop_assert_eq!(load_file_with_limits(&path, &at).unwrap().demo_count(), demos.len());
            let below = Limits { max_model_bytes: held - 1, ..limits() };
            let error = load_file_with_limits(&path, &below).unwrap_err();
            prop_assert_eq!(error.kind(), ErrorKind::Parse);
            prop_assert!(error.message().contains("max_model_bytes"), "{}", error);
            // The model built in code from the same demonstrations holds the same.
            let mut copy = Model::new(model.channels().to_vec(), btr::Params::default()).unwrap();
            for i in 0..model.demo_count() {
                copy.add_demo(model.demonstration(i).unwrap()).unwrap();
            }
            prop_assert_eq!(copy.held_bytes(), held);
        }
    }
}
