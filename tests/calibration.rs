//! The lost detector's calibration (SPEC §17) through the Rust API: on generated demo
//! sets, the threshold is SPEC §17 read plainly (each fold a model of the other
//! demonstrations built afresh, replaying the held-out one's rows with its own detector;
//! the rules applied as written); the same for every thread count; a demonstration that
//! is the only one of its kind is left out; a set that cannot be calibrated is refused.

use btr::calibration::{self, Rule};
use btr::{Channel, Demonstration, ErrorKind, Model, Params};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn config(cases: u32, seed: u64) -> ProptestConfig {
    let mut config = ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        config.rng_seed = RngSeed::Fixed(seed);
    }
    config
}

fn channels() -> Vec<Channel> {
    weighted_channels(1.0)
}

/// The channels, sensor b weighing `weight_b`.
fn weighted_channels(weight_b: f64) -> Vec<Channel> {
    let mut b = Channel::sensor("b", 0.0, 1.0, 0.15);
    b.weight = weight_b;
    vec![
        Channel::sensor("a", 0.0, 1.0, 0.08),
        b,
        Channel::motor("v", -1.0, 1.0),
    ]
}

/// A demonstration: two sensors drifting at their own rates from their own starts.
fn demo(start: (f64, f64), rate: (f64, f64), samples: usize) -> Demonstration {
    let sensors: Vec<Vec<f64>> = (0..samples)
        .map(|t| {
            let t = t as f64;
            vec![
                (start.0 + rate.0 * t).clamp(0.0, 1.0),
                (start.1 + rate.1 * t).clamp(0.0, 1.0),
            ]
        })
        .collect();
    let motors = sensors.iter().map(|r| vec![r[0] - r[1]]).collect();
    Demonstration::new(sensors, motors)
}

/// One demonstration of [`demo`]: its start, its rates and its samples.
type Shape = ((f64, f64), (f64, f64), usize);

/// What a demo set is made of: the demonstrations and the detector's parameters.
#[derive(Clone, Debug)]
struct Case {
    demos: Vec<Shape>,
    window: usize,
    level: f64,
    hysteresis: f64,
    /// `lost_margin`, nats per unit of sensor weight.
    margin: f64,
    /// Sensor b's weight (a's is 1).
    weight_b: f64,
}

impl Case {
    fn params(&self) -> Params {
        Params {
            lost_window: self.window,
            lost_level: self.level,
            lost_hysteresis: self.hysteresis,
            lost_margin: self.margin,
            ..Params::default()
        }
    }

    fn model_of(&self, which: impl Iterator<Item = usize>) -> Model {
        let mut model = Model::new(weighted_channels(self.weight_b), self.params()).unwrap();
        for i in which {
            let (start, rate, samples) = self.demos[i];
            model.add_demo(demo(start, rate, samples)).unwrap();
        }
        model
    }
}

fn case() -> impl Strategy<Value = Case> {
    let one = (
        (0.0..0.4f64, 0.0..0.4f64),
        (0.0..0.05f64, -0.01..0.03f64),
        2usize..24,
    );
    (
        proptest::collection::vec(one, 2..9),
        1usize..6,
        prop_oneof![Just(0.01), Just(0.1), Just(0.25), Just(0.5)],
        prop_oneof![Just(0.0), Just(1.0), Just(2.5)],
        prop_oneof![Just(0.0), Just(1.5), 0.0..4.0f64],
        prop_oneof![Just(1.0), Just(0.5), Just(0.0)],
    )
        .prop_map(
            |(demos, window, level, hysteresis, margin, weight_b)| Case {
                demos,
                window,
                level,
                hysteresis,
                margin,
                weight_b,
            },
        )
}

/// Fold d read plainly: a model of the others, built afresh, replays d's rows; a step
/// matching no state is taken as a time update (SPEC §14.1). The largest statistic over
/// the steps whose window is full.
fn plain_fold(case: &Case, d: usize) -> Option<f64> {
    let n = case.demos.len();
    let others = case.model_of((0..n).filter(|&i| i != d));
    let mut replay = others.replay().unwrap();
    let (start, rate, samples) = case.demos[d];
    let rows = demo(start, rate, samples).sensors;
    let mut highest: Option<f64> = None;
    for row in &rows {
        match replay.step(row) {
            Ok(_) => {}
            Err(e) if e.kind() == ErrorKind::Degenerate => {
                replay.step(&[f64::NAN, f64::NAN]).unwrap();
                continue;
            }
            Err(e) => panic!("{e}"),
        }
        if replay.lost_window_full() {
            let s = replay.lost_statistic();
            highest = Some(highest.map_or(s, |h: f64| h.max(s)));
        }
    }
    highest
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// SPEC §17 steps 2 and 3, read plainly, on the folds' maxima.
fn plain_threshold(maxima: &[Option<f64>], level: f64, hysteresis: f64) -> Option<(f64, bool)> {
    let m: Vec<f64> = maxima.iter().flatten().copied().collect();
    if m.len() < 2 {
        return None;
    }
    let mid = median(&m);
    let mad = median(&m.iter().map(|x| (x - mid).abs()).collect::<Vec<_>>());
    let mut kept: Vec<f64> = m
        .into_iter()
        .filter(|&x| !(mad > 0.0 && x - mid > 5.0 * mad))
        .collect();
    kept.sort_by(f64::total_cmp);
    let k = kept.len();
    // the smallest rank r with r ≥ (K + 1)(1 − β), counted up
    let mut rank = 1;
    while (rank as f64) < (k + 1) as f64 * (1.0 - level) - 1e-9 {
        rank += 1;
    }
    if rank <= k {
        return Some((kept[rank - 1], true));
    }
    let mean = kept.iter().sum::<f64>() / k as f64;
    let var = kept.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (k - 1) as f64;
    let b = var.sqrt() * 6f64.sqrt() / std::f64::consts::PI;
    let mu = mean - 0.577_215_664_901_532_9 * b;
    let q = mu - b * (-(1.0 - level).ln()).ln();
    Some((q.max(kept[k - 1] + hysteresis), false))
}

proptest! {
    #![proptest_config(config(150, 0x6361_6c69))]

    /// The calibration is SPEC §17 read plainly, and the same on 1 and 3 threads.
    #[test]
    fn the_threshold_is_the_plain_reading(case in case()) {
        let model = case.model_of(0..case.demos.len());
        let plain: Vec<Option<f64>> = (0..case.demos.len()).map(|d| plain_fold(&case, d)).collect();
        // step 3: the folds' level plus lost_margin for each unit of sensor weight (1 + b's)
        let allowance = case.margin * (1.0 + case.weight_b);
        let want = plain_threshold(&plain, case.level, case.hysteresis)
            .map(|(level, conformal)| (level + allowance, conformal));
        match calibration::calibrate(&model, 1) {
            Ok(found) => {
                let (h, conformal) = want.expect("the plain reading calibrates too");
                for (f, p) in found.folds.iter().zip(&plain) {
                    prop_assert_eq!(f.maximum.map(f64::to_bits), p.map(f64::to_bits), "fold {}", f.demo);
                }
                prop_assert!((found.threshold - h).abs() <= 1e-12 * h.abs().max(1.0),
                    "threshold {} vs {}", found.threshold, h);
                prop_assert_eq!(matches!(found.rule, Rule::Conformal { .. }), conformal);
                prop_assert_eq!(found.level, case.level);
                prop_assert_eq!(found.margin, case.margin);
                prop_assert!((found.allowance - allowance).abs() <= 1e-12);
                prop_assert_eq!(found.threshold, found.fold_level + found.allowance);
                prop_assert!(found.threshold.is_finite());
                let again = calibration::calibrate(&model, 3).unwrap();
                prop_assert_eq!(&again, &found);
                let mut calibrated = model.clone();
                found.apply(&mut calibrated).unwrap();
                prop_assert_eq!(calibrated.params().lost_threshold, Some(found.threshold));
                prop_assert_eq!(calibrated.params().lost_margin, case.margin);
            }
            Err(e) => {
                prop_assert!(want.is_none(), "refused ({e}) where the plain reading calibrates");
                prop_assert_eq!(e.kind(), ErrorKind::NoDemonstrations);
                prop_assert!(e.to_string().contains("window"), "{}", e);
            }
        }
    }
}

/// Twelve demonstrations of one kind and one of another: the other's fold is far above
/// the rest, reported singular and left out, so the threshold is the others'.
#[test]
fn the_only_one_of_its_kind_is_left_out() {
    let case = Case {
        demos: (0..12)
            .map(|k| ((0.1 + 0.004 * k as f64, 0.2), (0.02, 0.01), 30))
            .chain(std::iter::once(((0.9, 0.9), (-0.02, -0.02), 30)))
            .collect(),
        window: 3,
        level: 0.1,
        hysteresis: 1.0,
        margin: 0.0,
        weight_b: 1.0,
    };
    let model = case.model_of(0..13);
    let found = calibration::calibrate(&model, 0).unwrap();
    assert_eq!(found.singular(), vec![12]);
    assert_eq!(found.kept, 12);
    let odd = found.folds[12].maximum.unwrap();
    assert!(odd > found.threshold + 1.0, "{odd} vs {}", found.threshold);
    // 12 folds at β = 0.1: rank ⌈13 · 0.9⌉ = 12, the largest of the twelve
    assert_eq!(found.rule, Rule::Conformal { rank: 12 });
    let largest = found.folds[..12]
        .iter()
        .filter_map(|f| f.maximum)
        .fold(f64::MIN, f64::max);
    assert_eq!(found.threshold, largest);
}

/// A margin (or hysteresis) so large that the threshold is not finite is refused, naming
/// it, and the model keeps its parameters: a calibration never writes "no threshold".
#[test]
fn a_threshold_that_is_not_finite_is_refused() {
    let case = |margin: f64, hysteresis: f64| Case {
        demos: (0..4)
            .map(|k| ((0.1 + 0.01 * k as f64, 0.2), (0.02, 0.01), 20))
            .collect(),
        window: 3,
        level: 0.01,
        hysteresis,
        margin,
        weight_b: 1.0,
    };
    for (margin, hysteresis) in [
        (1e308, 1.0),
        (f64::MAX, 0.0),
        (1e308, 1e308),
        (0.0, f64::MAX),
    ] {
        let model = case(margin, hysteresis).model_of(0..4);
        let before = model.params().clone();
        match calibration::calibrate(&model, 1) {
            Ok(found) => assert!(
                found.threshold.is_finite(),
                "{margin}, {hysteresis}: {found:?}"
            ),
            Err(e) => {
                assert_eq!(e.kind(), ErrorKind::InvalidArgument, "{e}");
                assert!(e.to_string().contains("not a finite number"), "{e}");
            }
        }
        assert_eq!(model.params(), &before);
    }
    // the first is certainly refused: 1e308 × 2 sensors overflows
    let e = calibration::calibrate(&case(1e308, 1.0).model_of(0..4), 1).unwrap_err();
    assert!(e.to_string().contains("lost_margin"), "{e}");
}

#[test]
fn too_few_demonstrations_or_too_short_are_refused() {
    let mut one = Model::new(channels(), Params::default()).unwrap();
    one.add_demo(demo((0.1, 0.1), (0.01, 0.01), 20)).unwrap();
    let e = calibration::calibrate(&one, 1).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NoDemonstrations);
    assert!(e.to_string().contains("at least 2 demonstrations"), "{e}");
    let mut short = Model::new(
        channels(),
        Params {
            lost_window: 10,
            ..Params::default()
        },
    )
    .unwrap();
    for k in 0..3 {
        short
            .add_demo(demo((0.1, 0.1 * k as f64), (0.01, 0.01), 9))
            .unwrap();
    }
    let e = calibration::calibrate(&short, 1).unwrap_err();
    assert!(e.to_string().contains("0 of the 3"), "{e}");
    let e = calibration::calibrate(&short, 257).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InvalidArgument);
}
