//! `btr-dev bench`: time the tracker on synthetic demonstration sets, beside the
//! straightforward transcription of SPEC §6–§7 measured in the same run.

use btr::Params;
use btr_testkit::reference::ReferenceReplay;
use btr_testkit::synthetic;
use serde::Serialize;
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Sizes as DEMOSxSAMPLESxSENSORS, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "12x300x7,120x300x7,1000x1000x8,10000x1000x8"
    )]
    sizes: Vec<String>,
    /// Thread counts to measure, comma-separated (0 = all cores).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// Steps timed per measurement, from the start of a replay [default: the
    /// demonstrations' length, i.e. a whole replay]
    #[arg(long)]
    steps: Option<usize>,
    /// What the live sensors do: `tracking` (a new run like the demonstrations),
    /// `lost` (readings like no demonstration, drawn anew every step) or `unlike`
    /// (demonstrations that are random walks unlike each other, the run following the
    /// first: wide bands of live cells, the costly case).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "tracking")]
    scenario: Vec<Scenario>,
    /// Steps of the baseline (0 to skip it).
    #[arg(long, default_value_t = 5)]
    baseline_steps: usize,
    /// Largest number of latent cells the baseline is run on (it is slow).
    #[arg(long, default_value_t = 4_000_000)]
    baseline_max_cells: usize,
    /// Print one JSON document instead of a table.
    #[arg(long)]
    json: bool,
    /// Measure the floor of an all-live step instead (one erf lane, one cell of the
    /// prediction, the memory bus) and what it implies for each of `--sizes`.
    #[arg(long)]
    floor: bool,
    /// Compare the library's estimate of a step (`Model::step_cost`, what `btr check`
    /// prints and `max_step_work` bounds) with steps timed with every cell live (the
    /// fastest of `--steps`, the least disturbed on a shared machine; the median is
    /// printed beside it), for each of `--sizes`, `--threads` and `--oversampling`; exit
    /// 1 when a measured / estimated ratio falls outside [1 / `--factor`, `--factor`].
    #[arg(long)]
    estimate: bool,
    /// Oversamplings (C_r) of `--estimate`, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "3")]
    oversampling: Vec<usize>,
    /// Observation models of `--estimate`, comma-separated (gaussian, cauchy).
    #[arg(long, value_delimiter = ',', default_value = "gaussian")]
    observation_model: Vec<String>,
    /// The factor `--estimate` accepts between measured and estimated times.
    #[arg(long, default_value_t = 2.0)]
    factor: f64,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
enum Scenario {
    Tracking,
    Lost,
    Unlike,
}

#[derive(Serialize)]
struct Row {
    scenario: Scenario,
    demos: usize,
    samples: usize,
    sensors: usize,
    threads: usize,
    steps: usize,
    /// Mean fraction of the latent cells that the steps computed (the others were 0).
    live_cells: f64,
    median_ms: f64,
    /// Median over the last quarter of the steps (where every band has grown).
    tail_median_ms: f64,
    p99_ms: f64,
    max_ms: f64,
    baseline_median_ms: Option<f64>,
    speedup: Option<f64>,
    data_mib: f64,
    state_mib: f64,
    /// (data + replay state) / (data + latent cells)
    memory_ratio: f64,
    allocations_per_step: f64,
}

fn parse_size(text: &str) -> Result<(usize, usize, usize), btr::Error> {
    let parts: Vec<Option<usize>> = text.split('x').map(|p| p.trim().parse().ok()).collect();
    match parts.as_slice() {
        [Some(n), Some(l), Some(s)] if *n > 0 && *l >= 2 && *s > 0 => Ok((*n, *l, *s)),
        _ => Err(btr::Error::new(
            btr::ErrorKind::InvalidArgument,
            format!("--sizes: '{text}' is not DEMOSxSAMPLESxSENSORS (e.g. 120x300x7)"),
        )),
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    let index = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[index]
}

/// The baseline's median step on `model` (it computes every cell: its cost does not
/// depend on the step), if it is to be run at this size.
fn baseline_median(args: &Args, model: &btr::Model) -> Result<Option<f64>, btr::Error> {
    if args.baseline_steps == 0 || model.cell_count() > args.baseline_max_cells {
        return Ok(None);
    }
    let observations = synthetic::observations(args.baseline_steps, model.sensor_count(), 11);
    let mut replay = ReferenceReplay::new(model)?;
    let mut times = Vec::new();
    for obs in &observations {
        let start = Instant::now();
        replay.step(obs)?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    Ok(Some(percentile(&times, 0.5)))
}

pub fn run(args: Args) -> Result<ExitCode, btr::Error> {
    if args.floor {
        return floor(&args);
    }
    if args.estimate {
        return estimate(&args);
    }
    let mut rows = Vec::new();
    for size in &args.sizes {
        let (demos, samples, sensors) = parse_size(size)?;
        let steps = args.steps.unwrap_or(samples).max(1);
        // The smooth set (tracking, lost) is built once, the unlike set when asked for.
        let mut smooth: Option<(btr::Model, Option<f64>)> = None;
        for &scenario in &args.scenario {
            let unlike;
            let (model, baseline) = if scenario == Scenario::Unlike {
                let model = synthetic::unlike_model(demos, samples, sensors, Params::default(), 7)?;
                let baseline = baseline_median(&args, &model)?;
                unlike = (model, baseline);
                (&unlike.0, unlike.1)
            } else {
                if smooth.is_none() {
                    let model = synthetic::model(demos, samples, sensors, Params::default(), 7)?;
                    let baseline = baseline_median(&args, &model)?;
                    smooth = Some((model, baseline));
                }
                let (model, baseline) = smooth.as_ref().expect("built above");
                (model, *baseline)
            };
            let observations = match scenario {
                Scenario::Tracking => synthetic::observations(steps, sensors, 11),
                Scenario::Lost => synthetic::unmatched_observations(steps, sensors, 11),
                Scenario::Unlike => synthetic::following_observations(model, steps, 11),
            };
            for &threads in &args.threads {
                let params = Params {
                    threads,
                    ..Params::default()
                };
                let mut model = model.clone();
                model.set_params(params)?;
                let mut replay = model.replay()?;
                let mut command = vec![0.0; replay.motor_count()];
                replay.step_into(&observations[0], &mut command)?; // warm up
                replay.reset();
                let mut times = Vec::with_capacity(steps);
                let mut live = 0.0;
                let allocations_before = btr_testkit::alloc_count::all_threads();
                for obs in &observations {
                    live += replay.live_cells() as f64;
                    let start = Instant::now();
                    replay.step_into(obs, &mut command)?;
                    times.push(start.elapsed().as_secs_f64() * 1e3);
                }
                let allocations = btr_testkit::alloc_count::all_threads() - allocations_before;
                let mut tail = times[times.len() - times.len().div_ceil(4)..].to_vec();
                tail.sort_by(f64::total_cmp);
                times.sort_by(f64::total_cmp);
                let median = percentile(&times, 0.5);
                let mib = |b: usize| b as f64 / (1024.0 * 1024.0);
                let data = model.data_bytes();
                let state = replay.state_bytes();
                let reference = data + replay.cell_count() * std::mem::size_of::<f64>();
                rows.push(Row {
                    scenario,
                    demos,
                    samples,
                    sensors,
                    threads,
                    steps: times.len(),
                    live_cells: live / (times.len() as f64 * replay.cell_count() as f64),
                    median_ms: median,
                    tail_median_ms: percentile(&tail, 0.5),
                    p99_ms: percentile(&times, 0.99),
                    max_ms: *times.last().unwrap(),
                    baseline_median_ms: baseline,
                    speedup: baseline.map(|b| b / median),
                    data_mib: mib(data),
                    state_mib: mib(state),
                    memory_ratio: (data + state) as f64 / reference as f64,
                    allocations_per_step: allocations as f64 / times.len() as f64,
                });
            }
        }
    }
    if args.json {
        let doc = serde_json::json!({"version": btr::VERSION, "results": rows});
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).expect("serialisable")
        );
    } else {
        println!(
            "{:>8} {:>16} {:>4} {:>6} {:>6} {:>10} {:>10} {:>10} {:>10} {:>12} {:>8} {:>9} {:>9} {:>7} {:>7}",
            "scenario",
            "demos×len×sens",
            "thr",
            "steps",
            "live",
            "median ms",
            "tail ms",
            "p99 ms",
            "max ms",
            "baseline ms",
            "speedup",
            "data MiB",
            "state MiB",
            "mem ×",
            "alloc"
        );
        for r in &rows {
            let opt =
                |v: Option<f64>, p: usize| v.map_or("—".to_string(), |v| format!("{v:.p$}"));
            println!(
                "{:>8} {:>16} {:>4} {:>6} {:>5.1}% {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>12} {:>8} {:>9.1} {:>9.1} {:>7.2} {:>7.1}",
                format!("{:?}", r.scenario).to_lowercase(),
                format!("{}×{}×{}", r.demos, r.samples, r.sensors),
                r.threads,
                r.steps,
                100.0 * r.live_cells,
                r.median_ms,
                r.tail_median_ms,
                r.p99_ms,
                r.max_ms,
                opt(r.baseline_median_ms, 2),
                opt(r.speedup, 1),
                r.data_mib,
                r.state_mib,
                r.memory_ratio,
                r.allocations_per_step
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The fastest of `repeats` timings of `f`, in seconds (the fastest run is the one the
/// other programs of a shared machine disturbed least).
fn fastest(repeats: usize, f: impl FnMut()) -> f64 {
    fastest_after(repeats, || {}, f)
}

/// [`fastest`] of `f`, each run preceded by `before`, which is not timed.
fn fastest_after(repeats: usize, mut before: impl FnMut(), mut f: impl FnMut()) -> f64 {
    (0..repeats)
        .map(|_| {
            before();
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Streaming read of `data` by `threads` threads (each sums a contiguous part).
fn read_all(data: &[f64], threads: usize) -> f64 {
    let part = data.len().div_ceil(threads);
    std::thread::scope(|scope| {
        let sums: Vec<_> = data
            .chunks(part)
            .map(|chunk| {
                scope.spawn(move || {
                    // eight independent sums, so the loop is bound by the bus, not by
                    // the latency of one addition
                    let mut sums = [0.0; 8];
                    for eight in chunk.chunks_exact(8) {
                        for (s, &v) in sums.iter_mut().zip(eight) {
                            *s += v;
                        }
                    }
                    sums.iter().sum::<f64>()
                })
            })
            .collect();
        sums.into_iter().map(|s| s.join().expect("no panic")).sum()
    })
}

/// `btr-dev bench --floor`: the cost of the parts of a step where every cell is live.
fn floor(args: &Args) -> Result<ExitCode, btr::Error> {
    use std::hint::black_box;
    let mut rng = synthetic::Rng::new(5);
    let n = 4096;
    // erf of arguments in [−6, 6] (every lane evaluates a polynomial): in order of a
    // random walk like a recorded sensor's (a vector's lanes mostly in one piece), and
    // drawn independently (lanes in different pieces).
    let mut walk = Vec::with_capacity(n);
    let mut x: f64 = 0.0;
    for _ in 0..n {
        x = (x + 1.2 * (rng.uniform() - 0.5)).clamp(-5.99, 5.99);
        walk.push(x);
    }
    let independent: Vec<f64> = (0..n).map(|_| 11.98 * rng.uniform() - 5.99).collect();
    let erf_ns = |values: &[f64]| {
        let scratch = std::cell::RefCell::new(values.to_vec());
        // the arguments restored before each run, outside the timed part
        let seconds = fastest_after(
            2000,
            || scratch.borrow_mut().copy_from_slice(values),
            || btr::special::erf_in_place(black_box(&mut scratch.borrow_mut())),
        );
        seconds * 1e9 / n as f64
    };
    erf_ns(&walk); // the processor's clock and caches warmed up first
    let (erf_walk, erf_mixed) = (erf_ns(&walk), erf_ns(&independent));
    // every vector's lanes in one piece of the polynomial (src/special.rs): the cost of
    // each piece alone, what a lane would cost if no vector straddled two pieces
    let pieces: Vec<(&str, f64)> = [
        ("|x| < 3", 0.0, 2.99),
        ("[3, 4)", 3.0, 3.99),
        ("[4, 6)", 4.0, 5.99),
        ("beyond 6", 6.0, 7.0),
    ]
    .into_iter()
    .map(|(name, lo, hi)| {
        let values: Vec<f64> = (0..n).map(|_| lo + (hi - lo) * rng.uniform()).collect();
        (name, erf_ns(&values))
    })
    .collect();
    // one cell of the prediction (SPEC §4), default window, in cache
    let params = Params::default();
    let window = btr::TimeWindow::new(params.theta_tau, params.oversampling, params.window_cut)?;
    let cells_n = 3000;
    let mut cells: Vec<f64> = (0..cells_n).map(|_| rng.uniform()).collect();
    let mut scratch = vec![0.0; cells_n];
    let predict_ns =
        fastest(400, || window.predict(black_box(&mut cells), &mut scratch)) * 1e9 / cells_n as f64;
    // the memory bus: a streaming read of 512 MiB
    let data: Vec<f64> = (0..64usize << 20).map(|i| i as f64).collect();
    let bytes = (data.len() * 8) as f64;
    let bandwidth: Vec<(usize, f64)> = [1, 2]
        .iter()
        .map(|&t| {
            (
                t,
                bytes
                    / fastest(5, || {
                        black_box(read_all(black_box(&data), t));
                    })
                    / 1e9,
            )
        })
        .collect();
    drop(data);
    println!("simd: {:?}", btr::special::simd());
    println!("erf, one lane: {erf_walk:.2} ns (random-walk arguments), {erf_mixed:.2} ns (independent arguments)");
    let by_piece: Vec<String> = pieces
        .iter()
        .map(|(name, ns)| format!("{name} {ns:.2} ns"))
        .collect();
    println!(
        "erf, one lane, every vector in one piece: {}",
        by_piece.join(", ")
    );
    println!(
        "prediction, one cell: {predict_ns:.2} ns (W = {} weights)",
        window.len()
    );
    for (t, gb) in &bandwidth {
        println!("streaming read, {t} thread(s): {gb:.1} GB/s");
    }
    println!(
        "{:>16} {:>4} {:>12} {:>12} {:>12} {:>12}",
        "demos×len×sens", "thr", "read MB", "bus ms", "erf ms", "predict ms"
    );
    for size in &args.sizes {
        let (demos, samples, sensors) = parse_size(size)?;
        let samples_all = (demos * samples) as f64;
        let cr = params.oversampling as f64;
        // every sensor value; the cells read and written; two motors per sample
        let read = samples_all * 8.0 * (sensors as f64 + 2.0 * cr + 2.0);
        for &(threads, gb) in &bandwidth {
            let erf = samples_all * sensors as f64 * erf_walk / threads as f64 / 1e6;
            let predict = samples_all * cr * predict_ns / threads as f64 / 1e6;
            println!(
                "{:>16} {:>4} {:>12.0} {:>12.1} {:>12.2} {:>12.2}",
                format!("{demos}×{samples}×{sensors}"),
                threads,
                read / 1e6,
                read / gb / 1e6,
                erf,
                predict
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// One row of `btr-dev bench --estimate`.
#[derive(Serialize)]
struct EstimateRow {
    demos: usize,
    samples: usize,
    sensors: usize,
    oversampling: usize,
    observation_model: &'static str,
    window: usize,
    threads: usize,
    steps: usize,
    estimate_ms: f64,
    median_ms: f64,
    /// The fastest step: the one the other programs of a shared machine disturbed least.
    fastest_ms: f64,
    /// fastest / estimate
    ratio: f64,
    /// Each term's count (`StepCost::terms`), by name.
    counts: std::collections::BTreeMap<&'static str, u64>,
}

/// `btr-dev bench --estimate`: the cost model against steps with every cell live.
fn estimate(args: &Args) -> Result<ExitCode, btr::Error> {
    let mut rows = Vec::new();
    for size in &args.sizes {
        let (demos, samples, sensors) = parse_size(size)?;
        let steps = args.steps.unwrap_or(15).max(3);
        for (&oversampling, noise) in args
            .oversampling
            .iter()
            .flat_map(|c| args.observation_model.iter().map(move |m| (c, m)))
        {
            let params = Params {
                oversampling,
                observation_model: match noise.as_str() {
                    "gaussian" => btr::ObservationModel::Gaussian,
                    "cauchy" => btr::ObservationModel::Cauchy,
                    other => {
                        return Err(btr::Error::new(
                            btr::ErrorKind::InvalidArgument,
                            format!("--observation-model: '{other}' is not gaussian or cauchy"),
                        ))
                    }
                },
                ..Params::default()
            };
            let base = synthetic::unlike_model(demos, samples, sensors, params.clone(), 7)?;
            let observations = synthetic::unmatched_observations(steps + 1, sensors, 11);
            for &threads in &args.threads {
                let mut model = base.clone();
                model.set_params(Params {
                    threads,
                    ..params.clone()
                })?;
                let mut unlimited = model.clone();
                unlimited.set_limits(btr::Limits::unlimited());
                let cost = model.step_cost()?;
                let mut replay = unlimited.replay()?;
                let mut command = vec![0.0; replay.motor_count()];
                replay.lose_track();
                replay.step_into(&observations[steps], &mut command)?; // warm up
                let mut times = Vec::with_capacity(steps);
                for obs in &observations[..steps] {
                    replay.lose_track(); // every cell live again, untimed
                    let start = Instant::now();
                    replay.step_into(obs, &mut command)?;
                    times.push(start.elapsed().as_secs_f64() * 1e3);
                }
                times.sort_by(f64::total_cmp);
                let median = percentile(&times, 0.5);
                let estimate_ms = cost.estimate() * 1e3;
                rows.push(EstimateRow {
                    demos,
                    samples,
                    sensors,
                    oversampling,
                    observation_model: params.observation_model.name(),
                    window: replay.window().len(),
                    threads: replay_threads(&model),
                    steps,
                    estimate_ms,
                    median_ms: median,
                    fastest_ms: times[0],
                    ratio: times[0] / estimate_ms,
                    counts: cost.terms().iter().map(|t| (t.name, t.count)).collect(),
                });
            }
        }
    }
    let worst = rows
        .iter()
        .map(|r| r.ratio.max(1.0 / r.ratio))
        .fold(1.0, f64::max);
    let passed = worst <= args.factor;
    if args.json {
        let doc = serde_json::json!({"version": btr::VERSION, "factor": args.factor,
                                     "worst": worst, "passed": passed, "results": rows});
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).expect("serialisable")
        );
    } else {
        println!(
            "{:>20} {:>4} {:>6} {:>4} {:>6} {:>12} {:>12} {:>12} {:>8}",
            "demos×len×sens",
            "C_r",
            "W",
            "thr",
            "steps",
            "estimate ms",
            "median ms",
            "fastest ms",
            "ratio"
        );
        for r in &rows {
            println!(
                "{:>20} {:>4} {:>6} {:>4} {:>6} {:>12.3} {:>12.3} {:>12.3} {:>8.2}",
                format!("{}×{}×{}", r.demos, r.samples, r.sensors),
                r.oversampling,
                r.window,
                r.threads,
                r.steps,
                r.estimate_ms,
                r.median_ms,
                r.fastest_ms,
                r.ratio
            );
        }
        println!(
            "estimate: worst ratio {worst:.2} (fastest step / estimate, or its inverse), limit {}: {}",
            args.factor,
            if passed { "ok" } else { "FAILED" }
        );
    }
    Ok(if passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// The threads a replay of `model` steps on.
fn replay_threads(model: &btr::Model) -> usize {
    model.effective_threads()
}
