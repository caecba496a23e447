//! Special functions for the observation model, written so the compiler can run them
//! over whole arrays with SIMD: `erf` of many arguments at once (SPEC §6 needs one per
//! recorded sample and sensor every step).
//!
//! erf(x) is odd; for |x| < 3 it is x·P(2x²/9 − 1), for 3 ≤ |x| < 4 it is 1 − P(t) with
//! P fitting erfc itself, for 4 ≤ |x| < 6 it is 1 − e^{−x²}·P(t) with P fitting erfcx (t
//! affine in |x|), and beyond, ±1 (erfc(6) < 2^−55, so erf(6) rounds to 1). The first two
//! pieces need no exponential (most arguments fall there); in the last, erf is 1 minus
//! a few units in the last place, and the SPEC's differences of erf are made of those
//! units, so erfc is computed to a relative accuracy and erf rounds as a libm erf does.
//! The polynomials are Chebyshev interpolants (degree 22, 16 and 16; monomial form in
//! t ∈ [−1, 1]; made by `scripts/erf-coefficients.py`), evaluated by Estrin's scheme so
//! that one value's multiply-adds do not wait on each other. The absolute error stays
//! below 4.5e-16 (four units in the last place of values near 1).

const NEAR: [f64; 23] = [
    0.470131824721597,
    -0.2287983322302542,
    0.1574966938789657,
    -0.11009416195854309,
    0.07253517340556982,
    -0.04386415958786844,
    0.02414569059739015,
    -0.012094705465010135,
    0.00553024659401922,
    -0.0023187407977760667,
    0.0008958822948243093,
    -0.00032051062079518764,
    0.00010666243035946469,
    -3.315856628163796e-05,
    9.666528900849341e-06,
    -2.651695399140697e-06,
    6.868469434108184e-07,
    -1.6877934867676765e-07,
    3.928091183210497e-08,
    -8.4733712116871e-09,
    1.7986285665403995e-09,
    -4.559415964354773e-10,
    8.681285882530099e-11,
];
const MID: [f64; 17] = [
    7.430983723414128e-07,
    -2.699713388684737e-06,
    4.724498430211108e-06,
    -5.286938719890105e-06,
    4.23236317709234e-06,
    -2.566133814833159e-06,
    1.2147538494624603e-06,
    -4.546308966011726e-07,
    1.3382490644838658e-07,
    -2.9942798640112685e-08,
    4.532235618936637e-09,
    -2.173454458333863e-10,
    -1.083275095678068e-10,
    3.704656924408113e-11,
    -5.65176296514455e-12,
    4.7183739901332935e-14,
    1.363407168932516e-13,
];
const FAR: [f64; 17] = [
    0.11070463773306863,
    -0.021332789764826308,
    0.004040688908937075,
    -0.0007528968134274429,
    0.00013810242090033954,
    -2.4953883568128706e-05,
    4.4443343492985714e-06,
    -7.806319626987718e-07,
    1.3529365302452254e-07,
    -2.3147442750962905e-08,
    3.911235575229903e-09,
    -6.530435800013467e-10,
    1.0775422677534866e-10,
    -1.7487307640493828e-11,
    2.8223551375217665e-12,
    -5.033015540266547e-13,
    7.935106373004748e-14,
];

/// Where the pieces end: |x| below `NEAR_END`, below `MID_END`, below `FAR_END`, beyond.
const NEAR_END: f64 = 3.0;
const MID_END: f64 = 4.0;
const FAR_END: f64 = 6.0;

/// t = a·w + b of each piece (w = x² for the near piece, |x| for the tails), mapping the
/// piece onto [−1, 1].
const NEAR_T: (f64, f64) = (2.0 / (NEAR_END * NEAR_END), -1.0);
const MID_T: (f64, f64) = tail_t(NEAR_END, MID_END);
const FAR_T: (f64, f64) = tail_t(MID_END, FAR_END);

const fn tail_t(lo: f64, hi: f64) -> (f64, f64) {
    (2.0 / (hi - lo), -(hi + lo) / (hi - lo))
}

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

/// Σ_{k<17} c(k) t^k by Estrin's scheme: pairs c(2k) + c(2k+1)·t, then pairs of those
/// with t², t⁴, …, the odd last value carried up (depth 5 instead of Horner's 16, so one
/// value's multiply-adds run side by side). `mul(a, b)` and `mad(a, b, c)` = a·b + c are
/// the arithmetic of one value or of a vector: a macro, so that the scalar and vector
/// forms of erf run one sequence of operations, written once.
macro_rules! estrin17 {
    ($c:expr, $t:expr, $mul:expr, $mad:expr) => {{
        let (c, t, mul, mad) = ($c, $t, $mul, $mad);
        let t2 = mul(t, t);
        let t4 = mul(t2, t2);
        let t8 = mul(t4, t4);
        let t16 = mul(t8, t8);
        let e = |k: usize| mad(c(2 * k + 1), t, c(2 * k));
        let f = |k: usize| mad(e(2 * k + 1), t2, e(2 * k));
        let g0 = mad(f(1), t4, f(0));
        let g1 = mad(f(3), t4, f(2));
        mad(c(16), t16, mad(g1, t8, g0))
    }};
}

/// Σ_{k<23} c(k) t^k, the same scheme. With c(17..23) = 0 it gives the bits of
/// `estrin17!` on c(0..17) (every extra step is an exact fma(0, ·, v) = v), which the
/// vector form relies on when lanes of different pieces share one polynomial.
macro_rules! estrin23 {
    ($c:expr, $t:expr, $mul:expr, $mad:expr) => {{
        let (c, t, mul, mad) = ($c, $t, $mul, $mad);
        let t2 = mul(t, t);
        let t4 = mul(t2, t2);
        let t8 = mul(t4, t4);
        let t16 = mul(t8, t8);
        let e = |k: usize| mad(c(2 * k + 1), t, c(2 * k));
        let f = |k: usize| mad(e(2 * k + 1), t2, e(2 * k));
        let f5 = mad(c(22), t2, e(10));
        let g0 = mad(f(1), t4, f(0));
        let g1 = mad(f(3), t4, f(2));
        let g2 = mad(f5, t4, f(4));
        mad(g2, t16, mad(g1, t8, g0))
    }};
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
/// The Taylor polynomial is evaluated by Estrin's scheme, like `estrin17!`.
#[inline(always)]
fn exp_neg<const FUSED: bool>(w: f64) -> f64 {
    let y = -w.min(40.0);
    let kd = y * std::f64::consts::LOG2_E + EXP_MAGIC;
    let n = kd - EXP_MAGIC;
    let r = mad::<FUSED>(-n, LN2_LO, mad::<FUSED>(-n, LN2_HI, y)); // |r| ≤ ln2 / 2
                                                                   // 1 + r(1 + r(1/2 + r·Q(r))): the last steps by Horner's rule (one rounding near
                                                                   // the result), Q = Σ_{k≥3} r^{k−3}/k! by Estrin's scheme
    let c = &EXP_TAYLOR[3..];
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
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

/// a·b, for the scalar form of `estrin17!` / `estrin23!`.
#[inline(always)]
fn mul(a: f64, b: f64) -> f64 {
    a * b
}

/// erf(x), branch-free so that loops over it vectorise.
#[inline(always)]
#[cfg_attr(not(feature = "unstable-internals"), allow(dead_code))]
pub fn erf(x: f64) -> f64 {
    erf_with::<false>(x)
}

#[inline(always)]
fn erf_with<const FUSED: bool>(x: f64) -> f64 {
    let ax = x.abs().min(FAR_END);
    let r = if ax < NEAR_END {
        let t = mad::<FUSED>(ax * ax, NEAR_T.0, NEAR_T.1);
        ax * estrin23!(|k| NEAR[k], t, mul, mad::<FUSED>)
    } else if ax < MID_END {
        1.0 - estrin17!(
            |k| MID[k],
            mad::<FUSED>(ax, MID_T.0, MID_T.1),
            mul,
            mad::<FUSED>
        )
    } else if ax < FAR_END {
        let t = mad::<FUSED>(ax, FAR_T.0, FAR_T.1);
        let p = estrin17!(|k| FAR[k], t, mul, mad::<FUSED>);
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
        // the last one to three values as one more vector, padded with a copy of the
        // last value (so it stays in one piece); the lanes are independent, so the
        // values get the bits of the scalar form all the same
        let (rest, outs) = (fours.remainder(), outs.into_remainder());
        if let Some(&last) = rest.last() {
            let (mut padded, mut result) = ([last; 4], [0.0; 4]);
            padded[..rest.len()].copy_from_slice(rest);
            // SAFETY: as above.
            unsafe { vector::erf4(&padded, z, scale, &mut result) }
            outs.copy_from_slice(&result[..rest.len()]);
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
/// AVX2 (the pieces' coefficients are chosen per lane), so it is written out. A vector
/// whose lanes all lie in one piece evaluates that piece alone (trajectories are smooth,
/// so most do); the others take every lane's coefficients from a row of the three pieces.
#[cfg(target_arch = "x86_64")]
mod vector {
    use super::{EXP_MAGIC, EXP_TAYLOR, LN2_HI, LN2_LO};
    use super::{FAR, FAR_END, FAR_T, MID, MID_END, MID_T, NEAR, NEAR_END, NEAR_T};
    use std::arch::x86_64::*;

    /// Row k: NEAR[k], MID[k], FAR[k] (0 past a tail's degree) and a pad, so that one
    /// permutation gives every lane its piece's coefficient.
    static ROWS: [[f64; 4]; 23] = {
        let mut rows = [[0.0; 4]; 23];
        let mut k = 0;
        while k < 23 {
            rows[k][0] = NEAR[k];
            if k < 17 {
                rows[k][1] = MID[k];
                rows[k][2] = FAR[k];
            }
            k += 1;
        }
        rows
    };
    /// The t of every piece, as rows like [`ROWS`]: (a, b) of t = a·w + b.
    static T_SCALE: [f64; 4] = [NEAR_T.0, MID_T.0, FAR_T.0, 0.0];
    static T_OFFSET: [f64; 4] = [NEAR_T.1, MID_T.1, FAR_T.1, 0.0];

    #[inline(always)]
    unsafe fn splat(v: f64) -> __m256d {
        _mm256_set1_pd(v)
    }

    #[inline(always)]
    unsafe fn fma(a: __m256d, b: __m256d, c: __m256d) -> __m256d {
        _mm256_fmadd_pd(a, b, c)
    }

    #[inline(always)]
    unsafe fn mul(a: __m256d, b: __m256d) -> __m256d {
        _mm256_mul_pd(a, b)
    }

    /// The 64-bit elements of `row` that the 32-bit index pairs of `index` name.
    #[inline(always)]
    unsafe fn pick(row: __m256d, index: __m256i) -> __m256d {
        _mm256_castsi256_pd(_mm256_permutevar8x32_epi32(_mm256_castpd_si256(row), index))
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

    /// t = a·w + b of one piece for every lane.
    #[inline(always)]
    unsafe fn t_of(w: __m256d, (a, b): (f64, f64)) -> __m256d {
        fma(w, splat(a), splat(b))
    }

    /// out[l] = erf((s[l] − z) · scale) for the four lanes l.
    ///
    /// # Safety
    /// The processor must have AVX2 and FMA, and `s` and `out` hold at least 4 values.
    // (a target-feature function, so that the closures of `estrin17!` / `estrin23!`
    // are compiled with AVX2 and FMA too; inlined into its callers, which have both)
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn erf4(s: &[f64], z: f64, scale: f64, out: &mut [f64]) {
        debug_assert!(s.len() >= 4 && out.len() >= 4);
        let (sign, one) = (splat(-0.0), splat(1.0));
        let x = _mm256_mul_pd(
            _mm256_sub_pd(_mm256_loadu_pd(s.as_ptr()), splat(z)),
            splat(scale),
        );
        let ax = _mm256_min_pd(_mm256_andnot_pd(sign, x), splat(FAR_END));
        let near = _mm256_cmp_pd::<_CMP_LT_OQ>(ax, splat(NEAR_END));
        let mid = _mm256_cmp_pd::<_CMP_LT_OQ>(ax, splat(MID_END));
        let far = _mm256_cmp_pd::<_CMP_LT_OQ>(ax, splat(FAR_END));
        let (n, m, f) = (
            _mm256_movemask_pd(near),
            _mm256_movemask_pd(mid),
            _mm256_movemask_pd(far),
        );
        let r = if f == 0 {
            one // every lane at |x| ≥ 6 (or NaN, restored below)
        } else if n == 0b1111 {
            let t = t_of(_mm256_mul_pd(ax, ax), NEAR_T);
            _mm256_mul_pd(ax, estrin23!(|k| splat(NEAR[k]), t, mul, fma))
        } else if n == 0 && m == 0b1111 {
            _mm256_sub_pd(one, estrin17!(|k| splat(MID[k]), t_of(ax, MID_T), mul, fma))
        } else if m == 0 {
            let p = estrin17!(|k| splat(FAR[k]), t_of(ax, FAR_T), mul, fma);
            let e = exp_neg(_mm256_mul_pd(ax, ax));
            _mm256_blendv_pd(one, _mm256_fnmadd_pd(e, p, one), far)
        } else {
            // lanes in different pieces: piece 2 − [near] − [mid] (a true mask is −1);
            // lane l takes the 64-bit element `piece` of a row: 32-bit indices 2·piece,
            // 2·piece + 1
            let piece = _mm256_add_epi64(
                _mm256_set1_epi64x(2),
                _mm256_add_epi64(_mm256_castpd_si256(near), _mm256_castpd_si256(mid)),
            );
            let twice = _mm256_slli_epi64::<1>(piece);
            let high = _mm256_slli_epi64::<32>(_mm256_add_epi64(twice, _mm256_set1_epi64x(1)));
            let index = _mm256_or_si256(twice, high);
            let w = _mm256_blendv_pd(ax, _mm256_mul_pd(ax, ax), near);
            let t = fma(
                w,
                pick(_mm256_loadu_pd(T_SCALE.as_ptr()), index),
                pick(_mm256_loadu_pd(T_OFFSET.as_ptr()), index),
            );
            let row = |k: usize| pick(_mm256_loadu_pd(ROWS[k].as_ptr()), index);
            let p = estrin23!(row, t, mul, fma);
            // 1 − p for the mid piece, 1 − e^{−x²}·p for the far one (if any lane is there)
            let scaled = if f & !m == 0 {
                one
            } else {
                _mm256_blendv_pd(exp_neg(_mm256_mul_pd(ax, ax)), one, mid)
            };
            let tails = _mm256_blendv_pd(one, _mm256_fnmadd_pd(scaled, p, one), far);
            _mm256_blendv_pd(tails, _mm256_mul_pd(ax, p), near)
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
        // four units in the last place near 1 (this erf) plus one (libm's)
        assert!(worst <= 5.6e-16, "max |erf − libm erf| = {worst:e}");
        for x in [0.0, 1.0, 2.5, 6.0, -1.0, 1e-300, 40.0, -1e300] {
            assert!((erf(x) - libm::erf(x)).abs() <= 2.3e-16, "erf({x})");
        }
        assert!(erf(f64::NAN).is_nan());
        assert_eq!(erf(-0.0).to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn erf_is_within_four_units_of_the_true_value() {
        // erf at 150 bits (mpmath), rounded to f64
        let exact = [
            (0.01, 0.011283415555849618),
            (0.3, 0.3286267594591274),
            (0.61, 0.6116812188758802),
            (1.0, 0.8427007929497149),
            (1.42, 0.9553761786408962),
            (1.81, 0.9895245446219444),
            (1.93, 0.9936556501704964),
            (2.2, 0.9981371537020182),
            (2.6, 0.9997639655834707),
            (2.99, 0.9999764743969194),
            (3.0, 0.9999779095030014),
            (3.3, 0.9999969422902035),
            (3.9, 0.9999999652077514),
            (4.25, 0.9999999981494259),
            (4.6, 0.999999999922504),
            (5.2, 0.9999999999998075),
            (5.8, 0.9999999999999998),
            (5.95, 1.0),
        ];
        for (x, want) in exact {
            for (x, want) in [(x, want), (-x, -want)] {
                let got = erf(x);
                assert!(
                    (got - want).abs() <= 4.5e-16,
                    "erf({x}) = {got:e}, want {want:e}"
                );
                let mut lane = [x; 4];
                erf_in_place(&mut lane);
                assert!(
                    (lane[0] - want).abs() <= 4.5e-16,
                    "vector erf({x}) = {:e}",
                    lane[0]
                );
            }
        }
    }

    #[test]
    fn the_far_tail_rounds_as_one_minus_erfc() {
        // There erf is 1 minus a few units in the last place, and the SPEC's erf
        // differences are made of them: erfc must be nearly exact for erf to round as
        // 1 − erfc does (libm's erfc: within an ulp of erfc, far below erf's rounding).
        let mut x = 4.0;
        while x < 6.5 {
            let want = 1.0 - libm::erfc(x);
            let mut lanes = [x, -x, x, -x];
            erf_in_place(&mut lanes);
            assert_eq!(erf(x), want, "erf({x})");
            assert_eq!(lanes, [want, -want, want, -want], "vector erf({x})");
            x += 0.000_377;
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
}
