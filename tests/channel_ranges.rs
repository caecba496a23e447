//! SPEC §2, §6: a channel's range is one the normalisation can use. A range whose width
//! max − min overflows (±1.7e308, a "no limit" value), or whose normalised scale or σ
//! leaves the normal numbers, is refused with the reason, by the loaders, by `btr
//! check` and in code; every range accepted keeps its sensor a sensor: two
//! demonstrations told apart by it alone are told apart at replay, under range
//! normalisation always, under none when its densities stand above `obs_epsilon`
//! (which `btr check` warns of otherwise).

use btr::{Channel, Demonstration, ErrorKind, Model, Normalization, Params};
use proptest::prelude::*;
use serde_json::json;

fn model(sensor: Channel, normalization: Normalization) -> btr::Result<Model> {
    let params = Params {
        normalization,
        theta_i: 0.0,
        ..Params::default()
    };
    Model::new(vec![sensor, Channel::motor("v", -1.0, 1.0)], params)
}

/// p(A) after observing `value`, demonstration A recorded at `a` and B at `b`.
fn p_first(sensor: &Channel, normalization: Normalization, a: f64, b: f64, value: f64) -> f64 {
    let mut model = model(sensor.clone(), normalization).unwrap();
    let rows = |x: f64| vec![vec![x]; 4];
    model
        .add_demo(Demonstration::new(rows(a), vec![vec![0.5]; 4]))
        .unwrap();
    model
        .add_demo(Demonstration::new(rows(b), vec![vec![-0.5]; 4]))
        .unwrap();
    let mut replay = model.replay().unwrap();
    replay.step(&[value]).unwrap();
    let p = replay.trajectory_probabilities();
    assert!(p.iter().all(|x| x.is_finite()), "{p:?}");
    assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{p:?}");
    p[0]
}

#[test]
fn a_width_that_overflows_is_refused_by_the_loader_and_by_check() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demos.json");
    for (min, max) in [(-1.7e308, 1.7e308), (-f64::MAX, f64::MAX), (-1e308, 9e307)] {
        let set = json!({"channels": [
            {"name": "range", "kind": "sensor", "min": min, "max": max, "sigma": 0.1},
            {"name": "v", "kind": "motor", "min": -1, "max": 1}], "demos": []});
        std::fs::write(&path, set.to_string()).unwrap();
        let error = Model::from_file(&path).unwrap_err();
        assert_eq!(error.kind(), ErrorKind::InvalidArgument, "{error}");
        for part in [
            "demos.json",
            "channels[0]",
            "'range'",
            "too wide",
            "max − min = inf",
        ] {
            assert!(error.message().contains(part), "no '{part}': {error}");
        }
        let checked = btr::model::check_file(&path).unwrap();
        assert!(checked.model.is_none());
        assert_eq!(checked.problems.len(), 1, "{:?}", checked.problems);
        assert!(checked.problems[0].message().contains("too wide"));
    }
}

#[test]
fn a_motor_range_is_held_to_the_same_rule() {
    let error = Channel::motor("v", -1.7e308, 1.7e308)
        .validate()
        .unwrap_err();
    assert!(error.message().contains("too wide"), "{error}");
}

/// A number of magnitude 10^e (e from −320 to 308), of either sign.
fn magnitude() -> impl Strategy<Value = f64> {
    (-320i32..=308, 1.0f64..10.0, any::<bool>()).prop_map(|(e, m, negative)| {
        let x = m * 10f64.powi(e);
        if negative {
            -x
        } else {
            x
        }
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// Every range with min < max, both finite, and σ > 0 finite: refused exactly when
    /// the width or the normalised scale or σ is not a normal finite number, and then
    /// with the reason; accepted, the sensor tells two demonstrations apart.
    #[test]
    fn every_range_is_refused_with_its_reason_or_keeps_the_sensor_counting(
        a in magnitude(),
        b in magnitude(),
        sigma_fraction in -330i32..=10,
    ) {
        prop_assume!(a != b && a.is_finite() && b.is_finite());
        let (min, max) = if a < b { (a, b) } else { (b, a) };
        let width = max - min;
        let sigma = (width * 10f64.powi(sigma_fraction)).min(f64::MAX);
        prop_assume!(sigma.is_finite() && sigma > 0.0);
        let sensor = Channel::sensor("s", min, max, sigma);
        let scale = 2.0 / width;
        let usable = width.is_finite()
            && scale.is_normal()
            && sigma.is_normal()
            && (sigma * scale).is_normal();
        match sensor.validate() {
            Err(error) => {
                prop_assert!(!usable, "refused: {error}");
                prop_assert_eq!(error.kind(), ErrorKind::InvalidArgument);
                let message = error.message();
                prop_assert!(
                    message.contains("too wide") || message.contains("sigma"),
                    "{}", message
                );
                prop_assert!(model(sensor.clone(), Normalization::Range).is_err());
            }
            Ok(()) => {
                prop_assert!(usable, "accepted min {min:e} max {max:e} sigma {sigma:e}");
                // σ well below the range: the two ends are told apart, under each
                // normalisation whose densities (at most 1/(σ√2π) in its units) stand
                // above obs_epsilon (`btr check` warns of those that do not).
                if sigma_fraction <= -2 {
                    let (lo, hi) = (min + 0.05 * width, max - 0.05 * width);
                    prop_assume!(lo < hi);
                    let epsilon = Params::default().obs_epsilon;
                    for normalization in [Normalization::Range, Normalization::None] {
                        let sigma_n = sigma * normalization.affine(&sensor).0;
                        let peak = 1.0 / (sigma_n * (2.0 * std::f64::consts::PI).sqrt());
                        if peak < 1e6 * epsilon {
                            continue;
                        }
                        let p_lo = p_first(&sensor, normalization, lo, hi, lo);
                        let p_hi = p_first(&sensor, normalization, lo, hi, hi);
                        prop_assert!(p_lo > 0.5 && p_hi < 0.5,
                            "{normalization:?}: p(A | lo) = {p_lo}, p(A | hi) = {p_hi}");
                    }
                }
            }
        }
    }
}
