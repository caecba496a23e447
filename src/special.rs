//! Special functions for the observation model, written so the compiler can run them
//! over whole arrays with SIMD: `erf` of many arguments at once (SPEC §6 needs one per
//! recorded sample and sensor every step).
//!
//! erf(x) for |x| < 1 is x·P_A(2x² − 1); for 1 ≤ |x| < 6 it is 1 − e^{−x²}·P_B(t) with
//! P_B fitting erfcx on [1, 2.5] and [2.5, 6]; beyond, ±1 (erfc(6) < 2^−55). The
//! polynomials are degree-18 Chebyshev interpolants (monomial form in t ∈ [−1, 1]);
//! the absolute error is about one unit in the last place, as a libm erf.

const A: [f64; 19] = [
    0.9654687386698673,
    -0.1405360890227171,
    0.019852496688983708,
    -0.0022854855611440673,
    0.0002175171560415978,
    -1.7537169441491903e-05,
    1.2233827383720688e-06,
    -7.511569160771804e-08,
    4.115800541481909e-09,
    -2.0352493691326077e-10,
    9.167689121058808e-12,
    -3.7911229980247085e-13,
    1.448830067131472e-14,
    -5.146101366355255e-16,
    1.707233598813928e-17,
    -5.312932221165996e-19,
    1.5569028694917454e-20,
    -4.324073100428106e-22,
    1.1342617354652484e-23,
];
const B1: [f64; 19] = [
    0.2849722347374364,
    -0.09823225913586393,
    0.031367041923986594,
    -0.009390935492459373,
    0.0026591791241936573,
    -0.0007168914456252124,
    0.00018495607833968411,
    -4.5856167052362756e-05,
    1.0962893607629422e-05,
    -2.5345110647073046e-06,
    5.680167343563448e-07,
    -1.236598236632184e-07,
    2.6200160920446488e-08,
    -5.4141292740262066e-09,
    1.0913862125386419e-09,
    -2.1212376757225127e-10,
    4.093847922889574e-11,
    -9.189420172081477e-12,
    1.691370878456324e-12,
];
const B2: [f64; 19] = [
    0.12934527478598792,
    -0.05065257997558998,
    0.019391340463739106,
    -0.0072669543166608746,
    0.0026690037168546486,
    -0.0009617329943690538,
    0.0003403116175739242,
    -0.0001183540692437326,
    4.048624541815416e-05,
    -1.3632246843805208e-05,
    4.5207167905676e-06,
    -1.476177437211989e-06,
    4.757207180019287e-07,
    -1.5312337863738423e-07,
    4.800033821552839e-08,
    -1.3135483422807304e-08,
    4.044217888551993e-09,
    -2.091295143503896e-09,
    6.19202332443258e-10,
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

fn erf_portable(values: &mut [f64]) {
    for v in values {
        *v = erf(*v);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn erf_avx2_fma(values: &mut [f64]) {
    for v in values {
        *v = erf_with::<true>(*v);
    }
}

/// Replaces every value by its erf, with AVX2 and FMA where the processor has them.
/// (Fused multiply-adds round once instead of twice: the two variants may differ in
/// the last place; one machine always takes the same one.)
pub fn erf_in_place(values: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        // SAFETY: the processor supports AVX2 and FMA, checked just above.
        unsafe { erf_avx2_fma(values) };
        return;
    }
    erf_portable(values);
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
        let mut values: Vec<f64> = (0..1000).map(|i| (i as f64 - 500.0) / 71.0).collect();
        let scalar: Vec<f64> = values.iter().map(|&x| erf(x)).collect();
        erf_in_place(&mut values);
        for (a, b) in values.iter().zip(&scalar) {
            assert!((a - b).abs() <= 2.3e-16, "{a} vs {b}");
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
