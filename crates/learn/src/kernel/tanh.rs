//! `tanh` without a libm call, in f64 and f32.
//!
//! A network spends most of its time in `tanh` (five calls in the 2-5-6 net
//! of the extra-fingers paper, next to 40 multiply-adds). The libm call
//! cannot be inlined or overlapped; these inline versions can. Both use
//! `tanh a = u / (u + 2)` with `u = eᵗ − 1`, `t = 2|a|`, which has no
//! cancellation for small `a`, and compute `eᵗ − 1` by Cody–Waite range
//! reduction `t = k ln 2 + r`, `|r| ≤ ln 2 / 2`, and a Taylor polynomial in
//! `r` evaluated in Estrin's scheme for short dependency chains.

/// `ln 2` split so that `k · LN2_HI` is exact for the `k` used here.
const LN2_HI: f64 = 0.693_147_180_369_123_8;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;

/// `1.5 · 2⁵²` and `1.5 · 2²³`: added to `|x| < 2⁵¹` (`2²²`), they leave
/// `x` rounded to the nearest integer in the low mantissa bits.
const ROUND_F64: f64 = 6_755_399_441_055_744.0;
const ROUND_F32: f32 = 12_582_912.0;

/// `1 / n!` for `n = 0..=13`, each correctly rounded (`n!` is exact).
const INV_FACTORIAL: [f64; 14] = {
    let mut table = [1.0; 14];
    let mut factorial = 1.0;
    let mut n = 1;
    while n < 14 {
        factorial *= n as f64;
        table[n] = 1.0 / factorial;
        n += 1;
    }
    table
};

/// `tanh x` within a few ulp of the correctly rounded value. Branch-free,
/// so loops over it vectorise.
#[inline]
pub(crate) fn tanh(x: f64) -> f64 {
    tanh_with::<false>(x)
}

/// [`tanh`] with fused multiply-adds: fewer instructions and shorter
/// chains, but only where the code is compiled with FMA (inside a pulp
/// vector dispatch); elsewhere each `mul_add` is a library call. Always
/// inlined, so that it takes on its caller's instruction set.
#[inline(always)]
pub(crate) fn tanh_fma(x: f64) -> f64 {
    tanh_with::<true>(x)
}

/// `a · b + c`, rounded once when `FUSED`.
#[inline(always)]
fn mul_add<const FUSED: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FUSED { a.mul_add(b, c) } else { a * b + c }
}

#[inline(always)]
fn tanh_with<const FUSED: bool>(x: f64) -> f64 {
    // tanh rounds to ±1 from |x| ≈ 19.06 on: clamp there (NaN too, which
    // is put back at the end).
    let a = x.abs();
    let u = exp_m1::<FUSED>(2.0 * if a < 19.1 { a } else { 19.1 });
    let t = (u / (u + 2.0)).copysign(x);
    if x.is_nan() { x } else { t }
}

/// `eᵗ − 1` for `0 ≤ t ≤ 40`.
#[inline(always)]
fn exp_m1<const FUSED: bool>(t: f64) -> f64 {
    let fma = mul_add::<FUSED>;
    // Nearest k by adding 1.5·2⁵²: the sum rounds to an integer, whose low
    // mantissa bits are k. Unlike a float-to-int cast this vectorises.
    let shifted = fma(t, core::f64::consts::LOG2_E, ROUND_F64);
    let kf = shifted - ROUND_F64;
    let k = shifted.to_bits().wrapping_sub(ROUND_F64.to_bits());
    let r = fma(-kf, LN2_LO, fma(-kf, LN2_HI, t));
    // r + r²/2! + … + r¹³/13!; the next term is below 1e-17 relative.
    let c = |n: usize| INV_FACTORIAL[n];
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let p01 = fma(c(3), r, c(2));
    let p23 = fma(c(5), r, c(4));
    let p45 = fma(c(7), r, c(6));
    let p67 = fma(c(9), r, c(8));
    let p89 = fma(c(11), r, c(10));
    let pab = fma(c(13), r, c(12));
    let q = fma(
        fma(pab, r2, p89),
        r8,
        fma(fma(p67, r2, p45), r4, fma(p23, r2, p01)),
    );
    let p = fma(r2, q, r);
    // 2ᵏ from its exponent bits; 0 ≤ k ≤ 56.
    let two_k = f64::from_bits((k + 1023) << 52);
    fma(two_k, p, two_k - 1.0)
}

/// `tanh x` in single precision, within a few ulp.
#[inline]
pub(crate) fn tanh_f32(x: f32) -> f32 {
    // tanh rounds to ±1 in f32 from |x| ≈ 9.01 on.
    let a = x.abs();
    let t = 2.0 * if a < 9.1 { a } else { 9.1 };
    let shifted = t * core::f32::consts::LOG2_E + ROUND_F32;
    let kf = shifted - ROUND_F32;
    let k = shifted.to_bits().wrapping_sub(ROUND_F32.to_bits());
    // ln 2 = 0.693_145_75 + 1.428_606_8e-6, the first with 16 trailing zero bits.
    let r = (t - kf * 0.693_145_75) - kf * 1.428_606_8e-6;
    let r2 = r * r;
    // r + r²/2! + … + r⁷/7!
    let q = (0.5 + r * (1.0 / 6.0))
        + r2 * ((1.0 / 24.0 + r * (1.0 / 120.0)) + r2 * (1.0 / 720.0 + r * (1.0 / 5040.0)));
    let p = r + r2 * q;
    let two_k = f32::from_bits((k + 127) << 23);
    let u = two_k * p + (two_k - 1.0);
    let t = (u / (u + 2.0)).copysign(x);
    if x.is_nan() { x } else { t }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ulps(a: f64, b: f64) -> f64 {
        ((a - b) / (b.abs().max(f64::MIN_POSITIVE) * f64::EPSILON)).abs()
    }

    #[test]
    fn special_values() {
        for tanh in [tanh, tanh_fma] {
            assert_eq!(tanh(0.0), 0.0);
            assert!(tanh(-0.0).is_sign_negative());
            assert_eq!(tanh(30.0), 1.0);
            assert_eq!(tanh(f64::NEG_INFINITY), -1.0);
            assert!(tanh(f64::NAN).is_nan());
            assert_eq!(tanh(1e-300), 1e-300);
        }
        assert_eq!(tanh_f32(20.0), 1.0);
        assert!(tanh_f32(f32::NAN).is_nan());
    }

    #[test]
    fn dense_sweep_is_within_four_ulp_of_libm() {
        for tanh in [tanh, tanh_fma] {
            let mut worst: f64 = 0.0;
            for i in -200_000..=200_000 {
                let x = i as f64 * 1e-4;
                worst = worst.max(ulps(tanh(x), x.tanh()));
            }
            assert!(worst <= 4.0, "worst error {worst} ulp");
        }
        let mut worst32: f32 = 0.0;
        for i in -100_000..=100_000 {
            let x = i as f32 * 1e-4;
            let exact = (x as f64).tanh();
            let e = ((tanh_f32(x) as f64 - exact) / (exact.abs().max(1e-30) * f32::EPSILON as f64))
                .abs() as f32;
            worst32 = worst32.max(e);
        }
        assert!(worst32 <= 4.0, "worst f32 error {worst32} ulp");
    }

    proptest! {
        #[test]
        fn matches_libm_everywhere(x in -25.0f64..25.0) {
            prop_assert!(ulps(tanh(x), x.tanh()) <= 4.0);
            prop_assert!(ulps(tanh_fma(x), x.tanh()) <= 4.0);
        }

        #[test]
        fn is_odd_and_bounded(x in -1e3f64..1e3) {
            prop_assert_eq!(tanh(-x), -tanh(x));
            prop_assert!(tanh(x).abs() <= 1.0);
        }
    }
}
