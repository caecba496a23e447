//! Special functions for the observation model, written so the compiler can run them
//! over whole arrays with SIMD: `erf` of many arguments at once (SPEC §6 needs one per
//! recorded sample and sensor every step).
//!
//! erf(x) for |x| < 1 is x·P_A(2x² − 1); for 1 ≤ |x| < 6 it is 1 − e^{−x²}·P_B(t) with
//! P_B fitting erfcx on [1, 2.5] and [2.5, 6]; beyond, ±1 (erfc(6) < 2^−55). The
//! polynomials are degree-16 Chebyshev interpolants (monomial form in t ∈ [−1, 1]);
//! the absolute error is about one unit in the last place, as a libm erf.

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

/// e^{−w} for w ≥ 0 (w above 40 is taken as 40: the callers only need it below 36).
#[inline(always)]
fn exp_neg<const FUSED: bool>(w: f64) -> f64 {
    const MAGIC: f64 = 6755399441055744.0; // 1.5·2^52: adding it rounds to an integer
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    let y = -w.min(40.0);
    let kd = y * std::f64::consts::LOG2_E + MAGIC;
    let n = kd - MAGIC;
    let r = mad::<FUSED>(-n, LN2_LO, mad::<FUSED>(-n, LN2_HI, y)); // |r| ≤ ln2 / 2
                                                                   // e^r by its Taylor series to r^13 (remainder below 2^−56 relative)
    let mut p = 1.0 / 6_227_020_800.0;
    for inv_factorial in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = mad::<FUSED>(p, r, inv_factorial);
    }
    // 2^n from the integer sitting in kd's low bits
    let n_bits = kd.to_bits().wrapping_sub(MAGIC.to_bits()) as i64;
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
    let t = if in_a {
        2.0 * ax * ax - 1.0
    } else if in_b1 {
        (2.0 * ax - 3.5) * (1.0 / 1.5)
    } else {
        (2.0 * ax - 8.5) * (1.0 / 3.5)
    };
    let mut p = 0.0;
    for k in (0..A.len()).rev() {
        let c = if in_a {
            A[k]
        } else if in_b1 {
            B1[k]
        } else {
            B2[k]
        };
        p = mad::<FUSED>(p, t, c);
    }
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

/// erf of every value, inlined into the caller's instruction set. With `FUSED` (the
/// caller is compiled with AVX2 and FMA) sixteen values at a time go through
/// [`vector::erf_in_place_n`], which gives the same bits as [`erf_with`] lane by lane; without,
/// runs of 8 values all at |x| ≥ 6 (erf = ±1 exactly in f64) skip the polynomial.
#[inline(always)]
pub(crate) fn erf_slice<const FUSED: bool>(values: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if FUSED {
        // SAFETY (both loops): FUSED callers are compiled with (and run on) AVX2 and
        // FMA; each chunk holds exactly the values the call reads.
        let mut sixteens = values.chunks_exact_mut(16);
        for chunk in &mut sixteens {
            unsafe { vector::erf_in_place_n::<4>(chunk) }
        }
        let mut fours = sixteens.into_remainder().chunks_exact_mut(4);
        for chunk in &mut fours {
            unsafe { vector::erf_in_place_n::<1>(chunk) }
        }
        for x in fours.into_remainder() {
            *x = erf_with::<FUSED>(*x);
        }
        return;
    }
    // Plain loops, no closures: a closure that is not inlined would be compiled
    // without the caller's target features (and call a software fma).
    let mut chunks = values.chunks_exact_mut(8);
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
/// out. Vectors whose lanes all lie in one piece (|x| < 1, [1, 2.5), [2.5, 6) or
/// beyond) evaluate that piece alone (trajectories are smooth, so most do), several
/// vectors at once so the chains of dependent multiply-adds overlap.
#[cfg(target_arch = "x86_64")]
mod vector {
    use super::{A, B1, B2};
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

    /// Horner's rule on `N` vectors, each lane with the coefficients of its piece
    /// (0: A, 1: B1, 2: B2), the steps interleaved over the vectors.
    #[inline(always)]
    unsafe fn horner_mixed_n<const N: usize>(
        t: &[__m256d; N],
        piece: &[__m256i; N],
    ) -> [__m256d; N] {
        // lane l of the result takes the 64-bit element piece[l] of the row: 32-bit
        // indices 2·piece and 2·piece + 1
        let mut index = [_mm256_setzero_si256(); N];
        for v in 0..N {
            let twice = _mm256_slli_epi64::<1>(piece[v]);
            let high = _mm256_slli_epi64::<32>(_mm256_add_epi64(twice, _mm256_set1_epi64x(1)));
            index[v] = _mm256_or_si256(twice, high);
        }
        let row = _mm256_loadu_pd(ROWS[16].as_ptr());
        let mut p = [splat(0.0); N];
        for v in 0..N {
            p[v] = pick(row, index[v]); // = fma(0, t, c[16])
        }
        for k in (0..16).rev() {
            let row = _mm256_loadu_pd(ROWS[k].as_ptr());
            for v in 0..N {
                p[v] = _mm256_fmadd_pd(p[v], t[v], pick(row, index[v]));
            }
        }
        p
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

    /// `exp_neg::<true>` on four lanes.
    #[inline(always)]
    unsafe fn exp_neg(w: __m256d) -> __m256d {
        const MAGIC: f64 = 6755399441055744.0;
        const LN2_HI: f64 = 6.931_471_803_691_238e-1;
        const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
        let y = _mm256_xor_pd(splat(-0.0), _mm256_min_pd(w, splat(40.0)));
        let kd = _mm256_add_pd(
            _mm256_mul_pd(y, splat(std::f64::consts::LOG2_E)),
            splat(MAGIC),
        );
        let n = _mm256_sub_pd(kd, splat(MAGIC));
        let r = _mm256_fnmadd_pd(n, splat(LN2_LO), _mm256_fnmadd_pd(n, splat(LN2_HI), y));
        let mut p = splat(1.0 / 6_227_020_800.0);
        for inv_factorial in [
            1.0 / 479_001_600.0,
            1.0 / 39_916_800.0,
            1.0 / 3_628_800.0,
            1.0 / 362_880.0,
            1.0 / 40_320.0,
            1.0 / 5_040.0,
            1.0 / 720.0,
            1.0 / 120.0,
            1.0 / 24.0,
            1.0 / 6.0,
            0.5,
            1.0,
            1.0,
        ] {
            p = _mm256_fmadd_pd(p, r, splat(inv_factorial));
        }
        let n_bits = _mm256_sub_epi64(
            _mm256_castpd_si256(kd),
            _mm256_set1_epi64x(MAGIC.to_bits() as i64),
        );
        let scale = _mm256_slli_epi64::<52>(_mm256_add_epi64(n_bits, _mm256_set1_epi64x(1023)));
        _mm256_mul_pd(p, _mm256_castsi256_pd(scale))
    }

    /// Σ c[k] t^k on `N` vectors at once, the Horner steps interleaved so that the
    /// chains of dependent multiply-adds overlap.
    #[inline(always)]
    unsafe fn horner_n<const N: usize>(c: &[f64; 17], t: &[__m256d; N]) -> [__m256d; N] {
        let mut p = [splat(c[16]); N]; // = fma(0, t, c[16])
        for k in (0..16).rev() {
            let ck = splat(c[k]);
            for v in 0..N {
                p[v] = _mm256_fmadd_pd(p[v], t[v], ck);
            }
        }
        p
    }

    /// erf of the `4·N` values of `chunk`, in place. The `N` vectors take one path:
    /// one piece's polynomial if all their lanes lie in it, else each lane its own.
    ///
    /// # Safety
    /// The processor must have AVX2 and FMA, and `chunk` hold at least `4·N` values.
    #[inline(always)]
    pub(super) unsafe fn erf_in_place_n<const N: usize>(chunk: &mut [f64]) {
        debug_assert!(chunk.len() >= 4 * N);
        let sign = splat(-0.0);
        let zero = _mm256_setzero_pd();
        let (mut x, mut ax) = ([zero; N], [zero; N]);
        let (mut in_a, mut in_b1, mut near) = ([zero; N], [zero; N], [zero; N]);
        // bits of the lanes in A, in A ∪ B1, below 6, over all N vectors
        let (mut all_a, mut any_a, mut all_b1, mut any_b1, mut any_near) =
            (true, false, true, false, false);
        for v in 0..N {
            x[v] = _mm256_loadu_pd(chunk.as_ptr().add(4 * v));
            ax[v] = _mm256_min_pd(_mm256_andnot_pd(sign, x[v]), splat(6.0));
            in_a[v] = _mm256_cmp_pd::<_CMP_LT_OQ>(ax[v], splat(1.0));
            in_b1[v] = _mm256_cmp_pd::<_CMP_LT_OQ>(ax[v], splat(2.5));
            near[v] = _mm256_cmp_pd::<_CMP_LT_OQ>(ax[v], splat(6.0));
            let (a, b1, n) = (
                _mm256_movemask_pd(in_a[v]),
                _mm256_movemask_pd(in_b1[v]),
                _mm256_movemask_pd(near[v]),
            );
            all_a &= a == 0b1111;
            any_a |= a != 0;
            all_b1 &= b1 == 0b1111;
            any_b1 |= b1 != 0;
            any_near |= n != 0;
        }
        let mut t = [zero; N];
        let mut r = [splat(1.0); N];
        if !any_near {
            // every lane at |x| ≥ 6: ±1
        } else if all_a {
            for v in 0..N {
                t[v] = t_a(ax[v]);
            }
            let p = horner_n(&A, &t);
            for v in 0..N {
                r[v] = _mm256_mul_pd(ax[v], p[v]);
            }
        } else if !any_a && all_b1 {
            for v in 0..N {
                t[v] = t_b(ax[v], 3.5, 1.5);
            }
            let p = horner_n(&B1, &t);
            for v in 0..N {
                r[v] = tail(ax[v], p[v], near[v]);
            }
        } else if !any_b1 {
            for v in 0..N {
                t[v] = t_b(ax[v], 8.5, 3.5);
            }
            let p = horner_n(&B2, &t);
            for v in 0..N {
                r[v] = tail(ax[v], p[v], near[v]);
            }
        } else {
            // lanes in different pieces: each takes its own t and coefficients
            let mut piece = [_mm256_setzero_si256(); N];
            for v in 0..N {
                let (ax, in_a, in_b1) = (ax[v], in_a[v], in_b1[v]);
                t[v] = _mm256_blendv_pd(
                    _mm256_blendv_pd(t_b(ax, 8.5, 3.5), t_b(ax, 3.5, 1.5), in_b1),
                    t_a(ax),
                    in_a,
                );
                // 2 + (−1 if in A) + (−1 if in A ∪ B1)
                piece[v] = _mm256_add_epi64(
                    _mm256_set1_epi64x(2),
                    _mm256_add_epi64(_mm256_castpd_si256(in_a), _mm256_castpd_si256(in_b1)),
                );
            }
            let p = horner_mixed_n(&t, &piece);
            for v in 0..N {
                r[v] = _mm256_blendv_pd(
                    tail(ax[v], p[v], near[v]),
                    _mm256_mul_pd(ax[v], p[v]),
                    in_a[v],
                );
            }
        }
        for v in 0..N {
            // copysign(r, x); NaN stays NaN
            let signed = _mm256_or_pd(r[v], _mm256_and_pd(sign, x[v]));
            let nan = _mm256_cmp_pd::<_CMP_UNORD_Q>(x[v], x[v]);
            _mm256_storeu_pd(
                chunk.as_mut_ptr().add(4 * v),
                _mm256_blendv_pd(signed, x[v], nan),
            );
        }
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
    with_simd!(erf_slice; v: &mut [f64] = values)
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
