//! Jumps between demonstrations (SPEC §5).
//!
//! `T[i][i] = 1 − θ_I` and `T[i][j] = θ_I / (N − 1)` for j ≠ i (`T = [1]` when N = 1).
//! It acts on the mass of each demonstration; the observation update scales every
//! cell of demonstration i by jump_i = (T·mass)_i / mass_i, so that the mass of
//! demonstration i becomes (T·mass)_i and the shape of its time distribution is kept.

/// Writes (T·mass)_i for every demonstration into `out`, in O(N):
/// (T·m)_i = (1 − θ_I)·m_i + θ_I/(N−1)·Σ_{j≠i} m_j.
/// Σ_{j≠i} m_j comes from prefix and suffix sums rather than Σm − m_i, which would
/// cancel when θ_I is near 1 and m_i dominates.
pub fn transition(theta_i: f64, mass: &[f64], out: &mut [f64]) {
    let n = mass.len();
    debug_assert_eq!(out.len(), n);
    if n == 1 {
        out[0] = mass[0];
        return;
    }
    let spread = theta_i / (n - 1) as f64;
    let stay = 1.0 - theta_i;
    // out[i] holds Σ_{j<i} m_j first, then gets Σ_{j>i} m_j added going backwards.
    let mut before = 0.0;
    for (o, &m) in out.iter_mut().zip(mass) {
        *o = before;
        before += m;
    }
    let mut after = 0.0;
    for (o, &m) in out.iter_mut().zip(mass).rev() {
        let others = *o + after;
        after += m;
        *o = stay * m + spread * others;
    }
}

/// Writes jump_i = (T·mass)_i / mass_i for every demonstration into `factors`
/// (0 for a demonstration without mass, which has no shape to keep). The tracker
/// applies (T·mass)_i and 1/mass_i separately, since their ratio can overflow.
pub fn jump_factors(theta_i: f64, mass: &[f64], factors: &mut [f64]) {
    transition(theta_i, mass, factors);
    for (f, &m) in factors.iter_mut().zip(mass) {
        *f = if m > 0.0 { *f / m } else { 0.0 };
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
    fn theta_zero_keeps_every_demonstration() {
        let mut f = [0.0; 3];
        jump_factors(0.0, &[0.2, 0.0, 0.8], &mut f);
        assert_eq!(f, [1.0, 0.0, 1.0]);
    }

    #[test]
    fn theta_one_swaps_without_cancelling() {
        let mut t = [0.0; 2];
        transition(1.0, &[1.0, 1e-20], &mut t);
        assert_eq!(t, [1e-20, 1.0]);
    }
}
