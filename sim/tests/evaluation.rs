//! Small-trial evaluations of every task through the btr library, and the
//! pictures they produce (kept small so the suite runs in seconds).

use btr_sim::analysis::collisions;
use btr_sim::analysis::memory::MemoryTable;
use btr_sim::analysis::summary::Summary;
use btr_sim::plots;
use btr_sim::posterior;
use btr_sim::run::poster::Memory;
use btr_sim::run::{model, parallel, record, replay, spread, streams, trial};
use btr_sim::studies::time_stretch;
use btr_sim::tasks::{self, Outcome, Task};
use common::{btr_sim, btr_sim_json, png_size, sum_counts, sum_fractions, svg_document};
use std::path::Path;

mod common;

/// Parses an SVG file and returns the number of drawn elements under its root.
fn svg_elements(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc = svg_document(&text);
    doc.root_element()
        .descendants()
        .filter(|n| n.is_element())
        .count()
}

/// Records the task's demonstrations (keeping `demos` of them, evenly across
/// conditions), replays `trials` times and checks the summary's arithmetic.
fn small_evaluation(task: Task, demos: usize, trials: usize) -> Vec<trial::Trial> {
    let recordings = record::record(task, 1);
    assert_eq!(recordings.len(), task.paper_demo_count());
    let chosen = record::select_even(&recordings, demos);
    assert_eq!(chosen.len(), demos);
    let model = model::build_model(&chosen, &model::paper_params()).unwrap();
    let setups = tasks::test_setups(task, trials);
    let result = parallel::run_trials(&model, &setups, 7, None).unwrap();
    assert_eq!(result.len(), trials);
    for t in &result {
        assert!(
            task.outcomes().contains(&t.outcome),
            "{task}: unexpected outcome {}",
            t.outcome
        );
        assert!(!t.episode.is_empty() && t.episode.len() <= replay::time_limit(&model));
        assert_eq!(t.episode.trace.len(), t.episode.len() + 1);
    }
    let summary = Summary::new(task, result.iter().map(|t| t.outcome));
    assert_eq!(summary.trials, trials);
    assert_eq!(summary.counts.values().sum::<usize>(), trials);
    let total: f64 = summary.outcomes.values().sum();
    assert!((total - 1.0).abs() < 1e-12, "fractions add up to {total}");
    assert_eq!(summary.counts.len(), task.outcomes().len());
    // the memory of the poster is followed on every step of the tasks that have one
    let memory = MemoryTable::of(task, &result);
    assert_eq!(
        memory.is_some(),
        matches!(task, Task::GoToRoom | Task::Complex)
    );
    for t in &result {
        if memory.is_some() {
            assert_eq!(t.target_mass.len(), t.episode.len());
            assert!(t
                .target_mass
                .iter()
                .all(|m| (0.0..=1.0 + 1e-12).contains(m)));
            assert!(t.memory.is_some());
        } else {
            assert!(t.target_mass.is_empty() && t.memory.is_none());
        }
    }
    // the effective number of demonstrations is between 1 and N after every reading
    let n = model.demo_count() as f64;
    for t in &result {
        assert_eq!(t.effective_demos.len(), t.episode.len());
        assert!(t
            .effective_demos
            .iter()
            .all(|e| (1.0 - 1e-9..=n + 1e-9).contains(e)));
    }
    if let Some(memory) = &memory {
        let counted: usize = Memory::ALL
            .iter()
            .flat_map(|m| task.outcomes().iter().map(move |o| memory.count(*m, *o)))
            .sum();
        assert_eq!(counted, trials);
        assert_eq!(memory.table().lines().count(), 1 + Memory::ALL.len());
    }
    // every run that touched a wall has one first contact, placed in one part of the maze
    let contacts: usize = collisions::first_contacts(&result)
        .iter()
        .map(|(_, n)| n)
        .sum();
    let collided = result.iter().filter(|t| t.episode.collided).count();
    assert_eq!(contacts, collided);
    assert!(result
        .iter()
        .all(|t| t.episode.collided == t.episode.first_contact.is_some()));
    // each of them also ends in one of the task's other outcomes
    let ends = collisions::collision_ends(task, &result);
    assert_eq!(ends.iter().map(|(_, n)| n).sum::<usize>(), collided);
    assert!(ends.iter().all(|(o, _)| *o != Outcome::Collision));
    assert_eq!(ends.len(), task.outcomes().len() - 1);
    // the same seed gives the same trials, whatever the thread scheduling
    let again = parallel::run_trials(&model, &setups, 7, None).unwrap();
    assert!(result
        .iter()
        .zip(&again)
        .all(|(a, b)| a.outcome == b.outcome && a.episode.trace == b.episode.trace));
    result
}

/// The texts written in an SVG picture, in document order.
fn svg_texts(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc = svg_document(&text);
    doc.root_element()
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect()
}

fn pictures_of(task: Task, trials: &[trial::Trial]) {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join(format!("{task}.png"));
    let svg = dir.path().join(format!("{task}.svg"));
    plots::traces(&png, task, trials, "test").unwrap();
    plots::traces(&svg, task, trials, "test").unwrap();
    let (w, h) = png_size(&png);
    assert!(w > 800 && h > 300, "{w}×{h}");
    // walls, floors, one trace and one arrow per trial at least
    assert!(svg_elements(&svg) > 20 + 2 * trials.len());
    // the legend names every outcome of the task with its share of the trials
    let texts = svg_texts(&svg);
    let has = |t: &str| texts.iter().any(|x| x == t);
    let summary = Summary::new(task, trials.iter().map(|t| t.outcome));
    for &o in task.outcomes() {
        // to a tenth of a per cent, so that a rare outcome is never "0 %"
        let tenths = format!("{:.1}", 100.0 * summary.rate(o));
        let entry = format!(
            "{} {} %",
            o.name().replace('_', " "),
            tenths.strip_suffix(".0").unwrap_or(&tenths)
        );
        assert!(
            has(&entry),
            "{task}: no legend entry {entry:?} in {texts:?}"
        );
    }
    assert!(has(&format!(
        "{} replays; line colour = how the replay ended:",
        trials.len()
    )));
    assert!(has("final pose"), "{texts:?}");
    // the task's rule, and the starts
    let (goal, success) = task.rule();
    assert!(has(&format!("The task: {goal}.")), "{texts:?}");
    assert!(has(&format!("Success: {success}.")), "{texts:?}");
    assert!(has("Any contact with a wall is a collision."));
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("start (each replay placed within ±0.5 cm")),
        "{texts:?}"
    );
    // a scale bar in cm
    assert!(has("10 cm") || has("5 cm"), "{texts:?}");
    // which poster and background are drawn: the legend when one pair, panel titles otherwise
    let mut configs = vec![];
    for t in trials {
        if !configs.contains(&t.setup.config) {
            configs.push(t.setup.config);
        }
    }
    match task {
        Task::DeadEnd => {
            assert!(has("body at the end"), "{texts:?}");
            assert!(has("where the body's front must end for a success"));
            assert!(has("Success: the body ends 1.5 ± 1 cm from the wall."));
        }
        _ if configs.len() == 1 => {
            assert!(has(&format!("poster: {}", configs[0].poster)), "{texts:?}");
            assert!(has(&format!("its background: {}", configs[0].background)));
        }
        _ => {
            for c in &configs {
                let title = format!("{} poster on {} background:", c.poster, c.background);
                assert!(
                    texts.iter().any(|t| t.starts_with(&title)),
                    "no panel {title:?} in {texts:?}"
                );
            }
        }
    }
    if matches!(task, Task::Look | Task::Complex) {
        assert!(has("zone where the look must end"));
    }
}

#[test]
fn look_task() {
    let trials = small_evaluation(Task::Look, 10, 6);
    pictures_of(Task::Look, &trials);
}

#[test]
fn dead_end_task() {
    let trials = small_evaluation(Task::DeadEnd, 28, 6);
    // the test starts cycle through 1, 2, 3 … cm from the wall
    let gaps: Vec<f64> = trials.iter().map(|t| t.setup.gap()).collect();
    assert!(
        gaps.iter()
            .zip(1..)
            .all(|(g, k)| (g - k as f64).abs() < 1e-9),
        "{gaps:?}"
    );
    pictures_of(Task::DeadEnd, &trials);
}

#[test]
fn go_to_room_task() {
    let trials = small_evaluation(Task::GoToRoom, 8, 4);
    pictures_of(Task::GoToRoom, &trials);
}

#[test]
fn complex_task() {
    let trials = small_evaluation(Task::Complex, 12, 1);
    pictures_of(Task::Complex, &trials);
}

#[test]
fn start_spread_moves_the_starts_along_the_corridor_and_in_heading() {
    let setups = tasks::test_setups(Task::GoToRoom, 400);
    let mut spread = setups.clone();
    spread::spread_starts(&mut spread, 4.0, 0.1, 3).unwrap();
    let dx: Vec<f64> = spread.iter().zip(&setups).map(|(a, b)| a.x - b.x).collect();
    let dh: Vec<f64> = spread
        .iter()
        .zip(&setups)
        .map(|(a, b)| a.heading - b.heading)
        .collect();
    let sd = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    assert!((sd(&dx) - 4.0).abs() < 0.5, "sd along {}", sd(&dx));
    assert!((sd(&dh) - 0.1).abs() < 0.015, "sd of heading {}", sd(&dh));
    assert!(spread
        .iter()
        .zip(&setups)
        .all(|(a, b)| a.y == b.y && a.config == b.config));
    // the same seed gives the same starts; no spread changes nothing
    let mut again = setups.clone();
    spread::spread_starts(&mut again, 4.0, 0.1, 3).unwrap();
    assert_eq!(again, spread);
    let mut none = setups.clone();
    spread::spread_starts(&mut none, 0.0, 0.0, 3).unwrap();
    assert_eq!(none, setups);
    assert!(spread::spread_starts(&mut none, f64::NAN, 0.0, 3).is_err());
}

#[test]
fn recording_and_evaluation_streams_are_disjoint() {
    // the same number used as recording and evaluation seed draws different noise
    let mut a = streams::stream_rng(5, streams::Stream::Record, 0);
    let mut b = streams::stream_rng(5, streams::Stream::Evaluate, 0);
    use rand::RngCore;
    assert_ne!(a.next_u64(), b.next_u64());
    // recordings depend on the recording seed only
    let r1 = record::record(Task::Look, 3);
    let r2 = record::record(Task::Look, 3);
    let r3 = record::record(Task::Look, 4);
    assert_eq!(r1[0].episode.sensors, r2[0].episode.sensors);
    assert_ne!(r1[0].episode.sensors, r3[0].episode.sensors);
}

#[test]
fn posterior_picture_and_observation_log() {
    let recordings = record::select_even(&record::record(Task::GoToRoom, 1), 8);
    let model = model::build_model(&recordings, &model::paper_params()).unwrap();
    let setup = tasks::test_setups(Task::GoToRoom, 1)[0];
    let trial = replay::replay(
        &model,
        &setup,
        None,
        &btr_sim::sensors::SensorNoise::default(),
        &mut streams::stream_rng(3, streams::Stream::Evaluate, 0),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    // the observation log goes through a CSV file, with one reading missing
    let mut obs = trial.episode.sensors.clone();
    obs[3][6] = f64::NAN;
    let csv = dir.path().join("obs.csv");
    posterior::write_observations(&csv, &model, &obs).unwrap();
    let back = posterior::read_observations(&csv, &model).unwrap();
    assert_eq!(back.len(), obs.len());
    assert!(back[3][6].is_nan() && back[3][5] == obs[3][5]);

    let png = dir.path().join("posterior.png");
    let h = plots::draw_posterior(&model, &back, None, &png, "test").unwrap();
    assert_eq!(h.p_demo.len(), obs.len());
    assert_eq!(h.p_time.len(), obs.len());
    for row in &h.p_demo {
        assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }
    // the drawn demonstration is the most likely one after the last observation
    let last = h.p_demo.last().unwrap();
    assert!(last.iter().all(|&p| p <= last[h.demo]));
    assert_eq!(h.p_time[0].len(), model.demo_lengths()[h.demo]);
    assert!(png_size(&png).0 >= 1000);
    let svg = dir.path().join("posterior.svg");
    let h = plots::draw_posterior(&model, &back, Some(0), &svg, "test").unwrap();
    assert!(svg_elements(&svg) > 100);
    // every line is explained, each panel has a colour bar, the demonstrations are named
    let texts = svg_texts(&svg);
    let has = |t: &str| texts.iter().any(|x| x == t);
    assert!(
        has("demonstration 0, whose p(τ | I) is drawn below"),
        "{texts:?}"
    );
    assert!(has("p_end: the replay's end probability (right axis)"));
    assert!(has("p_end"), "the p_end axis has its title");
    if let Some(t) = h.finished_at {
        assert!(has(&format!(
            "step {t}: the replay reported it had finished (white line)"
        )));
    }
    assert!(
        has("p(I = i)") && has("p(τ | I) / max"),
        "colour bars: {texts:?}"
    );
    for (i, name) in h.demo_names.iter().enumerate() {
        assert!(has(&format!("{i}: {name}")), "demonstration {i} not named");
    }
    // tick labels of steps, demonstrations and samples are integers; only the
    // probability axes (0 to 1) have decimals
    for t in &texts {
        if let Ok(v) = t.parse::<f64>() {
            assert!(
                v.fract() == 0.0 || v <= 1.0,
                "tick label {t:?} is not an integer"
            );
        }
    }

    // bad input names the problem
    let err = plots::draw_posterior(&model, &back, Some(99), &png, "t")
        .unwrap_err()
        .to_string();
    assert!(err.contains("demonstration 99"), "{err}");
    let err = plots::traces(&dir.path().join("x.jpg"), Task::Look, &[], "t")
        .unwrap_err()
        .to_string();
    assert!(err.contains(".png or .svg"), "{err}");
    std::fs::write(&csv, "prox_front_right,camera\n1,2\n").unwrap();
    let err = posterior::read_observations(&csv, &model)
        .unwrap_err()
        .to_string();
    assert!(err.contains("prox_diag_right"), "{err}");
}

#[test]
fn sweep_pictures() {
    let dir = tempfile::tempdir().unwrap();
    // success against the start offset of the look task, from real replays
    let model = model::build_model(&record::record(Task::Look, 1), &model::paper_params()).unwrap();
    let points: Vec<(f64, f64)> = [-6.0, 0.0, 6.0]
        .iter()
        .map(|&offset| {
            let setups = vec![tasks::Setup::look(offset); 2];
            let trials = parallel::run_trials(&model, &setups, 4, None).unwrap();
            (
                offset,
                Summary::new(Task::Look, trials.iter().map(|t| t.outcome)).rate(Outcome::Success),
            )
        })
        .collect();
    assert!(points.iter().all(|p| (0.0..=1.0).contains(&p.1)));
    let series = [plots::Series {
        label: "θτ = 0.3".into(),
        points,
    }];
    let chart = plots::RateChart {
        title: "look",
        x_label: "start offset (cm)",
        y_label: "success rate",
        legend_heading: "θτ:",
        series: &series,
    };
    for name in ["fig5.png", "fig5.svg"] {
        plots::rate_lines(&dir.path().join(name), &chart).unwrap();
    }
    png_size(&dir.path().join("fig5.png"));
    assert!(svg_elements(&dir.path().join("fig5.svg")) > 10);
    assert_eq!(time_stretch::look_offsets().len(), 13);
    // stacked outcome bars
    let bars = vec![
        (
            "a".to_string(),
            Summary::new(Task::GoToRoom, [Outcome::Success, Outcome::WrongRoom]),
        ),
        (
            "b".to_string(),
            Summary::new(Task::GoToRoom, [Outcome::Collision]),
        ),
    ];
    let panel = plots::OutcomePanel {
        title: "θI".into(),
        x_label: "θI".into(),
        bars,
        marked: Some(1),
    };
    let png = dir.path().join("bars.png");
    let chart = plots::BarChart {
        title: "bars",
        panels: &[panel],
        columns: 3,
        notes: &["a note".to_string()],
    };
    plots::outcome_bars(&png, &chart).unwrap();
    png_size(&png);
}

#[test]
fn command_line_eval_prints_json() {
    let v = btr_sim_json(&[
        "eval", "--task", "look", "--trials", "3", "--seed", "9", "--json",
    ]);
    assert_eq!(v["task"], "look");
    assert_eq!(v["trials"], 3);
    let fractions = v["outcomes"].as_object().unwrap();
    for key in ["success", "collision", "not_in_front", "not_looking"] {
        assert!(fractions.contains_key(key), "{key} missing from {v}");
    }
    let total = sum_fractions(&v["outcomes"]);
    assert!((total - 1.0).abs() < 1e-12);

    let contacts = v["first_contact"].as_object().expect("first contacts");
    assert_eq!(contacts.len(), 6);
    let touched = sum_counts(&v["first_contact"]);
    assert_eq!(touched, v["counts"]["collision"].as_u64().unwrap());
    let ends = v["collision_ends"]
        .as_object()
        .expect("how the collisions ended");
    let keys: Vec<&str> = ends.keys().map(|k| k.as_str()).collect();
    assert_eq!(keys, ["not_in_front", "not_looking", "success"]);
    let ended = sum_counts(&v["collision_ends"]);
    assert_eq!(ended, touched);
    assert!(
        v.get("memory").is_none(),
        "the look task has no poster to remember"
    );

    let v = btr_sim_json(&[
        "eval",
        "--task",
        "go-to-room",
        "--trials",
        "4",
        "--seed",
        "9",
        "--demos",
        "8",
        "--json",
    ]);
    let memory = v["memory"].as_object().expect("a memory breakdown");
    let keys: Vec<&str> = memory.keys().map(|k| k.as_str()).collect();
    assert_eq!(
        keys,
        [
            "held",
            "lost_at_junction",
            "lost_at_look",
            "lost_in_corridor"
        ]
    );
    let counted: u64 = memory.values().map(sum_counts).sum();
    assert_eq!(counted, 4);
    let concentration = v["effective_demos"].as_object().expect("effective numbers");
    assert_eq!(concentration["leaving_left_corridor"]["trials"], 0);
    let at_exit = &concentration["leaving_wider_area"];
    assert!(at_exit["trials"].as_u64().unwrap() <= 4);
    if let Some(e) = at_exit["mean_effective_demos"].as_f64() {
        assert!((1.0 - 1e-9..=8.0 + 1e-9).contains(&e), "{e}");
    }
    assert!(v.get("facing_the_poster").is_none());
    assert!(v.get("start_spread").is_none());
    let entry = &v["entering_right_corridor"];
    assert!(entry["trials"].as_u64().unwrap() <= 4);
    if let Some(r) = entry["heading_facing_correlation"].as_f64() {
        assert!((-1.0 - 1e-9..=1.0 + 1e-9).contains(&r), "{r}");
    }

    // a diagnostic start spread: said in the JSON, and where the look task faced the poster
    let v = btr_sim_json(&[
        "eval",
        "--task",
        "look",
        "--trials",
        "4",
        "--seed",
        "9",
        "--start-spread",
        "3,5",
        "--json",
    ]);
    assert_eq!(v["start_spread"]["along_cm"], 3.0);
    assert_eq!(v["start_spread"]["heading_deg"], 5.0);
    let facing = &v["facing_the_poster"];
    assert_eq!(facing["trials"], 4);
    assert!(facing["x_sd"].as_f64().unwrap() >= 0.0);
    // the bands cover every run once, and their counts add up
    let bands = facing["by_position"].as_array().expect("bands");
    assert_eq!(bands.len(), 4);
    assert!(bands[0]["from_cm"].is_null() && bands[3]["to_cm"].is_null());
    let in_bands: u64 = bands.iter().map(|b| b["trials"].as_u64().unwrap()).sum();
    assert_eq!(in_bands, 4);
    for b in bands {
        let counted = sum_counts(&b["counts"]);
        assert_eq!(counted, b["trials"].as_u64().unwrap());
    }
    assert!(v.get("entering_right_corridor").is_none());
    for bad_spread in ["-1", "1,2,3", "x", "inf"] {
        let bad = btr_sim(&[
            "eval",
            "--task",
            "look",
            "--trials",
            "2",
            &format!("--start-spread={bad_spread}"),
        ]);
        assert!(!bad.status.success(), "{bad_spread} accepted");
        let err = String::from_utf8_lossy(&bad.stderr);
        assert!(err.contains("start-spread"), "{bad_spread}: {err}");
    }

    let bad = btr_sim(&["eval", "--task", "look", "--trials", "2", "--theta-tau=-1"]);
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("theta_tau"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
}

#[test]
fn every_training_demonstration_succeeds() {
    // the paper's demonstrations were all successful runs; so are the recorded ones,
    // driven by the two people in turn
    for task in Task::ALL {
        let recordings = record::record(task, 1);
        for (k, r) in recordings.iter().enumerate() {
            let maze = btr_sim::world::Maze::new(r.setup.config);
            assert!(
                r.episode.finished,
                "{task} demonstration {k} did not finish"
            );
            assert_eq!(
                tasks::classify(&r.setup, &maze, &r.episode),
                Outcome::Success,
                "{task} demonstration {k} ({})",
                r.setup.label()
            );
        }
    }
}
