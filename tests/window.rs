//! SPEC §4, the time window: its construction and cut, and the prediction step that
//! moves mass forward with it; checked through the public API against straightforward
//! computations written here.

mod common;

use btr::{Params, TimeWindow};
use common::fixtures::{close, recorded, three_demo_model};
use std::f64::consts::PI;

/// SPEC §4, written out directly.
fn spec_window(theta: f64, cr: usize, cut: f64) -> Vec<f64> {
    let f = |x: f64| {
        (-(x.ln() * x.ln()) / (2.0 * theta * theta)).exp() / (x * theta * (2.0 * PI).sqrt())
    };
    let mode = f((-theta * theta).exp());
    let mut w = vec![0.0];
    for j in 1..=cr {
        w.push(f(j as f64 / cr as f64));
    }
    while *w.last().unwrap() > cut * mode {
        w.push(f(w.len() as f64 / cr as f64));
    }
    let sum: f64 = w.iter().sum();
    w.iter().map(|v| v / sum).collect()
}

#[test]
fn window_matches_spec_construction() {
    for (theta, cr, cut) in [
        (0.3, 3, 0.02),
        (0.05, 4, 0.02),
        (0.5, 1, 0.02),
        (1.0, 2, 0.1),
        (0.3, 3, 0.5),
        (0.3, 6, 0.001),
        (3.0, 4, 0.02),
    ] {
        let what = format!("theta_tau {theta}, oversampling {cr}, window_cut {cut}");
        let got = TimeWindow::new(theta, cr, cut).unwrap();
        let want = spec_window(theta, cr, cut);
        assert_eq!(got.len(), want.len(), "{what}: W");
        assert_eq!(got.weights()[0], 0.0, "{what}: w[0]");
        for (j, (g, w)) in got.weights().iter().zip(&want).enumerate() {
            assert!(close(*g, *w, 1e-13), "{what}: w[{j}] = {g}, want {w}");
        }
        assert!(
            (got.weights().iter().sum::<f64>() - 1.0).abs() < 1e-14,
            "{what}: sum"
        );
    }
}

#[test]
fn window_cut_keeps_the_first_value_at_or_below_the_cut() {
    let f = |x: f64, theta: f64| {
        (-(x.ln() * x.ln()) / (2.0 * theta * theta)).exp() / (x * theta * (2.0 * PI).sqrt())
    };
    for (theta, cr, cut) in [
        (0.3, 3, 0.02),
        (0.05, 4, 0.02),
        (1.0, 2, 0.1),
        (0.3, 6, 0.001),
    ] {
        let w = TimeWindow::new(theta, cr, cut).unwrap();
        let threshold = cut * f((-theta * theta).exp(), theta);
        let last = w.len() - 1;
        assert!(last > cr, "the window goes beyond x = 1 here");
        // Before normalisation: the last kept value is ≤ the cut, the one before it above.
        assert!(f(last as f64 / cr as f64, theta) <= threshold);
        assert!(f((last - 1) as f64 / cr as f64, theta) > threshold);
    }
    // When even f(1) is below the cut, the window is exactly w[0..=C_r].
    let (theta, cr) = (3.0, 4);
    let w = TimeWindow::new(theta, cr, 0.02).unwrap();
    assert!(f(1.0, theta) <= 0.02 * f((-theta * theta).exp(), theta));
    assert_eq!(w.len(), cr + 1);
}

#[test]
fn replay_uses_the_window_of_its_parameters() {
    let params = Params {
        theta_tau: 0.5,
        oversampling: 2,
        window_cut: 0.05,
        ..Params::default()
    };
    let replay = three_demo_model(params).replay().unwrap();
    assert_eq!(
        replay.window().weights(),
        TimeWindow::new(0.5, 2, 0.05).unwrap().weights()
    );
}

#[test]
fn prediction_moves_mass_forward_and_piles_it_up_at_the_end() {
    let params = Params {
        theta_tau: 0.5,
        oversampling: 2,
        ..Params::default()
    };
    let model = three_demo_model(params);
    let mut replay = model.replay().unwrap();
    // A few steps to spread the mass, then a prediction checked cell by cell.
    for t in 0..6 {
        replay.step(&recorded(&model, 1, t)).unwrap();
    }
    let w = replay.window().weights().to_vec();
    let before: Vec<Vec<f64>> = (0..3).map(|i| replay.cells(i).unwrap().to_vec()).collect();
    replay.predict();
    for (i, cells) in before.iter().enumerate() {
        let n = cells.len();
        let mut want = vec![0.0; n];
        for (c, &p) in cells.iter().enumerate() {
            for (j, &wj) in w.iter().enumerate() {
                want[(c + j).min(n - 1)] += p * wj;
            }
        }
        let got = replay.cells(i).unwrap();
        for c in 0..n {
            assert!(
                (got[c] - want[c]).abs() <= 1e-15,
                "demo {i} cell {c}: {} vs {}",
                got[c],
                want[c]
            );
        }
        let (mass_before, mass_after): (f64, f64) = (cells.iter().sum(), got.iter().sum());
        assert!(
            (mass_before - mass_after).abs() < 1e-15,
            "demo {i} keeps its mass"
        );
    }
    // The last cell of the shortest demonstration now holds mass that passed its end.
    assert!(*replay.cells(1).unwrap().last().unwrap() > 0.0);
}
