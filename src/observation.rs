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
use crate::tally::{tally, Work};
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
    pub fn mul(&mut self, factor: f64) {
        let mut e = self.exponent as i64;
        mul_normal(&mut self.mantissa, &mut e, factor);
        self.exponent = e.clamp(i32::MIN as i64, i32::MAX as i64) as i32;
    }

    /// Multiplies by exp(ln_factor) (−∞ gives 0).
    pub fn mul_ln(&mut self, ln_factor: f64) {
        let mut e = self.exponent as i64;
        mul_ln(&mut self.mantissa, &mut e, ln_factor);
        self.exponent = e.clamp(i32::MIN as i64, i32::MAX as i64) as i32;
    }

    /// The value × 2^(−reference_exponent), as a plain number (0 when it underflows).
    pub fn relative(&self, reference_exponent: i32) -> f64 {
        if self.mantissa == 0.0 {
            return 0.0;
        }
        let d = self.exponent as i64 - reference_exponent as i64;
        libm::scalbn(self.mantissa, d.clamp(-2200, 2200) as i32)
    }
}

/// Runs `f` compiled with AVX2 and FMA (the caller checked the processor has them).
fn with_fma(f: impl FnOnce()) {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2,fma")]
        unsafe fn fma(f: impl FnOnce()) {
            f()
        }
        // SAFETY: only called when `simd()` found AVX2 and FMA.
        unsafe { fma(f) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    f()
}

/// Scratch arrays of [`SensorModel::multiply`], each at least as long as the demonstration.
pub struct Buffers<'a> {
    /// Scratch: erf values, then factors.
    pub factors: &'a mut [f64],
    /// Scratch: segment densities.
    pub segments: &'a mut [f64],
    /// Likelihood mantissas, in [1, 2) or 0.
    pub mantissa: &'a mut [f64],
    /// Likelihood exponents (powers of two).
    pub exponent: &'a mut [i64],
}

const MANTISSA_BITS: u64 = 0x000f_ffff_ffff_ffff;
const ONE_EXPONENT_BITS: u64 = 1023 << 52;

/// (m, e) ← (m · f) as mantissa in [1, 2) and exponent, for m in [1, 2) or 0 and
/// f in [1e-300, 1e300] (so m·f is normal or 0). Branch-free.
#[inline(always)]
fn mul_normal(m: &mut f64, e: &mut i64, f: f64) {
    let x = *m * f;
    let bits = x.to_bits();
    let zero = x == 0.0;
    let shift = ((bits >> 52) & 0x7ff) as i64 - 1023;
    *m = if zero {
        0.0
    } else {
        f64::from_bits((bits & MANTISSA_BITS) | ONE_EXPONENT_BITS)
    };
    *e += if zero { 0 } else { shift };
}

/// (m, e) ← (m · e^{ln_f}); −∞ gives 0.
fn mul_ln(m: &mut f64, e: &mut i64, ln_f: f64) {
    if ln_f == f64::NEG_INFINITY || *m == 0.0 {
        *m = 0.0;
        return;
    }
    let k = (ln_f / LN_2).floor().clamp(-1e15, 1e15);
    *e += k as i64;
    mul_normal(m, e, (ln_f - k * LN_2).exp()); // the factor is in [1, 2)
}

/// 2^d for d ≤ 0 as an f64, 0 below the subnormal range. Branch-free.
#[inline(always)]
pub fn pow2_nonpositive(d: i64) -> f64 {
    debug_assert!(d <= 0, "2^{d}: a positive power is out of range");
    let pow2 = |k: i64| f64::from_bits(((k + 1023) as u64) << 52);
    let d = d.max(-2200);
    let first = d.max(-1000);
    pow2(first) * pow2((d - first).max(-1022))
}

/// `each(&mut out[t], d_t)` for every sample t, d_t = seg(t − 1) + seg(t) of SPEC §6 (at
/// either end the one segment there, doubled); `seg` holds one value fewer than `out`.
/// Zipped slices, no indices, so that the loop vectorises.
#[inline(always)]
fn each_density(seg: &[f64], out: &mut [f64], mut each: impl FnMut(&mut f64, f64)) {
    let n = out.len();
    each(&mut out[0], 2.0 * seg[0]);
    each(&mut out[n - 1], 2.0 * seg[n - 2]);
    for ((o, &before), &after) in out[1..n - 1].iter_mut().zip(&seg[..n - 2]).zip(&seg[1..]) {
        each(o, before + after);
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
    if !a.is_finite() {
        return f64::NEG_INFINITY; // beyond any representable density
    }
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
                    // both far on one side: atan(b) − atan(a) = atan(1/a) − atan(1/b)
                    // = atan((1/a − 1/b) / (1 + 1/(ab))), free of overflow and cancellation
                    let (ra, rb) = (1.0 / ua, 1.0 / ub);
                    ((ra - rb) / (1.0 + ra * rb)).atan()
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
    /// (A convenience over [`SensorModel::multiply`], which the tracker uses.)
    pub fn apply(&self, recorded: &[f64], z: f64, shared: &mut [f64], likelihood: &mut [Scaled]) {
        let n = recorded.len();
        let mut segments = vec![0.0; n];
        let mut mantissa: Vec<f64> = likelihood.iter().map(|l| l.mantissa).collect();
        let mut exponent: Vec<i64> = likelihood.iter().map(|l| l.exponent as i64).collect();
        let degenerate = self.degenerate_segments(recorded);
        let buffers = Buffers {
            factors: &mut shared[..n],
            segments: &mut segments,
            mantissa: &mut mantissa,
            exponent: &mut exponent,
        };
        self.multiply(recorded, z, &degenerate, buffers);
        for ((l, m), e) in likelihood.iter_mut().zip(mantissa).zip(exponent) {
            *l = Scaled {
                mantissa: m,
                exponent: e.clamp(i32::MIN as i64, i32::MAX as i64) as i32,
            };
        }
    }

    /// Indices t of the segments s_t → s_{t+1} shorter than [`DEGENERATE_SEGMENT`]
    /// (normalised units): they take the density at s_t instead (SPEC §6).
    pub fn degenerate_segments(&self, recorded: &[f64]) -> Vec<u32> {
        self.degenerate_segments_in(recorded).collect()
    }

    /// [`SensorModel::degenerate_segments`], one at a time.
    pub(crate) fn degenerate_segments_in<'a>(
        &'a self,
        recorded: &'a [f64],
    ) -> impl Iterator<Item = u32> + 'a {
        recorded
            .windows(2)
            .enumerate()
            .filter(|(_, w)| ((w[1] - w[0]) * self.scale).abs() < DEGENERATE_SEGMENT)
            .map(|(t, _)| t as u32)
    }

    /// Multiplies the likelihood of every sample t of one demonstration, held as
    /// `mantissa[t] · 2^exponent[t]`, by factor_k(t)^weight (SPEC §6), for the live
    /// reading `z` (raw, clamped). `degenerate` lists the segments shorter than
    /// [`DEGENERATE_SEGMENT`] (from [`SensorModel::degenerate_segments`]).
    ///
    /// The loops run over whole arrays: one erf (or atan) per sample, shared by the two
    /// segments it bounds; the rare cases (degenerate segments, factors outside the
    /// range of plain arithmetic, weights other than 1) are fixed up afterwards.
    pub fn multiply(&self, recorded: &[f64], z: f64, degenerate: &[u32], buffers: Buffers<'_>) {
        let run = |fused: bool| {
            if fused {
                self.multiply_with::<true>(recorded, z, degenerate, 0, buffers)
            } else {
                self.multiply_with::<false>(recorded, z, degenerate, 0, buffers)
            }
        };
        match crate::special::simd() {
            crate::special::Simd::Portable => run(false),
            _ => with_fma(|| run(true)),
        }
    }

    /// [`SensorModel::multiply`] inlined into the caller, `FUSED` choosing fused
    /// multiply-adds in erf (the caller must be compiled with FMA when it is true).
    /// `recorded` may be a run of a demonstration's samples starting at sample `first`
    /// (`degenerate` then holds indices in the whole demonstration, all in the run): its
    /// two end samples are treated as the demonstration's ends.
    #[inline(always)]
    pub(crate) fn multiply_with<const FUSED: bool>(
        &self,
        recorded: &[f64],
        z: f64,
        degenerate: &[u32],
        first: usize,
        buffers: Buffers<'_>,
    ) {
        let n = recorded.len();
        let Buffers {
            factors,
            segments,
            mantissa,
            exponent,
        } = buffers;
        self.factors_with::<FUSED>(recorded, z, degenerate, first, factors, segments);
        let g = &mut factors[..n];
        let (mantissa, exponent) = (&mut mantissa[..n], &mut exponent[..n]);
        if self.weight != 1.0 {
            tally(Work::Weighted, n);
            for t in 0..n {
                let ln = self.weight * self.ln_factor_at(recorded, z, t, g[t]);
                mul_ln(&mut mantissa[t], &mut exponent[t], ln);
            }
            return;
        }
        let outside = g.iter().fold(false, |acc, &f| {
            acc | !(LINEAR_MIN..=LINEAR_MAX).contains(&f)
        });
        if outside {
            for t in 0..n {
                if !(LINEAR_MIN..=LINEAR_MAX).contains(&g[t]) {
                    tally(Work::LogSpace, 1);
                    let ln = self.ln_factor_at(recorded, z, t, g[t]);
                    mul_ln(&mut mantissa[t], &mut exponent[t], ln);
                    g[t] = 1.0;
                }
            }
        }
        tally(Work::Scaled, n);
        for ((m, e), &f) in mantissa.iter_mut().zip(exponent.iter_mut()).zip(g.iter()) {
            mul_normal(m, e, f);
        }
    }

    /// factor_k(t) of SPEC §6 (before the weight) of every sample of `recorded` into
    /// `factors`, `segments` as scratch (both at least as long as `recorded`); the
    /// arguments as for [`SensorModel::multiply_with`].
    #[inline(always)]
    pub(crate) fn factors_with<const FUSED: bool>(
        &self,
        recorded: &[f64],
        z: f64,
        degenerate: &[u32],
        first: usize,
        factors: &mut [f64],
        segments: &mut [f64],
    ) {
        let n = recorded.len();
        self.segments_with::<FUSED>(recorded, z, degenerate, first, factors, segments);
        let (g, seg) = (&mut factors[..n], &segments[..n - 1]);
        tally(Work::Factor, n);
        each_density(seg, g, |f, d| *f = self.factor(d));
    }

    /// seg(s_t, s_{t+1}) of SPEC §6 for every segment of `recorded` into `segments`,
    /// `scratch` for the erf (or atan) values: one per sample, shared by the two
    /// segments it bounds; the degenerate segments are fixed up after.
    #[inline(always)]
    fn segments_with<const FUSED: bool>(
        &self,
        recorded: &[f64],
        z: f64,
        degenerate: &[u32],
        first: usize,
        scratch: &mut [f64],
        segments: &mut [f64],
    ) {
        let n = recorded.len();
        debug_assert!(n >= 2);
        let (g, seg) = (&mut scratch[..n], &mut segments[..n - 1]);
        tally(Work::Erf, n);
        tally(Work::Run, 1);
        let k = match self.model {
            ObservationModel::Gaussian => {
                crate::special::erf_of_offsets::<FUSED>(recorded, z, FRAC_1_SQRT_2 / self.sigma, g);
                0.25 / self.scale
            }
            ObservationModel::Cauchy => {
                let inv = 1.0 / self.sigma;
                for (g, &s) in g.iter_mut().zip(recorded) {
                    *g = ((s - z) * inv).atan();
                }
                0.5 / (PI * self.scale)
            }
        };
        // seg(s_t, s_{t+1}) = (G(u_{t+1}) − G(u_t)) / (4 or 2π · (b − a)), normalised units
        // (zipped slices, no indices: one vector loop)
        let pairs = g[1..].iter().zip(&g[..n - 1]);
        let lengths = recorded[1..].iter().zip(&recorded[..n - 1]);
        for ((out, (&g1, &g0)), (&s1, &s0)) in seg.iter_mut().zip(pairs).zip(lengths) {
            *out = (g1 - g0) * k / (s1 - s0);
        }
        // A run of equal values (a saturated sensor) is a run of degenerate segments
        // with one value: the density is computed once for it.
        let mut last: Option<(u64, f64)> = None;
        for &t in degenerate {
            let t = t as usize - first;
            let a = recorded[t];
            seg[t] = match last {
                Some((bits, value)) if bits == a.to_bits() => value,
                _ => {
                    let value = 0.5 * self.density(self.argument(a, z));
                    last = Some((a.to_bits(), value));
                    value
                }
            };
        }
    }

    /// Bounds on factor_k(t) (SPEC §6) whatever the reading: d_t lies between 0 and the
    /// peak of the noise density (an average of the density, or the density itself on
    /// a degenerate segment), widened by a margin for rounding.
    pub fn factor_bounds(&self) -> (f64, f64) {
        let peak = self.density(0.0);
        (self.factor(0.0) * 0.5, self.factor(peak) * 2.0 + 1.0)
    }

    /// Whether every factor_k(t) lies in the range that is multiplied directly, whatever
    /// the reading; if not, some may be evaluated in log space (SPEC §6 with α = ε = 0).
    pub fn factors_stay_direct(&self) -> bool {
        let (lo, hi) = self.factor_bounds();
        LINEAR_MIN <= lo && hi <= LINEAR_MAX
    }

    /// `like[t] *= factor_k(t)` for every sample, in plain arithmetic, for sensors of
    /// weight 1 whose products of factors stay in the normal range of `f64` as long as
    /// every factor lies in `bounds` (from [`SensorModel::factor_bounds`]). Returns
    /// false if one does not (rounding on a segment of almost no length): `like` is then
    /// unusable and the caller takes the scaled path, [`SensorModel::multiply_with`].
    /// The other arguments are those of `multiply_with`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn multiply_plain<const FUSED: bool>(
        &self,
        recorded: &[f64],
        z: f64,
        degenerate: &[u32],
        first: usize,
        bounds: (f64, f64),
        factors: &mut [f64],
        segments: &mut [f64],
        like: &mut [f64],
    ) -> bool {
        let n = recorded.len();
        self.segments_with::<FUSED>(recorded, z, degenerate, first, factors, segments);
        let (seg, like) = (&segments[..n - 1], &mut like[..n]);
        let (lo, hi) = bounds;
        let mut inside = true;
        tally(Work::Factor, n);
        each_density(seg, like, |l, d| {
            let f = self.factor(d);
            inside &= (lo..=hi).contains(&f);
            *l *= f;
        });
        inside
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
