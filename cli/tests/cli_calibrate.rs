//! `btr calibrate` (SPEC §17) and the calibration `btr tune` makes after choosing, run as
//! a separate process: the calibrated file is the input with `lost_threshold` and
//! `lost_level` set and nothing else changed, it replays with the detector on, the
//! threshold is the library's, and every refusal names its reason and writes nothing.

#[path = "../../tests/common/mod.rs"]
mod common;

use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn btr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_btr"))
        .args(args)
        .current_dir(common::repository_root())
        .output()
        .expect("the btr binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8(bytes.to_vec()).unwrap()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn corridor() -> PathBuf {
    common::repository_root().join("examples/corridor/demos.json")
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn calibrate_writes_the_threshold_the_library_finds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("calibrated.json");
    let run = btr(&["calibrate", s(&corridor()), "--out", s(&out), "--json"]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let report: Value = serde_json::from_str(&text(&run.stdout)).unwrap();
    let model = btr::Model::from_file(corridor()).unwrap();
    let want = btr::calibration::calibrate(&model, 1).unwrap();
    assert_eq!(report["lost_threshold"], json!(want.threshold));
    assert_eq!(report["rule"], json!(want.rule.name()));
    assert_eq!(
        report["folds"].as_array().unwrap().len(),
        model.demo_count()
    );
    // the input with three parameters more, and CSV references made absolute (moved)
    let start = read_json(&corridor());
    let calibrated = read_json(&out);
    let mut params = start["params"].clone();
    params["lost_threshold"] = json!(want.threshold);
    params["lost_level"] = json!(0.01);
    params["lost_margin"] = json!(1.5);
    assert_eq!(calibrated["params"], params);
    // the threshold is the folds' level plus the allowance: 1.5 nats per sensor
    let sensors = model.sensor_count() as f64;
    assert_eq!(report["allowance"], json!(1.5 * sensors));
    assert_eq!(report["fold_level"], json!(want.fold_level));
    assert_eq!(want.threshold, want.fold_level + 1.5 * sensors);
    assert_eq!(calibrated["channels"], start["channels"]);
    assert_eq!(
        calibrated["demos"].as_array().unwrap().len(),
        start["demos"].as_array().unwrap().len()
    );
    // the written file loads with the detector on; the thread count changes nothing
    let loaded = btr::Model::from_file(&out).unwrap();
    assert_eq!(loaded.params().lost_threshold, Some(want.threshold));
    let again = dir.path().join("again.json");
    let run = btr(&[
        "calibrate",
        s(&corridor()),
        "--out",
        s(&again),
        "--threads",
        "3",
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    assert_eq!(read_json(&again)["params"], params);
    let summary = text(&run.stdout);
    assert!(
        summary.contains("rule: fitted") && summary.contains("4 of 4 folds"),
        "{summary}"
    );
}

#[test]
fn calibrate_takes_the_level_and_window_from_param() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("calibrated.json");
    let run = btr(&[
        "calibrate",
        s(&corridor()),
        "--out",
        s(&out),
        "--param",
        "lost_level=0.2",
        "--param",
        "lost_window=3",
        "--param",
        "lost_margin=0",
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let mut model = btr::Model::from_file(corridor()).unwrap();
    let mut p = model.params().clone();
    p.lost_level = 0.2;
    p.lost_window = 3;
    p.lost_margin = 0.0;
    model.set_params(p).unwrap();
    let want = btr::calibration::calibrate(&model, 1).unwrap();
    let written = read_json(&out)["params"].clone();
    assert_eq!(written["lost_threshold"], json!(want.threshold));
    assert_eq!(written["lost_level"], json!(0.2));
    assert_eq!(written["lost_window"], json!(3));
    // no allowance: the folds' level itself
    assert_eq!(written["lost_margin"], json!(0.0));
    assert_eq!(want.threshold, want.fold_level);
}

/// A demo set that cannot be calibrated, or a command that is wrong, is refused with a
/// message naming why, and nothing is written.
#[test]
fn calibrate_refuses_what_it_cannot_calibrate() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("calibrated.json");
    let one = dir.path().join("one.json");
    let mut set = read_json(&corridor());
    let demos = set["demos"].as_array().unwrap().clone();
    let root = corridor().parent().unwrap().to_path_buf();
    let absolute = |d: &Value| {
        let mut d = d.clone();
        if let Some(f) = d["file"].as_str() {
            d["file"] = json!(root.join(f).to_string_lossy());
        }
        d
    };
    set["demos"] = json!([absolute(&demos[0])]);
    std::fs::write(&one, set.to_string()).unwrap();
    // the corridor's demo set with one --param setting
    let with_param = |setting: &str| -> Vec<String> {
        vec![
            s(&corridor()).into(),
            "--out".into(),
            s(&out).into(),
            "--param".into(),
            setting.into(),
        ]
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![s(&one).into(), "--out".into(), s(&out).into()],
            "at least 2 demonstrations",
        ),
        (
            with_param("lost_window=1000"),
            "filled the detector's window of 1000 steps",
        ),
        (
            vec![s(&corridor()).into(), "--out".into(), s(&corridor()).into()],
            "is the input file",
        ),
        (
            vec![s(&corridor()).into(), "--out".into(), s(dir.path()).into()],
            "is a folder",
        ),
        (with_param("lost_levle=0.1"), "lost_level"),
        (with_param("lost_level=1"), "lost_level"),
        (
            with_param("lost_margin=1e308"),
            "is not a finite number; lower lost_margin",
        ),
        (with_param("lost_margin=-1"), "lost_margin"),
    ];
    for (args, why) in cases {
        let mut all = vec!["calibrate"];
        all.extend(args.iter().map(String::as_str));
        let run = btr(&all);
        let err = text(&run.stderr);
        assert!(!run.status.success(), "{all:?} succeeded");
        assert!(err.contains(why), "{all:?}: {err}");
        assert!(!out.exists(), "{all:?} wrote {}", out.display());
        let partials = std::fs::read_dir(dir.path())
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .contains(".partial-")
            })
            .count();
        assert_eq!(partials, 0, "{all:?} left a partial file");
    }
}

#[test]
fn tune_calibrates_after_choosing_unless_told_not_to() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tuned.json");
    let run = btr(&[
        "tune",
        s(&corridor()),
        "--out",
        s(&out),
        "--budget",
        "4",
        "--json",
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let report: Value = serde_json::from_str(&text(&run.stdout)).unwrap();
    // the threshold is the calibration of the tuned file's own parameters
    let tuned = btr::Model::from_file(&out).unwrap();
    let h = tuned.params().lost_threshold.expect("calibrated");
    let mut bare = tuned.clone();
    let mut p = bare.params().clone();
    p.lost_threshold = None;
    bare.set_params(p).unwrap();
    let want = btr::calibration::calibrate(&bare, 1).unwrap();
    assert_eq!(h, want.threshold);
    assert_eq!(report["calibration"]["lost_threshold"], json!(h));
    let plain = dir.path().join("plain.json");
    let run = btr(&[
        "tune",
        s(&corridor()),
        "--out",
        s(&plain),
        "--budget",
        "4",
        "--no-calibrate",
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let params = read_json(&plain)["params"].clone();
    assert!(params.get("lost_threshold").is_none(), "{params}");
    // a tuning whose calibration cannot be made is still written, without a threshold
    let long = dir.path().join("long.json");
    let run = btr(&[
        "tune",
        s(&corridor()),
        "--out",
        s(&long),
        "--budget",
        "4",
        "--param",
        "lost_window=1000",
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    assert!(
        text(&run.stderr).contains("not calibrated"),
        "{}",
        text(&run.stderr)
    );
    assert!(read_json(&long)["params"].get("lost_threshold").is_none());
}
