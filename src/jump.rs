//! Jumps between demonstrations (SPEC §5).
//!
//! T[i][i] = 1 − θ_I and T[i][j] = θ_I / (N − 1) for j ≠ i (T = [1] when N = 1).
//! It acts on the mass of each demonstration; the observation update scales every
//! cell of demonstration i by jump_i = (T·mass)_i / mass_i.

/// Writes jump_i = (T·mass)_i / mass_i for every demonstration into `factors`,
/// in O(N): (T·m)_i = (1 − θ_I − θ_I/(N−1))·m_i + θ_I/(N−1)·Σm.
/// A demonstration without mass stays without mass (factor 0).
pub fn jump_factors(theta_i: f64, mass: &[f64], factors: &mut [f64]) {
    let n = mass.len();
    debug_assert_eq!(factors.len(), n);
    if n == 1 {
        factors[0] = 1.0;
        return;
    }
    let spread = theta_i / (n - 1) as f64;
    let stay = 1.0 - theta_i - spread;
    let total: f64 = mass.iter().sum();
    for (f, &m) in factors.iter_mut().zip(mass) {
        *f = if m > 0.0 {
            (stay * m + spread * total) / m
        } else {
            0.0
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_demonstration_never_jumps() {
        let mut f = [0.0];
        jump_factors(0.3, &[1.0], &mut f);
        assert_eq!(f, [1.0]);
    }

    #[test]
    fn factors_match_the_full_matrix() {
        let theta = 0.2;
        let mass = [0.5, 0.3, 0.15, 0.05];
        let n = mass.len();
        let mut f = [0.0; 4];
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
            assert!((f[i] * mass[i] - tm).abs() < 1e-15, "row {i}");
        }
        // T is stochastic: total mass is kept.
        let after: f64 = f.iter().zip(&mass).map(|(f, m)| f * m).sum();
        assert!((after - 1.0).abs() < 1e-15);
    }

    #[test]
    fn theta_zero_keeps_every_demonstration() {
        let mut f = [0.0; 3];
        jump_factors(0.0, &[0.2, 0.0, 0.8], &mut f);
        assert_eq!(f, [1.0, 0.0, 1.0]);
    }
}
