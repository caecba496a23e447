//! Parameters chosen from the demonstrations alone (`btr::tune`, SPEC §14), judged in
//! closed loop: for each task and seed, the success of (a) the paper's parameters,
//! (b) the tuner started from them, (c) the tuner started from a poor set, (d) that
//! poor set. The tuner sees the task's training demonstrations only, never a trial.
//! And whether the open-loop score ranks parameters as closed-loop success does, on the
//! grids of the θ_τ, θ_I and α studies (Figs. 5, 8, 10, 11), read from their results.

use crate::analysis::summary::Summary;
use crate::run::model::{build_model, paper_params, PROXIMETER_GROUP};
use crate::run::parallel;
use crate::run::record::{self, Recording};
use crate::run::streams::{stream_rng, Stream};
use crate::tasks::{self, Outcome, Task};
use anyhow::{bail, Context, Result};
use btr::tune::{self, TuneOptions};
use btr::{Model, Params};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

/// The deliberately poor start: every σ × 4, θ_τ = 1, θ_I = 1e-2, α = 0.2.
pub fn poor(model: &Model) -> Result<Model> {
    let mut poor = model.clone();
    poor.set_params(Params {
        theta_tau: 1.0,
        theta_i: 1e-2,
        alpha: 0.2,
        ..model.params().clone()
    })?;
    let sigmas: Vec<f64> = model.sigmas().iter().map(|s| 4.0 * s).collect();
    poor.set_sigmas(&sigmas)?;
    Ok(poor)
}

/// The four arms of the study, in table order.
pub const ARMS: [&str; 4] = ["paper", "tuned from paper", "tuned from poor", "poor"];

/// θ_τ, θ_I, α and the σ of the simulator's two kinds of sensor.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Chosen {
    pub theta_tau: f64,
    pub theta_i: f64,
    pub alpha: f64,
    pub sigma_proximeter: f64,
    pub sigma_camera: f64,
}

impl Chosen {
    fn of(model: &Model) -> Chosen {
        let p = model.params();
        let sigma = |pick: &dyn Fn(&btr::Channel) -> bool| {
            model
                .sensor_channels()
                .into_iter()
                .find(|c| pick(c))
                .and_then(|c| c.sigma)
                .unwrap_or(f64::NAN)
        };
        Chosen {
            theta_tau: p.theta_tau,
            theta_i: p.theta_i,
            alpha: p.alpha,
            sigma_proximeter: sigma(&|c| c.group.as_deref() == Some(PROXIMETER_GROUP)),
            sigma_camera: sigma(&|c| c.group.is_none()),
        }
    }
}

/// What a tuning run cost and found.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TuneRun {
    pub score_start: f64,
    pub score_chosen: f64,
    pub evaluations: f64,
    pub points: usize,
    pub seconds: f64,
    pub stop: String,
    /// Every point scored: (evaluations spent, folds, score).
    pub trace: Vec<(f64, usize, f64)>,
}

/// One arm on one task and seed.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ArmResult {
    pub task: Task,
    pub seed: u64,
    pub arm: String,
    pub demos: usize,
    pub trials: usize,
    pub success: f64,
    /// The share of the trials of each outcome.
    pub outcomes: BTreeMap<String, f64>,
    pub params: Chosen,
    /// The score of the arm's parameters (the start's or the chosen one's for a tuned arm).
    pub score: f64,
    pub tune: Option<TuneRun>,
}

fn stop_name(stop: tune::Stop) -> String {
    format!("{stop:?}").to_lowercase()
}

/// The closed-loop study: for every task and seed, the four arms on `trials` trials
/// (the same starts and noise for every arm). Demonstrations come from record seed
/// `seed`, trials from evaluation seed `seed` (independent streams). `large_budget`,
/// if given, is the tuner's budget in evaluations for demo sets of more than 16
/// demonstrations (the default budget otherwise). An untuned arm's score is the start's
/// score of the tuning started from it (the same every-fold score).
pub fn closed_loop(
    tasks: &[Task],
    seeds: &[u64],
    trials: usize,
    options: &TuneOptions,
    large_budget: Option<f64>,
    mut done: impl FnMut(&ArmResult),
) -> Result<Vec<ArmResult>> {
    let mut results = Vec::new();
    for &task in tasks {
        for &seed in seeds {
            let recordings = record::record(task, seed);
            let paper = build_model(&recordings, &paper_params())?;
            let setups = tasks::test_setups(task, trials);
            let mut options = options.clone();
            if let Some(b) = large_budget.filter(|_| paper.demo_count() > 16) {
                options.max_evaluations = b;
            }
            let poor_model = poor(&paper)?;
            // (tuned arm, untuned arm, their start)
            let pairs = [
                (ARMS[1], ARMS[0], paper.clone()),
                (ARMS[2], ARMS[3], poor_model),
            ];
            let mut four: Vec<ArmResult> = Vec::new();
            for (tuned_arm, start_arm, start) in pairs {
                let tuning = tune::tune(&start, &options)
                    .with_context(|| format!("tuning {task}, seed {seed}, {tuned_arm}"))?;
                let mut tuned = start.clone();
                tuning.apply(&mut tuned)?;
                let run = TuneRun {
                    score_start: tuning.start.value,
                    score_chosen: tuning.best.value,
                    evaluations: tuning.evaluations,
                    points: tuning.tried.len(),
                    seconds: tuning.seconds,
                    stop: stop_name(tuning.stop),
                    trace: tuning
                        .tried
                        .iter()
                        .map(|t| (t.evaluations, t.folds, t.value))
                        .collect(),
                };
                let arms = [
                    (tuned_arm, tuned, tuning.best.value, Some(run)),
                    (start_arm, start, tuning.start.value, None),
                ];
                for (arm, model, score, tune) in arms {
                    let trials = parallel::run_trials(&model, &setups, seed, None)?;
                    let summary = Summary::new(task, trials.iter().map(|t| t.outcome));
                    let result = ArmResult {
                        task,
                        seed,
                        arm: arm.to_string(),
                        demos: model.demo_count(),
                        trials: summary.trials,
                        success: summary.rate(Outcome::Success),
                        outcomes: summary
                            .outcomes
                            .iter()
                            .map(|(k, &v)| (k.to_string(), v))
                            .collect(),
                        params: Chosen::of(&model),
                        score,
                        tune,
                    };
                    done(&result);
                    four.push(result);
                }
            }
            // in table order
            four.sort_by_key(|r| ARMS.iter().position(|a| *a == r.arm));
            results.extend(four);
        }
    }
    Ok(results)
}

/// One replay of every demonstration's sensor rows by the model of all of them, one
/// thread: the unit an evaluation of the score is compared with.
pub fn replay_all_seconds(model: &Model) -> Result<f64> {
    let mut model = model.clone();
    let mut params = model.params().clone();
    params.threads = 1;
    model.set_params(params)?;
    let started = Instant::now();
    let mut command = vec![0.0; model.motor_count()];
    for d in 0..model.demo_count() {
        let demo = model.demonstration(d).expect("index in range");
        let mut replay = model.replay()?;
        for row in &demo.sensors {
            replay.step_into(row, &mut command)?;
        }
    }
    Ok(started.elapsed().as_secs_f64())
}

/// The cost of one evaluation of the score against one replay of the same
/// demonstrations, both on one thread, and the score on `threads` threads.
#[derive(Clone, Debug, Serialize)]
pub struct Cost {
    pub task: Task,
    pub demos: usize,
    pub samples: usize,
    pub replay_seconds: f64,
    pub evaluation_seconds_one_thread: f64,
    pub evaluation_seconds: f64,
    pub threads: usize,
}

pub fn cost(task: Task, seed: u64, threads: usize) -> Result<Cost> {
    let model = build_model(&record::record(task, seed), &paper_params())?;
    let replay_seconds = replay_all_seconds(&model)?;
    let started = Instant::now();
    tune::score(&model, 1)?;
    let one = started.elapsed().as_secs_f64();
    let started = Instant::now();
    tune::score(&model, threads)?;
    let many = started.elapsed().as_secs_f64();
    Ok(Cost {
        task,
        demos: model.demo_count(),
        samples: model.demo_lengths().iter().sum(),
        replay_seconds,
        evaluation_seconds_one_thread: one,
        evaluation_seconds: many,
        threads,
    })
}

/// One point of a parameter grid: its score and its closed-loop success.
#[derive(Clone, Debug, Serialize)]
pub struct GridPoint {
    pub task: Task,
    /// The parameter varied (θτ, θI, α) and its value.
    pub parameter: String,
    pub value: f64,
    pub score: f64,
    pub surprise: f64,
    pub success: f64,
}

/// The rank correlation of two lists (ties take their mean rank); NaN if one is constant.
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    fn ranks(v: &[f64]) -> Vec<f64> {
        let mut order: Vec<usize> = (0..v.len()).collect();
        order.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
        let mut r = vec![0.0; v.len()];
        let mut i = 0;
        while i < order.len() {
            let mut j = i;
            while j + 1 < order.len() && v[order[j + 1]] == v[order[i]] {
                j += 1;
            }
            for &k in &order[i..=j] {
                r[k] = (i + j) as f64 / 2.0;
            }
            i = j + 1;
        }
        r
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let n = a.len() as f64;
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = ra.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = rb.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

fn read(path: &Path) -> Result<Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

fn run_u64(v: &Value, key: &str, path: &Path) -> Result<u64> {
    v["run"][key]
        .as_u64()
        .with_context(|| format!("{}: no run.{key}", path.display()))
}

/// The value in a series label such as "θτ = 0.05".
fn series_value(label: &str) -> Result<f64> {
    let (_, v) = label
        .split_once("= ")
        .context("a series label 'name = value'")?;
    Ok(v.trim().parse()?)
}

/// Mean rate per series of a rate-curve file, by series value, in file order.
fn mean_rates(v: &Value, path: &Path) -> Result<Vec<(f64, f64)>> {
    let mut sums: Vec<(f64, f64, usize)> = Vec::new();
    for p in v["points"]
        .as_array()
        .with_context(|| format!("{}: no points", path.display()))?
    {
        let x = series_value(p["series"].as_str().context("a series")?)?;
        let rate = p["rate"].as_f64().context("a rate")?;
        match sums.iter_mut().find(|s| s.0 == x) {
            Some(s) => {
                s.1 += rate;
                s.2 += 1;
            }
            None => sums.push((x, rate, 1)),
        }
    }
    Ok(sums
        .into_iter()
        .map(|(x, s, n)| (x, s / n as f64))
        .collect())
}

/// Success per bar of an outcome-bar file: (panel, label, success).
fn bar_rates(v: &Value, path: &Path) -> Result<Vec<(String, String, f64)>> {
    v["bars"]
        .as_array()
        .with_context(|| format!("{}: no bars", path.display()))?
        .iter()
        .map(|b| {
            Ok((
                b["panel"].as_str().context("a panel")?.to_string(),
                b["label"].as_str().context("a label")?.to_string(),
                b["summary"]["outcomes"]["success"]
                    .as_f64()
                    .context("a success rate")?,
            ))
        })
        .collect()
}

fn with(f: impl FnOnce(&mut Params)) -> Params {
    let mut p = paper_params();
    f(&mut p);
    p
}

/// The score of `recordings` with `params`, as a model of the simulator.
fn score_of(recordings: &[Recording], params: &Params, threads: usize) -> Result<tune::Score> {
    Ok(tune::score(&build_model(recordings, params)?, threads)?)
}

fn point(task: Task, parameter: &str, value: f64, score: &tune::Score, success: f64) -> GridPoint {
    GridPoint {
        task,
        parameter: parameter.to_string(),
        value,
        score: score.value,
        surprise: score.surprise,
        success,
    }
}

/// The score on the grids of Figs. 5, 8, 10 and 11, beside their closed-loop success as
/// the results in `results` hold it (the same demonstrations: record seeds and selections
/// from each file's run).
pub fn grids(results: &Path, threads: usize) -> Result<Vec<GridPoint>> {
    let mut points = Vec::new();
    // Fig. 5: look, θ_τ, success averaged over the start offsets.
    let path = results.join("fig5-look-theta-tau.json");
    let v = read(&path)?;
    let recordings = record::record(Task::Look, run_u64(&v, "record_seed", &path)?);
    for (tt, success) in mean_rates(&v, &path)? {
        let score = score_of(&recordings, &with(|p| p.theta_tau = tt), threads)?;
        points.push(point(Task::Look, "θτ", tt, &score, success));
    }
    // Fig. 8: dead-end, θ_τ, 5 demonstrations per selection: the score averaged over the
    // same selections, the success over the start gaps.
    let path = results.join("fig8-dead-end-theta-tau.json");
    let v = read(&path)?;
    let recordings = record::record(Task::DeadEnd, run_u64(&v, "record_seed", &path)?);
    let (seed, selections) = (
        run_u64(&v, "seed", &path)?,
        run_u64(&v, "selections", &path)?,
    );
    let chosen: Vec<Vec<Recording>> = (0..selections)
        .map(|s| record::select_random(&recordings, 5, &mut stream_rng(seed, Stream::Select, s)))
        .collect();
    for (tt, success) in mean_rates(&v, &path)? {
        let params = with(|p| p.theta_tau = tt);
        let scores = chosen
            .iter()
            .map(|c| score_of(c, &params, threads))
            .collect::<Result<Vec<_>>>()?;
        let n = scores.len() as f64;
        let mean = |f: fn(&tune::Score) -> f64| scores.iter().map(f).sum::<f64>() / n;
        points.push(GridPoint {
            task: Task::DeadEnd,
            parameter: "θτ".into(),
            value: tt,
            score: mean(|s| s.value),
            surprise: mean(|s| s.surprise),
            success,
        });
    }
    // Fig. 10: go-to-room, θ_I.
    let path = results.join("fig10-go-to-room-theta-i.json");
    let v = read(&path)?;
    let recordings = record::record(Task::GoToRoom, run_u64(&v, "record_seed", &path)?);
    for (_, label, success) in bar_rates(&v, &path)? {
        let ti: f64 = label.parse()?;
        let score = score_of(&recordings, &with(|p| p.theta_i = ti), threads)?;
        points.push(point(Task::GoToRoom, "θI", ti, &score, success));
    }
    // Fig. 11: complex, θ_τ, θ_I and α one at a time.
    let path = results.join("fig11-complex-parameters.json");
    let v = read(&path)?;
    let recordings = record::record(Task::Complex, run_u64(&v, "record_seed", &path)?);
    let mut seen: BTreeMap<(String, u64), tune::Score> = BTreeMap::new();
    for (panel, label, success) in bar_rates(&v, &path)? {
        let x: f64 = label.parse()?;
        let params = match panel.as_str() {
            "θτ" => with(|p| p.theta_tau = x),
            "θI" => with(|p| p.theta_i = x),
            "α" => with(|p| p.alpha = x),
            other => bail!("{}: unknown panel {other}", path.display()),
        };
        let key = (panel.clone(), x.to_bits());
        let score = match seen.get(&key) {
            Some(s) => s.clone(),
            None => {
                let s = score_of(&recordings, &params, threads)?;
                seen.insert(key, s.clone());
                s
            }
        };
        points.push(point(Task::Complex, &panel, x, &score, success));
    }
    Ok(points)
}
