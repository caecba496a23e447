//! Special functions for the observation model, written so the compiler can run them
//! over whole arrays with SIMD: `erf` of many arguments at once (SPEC §6 needs one per
//! recorded sample and sensor every step).
//!
//! erf(x) for |x| < 1 is x·P_A(2x² − 1); for 1 ≤ |x| < 6 it is 1 − e^{−x²}·P_B(t) with
//! P_B fitting erfcx on [1, 2.5] and [2.5, 6]; beyond, ±1 (erfc(6) < 2^−55). The
//! polynomials are degree-16 Chebyshev interpolants (monomial form in t ∈ [−1, 1]),
//! evaluated by Estrin's scheme so that one value's multiply-adds do not wait on each
//! other; the absolute error is about one unit in the last place, as a libm erf.

const A: [f64; 17] = [
    0.9654687386698673,
    -0.1405360890227171,
    0.019852496688983708,
    -0.0022854855611440673,
    0.0002175171560415978,
    -1.7537169441491903e-05,
    1.2233827383720688e-06,
    -7.511569160771852e-08,
    4.115800541481921e-09,
    -2.0352493691168155e-10,
    9.167689121017383e-12,
    -3.791123027886844e-13,
    1.4488300749647308e-14,
    -5.146069206724435e-16,
    1.7072251628996824e-17,
    -5.331309355077067e-19,
    1.5617234398906542e-20,
];
const B1: [f64; 17] = [
    0.2849722347374364,
    -0.09823225913586156,
    0.03136704192398616,
    -0.009390935492573131,
    0.0026591791242145998,
    -0.0007168914440304803,
    0.00018495607804611632,
    -4.58561770872284e-05,
    1.0962895454835647e-05,
    -2.5344775849952646e-06,
    5.6801057165092e-07,
    -1.237231790892047e-07,
    2.6211822611739873e-08,
    -5.345855677247112e-09,
    1.0788195417952996e-09,
    -2.511594022852881e-10,
    4.812336367757775e-11,
];
const B2: [f64; 17] = [
    0.12934527478598792,
    -0.05065257997505813,
    0.019391340463581565,
    -0.007266954342301149,
    0.002669003724448917,
    -0.0009617326341446026,
    0.0003403115108888953,
    -0.00011835634003887862,
    4.048691790079699e-05,
    -1.3624659296851946e-05,
    4.5184699008630915e-06,
    -1.490554096698809e-06,
    4.799778685654124e-07,
    -1.376136771444552e-07,
    4.340785233372781e-08,
    -2.2011655755558453e-08,
    6.672401239787541e-09,
];

/// a·b + c: fused (one rounding) where the processor has FMA, else two roundings.
/// `FUSED` is a compile-time choice so each variant is one straight loop.
#[inline(always)]
fn mad<const FUSED: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FUSED {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// Σ c[k] t^k for the 17 coefficients of a piece, by Estrin's scheme: pairs, then
/// pairs of pairs, … (depth 5 instead of Horner's 16, so the multiply-adds of one value
/// run side by side). The vector form below performs the same operations in the same
/// order, so every lane gets these bits.
#[inline(always)]
fn poly16<const FUSED: bool>(c: &[f64; 17], t: f64) -> f64 {
    let (t2, t4, t8, t16) = powers(t);
    let e = |k: usize| mad::<FUSED>(c[2 * k + 1], t, c[2 * k]);
    let f0 = mad::<FUSED>(e(1), t2, e(0));
    let f1 = mad::<FUSED>(e(3), t2, e(2));
    let f2 = mad::<FUSED>(e(5), t2, e(4));
    let f3 = mad::<FUSED>(e(7), t2, e(6));
    let g0 = mad::<FUSED>(f1, t4, f0);
    let g1 = mad::<FUSED>(f3, t4, f2);
    mad::<FUSED>(c[16], t16, mad::<FUSED>(g1, t8, g0))
}

/// t², t⁴, t⁸, t¹⁶.
#[inline(always)]
fn powers(t: f64) -> (f64, f64, f64, f64) {
    let t2 = t * t;
    let t4 = t2 * t2;
    let t8 = t4 * t4;
    (t2, t4, t8, t8 * t8)
}

/// 1/k! for k = 0 ..= 13: e^r by its Taylor series to r^13 (remainder below 2^−56
/// relative for |r| ≤ ln 2 / 2).
const EXP_TAYLOR: [f64; 14] = [
    1.0,
    1.0,
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];
const EXP_MAGIC: f64 = 6755399441055744.0; // 1.5·2^52: adding it rounds to an integer
const LN2_HI: f64 = 6.931_471_803_691_238e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;

/// e^{−w} for w ≥ 0 (w above 40 is taken as 40: the callers only need it below 36).
/// The Taylor polynomial is evaluated by Estrin's scheme, like [`poly16`].
#[inline(always)]
fn exp_neg<const FUSED: bool>(w: f64) -> f64 {
    let y = -w.min(40.0);
    let kd = y * std::f64::consts::LOG2_E + EXP_MAGIC;
    let n = kd - EXP_MAGIC;
    let r = mad::<FUSED>(-n, LN2_LO, mad::<FUSED>(-n, LN2_HI, y)); // |r| ≤ ln2 / 2
                                                                   // 1 + r(1 + r(1/2 + r·Q(r))): the last steps by Horner's rule (one rounding near
                                                                   // the result), Q = Σ_{k≥3} r^{k−3}/k! by Estrin's scheme
    let c = &EXP_TAYLOR[3..];
    let (r2, r4, r8, _) = powers(r);
    let e = |k: usize| mad::<FUSED>(c[2 * k + 1], r, c[2 * k]);
    let f0 = mad::<FUSED>(e(1), r2, e(0));
    let f1 = mad::<FUSED>(e(3), r2, e(2));
    let f2 = mad::<FUSED>(c[10], r2, e(4));
    let q = mad::<FUSED>(f2, r8, mad::<FUSED>(f1, r4, f0));
    let p = mad::<FUSED>(mad::<FUSED>(mad::<FUSED>(q, r, 0.5), r, 1.0), r, 1.0);
    // 2^n from the integer sitting in kd's low bits
    let n_bits = kd.to_bits().wrapping_sub(EXP_MAGIC.to_bits()) as i64;
    p * f64::from_bits(((n_bits + 1023) as u64) << 52)
}

/// erf(x), branch-free so that loops over it vectorise.
#[inline(always)]
#[cfg_attr(not(feature = "unstable-internals"), allow(dead_code))]
pub fn erf(x: f64) -> f64 {
    erf_with::<false>(x)
}

#[inline(always)]
fn erf_with<const FUSED: bool>(x: f64) -> f64 {
    let ax = x.abs().min(6.0);
    let in_a = ax < 1.0;
    let in_b1 = ax < 2.5;
    let (t, c) = if in_a {
        (2.0 * ax * ax - 1.0, &A)
    } else if in_b1 {
        ((2.0 * ax - 3.5) * (1.0 / 1.5), &B1)
    } else {
        ((2.0 * ax - 8.5) * (1.0 / 3.5), &B2)
    };
    let p = poly16::<FUSED>(c, t);
    let r = if in_a {
        ax * p
    } else if ax < 6.0 {
        mad::<FUSED>(-exp_neg::<FUSED>(ax * ax), p, 1.0)
    } else {
        1.0
    };
    let r = r.copysign(x);
    if x.is_nan() {
        x
    } else {
        r
    }
}

/// out[i] = erf((s[i] − z) · scale) for every i, inlined into the caller's instruction
/// set (`out` at least as long as `s`). With `FUSED` (the caller is compiled with AVX2
/// and FMA) four values at a time go through [`vector::erf4`], which gives the same
/// bits as [`erf_with`] lane by lane; without, runs of 8 values all at |x| ≥ 6
/// (erf = ±1 exactly in f64) skip the polynomial.
#[inline(always)]
pub(crate) fn erf_of_offsets<const FUSED: bool>(s: &[f64], z: f64, scale: f64, out: &mut [f64]) {
    let out = &mut out[..s.len()];
    #[cfg(target_arch = "x86_64")]
    if FUSED {
        let mut fours = s.chunks_exact(4);
        let mut outs = out.chunks_exact_mut(4);
        for (s, out) in (&mut fours).zip(&mut outs) {
            // SAFETY: FUSED callers are compiled with (and run on) AVX2 and FMA; both
            // chunks hold four values.
            unsafe { vector::erf4(s, z, scale, out) }
        }
        for (o, &s) in outs.into_remainder().iter_mut().zip(fours.remainder()) {
            *o = erf_with::<FUSED>((s - z) * scale);
        }
        return;
    }
    for (o, &s) in out.iter_mut().zip(s) {
        *o = (s - z) * scale;
    }
    // Plain loops, no closures: a closure that is not inlined would be compiled
    // without the caller's target features (and call a software fma).
    let mut chunks = out.chunks_exact_mut(8);
    for chunk in &mut chunks {
        let mut far = true;
        for x in chunk.iter() {
            far &= x.abs() >= 6.0;
        }
        if far {
            for x in chunk.iter_mut() {
                *x = 1f64.copysign(*x);
            }
        } else {
            for x in chunk.iter_mut() {
                *x = erf_with::<FUSED>(*x);
            }
        }
    }
    for x in chunks.into_remainder() {
        *x = erf_with::<FUSED>(*x);
    }
}

/// [`erf_with`] on vectors of four lanes with AVX2 and FMA: the same operations in the
/// same order, so the same bits. The compiler does not vectorise the scalar form on
/// AVX2 (the three polynomials' coefficients are chosen per lane), so it is written
/// out. A vector whose lanes all lie in one piece (|x| < 1, [1, 2.5), [2.5, 6) or
/// beyond) evaluates that piece alone (trajectories are smooth, so most do).
#[cfg(target_arch = "x86_64")]
mod vector {
    use super::{A, B1, B2, EXP_MAGIC, EXP_TAYLOR, LN2_HI, LN2_LO};
    use std::arch::x86_64::*;

    /// Row k of the three polynomials: A[k], B1[k], B2[k] (and a pad), so that one
    /// permutation gives every lane its piece's coefficient.
    const ROWS: [[f64; 4]; 17] = {
        let mut rows = [[0.0; 4]; 17];
        let mut k = 0;
        while k < 17 {
            rows[k] = [A[k], B1[k], B2[k], 0.0];
            k += 1;
        }
        rows
    };

    #[inline(always)]
    unsafe fn splat(v: f64) -> __m256d {
        _mm256_set1_pd(v)
    }

    #[inline(always)]
    unsafe fn fma(a: __m256d, b: __m256d, c: __m256d) -> __m256d {
        _mm256_fmadd_pd(a, b, c)
    }

    /// `super::poly16` on four lanes, coefficient k of every lane from `coef(k)`.
    #[inline(always)]
    unsafe fn poly16(coef: impl Fn(usize) -> __m256d, t: __m256d) -> __m256d {
        let t2 = _mm256_mul_pd(t, t);
        let t4 = _mm256_mul_pd(t2, t2);
        let t8 = _mm256_mul_pd(t4, t4);
        let t16 = _mm256_mul_pd(t8, t8);
        let e = |k: usize| fma(coef(2 * k + 1), t, coef(2 * k));
        let f0 = fma(e(1), t2, e(0));
        let f1 = fma(e(3), t2, e(2));
        let f2 = fma(e(5), t2, e(4));
        let f3 = fma(e(7), t2, e(6));
        let g0 = fma(f1, t4, f0);
        let g1 = fma(f3, t4, f2);
        fma(coef(16), t16, fma(g1, t8, g0))
    }

    /// The 64-bit elements of `row` that the 32-bit index pairs of `index` name.
    #[inline(always)]
    unsafe fn pick(row: __m256d, index: __m256i) -> __m256d {
        _mm256_castsi256_pd(_mm256_permutevar8x32_epi32(_mm256_castpd_si256(row), index))
    }

    /// t of the piece |x| < 1: 2x² − 1.
    #[inline(always)]
    unsafe fn t_a(ax: __m256d) -> __m256d {
        _mm256_sub_pd(_mm256_mul_pd(_mm256_mul_pd(splat(2.0), ax), ax), splat(1.0))
    }

    /// t of a piece of |x| ≥ 1: (2|x| − mid) / half.
    #[inline(always)]
    unsafe fn t_b(ax: __m256d, mid: f64, half: f64) -> __m256d {
        _mm256_mul_pd(
            _mm256_sub_pd(_mm256_mul_pd(splat(2.0), ax), splat(mid)),
            splat(1.0 / half),
        )
    }

    /// 1 − e^{−x²}·p for the lanes in `near` (|x| < 6), 1 for the others.
    #[inline(always)]
    unsafe fn tail(ax: __m256d, p: __m256d, near: __m256d) -> __m256d {
        let e = exp_neg(_mm256_mul_pd(ax, ax));
        _mm256_blendv_pd(splat(1.0), _mm256_fnmadd_pd(e, p, splat(1.0)), near)
    }

    /// `super::exp_neg::<true>` on four lanes.
    #[inline(always)]
    unsafe fn exp_neg(w: __m256d) -> __m256d {
        let y = _mm256_xor_pd(splat(-0.0), _mm256_min_pd(w, splat(40.0)));
        let kd = _mm256_add_pd(
            _mm256_mul_pd(y, splat(std::f64::consts::LOG2_E)),
            splat(EXP_MAGIC),
        );
        let n = _mm256_sub_pd(kd, splat(EXP_MAGIC));
        let r = _mm256_fnmadd_pd(n, splat(LN2_LO), _mm256_fnmadd_pd(n, splat(LN2_HI), y));
        let c = |k: usize| splat(EXP_TAYLOR[3 + k]);
        let r2 = _mm256_mul_pd(r, r);
        let r4 = _mm256_mul_pd(r2, r2);
        let r8 = _mm256_mul_pd(r4, r4);
        let e = |k: usize| fma(c(2 * k + 1), r, c(2 * k));
        let f0 = fma(e(1), r2, e(0));
        let f1 = fma(e(3), r2, e(2));
        let f2 = fma(c(10), r2, e(4));
        let q = fma(f2, r8, fma(f1, r4, f0));
        let p = fma(fma(fma(q, r, splat(0.5)), r, splat(1.0)), r, splat(1.0));
        let n_bits = _mm256_sub_epi64(
            _mm256_castpd_si256(kd),
            _mm256_set1_epi64x(EXP_MAGIC.to_bits() as i64),
        );
        let scale = _mm256_slli_epi64::<52>(_mm256_add_epi64(n_bits, _mm256_set1_epi64x(1023)));
        _mm256_mul_pd(p, _mm256_castsi256_pd(scale))
    }

    /// out[l] = erf((s[l] − z) · scale) for the four lanes l.
    ///
    /// # Safety
    /// The processor must have AVX2 and FMA, and `s` and `out` hold at least 4 values.
    #[inline(always)]
    pub(super) unsafe fn erf4(s: &[f64], z: f64, scale: f64, out: &mut [f64]) {
        debug_assert!(s.len() >= 4 && out.len() >= 4);
        let sign = splat(-0.0);
        let x = _mm256_mul_pd(
            _mm256_sub_pd(_mm256_loadu_pd(s.as_ptr()), splat(z)),
            splat(scale),
        );
        let ax = _mm256_min_pd(_mm256_andnot_pd(sign, x), splat(6.0));
        let in_a = _mm256_cmp_pd::<_CMP_LT_OQ>(ax, splat(1.0));
        let in_b1 = _mm256_cmp_pd::<_CMP_LT_OQ>(ax, splat(2.5));
        let near = _mm256_cmp_pd::<_CMP_LT_OQ>(ax, splat(6.0));
        let (a, b1, n) = (
            _mm256_movemask_pd(in_a),
            _mm256_movemask_pd(in_b1),
            _mm256_movemask_pd(near),
        );
        let r = if n == 0 {
            splat(1.0) // every lane at |x| ≥ 6 (or NaN, restored below)
        } else if a == 0b1111 {
            _mm256_mul_pd(ax, poly16(|k| splat(A[k]), t_a(ax)))
        } else if a == 0 && b1 == 0b1111 {
            tail(ax, poly16(|k| splat(B1[k]), t_b(ax, 3.5, 1.5)), near)
        } else if b1 == 0 {
            tail(ax, poly16(|k| splat(B2[k]), t_b(ax, 8.5, 3.5)), near)
        } else {
            // lanes in different pieces: each takes its own t and coefficients
            let t = _mm256_blendv_pd(
                _mm256_blendv_pd(t_b(ax, 8.5, 3.5), t_b(ax, 3.5, 1.5), in_b1),
                t_a(ax),
                in_a,
            );
            // piece 2 + (−1 if in A) + (−1 if in A ∪ B1); lane l of a coefficient takes
            // the 64-bit element `piece` of its row: 32-bit indices 2·piece, 2·piece + 1
            let piece = _mm256_add_epi64(
                _mm256_set1_epi64x(2),
                _mm256_add_epi64(_mm256_castpd_si256(in_a), _mm256_castpd_si256(in_b1)),
            );
            let twice = _mm256_slli_epi64::<1>(piece);
            let high = _mm256_slli_epi64::<32>(_mm256_add_epi64(twice, _mm256_set1_epi64x(1)));
            let index = _mm256_or_si256(twice, high);
            let p = poly16(|k| pick(_mm256_loadu_pd(ROWS[k].as_ptr()), index), t);
            _mm256_blendv_pd(tail(ax, p, near), _mm256_mul_pd(ax, p), in_a)
        };
        // copysign(r, x); NaN stays NaN
        let signed = _mm256_or_pd(r, _mm256_and_pd(sign, x));
        let nan = _mm256_cmp_pd::<_CMP_UNORD_Q>(x, x);
        _mm256_storeu_pd(out.as_mut_ptr(), _mm256_blendv_pd(signed, x, nan));
    }
}

/// The widest vector instructions this processor offers for the hot loops.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simd {
    /// AVX-512F with FMA (8 lanes of f64).
    Avx512,
    /// AVX2 with FMA (4 lanes).
    Avx2,
    /// The baseline of the target (SSE2 on x86-64), no fused multiply-add.
    Portable,
}

/// Detects [`Simd`] (the processor's answer is cached by the standard library).
#[inline]
pub fn simd() -> Simd {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("fma") {
            return Simd::Avx512;
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            return Simd::Avx2;
        }
    }
    Simd::Portable
}

/// Calls `$generic::<FUSED>(args…)` compiled for the widest instruction set the
/// processor has: `with_simd!(f; a: &mut [f64] = values, …)`. The variants are plain
/// functions with `#[target_feature]` whose bodies inline the generic (which must be
/// `#[inline(always)]`), so the whole pass is compiled for AVX-512 or AVX2 with FMA.
/// The AVX-512 and AVX2 variants give identical results (the same fused operations,
/// lane by lane); the portable one rounds each multiply-add twice.
macro_rules! with_simd {
    ($generic:ident; $($arg:ident : $ty:ty = $value:expr),* $(,)?) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx512f,avx2,fma")]
            unsafe fn avx512($($arg: $ty),*) {
                $generic::<true>($($arg),*)
            }
            #[target_feature(enable = "avx2,fma")]
            unsafe fn avx2($($arg: $ty),*) {
                $generic::<true>($($arg),*)
            }
            match $crate::special::simd() {
                // SAFETY: the processor has these features (checked by `simd`).
                $crate::special::Simd::Avx512 => unsafe { avx512($($value),*) },
                $crate::special::Simd::Avx2 => unsafe { avx2($($value),*) },
                $crate::special::Simd::Portable => $generic::<false>($($value),*),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $generic::<false>($($value),*)
        }
    }};
}
pub(crate) use with_simd;

/// Replaces every value by its erf, with the widest vector instructions available.
#[cfg_attr(not(feature = "unstable-internals"), allow(dead_code))]
pub fn erf_in_place(values: &mut [f64]) {
    #[inline(always)]
    fn run<const FUSED: bool>(values: &mut [f64]) {
        // in place: the arguments are read before the results are written
        for chunk in values.chunks_mut(256) {
            let mut copy = [0.0; 256];
            copy[..chunk.len()].copy_from_slice(chunk);
            erf_of_offsets::<FUSED>(&copy[..chunk.len()], 0.0, 1.0, chunk);
        }
    }
    with_simd!(run; v: &mut [f64] = values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_matches_libm_to_the_last_places() {
        let mut worst: f64 = 0.0;
        let mut x = -7.0;
        while x < 7.0 {
            worst = worst.max((erf(x) - libm::erf(x)).abs());
            x += 0.000_731;
        }
        assert!(worst <= 3.0e-16, "max |erf − libm erf| = {worst:e}");
        for x in [0.0, 1.0, 2.5, 6.0, -1.0, 1e-300, 40.0, -1e300] {
            assert!((erf(x) - libm::erf(x)).abs() <= 2.3e-16, "erf({x})");
        }
        assert!(erf(f64::NAN).is_nan());
        assert_eq!(erf(-0.0).to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn small_arguments_keep_relative_accuracy() {
        for x in [1e-10, 3e-7, 1e-3] {
            let rel = (erf(x) - libm::erf(x)).abs() / libm::erf(x);
            assert!(rel < 4e-16, "erf({x}) relative error {rel:e}");
        }
    }

    #[test]
    fn array_version_agrees_with_scalar() {
        // Runs far in both tails (skipped) and near 0 (computed), and a remainder.
        let mut values: Vec<f64> = (0..1003).map(|i| (i as f64 - 500.0) / 41.0).collect();
        let scalar: Vec<f64> = values.iter().map(|&x| erf(x)).collect();
        erf_in_place(&mut values);
        for (a, b) in values.iter().zip(&scalar) {
            assert!((a - b).abs() <= 2.3e-16, "{a} vs {b}");
        }
    }

    #[test]
    fn vector_lanes_give_the_scalar_bits() {
        if simd() == Simd::Portable {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2,fma")]
            unsafe fn scalar(values: &mut [f64]) {
                for x in values {
                    *x = erf_with::<true>(*x);
                }
            }
            // In order (vectors mostly in one piece) and shuffled (lanes in different
            // pieces), with the pieces' ends, zeros, NaN and huge values.
            let mut values: Vec<f64> = (0..20_011)
                .map(|i| (i as f64 - 10_000.0) / 1234.5)
                .collect();
            // xorshift64*, uniform in [0, 1)
            let mut state = 3u64.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
            let mut uniform = || {
                state ^= state >> 12;
                state ^= state << 25;
                state ^= state >> 27;
                (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
            };
            let shuffled: Vec<f64> = (0..20_000).map(|_| 16.0 * uniform() - 8.0).collect();
            values.extend(shuffled);
            values.extend([
                0.0,
                -0.0,
                1.0,
                -1.0,
                2.5,
                -2.5,
                6.0,
                -6.0,
                f64::NAN,
                1e-300,
                40.0,
                -1e300,
            ]);
            let mut vector = values.clone();
            erf_in_place(&mut vector);
            let mut expected = values.clone();
            // SAFETY: the processor has AVX2 and FMA (`simd` is not Portable).
            unsafe { scalar(&mut expected) };
            for ((x, v), e) in values.iter().zip(&vector).zip(&expected) {
                assert!(
                    v.to_bits() == e.to_bits() || (v.is_nan() && e.is_nan()),
                    "erf({x}): vector {v:e}, scalar {e:e}"
                );
            }
        }
    }

    #[test]
    fn exp_neg_is_accurate() {
        let mut w = 0.0;
        while w < 36.0 {
            let rel = (exp_neg::<false>(w) - (-w).exp()).abs() / (-w).exp();
            assert!(rel < 4e-16, "exp(−{w}) relative error {rel:e}");
            w += 0.0173;
        }
    }
}
