//! Bodies of btr's fuzz targets, shared by the libFuzzer binaries (`fuzz_targets/`)
//! and the stable tests (`tests/`), so that the two cannot drift apart.
//!
//! Each body takes one input, runs it through the library and panics on any broken
//! promise: a panic inside the library, an error of an unexpected kind or without a
//! message, a failed call that changed the replay, a posterior that does not sum to
//! 1 within 1e-12, NaN, a command outside the motor ranges, a model that does not
//! survive its own JSON, or a result that differs from the straightforward
//! transcription of the SPEC (`btr_testkit::reference`) where that one is exact enough.
//!
//! "SPEC §N" is section N of `docs/SPEC.md` in the repository.

use arbitrary::Arbitrary;
use btr::io::csv;
use btr::params::{Domain, PARAMETERS};
use btr::{
    Channel, CommandMode, Demonstration, Error, ErrorKind, Limits, Model, Normalization,
    ObservationModel, Params, Replay,
};
use btr_testkit::reference::ReferenceReplay;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Caps small enough that fuzzed documents reach them.
pub fn fuzz_limits() -> Limits {
    Limits {
        max_file_bytes: 1 << 20,
        max_demos: 64,
        max_samples_per_demo: 4096,
        max_total_samples: 16_384,
        max_channels: 32,
        max_model_bytes: 1 << 22,
        max_latent_cells: 1 << 18,
        max_step_work: 1 << 26,
        max_line_bytes: 1 << 12,
        confine_files: true,
    }
}

/// Sensors `a`, `b` and motor `v`: the channels of the CSV fixtures and seeds.
pub const CHANNELS: &str = r#"[
    {"name": "a", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
    {"name": "b", "kind": "sensor", "min": -5, "max": 5, "sigma": 0.5, "weight": 0.5},
    {"name": "v", "kind": "motor", "min": -1, "max": 1}]"#;

/// Demonstration CSV files that fuzzed demo sets may name (`{"file": "run.csv"}`);
/// nothing else on the machine is reachable from a fuzzed document.
const FIXTURES: [(&str, &str); 3] = [
    ("run.csv", "t,a,b,v\n0,0.1,-4,1\n1,0.5,0,0.5\n2,0.9,4,-1\n"),
    ("short.csv", "a,b,v\n0.5,0,0\n"),
    ("bad.csv", "a,b,v\n0.5,0,0\n0.5,x,0\n"),
];

/// The prefix of the fixture folders' names, followed by the process id.
const FIXTURES_PREFIX: &str = "btr-fuzz-";

static FIXTURES_DIR: OnceLock<PathBuf> = OnceLock::new();

/// The folder holding [`FIXTURES`], made once per process (`btr-fuzz-PID` in the
/// temporary folder) and removed when the process exits. A process that could not
/// remove its own (killed, or ended by libFuzzer after a crash) leaves it to the
/// next one, which removes the folders of processes that no longer run.
pub fn fixtures_dir() -> &'static Path {
    FIXTURES_DIR.get_or_init(|| {
        remove_stale_fixtures();
        let dir = std::env::temp_dir().join(format!("{FIXTURES_PREFIX}{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temporary folder");
        // SAFETY: registers a function taking and returning nothing, as atexit asks.
        let registered = unsafe { libc::atexit(remove_fixtures) } == 0;
        assert!(registered, "cannot register the fixtures' removal at exit");
        for (name, text) in FIXTURES {
            std::fs::write(dir.join(name), text).expect("fixture written");
        }
        dir
    })
}

/// Removes this process's fixture folder (at exit, whether the run passed or failed).
extern "C" fn remove_fixtures() {
    if let Some(dir) = FIXTURES_DIR.get() {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// Removes the fixture folders of processes that no longer run (on Linux, where
/// `/proc` tells; elsewhere nothing). A folder whose process id was taken again by
/// another process stays until that one ends.
fn remove_stale_fixtures() {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(std::env::temp_dir()) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(FIXTURES_PREFIX))
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        let fixtures_only = std::fs::read_dir(entry.path()).is_ok_and(|files| {
            files.flatten().all(|f| {
                FIXTURES
                    .iter()
                    .any(|(fixture, _)| f.file_name() == *fixture)
            })
        });
        if fixtures_only && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// The model of [`CHANNELS`] without demonstrations.
fn fixed_model() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(|| {
        Model::from_json(&format!("{{\"channels\": {CHANNELS}}}")).expect("valid channels")
    })
}

/// An error must be of one of `kinds` and say something.
fn check_error(error: &Error, kinds: &[ErrorKind], what: &str) {
    assert!(
        kinds.contains(&error.kind()),
        "{what}: unexpected {:?} error: {error}",
        error.kind()
    );
    assert!(!error.message().trim().is_empty(), "{what}: empty message");
}

// ------------------------------------------------------------------ demo-set JSON

/// True when every `{"file": …}` of the document is a plain name, resolved in
/// [`fixtures_dir`] (no folders, no `..`), so the loader touches no other file.
fn file_references_are_local(text: &str) -> bool {
    let Ok(doc) = serde_json::from_str::<serde_json::Value>(text) else {
        return true; // the loader stops at the same syntax error, before any file
    };
    let Some(demos) = doc.get("demos").and_then(|d| d.as_array()) else {
        return true;
    };
    demos.iter().all(|d| match d.get("file") {
        Some(serde_json::Value::String(name)) => {
            !name.is_empty()
                && !name.starts_with('.')
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        }
        _ => true,
    })
}

/// Whether the document asks for `{"file": …}` demonstrations at all.
fn has_file_references(text: &str) -> bool {
    text.contains("\"file\"") || text.contains("\\u")
}

/// Demo-set documents: the loader, under small caps, with the CSV fixtures; a model
/// that loads must round-trip through its JSON and replay cleanly; the C entry point
/// gives a status and a message, never a panic.
pub fn demo_set_json(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        ffi_from_json(data);
        return;
    };
    if !file_references_are_local(text) {
        return;
    }
    let limits = fuzz_limits();
    let origin = Path::new("fuzz.json");
    match btr::model::load_str_with_limits(text, Some(origin), fixtures_dir(), &limits) {
        Err(error) => check_error(
            &error,
            &[
                ErrorKind::Parse,
                ErrorKind::InvalidArgument,
                ErrorKind::SizeMismatch,
                ErrorKind::Io,
            ],
            "demo set",
        ),
        Ok(model) => {
            round_trip(&model);
            replay_a_little(&model);
        }
    }
    if !has_file_references(text) {
        ffi_from_json(data);
    }
}

/// The model written as JSON loads back to the same model.
fn round_trip(model: &Model) {
    let text = model.to_json_string();
    let back = Model::from_json(&text)
        .unwrap_or_else(|e| panic!("a loaded model does not load back: {e}\n{text}"));
    assert_eq!(back.channels(), model.channels());
    assert_eq!(back.params(), model.params());
    assert_eq!(back.demo_count(), model.demo_count());
    for i in 0..model.demo_count() {
        assert_eq!(back.demonstration(i), model.demonstration(i), "demo {i}");
    }
}

/// A few steps of a loaded model: mid-range, missing, out of range, at the bounds.
fn replay_a_little(model: &Model) {
    if model.demo_count() == 0 || model.params().threads > 4 {
        // (Thousands of threads are a resource question, not a fuzzing one.)
        return;
    }
    let mut replay = match model.replay() {
        Ok(replay) => replay,
        Err(e) => panic!("a loaded model with demonstrations does not replay: {e}"),
    };
    let sensors = model.sensor_channels();
    let readings: [&dyn Fn(&Channel) -> f64; 5] = [
        &|c| (c.min + c.max) / 2.0,
        &|_| f64::NAN,
        &|c| c.max + (c.max - c.min) * 10.0,
        &|c| c.min,
        &|c| c.max,
    ];
    for reading in readings {
        let observation: Vec<f64> = sensors.iter().map(|c| reading(c)).collect();
        checked_step(&mut replay, &observation, model);
    }
}

/// Steps once and checks the promises of a step; returns the command if it succeeded.
fn checked_step(replay: &mut Replay, observation: &[f64], model: &Model) -> Option<Vec<f64>> {
    let motors = model.motor_channels();
    let before = snapshot(replay);
    let bytes = replay.state_bytes();
    let mut command = vec![f64::NAN; replay.motor_count()];
    let result = replay.step_into(observation, &mut command);
    assert_eq!(replay.state_bytes(), bytes, "state size changed");
    match result {
        Ok(status) => {
            check_state(replay, &format!("after observation {observation:?}"));
            assert!(status.p_end == replay.end_probability());
            assert_eq!(
                status.finished,
                status.p_end > replay.params().end_probability
            );
            for (u, c) in command.iter().zip(&motors) {
                // (The absolute part covers ranges of subnormal numbers.)
                let tol = 1e-9 * (c.max - c.min).max(c.min.abs()).max(c.max.abs()) + 1e-300;
                assert!(
                    *u >= c.min - tol && *u <= c.max + tol,
                    "command {u} outside [{}, {}] of motor '{}'",
                    c.min,
                    c.max,
                    c.name
                );
            }
            Some(command)
        }
        Err(error) => {
            let infinite = observation.iter().any(|z| z.is_infinite());
            let kinds: &[ErrorKind] = if infinite {
                &[ErrorKind::InvalidArgument]
            } else if replay.params().alpha > 0.0 && !weight_beyond_exponents(model) {
                // With α > 0 every factor is at least α/R_k: never degenerate.
                &[]
            } else {
                &[ErrorKind::Degenerate]
            };
            check_error(&error, kinds, &format!("step on {observation:?}"));
            assert!(
                snapshot(replay) == before,
                "a failed step changed the state"
            );
            assert!(command.iter().all(|u| u.is_nan()), "a failed step wrote");
            None
        }
    }
}

/// A weight so large (above 10^6) that a factor's power leaves every exponent range:
/// the likelihoods round to 0 or overflow, and a degenerate error is the right answer.
fn weight_beyond_exponents(model: &Model) -> bool {
    model.sensor_channels().iter().any(|c| c.weight > 1e6)
}

/// True when the plain transcription (`btr_testkit::reference`) cannot follow the model in
/// `f64`: a sensor whose weighted factors ((1 − α)(d + ε) + α/R_k)^weight (SPEC §6)
/// span more than about 250 decades between the density's peak (about 1/σ in
/// normalised units) and its floor α/R_k, or a noise scale so small that the peak
/// itself overflows.
fn beyond_plain_f64(model: &Model) -> bool {
    let p = model.params();
    model.sensor_channels().iter().any(|c| {
        let sigma = c.sigma.unwrap_or(1.0) * p.normalization.affine(c).0;
        let floor = p.alpha / p.normalization.range(c) + (1.0 - p.alpha) * p.obs_epsilon;
        let mut decades = sigma.log10().abs();
        if floor > 0.0 {
            decades += floor.log10().abs();
        }
        let span = c.weight * decades;
        sigma < 1e-100 || span.is_nan() || span > 250.0
    })
}

/// Everything observable of a replay's state.
#[derive(PartialEq)]
struct Snapshot {
    mass: Vec<f64>,
    cells: Vec<Vec<f64>>,
    p_end: u64,
    finished: bool,
    steps: u64,
}

fn snapshot(replay: &Replay) -> Snapshot {
    Snapshot {
        mass: replay.trajectory_probabilities().to_vec(),
        cells: (0..replay.demo_count())
            .map(|i| replay.cells(i).expect("in range").to_vec())
            .collect(),
        p_end: replay.end_probability().to_bits(),
        finished: replay.finished(),
        steps: replay.step_count(),
    }
}

/// The posterior is a distribution: finite, non-negative, summing to 1 within 1e-12,
/// per demonstration and over all cells.
fn check_state(replay: &Replay, what: &str) {
    let p = replay.trajectory_probabilities();
    assert!(
        p.iter().all(|q| q.is_finite() && *q >= 0.0),
        "{what}: p = {p:?}"
    );
    let sum: f64 = p.iter().sum();
    assert!((sum - 1.0).abs() <= 1e-12, "{what}: Σ p(I = i) = {sum:e}");
    let mut cells = 0.0;
    for i in 0..replay.demo_count() {
        let c = replay.cells(i).expect("in range");
        assert!(
            c.iter().all(|q| q.is_finite() && *q >= 0.0),
            "{what}: cells of {i}"
        );
        cells += c.iter().sum::<f64>();
    }
    assert!((cells - 1.0).abs() <= 1e-12, "{what}: Σ cells = {cells:e}");
    let p_end = replay.end_probability();
    assert!(
        (0.0..=1.0 + 1e-12).contains(&p_end),
        "{what}: p_end = {p_end}"
    );
}

/// The C entry point on the raw bytes: a status, a message on failure, no panic.
fn ffi_from_json(data: &[u8]) {
    use btr_capi::*;
    let mut model = std::ptr::null_mut();
    let status = unsafe { btr_model_from_json(data.as_ptr().cast(), data.len(), &mut model) };
    if status == BTR_OK {
        assert!(!model.is_null());
        unsafe { btr_model_free(model) };
    } else {
        assert!(status < 0 && status != BTR_ERROR_PANIC, "status {status}");
        assert!(model.is_null(), "a failed call wrote its output");
        let message = unsafe { std::ffi::CStr::from_ptr(btr_last_error()) };
        assert!(
            !message.to_bytes().is_empty(),
            "no message for status {status}"
        );
    }
}

// ------------------------------------------------------------------ CSV

/// CSV text as a demonstration of the channels `a`, `b`, `v` and as an observation log
/// of `a`, `b`; what loads is replayed.
pub fn demo_csv(data: &[u8]) {
    let limits = fuzz_limits();
    let model = fixed_model();
    let demo = csv::parse_demonstration(
        data,
        "fuzz.csv",
        &model.sensor_names(),
        &model.motor_names(),
        &limits,
    );
    let mut model = model.clone();
    match demo {
        Err(error) => check_error(
            &error,
            &[ErrorKind::Parse, ErrorKind::InvalidArgument],
            "demonstration CSV",
        ),
        Ok(demo) => {
            assert!(demo.samples() >= 2);
            assert!(demo.sensors.iter().all(|r| r.len() == 2));
            assert!(demo.motors.iter().all(|r| r.len() == 1));
            model
                .add_demo(demo)
                .unwrap_or_else(|e| panic!("a loaded demonstration is refused: {e}"));
        }
    }
    match csv::parse_observations(data, "fuzz.csv", &model.sensor_names(), &limits) {
        Err(error) => check_error(&error, &[ErrorKind::Parse], "observation log"),
        Ok(rows) => {
            assert!(rows.iter().all(|r| r.len() == 2));
            assert!(rows.iter().flatten().all(|z| z.is_finite() || z.is_nan()));
            if model.demo_count() > 0 {
                let mut replay = model.replay().expect("replay");
                for observation in rows.iter().take(64) {
                    checked_step(&mut replay, observation, &model);
                }
            }
        }
    }
}

// ------------------------------------------------------------------ steps

/// A number from the fuzzer: mapped into a field's useful range (`Unit`), or taken as
/// it is (`Raw`: any bit pattern, NaN and infinities included) to test validation.
#[derive(Clone, Copy, Debug)]
pub enum Num {
    /// Position in the field's range, 0 ..= 65535.
    Unit(u16),
    /// The value itself.
    Raw(f64),
}

impl<'a> Arbitrary<'a> for Num {
    /// Mostly `Unit` (1 in 16 is `Raw`), so that most models are valid.
    fn arbitrary(u: &mut arbitrary::Unstructured<'a>) -> arbitrary::Result<Self> {
        Ok(if u8::arbitrary(u)? < 240 {
            Num::Unit(u16::arbitrary(u)?)
        } else {
            Num::Raw(f64::arbitrary(u)?)
        })
    }
}

impl Num {
    fn unit(self) -> Option<f64> {
        match self {
            Num::Unit(u) => Some(u as f64 / 65535.0),
            Num::Raw(_) => None,
        }
    }

    /// `Unit` mapped linearly onto [lo, hi].
    fn linear(self, lo: f64, hi: f64) -> f64 {
        match self {
            Num::Unit(_) => lo + (hi - lo) * self.unit().unwrap(),
            Num::Raw(x) => x,
        }
    }

    /// `Unit` mapped onto [10^lo, 10^hi], evenly in the exponent.
    fn log(self, lo: f64, hi: f64) -> f64 {
        match self {
            Num::Unit(_) => 10f64.powf(lo + (hi - lo) * self.unit().unwrap()),
            Num::Raw(x) => x,
        }
    }
}

/// A sensor channel: range [min, min + width], noise scale relative to the width.
#[derive(Arbitrary, Clone, Debug)]
pub struct SensorSpec {
    /// Lower end.
    pub min: Num,
    /// Width of the range.
    pub width: Num,
    /// σ as a fraction of the width.
    pub sigma: Num,
    /// Likelihood exponent.
    pub weight: Num,
}

/// A motor channel: range [min, min + width].
#[derive(Arbitrary, Clone, Debug)]
pub struct MotorSpec {
    /// Lower end.
    pub min: Num,
    /// Width of the range.
    pub width: Num,
}

/// The SPEC §8 parameters.
#[derive(Arbitrary, Clone, Debug)]
pub struct ParamsSpec {
    /// θ_τ.
    pub theta_tau: Num,
    /// θ_I.
    pub theta_i: Num,
    /// α.
    pub alpha: Num,
    /// C_r = 1 + oversampling % 5.
    pub oversampling: u8,
    /// C_w.
    pub window_cut: Num,
    /// C_f = 1 + end_steps % 20.
    pub end_steps: u8,
    /// C_fp.
    pub end_probability: Num,
    /// ε, one of a few magnitudes (or raw).
    pub obs_epsilon: Num,
    /// `none` instead of `range`.
    pub raw_units: bool,
    /// Cauchy instead of Gaussian.
    pub cauchy: bool,
    /// `most_likely` instead of `mean`.
    pub most_likely: bool,
    /// 2 threads when 255, else 1.
    pub threads: u8,
}

/// One recorded sample: values for up to 4 sensors and 3 motors.
#[derive(Arbitrary, Clone, Debug)]
pub struct SampleSpec {
    /// Sensor values, `Unit` across the range and a tenth beyond each end.
    pub sensors: [Num; 4],
    /// Motor values, likewise.
    pub motors: [Num; 3],
}

/// One live reading.
#[derive(Clone, Copy, Debug)]
pub enum Reading {
    /// Across the range and as much again beyond each end.
    Unit(u16),
    /// Any value (NaN = missing, ±inf = an error).
    Raw(f64),
    /// Missing (NaN).
    Missing,
    /// Exactly at the lower end.
    AtMin,
    /// Exactly at the upper end.
    AtMax,
    /// ±1e300, far outside.
    Far(bool),
}

impl<'a> Arbitrary<'a> for Reading {
    /// Half `Unit`, the rest shared by the special readings.
    fn arbitrary(u: &mut arbitrary::Unstructured<'a>) -> arbitrary::Result<Self> {
        Ok(match u8::arbitrary(u)? {
            0..=127 => Reading::Unit(u16::arbitrary(u)?),
            128..=159 => Reading::Raw(f64::arbitrary(u)?),
            160..=191 => Reading::Missing,
            192..=207 => Reading::AtMin,
            208..=223 => Reading::AtMax,
            _ => Reading::Far(bool::arbitrary(u)?),
        })
    }
}

/// What to do at one step.
#[derive(Arbitrary, Clone, Debug)]
pub enum StepSpec {
    /// `step_into` with one reading per sensor.
    Step([Reading; 4]),
    /// The four stages one by one, compared with `step_into` on a copy.
    Staged([Reading; 4]),
    /// `reset`.
    Reset,
}

/// A small model and the steps to take on it.
#[derive(Arbitrary, Clone, Debug)]
pub struct StepInput {
    /// Sensor channels (1 to 4 are used).
    pub sensors: Vec<SensorSpec>,
    /// Motor channels (1 to 3 are used).
    pub motors: Vec<MotorSpec>,
    /// Parameters.
    pub params: ParamsSpec,
    /// Demonstrations (up to 4, of up to 40 samples).
    pub demos: Vec<Vec<SampleSpec>>,
    /// Steps (up to 64).
    pub steps: Vec<StepSpec>,
}

const DEFAULT_SENSOR: SensorSpec = SensorSpec {
    min: Num::Unit(32768),
    width: Num::Unit(32768),
    sigma: Num::Unit(32768),
    weight: Num::Unit(21845),
};
const DEFAULT_MOTOR: MotorSpec = MotorSpec {
    min: Num::Unit(32768),
    width: Num::Unit(32768),
};

impl StepInput {
    fn channels(&self) -> Vec<Channel> {
        let sensors = if self.sensors.is_empty() {
            std::slice::from_ref(&DEFAULT_SENSOR)
        } else {
            &self.sensors[..self.sensors.len().min(4)]
        };
        let motors = if self.motors.is_empty() {
            std::slice::from_ref(&DEFAULT_MOTOR)
        } else {
            &self.motors[..self.motors.len().min(3)]
        };
        let mut channels = Vec::new();
        for (k, s) in sensors.iter().enumerate() {
            let min = s.min.linear(-100.0, 100.0);
            let width = s.width.log(-3.0, 2.0);
            let sigma = match s.sigma {
                Num::Unit(_) => width * s.sigma.log(-3.0, 0.5),
                Num::Raw(x) => x,
            };
            channels.push(
                Channel::sensor(&format!("s{k}"), min, min + width, sigma)
                    .with_weight(s.weight.linear(0.0, 3.0)),
            );
        }
        for (m, spec) in motors.iter().enumerate() {
            let min = spec.min.linear(-100.0, 100.0);
            channels.push(Channel::motor(
                &format!("m{m}"),
                min,
                min + spec.width.log(-3.0, 2.0),
            ));
        }
        channels
    }

    fn params(&self) -> Params {
        let p = &self.params;
        Params {
            theta_tau: p.theta_tau.log(-2.0, 0.3),
            theta_i: match p.theta_i {
                Num::Unit(_) => p.theta_i.unit().unwrap().powi(4),
                Num::Raw(x) => x,
            },
            alpha: match p.alpha {
                Num::Unit(_) => p.alpha.unit().unwrap().powi(2),
                Num::Raw(x) => x,
            },
            oversampling: 1 + p.oversampling as usize % 5,
            window_cut: p.window_cut.linear(0.001, 0.5),
            end_steps: 1 + p.end_steps as usize % 20,
            end_probability: p.end_probability.linear(0.01, 1.0),
            obs_epsilon: match p.obs_epsilon {
                Num::Unit(u) => [0.0, 1e-300, 1e-150, 1e-50, 1e-10][u as usize % 5],
                Num::Raw(x) => x,
            },
            normalization: if p.raw_units {
                Normalization::None
            } else {
                Normalization::Range
            },
            observation_model: if p.cauchy {
                ObservationModel::Cauchy
            } else {
                ObservationModel::Gaussian
            },
            command_mode: if p.most_likely {
                CommandMode::MostLikely
            } else {
                CommandMode::Mean
            },
            threads: if p.threads == 255 { 2 } else { 1 },
            // the lost detector's rows (SPEC §16) change no command: their defaults
            ..Params::default()
        }
    }
}

/// A value across [min, max] and `beyond` times its width past each end.
fn spread(value: Num, c: &Channel, beyond: f64) -> f64 {
    let w = c.max - c.min;
    value.linear(c.min - beyond * w, c.max + beyond * w)
}

fn reading(r: Reading, c: &Channel) -> f64 {
    match r {
        Reading::Unit(u) => spread(Num::Unit(u), c, 1.0),
        Reading::Raw(x) => x,
        Reading::Missing => f64::NAN,
        Reading::AtMin => c.min,
        Reading::AtMax => c.max,
        Reading::Far(up) => {
            if up {
                1e300
            } else {
                -1e300
            }
        }
    }
}

/// [`step`] on the input that `data` decodes to, as the fuzz target decodes it
/// (`arbitrary_take_rest`); bytes that decode to nothing are skipped.
pub fn step_bytes(data: &[u8]) {
    if let Ok(input) = StepInput::arbitrary_take_rest(arbitrary::Unstructured::new(data)) {
        step(&input);
    }
}

/// The model `input` describes, with the demonstrations the model accepts (a refused
/// one must leave it unchanged); `None` if the channels or parameters are refused.
pub fn model_of(input: &StepInput) -> Option<Model> {
    let mut model = match Model::new(input.channels(), input.params()) {
        Ok(model) => model,
        Err(error) => {
            check_error(&error, &[ErrorKind::InvalidArgument], "model");
            return None;
        }
    };
    let sensors: Vec<Channel> = model.sensor_channels().into_iter().cloned().collect();
    let motors: Vec<Channel> = model.motor_channels().into_iter().cloned().collect();
    let rows = |channels: &[Channel], values: &[Num]| -> Vec<f64> {
        channels
            .iter()
            .zip(values)
            .map(|(c, &v)| spread(v, c, 0.1))
            .collect()
    };
    for samples in input.demos.iter().take(4) {
        let samples = &samples[..samples.len().min(40)];
        let demo = Demonstration::new(
            samples.iter().map(|s| rows(&sensors, &s.sensors)).collect(),
            samples.iter().map(|s| rows(&motors, &s.motors)).collect(),
        );
        let count = model.demo_count();
        if let Err(error) = model.add_demo(demo) {
            check_error(
                &error,
                &[ErrorKind::InvalidArgument, ErrorKind::SizeMismatch],
                "demonstration",
            );
            assert_eq!(
                model.demo_count(),
                count,
                "a refused demonstration was added"
            );
        }
    }
    Some(model)
}

/// The observation `readings` describe for `model`'s sensors.
pub fn observation_of(model: &Model, readings: &[Reading; 4]) -> Vec<f64> {
    model
        .sensor_channels()
        .into_iter()
        .zip(readings)
        .map(|(c, &r)| reading(r, c))
        .collect()
}

/// Replay steps on a small model built from `input`: every promise of a step is
/// checked at every step, the staged API against `step_into`, and where the plain
/// transcription is exact enough, every result against it.
pub fn step(input: &StepInput) {
    let Some(model) = model_of(input) else { return };
    let mut replay = match model.replay() {
        Ok(replay) => replay,
        Err(error) => {
            assert_eq!(model.demo_count(), 0, "no replay: {error}");
            check_error(&error, &[ErrorKind::NoDemonstrations], "replay");
            return;
        }
    };
    check_state(&replay, "initial state");
    let mut baseline =
        exact_enough(&model).then(|| ReferenceReplay::new(&model).expect("baseline"));
    for (t, spec) in input.steps.iter().take(64).enumerate() {
        let observation = |r: &[Reading; 4]| observation_of(&model, r);
        match spec {
            StepSpec::Reset => {
                replay.reset();
                check_state(&replay, "after reset");
                assert_eq!(replay.step_count(), 0);
                if let Some(b) = baseline.as_mut() {
                    *b = ReferenceReplay::new(&model).expect("baseline");
                }
            }
            StepSpec::Step(r) => {
                let z = observation(r);
                let command = checked_step(&mut replay, &z, &model);
                compare_with_baseline(&mut baseline, &replay, &z, command.as_deref(), t);
            }
            StepSpec::Staged(r) => {
                let z = observation(r);
                let mut staged = replay.clone();
                let command = checked_step(&mut replay, &z, &model);
                compare_stages(&mut staged, &replay, &z, command.as_deref());
                compare_with_baseline(&mut baseline, &replay, &z, command.as_deref(), t);
            }
        }
    }
}

/// |got − want| ≤ 1e-9 + 1e-6·|want| (SPEC §12), `scale` for values in raw units.
fn close(got: f64, want: f64, scale: f64) -> bool {
    (got - want).abs() <= 1e-9 * scale + 1e-6 * want.abs()
}

/// `observe`, `end_test`, `command_into` and `predict` on `staged` give what
/// `step_into` gave on `stepped` (from the same state).
fn compare_stages(staged: &mut Replay, stepped: &Replay, z: &[f64], command: Option<&[f64]>) {
    let observed = staged.observe(z);
    let Some(command) = command else {
        assert!(observed.is_err(), "observe succeeded where step failed");
        return;
    };
    observed.unwrap_or_else(|e| panic!("observe failed where step succeeded: {e}"));
    let status = staged.end_test();
    assert!(
        close(status.p_end, stepped.end_probability(), 1.0),
        "p_end {} staged, {} stepped",
        status.p_end,
        stepped.end_probability()
    );
    let mut staged_command = vec![0.0; command.len()];
    staged.command_into(&mut staged_command).expect("sizes");
    for (m, (a, b)) in staged_command.iter().zip(command).enumerate() {
        assert!(
            close(*a, *b, b.abs().max(1.0)),
            "command[{m}] {a} staged, {b} stepped"
        );
    }
    staged.predict();
    for i in 0..stepped.demo_count() {
        let (a, b) = (staged.cells(i).unwrap(), stepped.cells(i).unwrap());
        for (c, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                close(*x, *y, 1.0),
                "cell ({i}, {c}): {x} staged, {y} stepped"
            );
        }
    }
}

/// Models on which the plain transcription keeps its products inside the range of
/// `f64`: α ≥ 1e-3 bounds every factor below, ε ≤ 1 and weights ≤ 2 above,
/// normalised units, the `mean` command (the only one it computes); and no recorded
/// segment shorter than 1e-6 σ without being empty: SPEC §6's erf difference over
/// such a segment cancels, and the two implementations (one in raw units, one in
/// normalised units) round it differently (see the report of `near_degenerate`).
fn exact_enough(model: &Model) -> bool {
    let p = model.params();
    !beyond_plain_f64(model)
        && !near_degenerate(model)
        && p.alpha >= 1e-3
        && p.obs_epsilon <= 1.0
        && p.command_mode == CommandMode::Mean
        && p.normalization == Normalization::Range
        && model.sensor_channels().iter().all(|c| c.weight <= 2.0)
}

/// True when some recorded segment (two consecutive samples of one sensor) is
/// shorter than 1e-6 σ but not empty.
fn near_degenerate(model: &Model) -> bool {
    let sensors = model.sensor_channels();
    (0..model.demo_count()).any(|i| {
        let demo = model.demonstration(i).expect("in range");
        demo.sensors.windows(2).any(|pair| {
            sensors.iter().enumerate().any(|(k, c)| {
                let d = (pair[1][k] - pair[0][k]).abs();
                d > 0.0 && d < 1e-6 * c.sigma.unwrap_or(1.0)
            })
        })
    })
}

fn compare_with_baseline(
    baseline: &mut Option<ReferenceReplay>,
    replay: &Replay,
    z: &[f64],
    command: Option<&[f64]>,
    t: usize,
) {
    let Some(b) = baseline.as_mut() else { return };
    let Some(command) = command else {
        // The tracker refused the observation (±inf): so does the SPEC; the baseline does
        // not check its input, so it is not stepped either.
        assert!(z.iter().any(|v| v.is_infinite()), "step {t} failed");
        return;
    };
    let (want, p_end) = b
        .step(z)
        .unwrap_or_else(|e| panic!("baseline step {t}: {e}"));
    assert!(
        close(replay.end_probability(), p_end, 1.0),
        "step {t}: p_end {} vs baseline {p_end}",
        replay.end_probability()
    );
    for (m, (got, want)) in command.iter().zip(&want).enumerate() {
        assert!(
            close(*got, *want, want.abs().max(1.0)),
            "step {t}: command[{m}] {got} vs baseline {want}"
        );
    }
    let p = b.trajectory_probabilities();
    for (i, (got, want)) in replay.trajectory_probabilities().iter().zip(&p).enumerate() {
        assert!(
            close(*got, *want, 1.0),
            "step {t}: p[{i}] {got} vs baseline {want}"
        );
    }
}

// ------------------------------------------------------------------ set_param, then replay

/// One parameter change: which parameter, how its value is drawn, the raw value.
#[derive(Arbitrary, Clone, Copy, Debug)]
pub struct ParamChange {
    pub name: u8,
    pub shape: u8,
    pub raw: f64,
}

/// A model of `samples` samples (in up to 3 demonstrations), parameters changed through
/// the C ABI, then a replay.
#[derive(Arbitrary, Clone, Debug)]
pub struct ParamInput {
    pub samples: u16,
    pub demos: u8,
    pub changes: Vec<ParamChange>,
}

/// The parameters a change may name: the numeric rows of the parameter table
/// (`btr::params::PARAMETERS`), in its order, but `threads`, each of whose values would
/// start that many real threads per input and none of which changes a result (the
/// thread tests cover it).
pub fn numeric_params() -> &'static [&'static str] {
    static NAMES: OnceLock<Vec<&'static str>> = OnceLock::new();
    NAMES.get_or_init(|| {
        assert!(
            btr::params::parameter("threads").is_ok(),
            "the table has threads"
        );
        PARAMETERS
            .iter()
            .filter(|p| !matches!(p.domain, Domain::Choice { .. }) && p.name != "threads")
            .map(|p| p.name)
            .collect()
    })
}

/// The [`ParamChange::name`] that picks the numeric parameter `name`.
pub fn param_change_name(name: &str) -> u8 {
    let index = numeric_params().iter().position(|&n| n == name);
    index.unwrap_or_else(|| panic!("{name} is not a numeric parameter")) as u8
}

impl ParamChange {
    /// The value to set: the raw number, a whole number, a power of ten or of two.
    pub fn value(self) -> f64 {
        let r = self.raw;
        match self.shape % 4 {
            0 => r,
            1 => (r.abs() % 16_777_216.0).floor(),
            2 => 10f64.powi((r.abs() % 48.0) as i32 - 24),
            _ => 2f64.powi((r.abs() % 70.0) as i32),
        }
    }
}

/// [`set_param_then_replay`] on the input `data` decodes to.
pub fn set_param_replay_bytes(data: &[u8]) {
    if let Ok(input) = ParamInput::arbitrary_take_rest(arbitrary::Unstructured::new(data)) {
        set_param_then_replay(&input);
    }
}

/// `btr_model_set_param` accepts any valid value (the model has no replay yet), but
/// `btr_replay_new` then answers with a replay within the default caps, or a clean
/// error without writing `out`: never an abort for memory, never a panic. A replay
/// made steps once, and a failed step allocates nothing is checked in tests/alloc.rs.
pub fn set_param_then_replay(input: &ParamInput) {
    use btr_capi::*;
    let samples = (input.samples as usize % 400).max(2);
    let demos = (input.demos as usize % 3) + 1;
    let channels = [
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
    let mut model = std::ptr::null_mut();
    assert_eq!(
        unsafe { btr_model_new(channels.as_ptr(), 2, &mut model) },
        BTR_OK
    );
    let sensors: Vec<f64> = (0..samples).map(|t| t as f64 / samples as f64).collect();
    let motors: Vec<f64> = (0..samples)
        .map(|t| 1.0 - t as f64 / samples as f64)
        .collect();
    for _ in 0..demos {
        let status =
            unsafe { btr_model_add_demo(model, sensors.as_ptr(), motors.as_ptr(), samples) };
        assert_eq!(status, BTR_OK);
    }
    for change in input.changes.iter().take(8) {
        let names = numeric_params();
        let name = names[change.name as usize % names.len()];
        let name = std::ffi::CString::new(name).unwrap();
        let status = unsafe { btr_model_set_param(model, name.as_ptr(), change.value()) };
        assert!(
            status == BTR_OK || status == BTR_ERROR_INVALID_ARGUMENT,
            "set_param status {status}"
        );
    }
    let sentinel = std::ptr::NonNull::<btr_replay>::dangling().as_ptr();
    let mut replay = sentinel;
    let status = unsafe { btr_replay_new(model, &mut replay) };
    if status == BTR_OK {
        assert!(!replay.is_null() && replay != sentinel);
        let limits = Limits::default();
        let mut oversampling = 0.0;
        let status =
            unsafe { btr_model_get_param(model, c"oversampling".as_ptr(), &mut oversampling) };
        assert_eq!(status, BTR_OK);
        let cells = samples * demos * oversampling as usize;
        assert!(cells <= limits.max_latent_cells, "{cells} cells made");
        let (observation, mut command) = ([0.5], [0.0]);
        let status =
            unsafe { btr_replay_step(replay, observation.as_ptr(), 1, command.as_mut_ptr(), 1) };
        assert!(
            status >= 0 || status == BTR_ERROR_DEGENERATE,
            "step status {status}"
        );
        unsafe { btr_replay_free(replay) };
    } else {
        assert!(
            status < 0 && status != BTR_ERROR_PANIC,
            "replay_new status {status}"
        );
        assert_eq!(replay, sentinel, "a failed btr_replay_new wrote its output");
        let message = unsafe { std::ffi::CStr::from_ptr(btr_last_error()) };
        assert!(
            !message.to_bytes().is_empty(),
            "no message for status {status}"
        );
    }
    unsafe { btr_model_free(model) };
}
