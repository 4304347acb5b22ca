//! Sine and cosine together for joint angles, the inner step of forward
//! kinematics.

/// π/2 in three parts of 33 significant bits or fewer, so that `k` times
/// the first two is exact for `|k| < 2²⁰` (fdlibm's split).
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21;

/// Largest `|x|` reduced here; beyond it, std's full reduction.
const FAST_RANGE: f64 = 1e5;

/// `(sin x, cos x)`, each within `f64::EPSILON` of std's for `|x| ≤ 1e5`
/// (half of it below 1e4) and equal to std's beyond.
///
/// The angle is reduced by multiples of π/2 (Cody and Waite's three-part
/// subtraction) to `[−π/4, π/4]`, where the Taylor series to x¹⁵ and x¹⁶
/// are below half an ulp from the true values. It costs about a third of
/// the instructions of the C library's `sincos`, whose reduction is built
/// for any `f64`; FK needs the few radians of a joint.
///
/// ```
/// let (s, c) = phalanx_math::sin_cos(2.0);
/// assert!((s - 2f64.sin()).abs() <= 2.0 * f64::EPSILON);
/// assert!((c - 2f64.cos()).abs() <= 2.0 * f64::EPSILON);
/// assert!(phalanx_math::sin_cos(f64::NAN).0.is_nan());
/// ```
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // NaN and infinities go to std as well, which makes them NaN.
    if x.is_nan() || x.abs() > FAST_RANGE {
        return x.sin_cos();
    }
    // The nearest integer by the 1.5 · 2⁵² trick: adding it rounds away
    // the fraction (ties to even), with no call to the C library's round.
    const ROUNDER: f64 = 6_755_399_441_055_744.0;
    let k = (x * std::f64::consts::FRAC_2_PI + ROUNDER) - ROUNDER;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let (s, c) = (sin_series(r), cos_series(r));
    // The quadrant: k mod 4, for k of either sign.
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// 1/n! of the sine's terms from x³ to x¹⁵, and of the cosine's from x²
/// to x¹⁶.
const SIN: [f64; 7] = [
    1.0 / 6.0,
    1.0 / 120.0,
    1.0 / 5_040.0,
    1.0 / 362_880.0,
    1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    1.0 / 1_307_674_368_000.0,
];
const COS: [f64; 8] = [
    0.5,
    1.0 / 24.0,
    1.0 / 720.0,
    1.0 / 40_320.0,
    1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// `c₀ − z (c₁ − z (c₂ − …))` by Horner's rule, the last coefficient first.
#[inline]
fn alternating<const N: usize>(z: f64, c: &[f64; N]) -> f64 {
    c.iter()
        .rev()
        .copied()
        .reduce(|p, c| c - z * p)
        .unwrap_or(0.0)
}

/// sin r for |r| ≤ π/4.
#[inline]
fn sin_series(r: f64) -> f64 {
    let z = r * r;
    r - r * z * alternating(z, &SIN)
}

/// cos r for |r| ≤ π/4.
#[inline]
fn cos_series(r: f64) -> f64 {
    let z = r * r;
    1.0 - z * alternating(z, &COS)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ulps between two values of the same sign (or both tiny).
    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (f64::EPSILON * a.abs().max(b.abs()).max(f64::MIN_POSITIVE))
    }

    #[test]
    fn agrees_with_std_over_every_quadrant_and_far_out() {
        let mut rng = crate::SplitMix64::new(8);
        let mut worst = 0.0f64;
        for scale in [1e-8, 0.5, 1.0, 4.0, 30.0, 1e3, 1e5] {
            for _ in 0..20_000 {
                let x = scale * (2.0 * rng.uniform() - 1.0);
                let (s, c) = sin_cos(x);
                let (ws, wc) = x.sin_cos();
                // Against the larger of the pair, so that a value near
                // zero is judged on the scale of the unit circle.
                let err = (s - ws).abs().max((c - wc).abs()) / f64::EPSILON;
                worst = worst.max(err);
                // Half an epsilon up to 1e4 rad; the reduction's last part
                // brings 1e5 within one.
                let bound = if scale < 1e5 { 0.5 } else { 1.0 };
                assert!(err <= bound, "{x}: {s} {c} against {ws} {wc}");
            }
        }
        // Not the identity, nor std itself in disguise below 1e5.
        assert!(worst > 0.0);
        // Quadrant boundaries, both signs, and the exact values there.
        for k in -8..=8 {
            let x = f64::from(k) * std::f64::consts::FRAC_PI_2;
            let (s, c) = sin_cos(x);
            let (ws, wc) = x.sin_cos();
            assert!((s - ws).abs() <= 2.0 * f64::EPSILON && (c - wc).abs() <= 2.0 * f64::EPSILON);
        }
        // Small angles keep their relative precision.
        for x in [1e-300, -1e-20, 1e-9, 3e-5] {
            let (s, c) = sin_cos(x);
            assert!(ulps(s, x.sin()) <= 1.0 && ulps(c, x.cos()) <= 1.0, "{x}");
        }
    }

    #[test]
    fn beyond_its_range_and_for_non_numbers_it_is_std() {
        for x in [1e5 + 1.0, -3e7, 1e300, f64::MAX] {
            assert_eq!(sin_cos(x), x.sin_cos(), "{x}");
        }
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan());
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }
}
