//! SPEC §5, jumps between demonstrations: the jump factors and their effect on the
//! demonstration masses, through the public API against straightforward computations
//! written here.

mod common;

use btr::jump::jump_factors;
use btr::Params;
use common::fixtures::{close, recorded, three_demo_model};

#[test]
fn jump_factor_with_one_demonstration_is_one() {
    for theta in [0.0, 1e-8, 0.5, 1.0] {
        for mass in [1.0, 0.3, 1e-200] {
            let mut f = [f64::NAN];
            jump_factors(theta, &[mass], &mut f);
            assert_eq!(f, [1.0], "θ_I {theta} mass {mass}");
        }
    }
}

#[test]
fn jump_factors_apply_the_jump_matrix() {
    let mass = [0.55, 0.25, 0.12, 0.06, 0.02];
    let n = mass.len();
    for theta in [0.0, 1e-8, 0.1, 0.5, 1.0] {
        let mut f = [0.0; 5];
        jump_factors(theta, &mass, &mut f);
        for i in 0..n {
            let tm: f64 = (0..n)
                .map(|j| {
                    let t = if i == j {
                        1.0 - theta
                    } else {
                        theta / (n - 1) as f64
                    };
                    t * mass[j]
                })
                .sum();
            assert!(close(f[i] * mass[i], tm, 1e-14), "θ_I {theta} row {i}");
        }
        // T is stochastic: the total mass is kept.
        let after: f64 = f.iter().zip(&mass).map(|(f, m)| f * m).sum();
        assert!(close(after, 1.0, 1e-15), "θ_I {theta}: total {after}");
    }
    // Two demonstrations, θ_I = 1: the masses swap.
    let mut f = [0.0; 2];
    jump_factors(1.0, &[0.8, 0.2], &mut f);
    assert!(close(f[0] * 0.8, 0.2, 1e-15) && close(f[1] * 0.2, 0.8, 1e-15));
}

#[test]
fn jump_with_theta_one_keeps_a_small_mass() {
    // θ_I = 1, two demonstrations: T swaps the masses exactly, (T·m)_0 = m_1.
    let mass = [1.0, 1e-20];
    let mut f = [0.0; 2];
    jump_factors(1.0, &mass, &mut f);
    assert!(
        close(f[0] * mass[0], 1e-20, 1e-12),
        "(T·m)_0 = {:e}",
        f[0] * mass[0]
    );
    assert!(
        close(f[1] * mass[1], 1.0, 1e-12),
        "(T·m)_1 = {:e}",
        f[1] * mass[1]
    );
    // Five demonstrations, θ_I = 0.999: (T·m)_0 = 0.001·m_0 + 0.999/4·Σ_{j≠0} m_j.
    let mass = [1.0, 1e-18, 2e-18, 0.0, 1e-18];
    let mut f = [0.0; 5];
    jump_factors(0.999, &mass, &mut f);
    let want = 0.001 + 0.999 / 4.0 * 4e-18;
    assert!(
        close(f[0] * mass[0], want, 1e-12),
        "(T·m)_0 = {:e}",
        f[0] * mass[0]
    );
}

#[test]
fn observation_applies_jumps_to_the_demonstration_masses() {
    let params = Params {
        theta_i: 0.3,
        ..Params::default()
    };
    let model = three_demo_model(params);
    let mut replay = model.replay().unwrap();
    for t in 0..4 {
        replay.step(&recorded(&model, 2, t)).unwrap();
    }
    let mass = replay.trajectory_probabilities().to_vec();
    let shapes: Vec<Vec<f64>> = (0..3)
        .map(|i| replay.time_distribution(i).unwrap())
        .collect();
    // An observation with every reading missing: only the jump acts.
    replay.observe(&[f64::NAN, f64::NAN]).unwrap();
    let total: f64 = mass.iter().sum();
    for i in 0..3 {
        let want = 0.7 * mass[i] + 0.15 * (total - mass[i]);
        let got = replay.trajectory_probabilities()[i];
        assert!(close(got, want, 1e-13), "demo {i}: {got} vs {want}");
        let shape = replay.time_distribution(i).unwrap();
        for (a, b) in shape.iter().zip(&shapes[i]) {
            assert!(
                (a - b).abs() < 1e-14,
                "demo {i} keeps its time distribution"
            );
        }
    }
}
