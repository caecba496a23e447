//! `btr-dev soak`: a long replay on adversarial observations, checking at every step the
//! promises a robot relies on: no error, no NaN, a posterior that sums to 1 within
//! 1e-12, a command inside the motor ranges, and constant memory (no allocation per
//! step, the replay's state size unchanged, the process's resident memory flat).

use btr::{Channel, ObservationModel, Params};
use btr_testkit::synthetic::{self, Rng};
use serde::Serialize;
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Steps to take.
    #[arg(long, default_value_t = 1_000_000)]
    steps: u64,
    /// Demonstrations of the synthetic model.
    #[arg(long, default_value_t = 4)]
    demos: usize,
    /// Samples per demonstration.
    #[arg(long, default_value_t = 1_000)]
    samples: usize,
    /// Sensors (in [-1, 1], σ = 0.1).
    #[arg(long, default_value_t = 3)]
    sensors: usize,
    /// Observation model: gaussian or cauchy.
    #[arg(long, default_value = "gaussian")]
    observation_model: String,
    /// Worker threads of the replay (0 = all cores).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Largest growth of the resident memory accepted, KiB (sampled every 10,000 steps).
    #[arg(long, default_value_t = 1024)]
    max_rss_growth_kib: u64,
    /// Seed of the model and of the observations.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON document instead of text.
    #[arg(long)]
    json: bool,
}

/// The kinds of observations of one cycle (see `CYCLE`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// A new run like the demonstrations, with noise.
    Follow,
    /// Readings far outside the ranges (±1e300, ±f64::MAX, ±1e6), mixed with plausible ones.
    Outliers,
    /// Every reading missing, long enough to run far past the end of every demonstration.
    AllMissing,
    /// Readings exactly at the bounds of their channels.
    Bounds,
    /// Uniform in the ranges, about a third of them missing.
    Random,
    /// Zeros, subnormals and tiny values.
    Tiny,
}

/// One cycle: the replay is reset, then gets every kind of observation while it is
/// inside the demonstrations (the first 1,000 steps, for demonstrations of 1,000
/// samples), then a long run of missing readings that takes it far past their ends,
/// then every kind again there.
const CYCLE: [(Phase, u64); 12] = [
    (Phase::Follow, 300),
    (Phase::Outliers, 150),
    (Phase::Bounds, 150),
    (Phase::Tiny, 100),
    (Phase::Random, 300),
    (Phase::AllMissing, 3_000),
    (Phase::Outliers, 300),
    (Phase::Bounds, 300),
    (Phase::Random, 300),
    (Phase::Tiny, 100),
    (Phase::Follow, 300),
    (Phase::AllMissing, 500),
];

const PHASES: [Phase; 6] = [
    Phase::Follow,
    Phase::Outliers,
    Phase::AllMissing,
    Phase::Bounds,
    Phase::Random,
    Phase::Tiny,
];

const PHASE_NAMES: [&str; 6] = [
    "follow",
    "outliers",
    "all_missing",
    "bounds",
    "random",
    "tiny",
];

fn observation(
    phase: Phase,
    t: u64,
    run: &[Vec<f64>],
    sensors: &[&Channel],
    rng: &mut Rng,
    out: &mut [f64],
) {
    let follow = &run[t as usize % run.len()];
    for (k, (z, c)) in out.iter_mut().zip(sensors).enumerate() {
        let u = rng.uniform();
        *z = match phase {
            Phase::Follow => follow[k],
            Phase::Outliers => match (u * 8.0) as u32 {
                0 => 1e300,
                1 => -1e300,
                2 => f64::MAX,
                3 => -f64::MAX,
                4 => 1e6,
                5 => -1e6,
                _ => follow[k],
            },
            Phase::AllMissing => f64::NAN,
            Phase::Bounds => {
                if u < 0.5 {
                    c.min
                } else {
                    c.max
                }
            }
            Phase::Random => {
                if u < 0.33 {
                    f64::NAN
                } else {
                    c.min + (c.max - c.min) * rng.uniform()
                }
            }
            Phase::Tiny => {
                [0.0, -0.0, 5e-324, -5e-324, f64::MIN_POSITIVE, 1e-300][(u * 6.0) as usize % 6]
            }
        };
    }
}

/// Resident memory from /proc/self/statm, in bytes (None where there is no /proc).
fn resident_bytes(page: u64) -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * page)
}

/// The page size from the auxiliary vector (AT_PAGESZ), 4096 if unreadable.
fn page_size() -> u64 {
    const AT_PAGESZ: u64 = 6;
    let Ok(auxv) = std::fs::read("/proc/self/auxv") else {
        return 4096;
    };
    let word = |b: &[u8]| u64::from_ne_bytes(b.try_into().expect("8 bytes"));
    auxv.chunks_exact(16)
        .find(|pair| word(&pair[..8]) == AT_PAGESZ)
        .map_or(4096, |pair| word(&pair[8..]))
}

#[derive(Serialize, Default)]
struct Violations {
    errors: u64,
    not_normalised: u64,
    not_finite: u64,
    command_out_of_range: u64,
    state_size_changed: u64,
    allocating_steps: u64,
    rss_growth: u64,
}

impl Violations {
    fn total(&self) -> u64 {
        self.errors
            + self.not_normalised
            + self.not_finite
            + self.command_out_of_range
            + self.state_size_changed
            + self.allocating_steps
            + self.rss_growth
    }
}

#[derive(Serialize)]
struct Summary {
    version: &'static str,
    steps: u64,
    seconds: f64,
    steps_per_second: f64,
    demos: usize,
    samples: usize,
    sensors: usize,
    observation_model: &'static str,
    threads: usize,
    steps_per_phase: Vec<(&'static str, u64)>,
    resets: u64,
    finished_steps: u64,
    max_sum_error: f64,
    max_cell_sum_error: f64,
    p_end_range: [f64; 2],
    state_bytes: usize,
    allocations: u64,
    rss_start_kib: Option<u64>,
    rss_end_kib: Option<u64>,
    rss_max_kib: Option<u64>,
    rss_growth_kib: Option<u64>,
    violations: Violations,
    first_violation: Option<String>,
    passed: bool,
}

pub fn run(args: Args) -> Result<ExitCode, btr::Error> {
    let observation_model = match args.observation_model.as_str() {
        "gaussian" => ObservationModel::Gaussian,
        "cauchy" => ObservationModel::Cauchy,
        other => {
            return Err(btr::Error::new(
                btr::ErrorKind::InvalidArgument,
                format!("--observation-model: '{other}' is not gaussian or cauchy"),
            ))
        }
    };
    if args.demos == 0 || args.samples < 2 || args.sensors == 0 {
        return Err(btr::Error::new(
            btr::ErrorKind::InvalidArgument,
            "--demos and --sensors must be at least 1, --samples at least 2",
        ));
    }
    let params = Params {
        observation_model,
        threads: args.threads,
        ..Params::default()
    };
    let model = synthetic::model(args.demos, args.samples, args.sensors, params, args.seed)?;
    let sensors = model.sensor_channels();
    let motors = model.motor_channels();
    let run = synthetic::observations(args.samples, args.sensors, args.seed);
    let mut replay = model.replay()?;
    let state_bytes = replay.state_bytes();
    let page = page_size();
    let mut rng = Rng::new(args.seed ^ 0x50a6);
    let mut z = vec![0.0; args.sensors];
    let mut command = vec![0.0; replay.motor_count()];
    let mut v = Violations::default();
    let mut first: Option<String> = None;
    let note = |what: String, first: &mut Option<String>| {
        if first.is_none() {
            *first = Some(what);
        }
    };
    let (mut max_sum, mut max_cells, mut p_end_range) = (0.0f64, 0.0f64, [f64::INFINITY, 0.0f64]);
    let mut finished = 0;
    let mut per_phase = [0u64; PHASES.len()];
    let (mut rss_start, mut rss_end, mut rss_max) = (None, None, None::<u64>);
    let mut allocations = 0;
    let mut resets = 0;
    let cycle: u64 = CYCLE.iter().map(|p| p.1).sum();
    let start = Instant::now();
    for t in 0..args.steps {
        // Where in the cycle: reset at its start, then each phase for its length.
        let mut at = t % cycle;
        if at == 0 && t > 0 {
            replay.reset();
            resets += 1;
        }
        let mut index = 0;
        while at >= CYCLE[index].1 {
            at -= CYCLE[index].1;
            index += 1;
        }
        let phase = CYCLE[index].0;
        per_phase[PHASES.iter().position(|&p| p == phase).expect("listed")] += 1;
        observation(phase, at, &run, &sensors, &mut rng, &mut z);

        let before = btr_testkit::alloc_count::all_threads();
        let result = replay.step_into(&z, &mut command);
        let allocated = btr_testkit::alloc_count::all_threads() - before;
        allocations += allocated;
        let status = match result {
            Ok(status) => status,
            Err(e) => {
                v.errors += 1;
                note(format!("step {t} ({:?}): {e}", phase), &mut first);
                continue;
            }
        };
        if allocated > 0 {
            v.allocating_steps += 1;
            note(format!("step {t}: {allocated} allocations"), &mut first);
        }
        if replay.state_bytes() != state_bytes {
            v.state_size_changed += 1;
            note(
                format!(
                    "step {t}: state size {} bytes, was {state_bytes}",
                    replay.state_bytes()
                ),
                &mut first,
            );
        }
        finished += u64::from(status.finished);
        let p = replay.trajectory_probabilities();
        let sum: f64 = p.iter().sum();
        let mut cells = 0.0;
        let mut finite = p.iter().all(|q| q.is_finite() && *q >= 0.0) && status.p_end.is_finite();
        for i in 0..replay.demo_count() {
            let c = replay.cells(i).expect("in range");
            finite &= c.iter().all(|q| q.is_finite() && *q >= 0.0);
            cells += c.iter().sum::<f64>();
        }
        finite &= command.iter().all(|u| u.is_finite());
        if !finite {
            v.not_finite += 1;
            note(
                format!("step {t} ({phase:?}): NaN, infinite or negative value"),
                &mut first,
            );
        }
        let (sum_error, cell_error) = ((sum - 1.0).abs(), (cells - 1.0).abs());
        max_sum = max_sum.max(sum_error);
        max_cells = max_cells.max(cell_error);
        if !(sum_error <= 1e-12 && cell_error <= 1e-12) {
            v.not_normalised += 1;
            note(
                format!(
                    "step {t} ({phase:?}): Σ p − 1 = {:e}, Σ cells − 1 = {:e}",
                    sum - 1.0,
                    cells - 1.0
                ),
                &mut first,
            );
        }
        p_end_range = [
            p_end_range[0].min(status.p_end),
            p_end_range[1].max(status.p_end),
        ];
        for (u, c) in command.iter().zip(&motors) {
            let tol = 1e-12 * (c.max - c.min);
            if !(*u >= c.min - tol && *u <= c.max + tol) {
                v.command_out_of_range += 1;
                note(
                    format!(
                        "step {t}: command {u} outside [{}, {}] of '{}'",
                        c.min, c.max, c.name
                    ),
                    &mut first,
                );
            }
        }
        // Resident memory, from the end of the first cycle (warm) on.
        if (t + 1) % 10_000 == 0 || t + 1 == args.steps {
            if let Some(rss) = resident_bytes(page) {
                if t + 1 >= cycle.min(args.steps) {
                    rss_start.get_or_insert(rss);
                    rss_max = Some(rss_max.map_or(rss, |m| m.max(rss)));
                    rss_end = Some(rss);
                }
            }
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    let kib = |b: Option<u64>| b.map(|b| b / 1024);
    let growth = match (rss_start, rss_max) {
        (Some(s), Some(m)) => Some(m.saturating_sub(s)),
        _ => None,
    };
    if growth.is_some_and(|g| g > args.max_rss_growth_kib * 1024) {
        v.rss_growth += 1;
        note(
            format!("resident memory grew by {} KiB", growth.unwrap() / 1024),
            &mut first,
        );
    }
    let passed = v.total() == 0;
    let summary = Summary {
        version: btr::VERSION,
        steps: args.steps,
        seconds,
        steps_per_second: args.steps as f64 / seconds.max(1e-9),
        demos: args.demos,
        samples: args.samples,
        sensors: args.sensors,
        observation_model: observation_model.name(),
        threads: args.threads,
        steps_per_phase: PHASE_NAMES.iter().copied().zip(per_phase).collect(),
        resets,
        finished_steps: finished,
        max_sum_error: max_sum,
        max_cell_sum_error: max_cells,
        p_end_range,
        state_bytes,
        allocations,
        rss_start_kib: kib(rss_start),
        rss_end_kib: kib(rss_end),
        rss_max_kib: kib(rss_max),
        rss_growth_kib: kib(growth),
        violations: v,
        first_violation: first,
        passed,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&summary).expect("serialisable")
        );
    } else {
        print_text(&summary);
    }
    Ok(if passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn print_text(s: &Summary) {
    println!(
        "soak: {} steps in {:.1} s ({:.0} steps/s); {} demonstrations × {} samples × {} sensors, {}, {} thread(s)",
        s.steps, s.seconds, s.steps_per_second, s.demos, s.samples, s.sensors, s.observation_model, s.threads
    );
    let phases: Vec<String> = s
        .steps_per_phase
        .iter()
        .map(|(n, c)| format!("{n} {c}"))
        .collect();
    println!("phases: {}; {} resets", phases.join(", "), s.resets);
    println!(
        "finished at {} steps; p_end in [{:.3e}, {:.6}]",
        s.finished_steps, s.p_end_range[0], s.p_end_range[1]
    );
    println!(
        "largest |Σ p(I = i) − 1| = {:.2e}, |Σ cells − 1| = {:.2e} (limit 1e-12)",
        s.max_sum_error, s.max_cell_sum_error
    );
    let rss = |v: Option<u64>| v.map_or("—".to_string(), |v| format!("{v} KiB"));
    println!(
        "memory: replay state {} bytes throughout; {} allocations in the steps; resident {} at the start, {} at the end, {} at most (growth {})",
        s.state_bytes,
        s.allocations,
        rss(s.rss_start_kib),
        rss(s.rss_end_kib),
        rss(s.rss_max_kib),
        rss(s.rss_growth_kib)
    );
    let v = &s.violations;
    println!(
        "violations: errors {}, not normalised {}, not finite {}, command out of range {}, state size changed {}, allocating steps {}, resident growth {}",
        v.errors, v.not_normalised, v.not_finite, v.command_out_of_range, v.state_size_changed, v.allocating_steps, v.rss_growth
    );
    if let Some(first) = &s.first_violation {
        println!("first violation: {first}");
    }
    println!(
        "{}",
        if s.passed {
            "soak passed"
        } else {
            "soak FAILED"
        }
    );
}
