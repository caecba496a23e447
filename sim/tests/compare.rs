//! The comparison with the Gaussian-process baselines (paper §5) on small
//! demonstration subsets and a few trials, with small fitting caps so the
//! processes train in seconds in a debug build.

use btr_baselines::{Controller, FitOptions};
use btr_sim::compare::{self, Protocol, RunOptions, CONTROLLERS};
use btr_sim::run::{model, parallel, record, replay};
use btr_sim::tasks::{Setup, Task, COMPLEX_STARTS};
use common::{btr_sim, png_size, sum_counts, sum_fractions, svg_document};
use std::path::Path;

mod common;

/// Fitting caps small enough for a debug build (the command line's defaults are 1500 and 400).
fn small_fit() -> FitOptions {
    FitOptions {
        max_points: 150,
        max_fit_points: 40,
        restarts: 0,
        max_iters: 15,
        ..Default::default()
    }
}

fn small_comparison(protocol: Protocol, demos: usize, trials: usize) -> compare::Comparison {
    let options = RunOptions {
        trials,
        seed: 11,
        record_seed: 1,
        demos: Some(demos),
        fit: small_fit(),
        ..Default::default()
    };
    let c = compare::run(protocol, &options).unwrap();
    assert_eq!(
        (c.protocol, c.trials, c.demos, c.seed, c.record_seed),
        (protocol, trials, demos, 11, 1)
    );
    assert_eq!(
        c.controllers.keys().copied().collect::<Vec<_>>(),
        CONTROLLERS
    );
    let task = protocol.task();
    let recorded = record::record_setups(&protocol.training_setups(), 1);
    let longest = record::select_even(&recorded, demos)
        .iter()
        .map(|r| r.episode.len())
        .max()
        .unwrap();
    for (name, r) in &c.controllers {
        let s = &r.summary;
        assert_eq!(s.task, task, "{name}");
        assert_eq!(s.trials, trials, "{name}");
        assert_eq!(
            s.counts.values().sum::<usize>(),
            trials,
            "{name} on {protocol}: {:?}",
            s.counts
        );
        let names: Vec<&str> = task.outcomes().iter().map(|o| o.name()).collect();
        assert!(
            s.counts.keys().all(|k| names.contains(k)) && s.counts.len() == names.len(),
            "{name}"
        );
        let total: f64 = s.outcomes.values().sum();
        assert!(
            (total - 1.0).abs() < 1e-12,
            "{name}: fractions add up to {total}"
        );
        let by_condition: usize = r.by_condition.iter().flat_map(|c| c.counts.values()).sum();
        assert_eq!(by_condition, trials, "{name}");
        let factor = if *name == "BTR" {
            replay::TIME_LIMIT_FACTOR
        } else {
            btr_baselines::controllers::TIME_LIMIT_FACTOR
        };
        assert_eq!(
            r.time_limit,
            (longest as f64 * factor).ceil() as usize,
            "{name}"
        );
    }
    // the table has a line per outcome class and a column per controller
    let table = c.table();
    for o in task.outcomes() {
        assert!(table.contains(o.name()), "{table}");
    }
    assert!(CONTROLLERS.iter().all(|n| table.contains(n)), "{table}");
    c
}

#[test]
fn look_from_one_start() {
    small_comparison(Protocol::Look, 3, 3);
}

#[test]
fn look_from_three_starts() {
    let c = small_comparison(Protocol::Look3, 3, 3);
    // the test starts cycle from 5 cm on
    let conditions: Vec<&str> = c.controllers["RpGP"]
        .by_condition
        .iter()
        .map(|x| x.condition.as_str())
        .collect();
    assert_eq!(conditions, ["start 5 cm", "start 6 cm", "start 7 cm"]);
}

#[test]
fn dead_end() {
    small_comparison(Protocol::DeadEnd, 4, 4);
}

#[test]
fn go_to_room() {
    small_comparison(Protocol::GoToRoom, 4, 4);
}

#[test]
fn complex() {
    small_comparison(Protocol::Complex, 4, 2);
}

#[test]
fn protocols_of_section_5_2() {
    assert_eq!(Protocol::Look.training_setups(), vec![Setup::look(0.0); 40]);
    let three = Protocol::Look3.training_setups();
    assert_eq!(three.len(), 120);
    for (k, &x) in COMPLEX_STARTS.iter().enumerate() {
        assert!(three[40 * k..40 * (k + 1)]
            .iter()
            .all(|s| s.task == Task::Look && s.x == x));
    }
    let starts: Vec<f64> = Protocol::Look3
        .test_conditions()
        .iter()
        .map(|s| s.x)
        .collect();
    assert_eq!(starts, (5..=19).map(f64::from).collect::<Vec<_>>());
    assert_eq!(Protocol::DeadEnd.training_setups().len(), 140);
    assert_eq!(Protocol::GoToRoom.training_setups().len(), 120);
    assert_eq!(Protocol::Complex.training_setups().len(), 120);
    let paper: Vec<usize> = Protocol::ALL.iter().map(|p| p.paper_trials()).collect();
    assert_eq!(paper, [800, 13_600, 16_000, 800, 13_600]);
    // the look protocol's first ten recordings are the look task's training set of §4.3
    let forty = record::record_setups(&Protocol::Look.training_setups(), 1);
    let ten = record::record(Task::Look, 1);
    assert!(ten
        .iter()
        .zip(&forty)
        .all(|(a, b)| a.episode.sensors == b.episode.sensors));
}

#[test]
fn every_controller_starts_trial_k_from_the_same_placement() {
    let protocol = Protocol::GoToRoom;
    let chosen = record::select_even(&record::record_setups(&protocol.training_setups(), 1), 4);
    let model = model::build_model(&chosen, &model::paper_params()).unwrap();
    let gps = compare::train_baselines(&chosen, &small_fit()).unwrap();
    let setups = protocol.test_setups(4);
    let btr = parallel::run_trials(&model, &setups, 3, None).unwrap();
    let dgp = parallel::run_controller_trials(&gps.dgp, gps.time_limit, &setups, 3, None).unwrap();
    let ragp =
        parallel::run_controller_trials(&gps.ragp, gps.time_limit, &setups, 3, None).unwrap();
    let rpgp =
        parallel::run_controller_trials(&gps.rpgp, gps.time_limit, &setups, 3, None).unwrap();
    for k in 0..setups.len() {
        let start = btr[k].episode.trace[0];
        for other in [&dgp, &ragp, &rpgp] {
            assert_eq!(other[k].episode.trace[0], start, "trial {k}");
            assert_eq!(other[k].setup, setups[k]);
        }
        // the controllers do not differ only by their start: they drive differently
        assert_ne!(dgp[k].episode.trace, ragp[k].episode.trace);
    }
    for t in dgp.iter().chain(&ragp).chain(&rpgp) {
        assert!(!t.episode.is_empty() && t.episode.len() <= gps.time_limit);
        assert_eq!(t.episode.trace.len(), t.episode.len() + 1);
    }
    // same seed, same trials, whatever the thread scheduling
    let again =
        parallel::run_controller_trials(&gps.rpgp, gps.time_limit, &setups, 3, None).unwrap();
    assert!(again
        .iter()
        .zip(&rpgp)
        .all(|(a, b)| a.episode.trace == b.episode.trace && a.outcome == b.outcome));
}

/// A controller that answers the wrong way, to check the errors name it.
#[derive(Clone)]
struct Faulty {
    values: usize,
}

impl Controller for Faulty {
    fn reset(&mut self) {}
    fn command(&mut self, time_step: usize, sensors: &[f64]) -> btr_baselines::Result<Vec<f64>> {
        if self.values == 0 {
            return Err(btr_baselines::Error::SensorNotFinite {
                controller: "Faulty".into(),
                index: time_step,
                value: sensors[0],
            });
        }
        Ok(vec![1.0; self.values])
    }
    fn name(&self) -> &str {
        "Faulty"
    }
}

#[test]
fn controller_failures_are_reported() {
    let setups = vec![Setup::look(0.0)];
    let err = parallel::run_controller_trials(&Faulty { values: 3 }, 10, &setups, 1, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("Faulty") && err.contains("3 values"), "{err}");
    let err = parallel::run_controller_trials(&Faulty { values: 0 }, 10, &setups, 1, None)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("Faulty") && err.contains("start 12 cm"),
        "{err}"
    );
    let ok = parallel::run_controller_trials(&Faulty { values: 2 }, 10, &setups, 1, None).unwrap();
    assert_eq!(ok[0].episode.len(), 10, "runs to the time limit");
}

/// Parses an SVG file; returns its text elements' contents.
fn svg_texts(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    svg_document(&text)
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text().map(|t| t.trim().to_string()))
        .collect()
}

const SMALL: [&str; 6] = [
    "--demos",
    "3",
    "--gp-points",
    "120",
    "--gp-fit-points",
    "30",
];

#[test]
fn command_line_json_plot_and_traces() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("compare.png");
    let svg = dir.path().join("compare.svg");
    let traces = dir.path().join("traces");
    let mut args = vec![
        "compare", "--task", "look", "--trials", "2", "--seed", "9", "--json",
    ];
    args.extend(SMALL);
    let (png_s, svg_s, traces_s) = (
        png.to_str().unwrap(),
        svg.to_str().unwrap(),
        traces.to_str().unwrap(),
    );
    args.extend(["--plot", png_s, "--plot", svg_s, "--traces", traces_s]);
    let out = btr_sim(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["task"], "look");
    assert_eq!(v["trials"], 2);
    assert_eq!(v["seed"], 9);
    assert_eq!(v["record_seed"], 1);
    assert_eq!(v["demos"], 3);
    assert_eq!(v["gp_fit"]["max_points"], 120);
    let controllers = v["controllers"].as_object().unwrap();
    assert_eq!(controllers.keys().collect::<Vec<_>>(), CONTROLLERS);
    for (name, c) in controllers {
        let counts = c["counts"].as_object().unwrap();
        assert_eq!(counts.len(), 4, "{name}: {c}");
        assert_eq!(sum_counts(&c["counts"]), 2, "{name}");
        let total = sum_fractions(&c["outcomes"]);
        assert!((total - 1.0).abs() < 1e-12, "{name}");
        assert!(c["time_limit"].as_u64().unwrap() > 0);
        assert_eq!(c["by_condition"][0]["condition"], "start 12 cm");
    }
    let (w, h) = png_size(&png);
    assert!(w >= 400 && h >= 400, "{w}×{h}");
    let texts = svg_texts(&svg);
    for label in CONTROLLERS.iter().chain(&["success", "not looking"]) {
        assert!(texts.iter().any(|t| t == label), "{label} not in {texts:?}");
    }
    for name in CONTROLLERS {
        png_size(&traces.join(format!("traces-look-{name}.png")));
    }
}

#[test]
fn command_line_all_protocols() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("all.svg");
    let mut args = vec![
        "compare",
        "--task",
        "all",
        "--trials",
        "1",
        "--json",
        "--plot",
        svg.to_str().unwrap(),
    ];
    args.extend(SMALL);
    let out = btr_sim(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // one JSON object per protocol, one per line, in the order of §5.2
    let tasks: Vec<String> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["task"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(
        tasks,
        ["look", "look-3", "dead-end", "go-to-room", "complex"]
    );
    // one panel per protocol
    let texts = svg_texts(&svg);
    for figure in [
        "Fig. 14 left",
        "Fig. 14 right",
        "Fig. 15",
        "Fig. 16",
        "Fig. 17",
    ] {
        assert!(
            texts.iter().any(|t| t.contains(figure)),
            "{figure} not in {texts:?}"
        );
    }
    assert_eq!(texts.iter().filter(|t| *t == "RpGP").count(), 5);

    // bad arguments are named
    let bad = btr_sim(&["compare", "--task", "all", "--trials", "1,2"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--trials has 2 values"));
    let bad = btr_sim(&["compare", "--task", "look", "--plot", "bars.jpg"]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains(".png or .svg"));
    let bad = btr_sim(&["compare", "--task", "look", "--demos", "41"]);
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("records 40"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
}
