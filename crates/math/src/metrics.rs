//! Goodness-of-fit metrics between targets `y` and predictions `ŷ`.
//!
//! | function | formula | source |
//! | --- | --- | --- |
//! | [`sse`] | `Σ (yᵢ − ŷᵢ)²` | Eq. (9) of the extra-fingers paper |
//! | [`mse`] | `SSE / N` | Eq. (8) of the extra-fingers paper |
//! | [`rmse`] | `sqrt(MSE)` | |
//! | [`fit_r`] | `1 − sqrt(SSE / Σ yᵢ²)` | Eq. (10) of the extra-fingers paper |
//! | [`pearson_r`] | `Σ (yᵢ − ȳ)(ŷᵢ − ŷ̄) / sqrt(Σ (yᵢ − ȳ)² · Σ (ŷᵢ − ŷ̄)²)` | the R of MATLAB's `plotregression` |
//! | [`r_squared`] | `1 − SSE / Σ (yᵢ − ȳ)²` | coefficient of determination |
//!
//! Matrices of several outputs are compared element by element: pass
//! `targets.as_slice()` and `predictions.as_slice()` of equal shape.
//!
//! Note that Eq. (10) is not Pearson's r: it is one minus a relative error
//! norm, can be negative for a poor model, and depends on the origin of `y`.

use crate::check;
use crate::error::{Error, Result};

fn check_pair(y: &[f64], y_hat: &[f64]) -> Result<()> {
    if y.is_empty() {
        return Err(Error::Empty { what: "targets" });
    }
    check::same_len("predictions", y.len(), y_hat.len())?;
    check::all_finite("targets", y)?;
    Ok(check::all_finite("predictions", y_hat)?)
}

fn sum_sq_err(y: &[f64], y_hat: &[f64]) -> f64 {
    y.iter().zip(y_hat).map(|(a, b)| (a - b) * (a - b)).sum()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Sum of squared errors, Eq. (9) of the extra-fingers paper.
///
/// ```
/// assert_eq!(phalanx_math::sse(&[1.0, 2.0], &[1.5, 1.0])?, 1.25);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
///
/// # Errors
///
/// [`Error::Empty`] for no samples, [`Error::LengthMismatch`] for slices of
/// different length, [`Error::NonFinite`] for NaN or infinite values, or
/// values so large that the sum overflows.
pub fn sse(y: &[f64], y_hat: &[f64]) -> Result<f64> {
    check_pair(y, y_hat)?;
    Ok(check::finite(
        "sum of squared errors",
        sum_sq_err(y, y_hat),
    )?)
}

/// Mean squared error, Eq. (8) of the extra-fingers paper.
///
/// # Errors
///
/// As [`sse`].
pub fn mse(y: &[f64], y_hat: &[f64]) -> Result<f64> {
    Ok(sse(y, y_hat)? / y.len() as f64)
}

/// Root-mean-square error, in the unit of `y`.
///
/// # Errors
///
/// As [`sse`].
pub fn rmse(y: &[f64], y_hat: &[f64]) -> Result<f64> {
    Ok(mse(y, y_hat)?.sqrt())
}

/// The fit measure R of Eq. (10) of the extra-fingers paper:
/// `1 − sqrt(Σ (yᵢ − ŷᵢ)² / Σ yᵢ²)`. One for a perfect fit.
///
/// ```
/// let r = phalanx_math::fit_r(&[3.0, 4.0], &[3.0, 4.0])?;
/// assert_eq!(r, 1.0);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
///
/// # Errors
///
/// As [`sse`], plus [`Error::ZeroVariance`] when every target is zero (the
/// denominator vanishes).
pub fn fit_r(y: &[f64], y_hat: &[f64]) -> Result<f64> {
    let err = sse(y, y_hat)?;
    let energy = check::finite("sum of squared targets", y.iter().map(|v| v * v).sum())?;
    if energy == 0.0 {
        return Err(Error::ZeroVariance {
            what: "fit R of Eq. (10)",
        });
    }
    // A tiny target energy against a large error overflows the ratio.
    Ok(check::finite(
        "fit R of Eq. (10)",
        1.0 - (err / energy).sqrt(),
    )?)
}

/// Pearson's correlation coefficient between targets and predictions, the
/// R that MATLAB's regression plot reports.
///
/// # Errors
///
/// As [`sse`], plus [`Error::ZeroVariance`] if either series is constant.
pub fn pearson_r(y: &[f64], y_hat: &[f64]) -> Result<f64> {
    check_pair(y, y_hat)?;
    let (my, mp) = (mean(y), mean(y_hat));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in y.iter().zip(y_hat) {
        let (da, db) = (a - my, b - mp);
        sxy += da * db;
        sxx += da * da;
        syy += db * db;
    }
    check::all_finite("Pearson r sums", [sxy, sxx, syy])?;
    if sxx == 0.0 || syy == 0.0 {
        return Err(Error::ZeroVariance { what: "Pearson r" });
    }
    // Two square roots, so that the product of two large sums cannot
    // overflow; round-off can push |r| a hair past one.
    Ok((sxy / (sxx.sqrt() * syy.sqrt())).clamp(-1.0, 1.0))
}

/// Coefficient of determination `R² = 1 − SSE / Σ (yᵢ − ȳ)²`; negative when
/// the model is worse than predicting the mean.
///
/// # Errors
///
/// As [`sse`], plus [`Error::ZeroVariance`] if the targets are constant.
pub fn r_squared(y: &[f64], y_hat: &[f64]) -> Result<f64> {
    let err = sse(y, y_hat)?;
    let my = mean(y);
    let total = check::finite(
        "sum of squared deviations",
        y.iter().map(|v| (v - my) * (v - my)).sum(),
    )?;
    if total == 0.0 {
        return Err(Error::ZeroVariance { what: "R²" });
    }
    Ok(check::finite("R²", 1.0 - err / total)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    proptest! {
        /// Any values: every metric is an error or a finite number.
        #[test]
        fn hostile_metrics_are_finite_or_refuse(y in phalanx_testkit::hostile_vec(1..6), p in phalanx_testkit::hostile_vec(1..6)) {
            let n = y.len().min(p.len());
            let (y, p) = (&y[..n], &p[..n]);
            let all = [sse(y, p), mse(y, p), rmse(y, p), fit_r(y, p), pearson_r(y, p), r_squared(y, p)];
            for v in all.into_iter().flatten() {
                prop_assert!(v.is_finite());
            }
        }
    }

    const Y: [f64; 4] = [1.0, 2.0, 3.0, 4.0];
    const P: [f64; 4] = [1.1, 1.9, 3.2, 3.6];

    #[test]
    fn values_by_hand() {
        // Errors: -0.1, 0.1, -0.2, 0.4 → squares 0.01, 0.01, 0.04, 0.16.
        assert_relative_eq!(sse(&Y, &P).unwrap(), 0.22, epsilon = 1e-12);
        assert_relative_eq!(mse(&Y, &P).unwrap(), 0.055, epsilon = 1e-12);
        assert_relative_eq!(rmse(&Y, &P).unwrap(), 0.055f64.sqrt(), epsilon = 1e-12);
        // Σy² = 30.
        assert_relative_eq!(
            fit_r(&Y, &P).unwrap(),
            1.0 - (0.22f64 / 30.0).sqrt(),
            epsilon = 1e-12
        );
        // Σ(y − ȳ)² = 5.
        assert_relative_eq!(
            r_squared(&Y, &P).unwrap(),
            1.0 - 0.22 / 5.0,
            epsilon = 1e-12
        );
        // ȳ = 2.5, p̄ = 2.45; deviations of p: -1.35, -0.55, 0.75, 1.15.
        let sxy = -1.5 * -1.35 + -0.5 * -0.55 + 0.5 * 0.75 + 1.5 * 1.15;
        let syy = 1.35f64.powi(2) + 0.55f64.powi(2) + 0.75f64.powi(2) + 1.15f64.powi(2);
        assert_relative_eq!(
            pearson_r(&Y, &P).unwrap(),
            sxy / (5.0 * syy).sqrt(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn pearson_ignores_scale_but_fit_r_does_not() {
        let scaled: Vec<f64> = Y.iter().map(|v| 2.0 * v + 1.0).collect();
        assert_relative_eq!(pearson_r(&Y, &scaled).unwrap(), 1.0, epsilon = 1e-12);
        assert!(fit_r(&Y, &scaled).unwrap() < 0.0);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(mse(&[], &[]), Err(Error::Empty { .. })));
        assert!(matches!(
            mse(&[1.0], &[1.0, 2.0]),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            mse(&[1.0], &[f64::NAN]),
            Err(Error::NonFinite {
                what: "predictions",
                ..
            })
        ));
        assert!(matches!(
            fit_r(&[0.0, 0.0], &[1.0, 0.0]),
            Err(Error::ZeroVariance { .. })
        ));
        assert!(matches!(
            pearson_r(&[1.0, 1.0], &[1.0, 2.0]),
            Err(Error::ZeroVariance { .. })
        ));
        assert!(matches!(
            r_squared(&[2.0, 2.0], &[1.0, 2.0]),
            Err(Error::ZeroVariance { .. })
        ));
    }

    proptest! {
        #[test]
        fn metric_identities(
            pairs in proptest::collection::vec((-100.0..100.0f64, -100.0..100.0f64), 2..40),
        ) {
            let (y, p): (Vec<f64>, Vec<f64>) = pairs.into_iter().unzip();
            let s = sse(&y, &p).unwrap();
            prop_assert!(s >= 0.0);
            prop_assert!((mse(&y, &p).unwrap() * y.len() as f64 - s).abs() <= 1e-9 * (1.0 + s));
            if let Ok(r) = pearson_r(&y, &p) {
                prop_assert!((-1.0..=1.0).contains(&r));
            }
            if let Ok(r) = fit_r(&y, &p) {
                prop_assert!(r <= 1.0);
            }
        }
    }
}
