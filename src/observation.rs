//! The observation model (SPEC §6): how likely each recorded sample is, given one
//! live reading of one sensor.
//!
//! Densities are computed in the sensor's normalised units. The recorded and live
//! values are kept in raw units: with the affine map of SPEC §2 (scale a), the
//! arguments of erf/atan do not change, and a density in normalised units is the raw
//! one divided by a.
//!
//! A sample's likelihood is a product over sensors that can leave the range of `f64`
//! (many sensors, α = ε = 0, readings far from the data), so it is kept in a scaled form,
//! mantissa × 2^exponent ([`Scaled`]). A factor that is 0 or out of range in plain
//! arithmetic (far in a Gaussian tail with ε = α = 0) is evaluated in log space.

use crate::params::ObservationModel;
use std::f64::consts::{FRAC_1_SQRT_2, LN_2, PI};

/// Segments shorter than this (normalised units) use the density at their start (SPEC §6).
pub const DEGENERATE_SEGMENT: f64 = 1e-150;

/// Factors inside this range are multiplied directly; others go through log space.
const LINEAR_MIN: f64 = 1e-300;
const LINEAR_MAX: f64 = 1e300;

/// One sensor's observation model with its constants in normalised units.
#[derive(Clone, Debug)]
pub struct SensorModel {
    /// Gaussian or Cauchy.
    pub model: ObservationModel,
    /// σ_k in raw units.
    pub sigma: f64,
    /// a_k: normalised = raw · a_k + b_k.
    pub scale: f64,
    /// α.
    pub alpha: f64,
    /// ε (`obs_epsilon`).
    pub epsilon: f64,
    /// R_k in normalised units.
    pub range: f64,
    /// Exponent on the factor (SPEC §6); 0 never reaches here.
    pub weight: f64,
}

/// A non-negative number as mantissa × 2^exponent, mantissa in [1, 2) (or 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scaled {
    /// In [1, 2), or 0 for an exact zero.
    pub mantissa: f64,
    /// Power of two.
    pub exponent: i32,
}

impl Scaled {
    /// The number 1.
    pub const ONE: Scaled = Scaled {
        mantissa: 1.0,
        exponent: 0,
    };

    /// Multiplies by a positive normal factor in [1e-300, 1e300].
    #[inline]
    pub fn mul(&mut self, factor: f64) {
        let m = self.mantissa * factor;
        if m == 0.0 {
            self.mantissa = 0.0;
            return;
        }
        // m is a normal number: split off its binary exponent.
        let bits = m.to_bits();
        let e = ((bits >> 52) & 0x7ff) as i32 - 1023;
        self.mantissa = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | (1023 << 52));
        self.exponent = self.exponent.saturating_add(e);
    }

    /// Multiplies by exp(ln_factor) (−∞ gives 0).
    pub fn mul_ln(&mut self, ln_factor: f64) {
        if ln_factor == f64::NEG_INFINITY || self.mantissa == 0.0 {
            self.mantissa = 0.0;
            return;
        }
        let k = (ln_factor / LN_2).floor();
        let k = k.clamp(-1e9, 1e9);
        self.exponent = self.exponent.saturating_add(k as i32);
        self.mul((ln_factor - k * LN_2).exp()); // in [1, 2)
    }

    /// The value × 2^(−shift), as a plain number (0 when it underflows).
    #[inline]
    pub fn relative(&self, reference_exponent: i32) -> f64 {
        if self.mantissa == 0.0 {
            return 0.0;
        }
        let d = (self.exponent as i64 - reference_exponent as i64).clamp(-2000, 2000);
        libm::scalbn(self.mantissa, d as i32)
    }
}

/// ln(e^a + e^b), safe with −∞.
fn ln_add(a: f64, b: f64) -> f64 {
    let (hi, lo) = if a > b { (a, b) } else { (b, a) };
    if hi == f64::NEG_INFINITY {
        return hi;
    }
    hi + (lo - hi).exp().ln_1p()
}

/// ln erfc(x) for x ≥ 0, accurate far beyond where erfc underflows.
fn ln_erfc(x: f64) -> f64 {
    if x < 26.0 {
        libm::erfc(x).ln()
    } else {
        // erfc(x) = e^{−x²}/(x√π) · (1 − 1/(2x²) + 3/(4x⁴) − 15/(8x⁶) + 105/(16x⁸) − …)
        let y = 1.0 / (2.0 * x * x);
        let series = 1.0 - y * (1.0 - 3.0 * y * (1.0 - 5.0 * y * (1.0 - 7.0 * y)));
        -x * x - (x * PI.sqrt()).ln() + series.ln()
    }
}

/// ln(erf(v) − erf(u)) for u < v.
fn ln_erf_difference(u: f64, v: f64) -> f64 {
    if u < 0.0 && v > 0.0 {
        return (libm::erf(v) - libm::erf(u)).ln();
    }
    // Same side of 0: by symmetry, 0 ≤ lo < hi and erf(hi) − erf(lo) = erfc(lo) − erfc(hi).
    let (lo, hi) = if u >= 0.0 { (u, v) } else { (-v, -u) };
    let a = ln_erfc(lo);
    let x = ln_erfc(hi) - a; // < 0
    if x > -1e-9 {
        // hi ≈ lo: the integral of (2/√π) e^{−t²} over [lo, hi] by its midpoint.
        let m = 0.5 * (lo + hi);
        return (2.0 / PI.sqrt()).ln() - m * m + (hi - lo).ln();
    }
    a + (-x.exp_m1()).ln()
}

impl SensorModel {
    /// `erf`/`atan` argument of a recorded or live raw value, and the per-sample shared term.
    #[inline]
    fn argument(&self, s: f64, z: f64) -> f64 {
        match self.model {
            ObservationModel::Gaussian => (s - z) * FRAC_1_SQRT_2 / self.sigma,
            ObservationModel::Cauchy => (s - z) / self.sigma,
        }
    }

    /// Shared term of one sample: erf(u) for Gaussian, atan(u) for Cauchy.
    #[inline]
    fn shared(&self, u: f64) -> f64 {
        match self.model {
            ObservationModel::Gaussian => libm::erf(u),
            ObservationModel::Cauchy => u.atan(),
        }
    }

    /// seg(a, b) of SPEC §6 in normalised units, from the arguments and shared terms
    /// (erf or atan) of its ends and the raw length b − a.
    #[inline]
    fn segment(&self, ua: f64, ga: f64, gb: f64, raw_length: f64) -> f64 {
        let length = raw_length * self.scale;
        if length.abs() < DEGENERATE_SEGMENT {
            return 0.5 * self.density(ua);
        }
        // The plain difference, as the reference computes it: far in a Gaussian tail it
        // cancels to 0, and then the factor is ε (or, with ε = α = 0, `ln_segment` takes over).
        match self.model {
            ObservationModel::Gaussian => (gb - ga) / (4.0 * length),
            ObservationModel::Cauchy => (gb - ga) / (2.0 * PI * length),
        }
    }

    /// ln seg(a, b), for segments whose density is too small for `segment`.
    fn ln_segment(&self, ua: f64, ub: f64, raw_length: f64) -> f64 {
        let length = raw_length * self.scale;
        if length.abs() < DEGENERATE_SEGMENT {
            return self.ln_density(ua) - LN_2;
        }
        match self.model {
            ObservationModel::Gaussian => {
                let (u, v) = if ua < ub { (ua, ub) } else { (ub, ua) };
                ln_erf_difference(u, v) - (4.0 * length.abs()).ln()
            }
            ObservationModel::Cauchy => {
                let difference = if ua * ub > 1.0 {
                    // both far on one side: atan(b) − atan(a) = atan((b − a)/(1 + ab))
                    ((ub - ua) / (1.0 + ua * ub)).atan()
                } else {
                    ub.atan() - ua.atan()
                };
                (difference / (2.0 * PI * length)).ln()
            }
        }
    }

    /// Noise density at argument u, normalised units: N(a; z, σ) or Cauchy(a; z, σ).
    #[inline]
    fn density(&self, u: f64) -> f64 {
        let sigma = self.sigma * self.scale;
        match self.model {
            ObservationModel::Gaussian => (-u * u).exp() / (sigma * (2.0 * PI).sqrt()),
            ObservationModel::Cauchy => 1.0 / (PI * sigma * (1.0 + u * u)),
        }
    }

    fn ln_density(&self, u: f64) -> f64 {
        let sigma = self.sigma * self.scale;
        match self.model {
            ObservationModel::Gaussian => -u * u - (sigma * (2.0 * PI).sqrt()).ln(),
            ObservationModel::Cauchy => -(PI * sigma * (1.0 + u * u)).ln(),
        }
    }

    /// factor_k(t) = (1 − α)(d_t + ε) + α / R_k (SPEC §6), before the weight.
    #[inline]
    fn factor(&self, d: f64) -> f64 {
        (1.0 - self.alpha) * (d + self.epsilon) + self.alpha / self.range
    }

    /// ln factor_k(t) from ln d_t.
    fn ln_factor(&self, ln_d: f64) -> f64 {
        let keep = (1.0 - self.alpha).ln();
        let mixed = ln_add(keep + ln_d, keep + self.epsilon.ln());
        ln_add(mixed, (self.alpha / self.range).ln())
    }

    /// Multiplies `likelihood[t]` by factor_k(t)^weight for every sample t of one
    /// demonstration, given this sensor's recorded values `recorded` (raw, clamped)
    /// and the live reading `z` (raw, clamped). `shared` is scratch of the same length.
    pub fn apply(&self, recorded: &[f64], z: f64, shared: &mut [f64], likelihood: &mut [Scaled]) {
        let n = recorded.len();
        debug_assert!(n >= 2 && shared.len() >= n && likelihood.len() == n);
        // One erfc (or atan) per sample, shared by the two segments it bounds.
        for (g, &s) in shared.iter_mut().zip(recorded) {
            *g = self.shared(self.argument(s, z));
        }
        let u = |t: usize| self.argument(recorded[t], z);
        // seg(t) is the segment s_t → s_{t+1}
        let seg = |t: usize| {
            let raw_length = recorded[t + 1] - recorded[t];
            self.segment(u(t), shared[t], shared[t + 1], raw_length)
        };
        let mut before = 0.0; // seg(s_{t−1}, s_t)
        for t in 0..n {
            let after = if t + 1 < n { seg(t) } else { 0.0 };
            // d_t = seg(s_{t−1}, s_t) + seg(s_t, s_{t+1}); at either end the one term, doubled
            let d = if t == 0 {
                2.0 * after
            } else if t + 1 == n {
                2.0 * before
            } else {
                before + after
            };
            let f = self.factor(d);
            if self.weight == 1.0 && (LINEAR_MIN..=LINEAR_MAX).contains(&f) {
                likelihood[t].mul(f);
            } else {
                likelihood[t].mul_ln(self.weight * self.ln_factor_at(recorded, z, t, f));
            }
            before = after;
        }
    }

    /// ln factor_k(t), exact also where the factor leaves the range of `f64`.
    fn ln_factor_at(&self, recorded: &[f64], z: f64, t: usize, linear: f64) -> f64 {
        if (LINEAR_MIN..=LINEAR_MAX).contains(&linear) {
            return linear.ln();
        }
        let n = recorded.len();
        let u = |t: usize| self.argument(recorded[t], z);
        let ln_seg = |t: usize| self.ln_segment(u(t), u(t + 1), recorded[t + 1] - recorded[t]);
        let ln_d = if t == 0 {
            LN_2 + ln_seg(0)
        } else if t + 1 == n {
            LN_2 + ln_seg(t - 1)
        } else {
            ln_add(ln_seg(t - 1), ln_seg(t))
        };
        self.ln_factor(ln_d)
    }
}
