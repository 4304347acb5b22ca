//! Polynomials: least-squares fit, Horner evaluation, derivative,
//! monotonicity on an interval, and inversion where monotone.
//!
//! A fitted polynomial is stored in a normalised variable
//! `t = (x − center) / scale` that maps the fitted x range onto [−1, 1].
//! Without it a degree-3 fit of FSR readings (x up to 1023 counts) has a
//! Vandermonde matrix with condition number near 1e9; with it, below 10.

use crate::check;
use crate::error::{Error, Result};

/// Largest condition number of the (normalised) design matrix accepted by
/// [`Polynomial::fit`]; beyond it the coefficients are dominated by noise.
pub const MAX_FIT_CONDITION: f64 = 1e10;

/// Highest degree a polynomial may have. Sensor curves are fitted with
/// degree 5 at most; the cap keeps the quadratic-time monotonicity test and
/// a loaded file's allocation small.
pub const MAX_DEGREE: usize = 32;

/// Maximum number of sub-intervals examined by [`Polynomial::monotonicity`].
const MAX_SUBDIVISIONS: usize = 4096;

/// Direction of a polynomial on an interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Monotonicity {
    /// Non-decreasing, and increasing somewhere.
    Increasing,
    /// Non-increasing, and decreasing somewhere.
    Decreasing,
    /// Constant within round-off.
    Constant,
    /// Rises somewhere and falls somewhere.
    NotMonotone,
}

/// A real polynomial `p(x) = Σ c_k t^k` with `t = (x − center) / scale`.
///
/// ```
/// use phalanx_math::Polynomial;
/// // p(x) = 1 + 2x + 3x²
/// let p = Polynomial::new(vec![1.0, 2.0, 3.0])?;
/// assert_eq!(p.eval(2.0)?, 17.0);
/// assert_eq!(p.derivative()?.eval(2.0)?, 14.0);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
///
/// Loaded through the checks of [`Polynomial::normalised`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "PolyData", into = "PolyData"))]
pub struct Polynomial {
    coeffs: Vec<f64>,
    center: f64,
    scale: f64,
}

#[cfg(feature = "serde")]
crate::checked_serde! {
    Polynomial as PolyData {
        coeffs: Vec<f64>,
        center: f64,
        scale: f64,
    }
    load(d) => Self::normalised(d.coeffs, d.center, d.scale);
    save;
}

/// The result of a least-squares polynomial fit.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PolyFit {
    /// The fitted polynomial.
    pub polynomial: Polynomial,
    /// Smallest x of the data: the fit is trusted on `[x_min, x_max]`.
    pub x_min: f64,
    /// Largest x of the data.
    pub x_max: f64,
    /// Condition number of the normalised design matrix.
    pub condition: f64,
    /// Root-mean-square residual of the fit, in units of y.
    pub rms_residual: f64,
}

impl Polynomial {
    /// A polynomial from its coefficients in ascending powers of `x`.
    ///
    /// # Errors
    ///
    /// [`Error::Empty`] for no coefficients, [`Error::TooLarge`] for more
    /// than `MAX_DEGREE + 1`, [`Error::NonFinite`] for NaN or infinite ones.
    pub fn new(coeffs: Vec<f64>) -> Result<Self> {
        Self::normalised(coeffs, 0.0, 1.0)
    }

    /// A polynomial in `t = (x − center) / scale`, coefficients in ascending
    /// powers of `t`.
    ///
    /// # Errors
    ///
    /// As [`Polynomial::new`], plus [`Error::InvalidParameter`] when `center`
    /// is not finite or `scale` is not positive and finite.
    pub fn normalised(coeffs: Vec<f64>, center: f64, scale: f64) -> Result<Self> {
        if coeffs.is_empty() {
            return Err(Error::Empty {
                what: "coefficients",
            });
        }
        check::size("coefficients", &[coeffs.len()], MAX_DEGREE + 1)?;
        check::all_finite("coefficients", &coeffs)?;
        if !center.is_finite() {
            return Err(Error::InvalidParameter {
                name: "center",
                value: center,
                reason: "must be finite",
            });
        }
        check::positive("scale", scale)?;
        Ok(Self {
            coeffs,
            center,
            scale,
        })
    }

    /// Least-squares fit of degree `degree` to the points `(x[i], y[i])`,
    /// solved by SVD (faer) on the normalised Vandermonde matrix.
    ///
    /// ```
    /// use phalanx_math::Polynomial;
    /// let x = [0.0, 1.0, 2.0, 3.0];
    /// let y = [1.0, 3.0, 5.0, 7.0];
    /// let fit = Polynomial::fit(&x, &y, 1)?;
    /// assert!((fit.polynomial.eval(10.0)? - 21.0).abs() < 1e-12);
    /// assert!(fit.rms_residual < 1e-12);
    /// # Ok::<(), phalanx_math::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::TooLarge`] for a degree above [`MAX_DEGREE`],
    /// [`Error::LengthMismatch`] when `x` and `y` differ in length,
    /// [`Error::TooFewPoints`] with fewer than `degree + 1` points,
    /// [`Error::NonFinite`] for NaN or infinite data,
    /// [`Error::DegenerateRange`] when all x are equal and `degree > 0`,
    /// [`Error::IllConditioned`] when the design matrix has condition number
    /// above [`MAX_FIT_CONDITION`] (for example fewer distinct x than
    /// coefficients), [`Error::NoConvergence`] if the SVD fails.
    pub fn fit(x: &[f64], y: &[f64], degree: usize) -> Result<PolyFit> {
        check::size("polynomial degree", &[degree], MAX_DEGREE)?;
        check::same_len("y", x.len(), y.len())?;
        let terms = degree + 1;
        if x.len() < terms {
            return Err(Error::TooFewPoints {
                what: "polynomial fit",
                needed: terms,
                got: x.len(),
            });
        }
        check::all_finite("x", x)?;
        check::all_finite("y", y)?;
        let x_min = x.iter().copied().fold(f64::INFINITY, f64::min);
        let x_max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        // Halved before adding, so that data near ±f64::MAX cannot overflow.
        let (center, scale) = if x_max > x_min {
            (0.5 * x_max + 0.5 * x_min, 0.5 * x_max - 0.5 * x_min)
        } else if degree == 0 {
            (x_min, 1.0)
        } else {
            return Err(Error::DegenerateRange {
                min: x_min,
                max: x_max,
            });
        };

        let design = faer::Mat::<f64>::from_fn(x.len(), terms, |i, k| {
            ((x[i] - center) / scale).powi(k as i32)
        });
        let svd = design
            .thin_svd()
            .map_err(|_| Error::NoConvergence { what: "SVD" })?;
        let sigma = svd.S().column_vector();
        let (u, v) = (svd.U(), svd.V());
        let s_max = (0..terms).map(|j| sigma[j]).fold(0.0, f64::max);
        let s_min = (0..terms).map(|j| sigma[j]).fold(f64::INFINITY, f64::min);
        let condition = if s_min > 0.0 {
            s_max / s_min
        } else {
            f64::INFINITY
        };
        // NaN (a design matrix that overflowed) is refused with the rest.
        if condition.is_nan() || condition > MAX_FIT_CONDITION {
            return Err(Error::IllConditioned {
                condition,
                limit: MAX_FIT_CONDITION,
            });
        }

        // coeffs = V · Σ⁻¹ · Uᵀ · y
        let mut coeffs = vec![0.0; terms];
        for j in 0..terms {
            let w = (0..x.len()).map(|i| u[(i, j)] * y[i]).sum::<f64>() / sigma[j];
            for (k, c) in coeffs.iter_mut().enumerate() {
                *c += v[(k, j)] * w;
            }
        }
        // A subnormal scale or data near f64::MAX can still overflow here.
        let polynomial = Self::normalised(coeffs, center, scale)?;
        let sse: f64 = x
            .iter()
            .zip(y)
            .map(|(&xi, &yi)| (polynomial.horner(xi) - yi).powi(2))
            .sum();
        Ok(PolyFit {
            rms_residual: check::finite("fit residual", (sse / x.len() as f64).sqrt())?,
            polynomial,
            x_min,
            x_max,
            condition,
        })
    }

    /// Degree (number of coefficients minus one; trailing zeros count).
    pub fn degree(&self) -> usize {
        self.coeffs.len() - 1
    }

    /// Coefficients in ascending powers of `t = (x − center) / scale`.
    pub fn coefficients(&self) -> &[f64] {
        &self.coeffs
    }

    /// The `center` of the normalised variable.
    pub fn center(&self) -> f64 {
        self.center
    }

    /// The `scale` of the normalised variable.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// `p(x)` by Horner's rule.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a non-finite `x` (`what` = "x"), or when
    /// `p(x)` overflows `f64` (`what` = "p(x)").
    #[inline]
    pub fn eval(&self, x: f64) -> Result<f64> {
        check::finite("x", x)?;
        Ok(check::finite("p(x)", self.horner(x))?)
    }

    fn horner(&self, x: f64) -> f64 {
        let t = (x - self.center) / self.scale;
        self.coeffs.iter().rev().fold(0.0, |acc, &c| acc * t + c)
    }

    /// The derivative `dp/dx`, in the same normalised variable.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] when a coefficient overflows (a scale near the
    /// smallest positive `f64`).
    pub fn derivative(&self) -> Result<Self> {
        let coeffs = if self.coeffs.len() == 1 {
            vec![0.0]
        } else {
            self.coeffs
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, &c)| k as f64 * c / self.scale)
                .collect()
        };
        Self::normalised(coeffs, self.center, self.scale)
    }

    /// Coefficients in ascending powers of `x` itself.
    ///
    /// Expanding the normalised form loses precision when `|center| / scale`
    /// is large; evaluate with [`Polynomial::eval`] where accuracy matters.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] when a coefficient overflows `f64`.
    pub fn power_coefficients(&self) -> Result<Vec<f64>> {
        // t = (x − c)/s = α + β x, expanded by Horner in polynomial arithmetic.
        let (alpha, beta) = (-self.center / self.scale, 1.0 / self.scale);
        let coeffs = compose_linear(&self.coeffs, alpha, beta);
        check::all_finite("power coefficients", &coeffs)?;
        Ok(coeffs)
    }

    /// Whether `p` rises, falls, or both on `[lo, hi]`.
    ///
    /// The derivative is written in Bernstein form on the interval and
    /// subdivided until each piece has a certain sign; end values of pieces
    /// are true derivative values, so `NotMonotone` is never a false alarm.
    /// Derivative values within `1e-12` of the largest Bernstein coefficient
    /// count as zero, so a derivative that only touches zero (a point of
    /// inflection) is still monotone.
    ///
    /// ```
    /// use phalanx_math::{Monotonicity, Polynomial};
    /// let cubic = Polynomial::new(vec![0.0, 0.0, 0.0, 1.0])?; // x³
    /// assert_eq!(cubic.monotonicity(-1.0, 1.0)?, Monotonicity::Increasing);
    /// let square = Polynomial::new(vec![0.0, 0.0, 1.0])?; // x²
    /// assert_eq!(square.monotonicity(-1.0, 1.0)?, Monotonicity::NotMonotone);
    /// # Ok::<(), phalanx_math::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a non-finite bound, or an interval so far
    /// from the polynomial's center that its coefficients there overflow;
    /// [`Error::DegenerateRange`] unless `lo < hi`.
    pub fn monotonicity(&self, lo: f64, hi: f64) -> Result<Monotonicity> {
        check_interval(lo, hi)?;
        // g(u) = p(lo + (hi − lo) u) on u ∈ [0, 1]; g' has the sign of p'.
        let t0 = (lo - self.center) / self.scale;
        let k = (hi - lo) / self.scale;
        let g = compose_linear(&self.coeffs, t0, k);
        let dg: Vec<f64> = g
            .iter()
            .enumerate()
            .skip(1)
            .map(|(i, &c)| i as f64 * c)
            .collect();
        if dg.is_empty() {
            return Ok(Monotonicity::Constant);
        }
        let bernstein = power_to_bernstein(&dg);
        check::all_finite("derivative on the interval", &bernstein)?;
        let tol = 1e-12 * bernstein.iter().fold(0.0, |m: f64, b| m.max(b.abs()));
        if tol == 0.0 {
            return Ok(Monotonicity::Constant);
        }

        let (mut rises, mut falls) = (false, false);
        let mut stack = vec![bernstein];
        let mut examined = 0;
        while let Some(b) = stack.pop() {
            examined += 1;
            for end in [b[0], b[b.len() - 1]] {
                rises |= end > tol;
                falls |= end < -tol;
            }
            if rises && falls {
                return Ok(Monotonicity::NotMonotone);
            }
            let certain = b.iter().all(|&c| c >= -tol) || b.iter().all(|&c| c <= tol);
            if !certain && examined < MAX_SUBDIVISIONS {
                let (left, right) = subdivide(&b);
                stack.push(left);
                stack.push(right);
            }
        }
        Ok(match (rises, falls) {
            (true, false) => Monotonicity::Increasing,
            (false, true) => Monotonicity::Decreasing,
            // Both cannot happen here; neither means p' ≈ 0 throughout.
            _ => Monotonicity::Constant,
        })
    }

    /// The `x` in `[lo, hi]` with `p(x) = y`, where `p` is strictly
    /// monotone on `[lo, hi]`.
    ///
    /// Used to turn a force threshold into an ADC-count threshold through a
    /// fitted sensor curve. Solved by bisection to the last representable
    /// digit, which is exact enough and cannot diverge.
    ///
    /// ```
    /// use phalanx_math::Polynomial;
    /// let p = Polynomial::new(vec![0.0, 0.0, 1.0])?; // x²
    /// let x = p.inverse_on(2.0, 0.0, 4.0)?;
    /// assert!((x - 2f64.sqrt()).abs() < 1e-12);
    /// # Ok::<(), phalanx_math::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a non-finite `y` or bound,
    /// [`Error::DegenerateRange`] unless `lo < hi`, [`Error::NotMonotone`]
    /// if `p` is not monotone on the interval, and [`Error::OutOfRange`] if
    /// `y` lies outside `[p(lo), p(hi)]`.
    pub fn inverse_on(&self, y: f64, lo: f64, hi: f64) -> Result<f64> {
        if !y.is_finite() {
            return Err(Error::NonFinite {
                what: "y",
                index: 0,
                value: y,
            });
        }
        let increasing = match self.monotonicity(lo, hi)? {
            Monotonicity::Increasing => true,
            Monotonicity::Decreasing => false,
            Monotonicity::Constant | Monotonicity::NotMonotone => {
                return Err(Error::NotMonotone { what: "polynomial" });
            }
        };
        let (y_lo, y_hi) = (self.eval(lo)?, self.eval(hi)?);
        let (min, max) = if increasing {
            (y_lo, y_hi)
        } else {
            (y_hi, y_lo)
        };
        if !(min..=max).contains(&y) {
            return Err(Error::OutOfRange { value: y, min, max });
        }
        let (mut a, mut b) = (lo, hi);
        for _ in 0..200 {
            // Halved before adding: a + b overflows for bounds near ±f64::MAX.
            let mid = 0.5 * a + 0.5 * b;
            if mid <= a || mid >= b {
                break;
            }
            if (self.horner(mid) < y) == increasing {
                a = mid;
            } else {
                b = mid;
            }
        }
        Ok(0.5 * a + 0.5 * b)
    }
}

fn check_interval(lo: f64, hi: f64) -> Result<()> {
    check::all_finite("interval", [lo, hi])?;
    if lo < hi {
        Ok(())
    } else {
        Err(Error::DegenerateRange { min: lo, max: hi })
    }
}

/// Coefficients in `u` of `Σ c_k (α + β u)^k`.
fn compose_linear(coeffs: &[f64], alpha: f64, beta: f64) -> Vec<f64> {
    let mut out = vec![0.0; coeffs.len()];
    for (step, &c) in coeffs.iter().rev().enumerate() {
        // out ← out · (α + β u) + c, where out has degree `step − 1`.
        for i in (0..=step).rev() {
            let shifted = if i > 0 { out[i - 1] * beta } else { 0.0 };
            out[i] = out[i] * alpha + shifted;
        }
        out[0] += c;
    }
    out
}

/// Bernstein coefficients on [0, 1] of a polynomial given in powers of u:
/// `b_i = Σ_{j ≤ i} C(i, j) / C(n, j) · a_j`.
fn power_to_bernstein(a: &[f64]) -> Vec<f64> {
    let n = a.len() - 1;
    (0..=n)
        .map(|i| {
            (0..=i)
                .map(|j| binomial(i, j) / binomial(n, j) * a[j])
                .sum()
        })
        .collect()
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// De Casteljau split of a Bernstein polynomial at u = 1/2.
fn subdivide(b: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut work = b.to_vec();
    let n = work.len();
    let mut left = Vec::with_capacity(n);
    let mut right = Vec::with_capacity(n);
    for level in 0..n {
        left.push(work[0]);
        right.push(work[n - 1 - level]);
        for i in 0..n - 1 - level {
            work[i] = 0.5 * (work[i] + work[i + 1]);
        }
    }
    right.reverse();
    (left, right)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::{assert_relative_eq, relative_eq};
    use proptest::prelude::*;

    fn power_eval(c: &[f64], x: f64) -> f64 {
        c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci)
    }

    #[test]
    fn fit_recovers_cubic_at_sensor_scale() {
        // A cubic over ADC counts 100..1000, where the raw Vandermonde matrix
        // would be hopeless.
        let truth = [2.0, -0.03, 4e-5, 1e-8];
        let x: Vec<f64> = (0..20).map(|i| 100.0 + 45.0 * i as f64).collect();
        let y: Vec<f64> = x.iter().map(|&x| power_eval(&truth, x)).collect();
        let fit = Polynomial::fit(&x, &y, 3).unwrap();
        assert!(fit.condition < 10.0, "condition {}", fit.condition);
        assert!(fit.rms_residual < 1e-9);
        for &xi in &[100.0, 333.0, 1000.0] {
            assert_relative_eq!(
                fit.polynomial.eval(xi).unwrap(),
                power_eval(&truth, xi),
                max_relative = 1e-10
            );
        }
        let power = fit.polynomial.power_coefficients().unwrap();
        for (got, want) in power.iter().zip(truth) {
            assert_relative_eq!(*got, want, max_relative = 1e-6);
        }
        assert_eq!((fit.x_min, fit.x_max), (100.0, 955.0));
    }

    #[test]
    fn fit_of_noisy_line_matches_closed_form() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [0.1, 0.9, 2.2, 2.8, 4.1];
        let fit = Polynomial::fit(&x, &y, 1).unwrap();
        // Ordinary least squares: slope = Sxy/Sxx, intercept = ȳ − slope·x̄.
        let (xm, ym) = (2.0, 10.1 / 5.0);
        let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - xm) * (b - ym)).sum();
        let slope = sxy / 10.0;
        let c = fit.polynomial.power_coefficients().unwrap();
        assert_relative_eq!(c[1], slope, epsilon = 1e-12);
        assert_relative_eq!(c[0], ym - slope * xm, epsilon = 1e-12);
    }

    #[test]
    fn fit_rejects_bad_input() {
        let x = [1.0, 2.0, 3.0];
        assert!(matches!(
            Polynomial::fit(&x, &[1.0, 2.0], 1),
            Err(Error::LengthMismatch {
                expected: 3,
                got: 2,
                ..
            })
        ));
        assert!(matches!(
            Polynomial::fit(&x, &[1.0, 2.0, 3.0], 3),
            Err(Error::TooFewPoints {
                needed: 4,
                got: 3,
                ..
            })
        ));
        assert!(matches!(
            Polynomial::fit(&[1.0, f64::NAN, 3.0], &[1.0, 2.0, 3.0], 1),
            Err(Error::NonFinite {
                what: "x",
                index: 1,
                ..
            })
        ));
        assert!(matches!(
            Polynomial::fit(&[2.0, 2.0, 2.0], &[1.0, 2.0, 3.0], 1),
            Err(Error::DegenerateRange { .. })
        ));
        // Four points but only two distinct x: a cubic is not determined.
        assert!(matches!(
            Polynomial::fit(&[0.0, 0.0, 1.0, 1.0], &[0.0, 0.1, 1.0, 1.1], 3),
            Err(Error::IllConditioned { .. })
        ));
        // A constant can be fitted to equal x.
        let fit = Polynomial::fit(&[2.0, 2.0], &[1.0, 3.0], 0).unwrap();
        assert_relative_eq!(fit.polynomial.eval(5.0).unwrap(), 2.0, epsilon = 1e-14);
    }

    #[test]
    fn constructors_reject_bad_input() {
        assert!(matches!(Polynomial::new(vec![]), Err(Error::Empty { .. })));
        assert!(matches!(
            Polynomial::new(vec![1.0, f64::NAN]),
            Err(Error::NonFinite { index: 1, .. })
        ));
        assert!(matches!(
            Polynomial::normalised(vec![1.0], 0.0, 0.0),
            Err(Error::InvalidParameter { name: "scale", .. })
        ));
        assert!(matches!(
            Polynomial::normalised(vec![1.0], f64::INFINITY, 1.0),
            Err(Error::InvalidParameter { name: "center", .. })
        ));
    }

    #[test]
    fn sizes_and_overflow_are_refused() {
        // Before the cap, a degree of usize::MAX overflowed `degree + 1`.
        assert!(matches!(
            Polynomial::fit(&[0.0, 1.0], &[0.0, 1.0], usize::MAX),
            Err(Error::TooLarge { .. })
        ));
        assert!(matches!(
            Polynomial::new(vec![1.0; MAX_DEGREE + 2]),
            Err(Error::TooLarge { .. })
        ));
        // Data at ±1e308 used to give scale = inf and NaN coefficients.
        let fit = Polynomial::fit(&[-1e308, 1e308], &[0.0, 1.0], 1).unwrap();
        assert_relative_eq!(fit.polynomial.eval(0.0).unwrap(), 0.5);
        let p = Polynomial::new(vec![0.0, 0.0, 1.0]).unwrap();
        assert!(matches!(
            p.eval(1e200),
            Err(Error::NonFinite { what: "p(x)", .. })
        ));
        assert!(matches!(
            p.eval(f64::NAN),
            Err(Error::NonFinite { what: "x", .. })
        ));
        let tiny = Polynomial::normalised(vec![0.0, 1e300], 0.0, 1e-300).unwrap();
        assert!(tiny.derivative().is_err());
    }

    #[cfg(feature = "serde")]
    #[test]
    fn loading_checks_like_the_constructor() {
        let p: Polynomial =
            serde_json::from_str(r#"{"coeffs":[1,2],"center":0,"scale":1}"#).unwrap();
        assert_eq!(p, Polynomial::new(vec![1.0, 2.0]).unwrap());
        for bad in [
            r#"{"coeffs":[],"center":0,"scale":1}"#,
            r#"{"coeffs":[1],"center":0,"scale":0}"#,
            r#"{"coeffs":[1],"center":0,"scale":-1}"#,
        ] {
            assert!(serde_json::from_str::<Polynomial>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn derivative_of_normalised_form() {
        // p(x) = ((x − 3)/2)² has p'(x) = (x − 3)/2.
        let p = Polynomial::normalised(vec![0.0, 0.0, 1.0], 3.0, 2.0).unwrap();
        let d = p.derivative().unwrap();
        assert_relative_eq!(d.eval(7.0).unwrap(), 2.0, epsilon = 1e-15);
        let third = d.derivative().unwrap().derivative().unwrap();
        assert_relative_eq!(third.eval(1.0).unwrap(), 0.0);
    }

    #[test]
    fn monotonicity_cases() {
        let p = |c: Vec<f64>| Polynomial::new(c).unwrap();
        assert_eq!(
            p(vec![1.0, -2.0]).monotonicity(0.0, 5.0).unwrap(),
            Monotonicity::Decreasing
        );
        assert_eq!(
            p(vec![4.0]).monotonicity(0.0, 5.0).unwrap(),
            Monotonicity::Constant
        );
        // x² rises on [0.5, 2] but not across zero.
        let square = p(vec![0.0, 0.0, 1.0]);
        assert_eq!(
            square.monotonicity(0.5, 2.0).unwrap(),
            Monotonicity::Increasing
        );
        assert_eq!(
            square.monotonicity(-0.1, 2.0).unwrap(),
            Monotonicity::NotMonotone
        );
        // (x − 1/3)³: derivative touches zero at a non-dyadic point.
        let c = 1.0 / 3.0;
        let cubic = p(vec![-c * c * c, 3.0 * c * c, -3.0 * c, 1.0]);
        assert_eq!(
            cubic.monotonicity(0.0, 1.0).unwrap(),
            Monotonicity::Increasing
        );
        // A wiggle far smaller than the trend is still caught.
        let wiggly = p(vec![0.0, 1.0, 0.0, -1.0]); // x − x³, peak at 1/√3
        assert_eq!(
            wiggly.monotonicity(0.0, 0.57).unwrap(),
            Monotonicity::Increasing
        );
        assert_eq!(
            wiggly.monotonicity(0.0, 0.6).unwrap(),
            Monotonicity::NotMonotone
        );
        assert!(matches!(
            square.monotonicity(1.0, 1.0),
            Err(Error::DegenerateRange { .. })
        ));
        assert!(matches!(
            square.monotonicity(f64::NAN, 1.0),
            Err(Error::NonFinite { .. })
        ));
    }

    #[test]
    fn inverse_on_cases() {
        let falling = Polynomial::new(vec![10.0, -2.0]).unwrap();
        assert_relative_eq!(
            falling.inverse_on(4.0, 0.0, 5.0).unwrap(),
            3.0,
            epsilon = 1e-14
        );
        assert!(matches!(
            falling.inverse_on(11.0, 0.0, 5.0),
            Err(Error::OutOfRange { .. })
        ));
        let square = Polynomial::new(vec![0.0, 0.0, 1.0]).unwrap();
        assert!(matches!(
            square.inverse_on(0.5, -1.0, 1.0),
            Err(Error::NotMonotone { .. })
        ));
        assert!(matches!(
            square.inverse_on(f64::NAN, 0.0, 1.0),
            Err(Error::NonFinite { .. })
        ));
    }

    proptest! {
        #[test]
        fn fit_recovers_exact_polynomial(
            coeffs in proptest::collection::vec(-5.0..5.0f64, 1..6),
            x0 in -100.0..100.0f64,
            width in 0.5..200.0f64,
        ) {
            let degree = coeffs.len() - 1;
            let x: Vec<f64> = (0..=2 * degree + 2).map(|i| x0 + width * i as f64 / (2 * degree + 2) as f64).collect();
            // Evaluate the truth in a normalised variable so values stay moderate.
            let truth = Polynomial::normalised(coeffs, x0 + 0.5 * width, 0.5 * width).unwrap();
            let y: Vec<f64> = x.iter().map(|&v| truth.eval(v).unwrap()).collect();
            let fit = Polynomial::fit(&x, &y, degree).unwrap();
            for (got, want) in fit.polynomial.coefficients().iter().zip(truth.coefficients()) {
                prop_assert!(relative_eq!(*got, *want, epsilon = 1e-9));
            }
        }

        /// Any polynomial that builds, any x: every method returns an error
        /// or finite values.
        #[test]
        fn hostile_polynomials_are_finite_or_refuse(
            coeffs in phalanx_testkit::hostile_vec(0..6),
            center in phalanx_testkit::hostile_f64(),
            scale in phalanx_testkit::hostile_f64(),
            x in phalanx_testkit::hostile_f64(),
            lo in phalanx_testkit::hostile_f64(),
            hi in phalanx_testkit::hostile_f64(),
        ) {
            if let Ok(p) = Polynomial::normalised(coeffs, center, scale) {
                if let Ok(y) = p.eval(x) { prop_assert!(y.is_finite()); }
                if let Ok(d) = p.derivative() {
                    prop_assert!(d.coefficients().iter().all(|c| c.is_finite()));
                }
                if let Ok(c) = p.power_coefficients() {
                    prop_assert!(c.iter().all(|c| c.is_finite()));
                }
                let _verdict = p.monotonicity(lo, hi);
                if let Ok(r) = p.inverse_on(x, lo, hi) {
                    prop_assert!(r.is_finite() && lo <= r && r <= hi);
                }
            }
        }

        #[test]
        fn hostile_fits_are_finite_or_refuse(
            x in phalanx_testkit::hostile_vec(0..8),
            y in phalanx_testkit::hostile_vec(0..8),
            degree in prop_oneof![0usize..4, Just(usize::MAX), Just(MAX_DEGREE + 1)],
        ) {
            let n = x.len().min(y.len());
            if let Ok(fit) = Polynomial::fit(&x[..n], &y[..n], degree) {
                prop_assert!(fit.polynomial.coefficients().iter().all(|c| c.is_finite()));
                prop_assert!(fit.rms_residual.is_finite() && fit.condition.is_finite());
            }
        }

        #[test]
        fn monotonicity_agrees_with_dense_sampling(
            coeffs in proptest::collection::vec(-3.0..3.0f64, 2..6),
        ) {
            let p = Polynomial::new(coeffs).unwrap();
            let verdict = p.monotonicity(-1.0, 1.0).unwrap();
            let d = p.derivative().unwrap();
            let samples: Vec<f64> = (0..=2000).map(|i| d.eval(-1.0 + i as f64 / 1000.0).unwrap()).collect();
            // Sampled sign changes beyond round-off prove non-monotonicity.
            let scale = samples.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let rises = samples.iter().any(|&v| v > 1e-6 * scale);
            let falls = samples.iter().any(|&v| v < -1e-6 * scale);
            match verdict {
                Monotonicity::Increasing => prop_assert!(!falls),
                Monotonicity::Decreasing => prop_assert!(!rises),
                Monotonicity::NotMonotone => {},
                Monotonicity::Constant => prop_assert!(!rises && !falls),
            }
            if rises && falls {
                prop_assert_eq!(verdict, Monotonicity::NotMonotone);
            }
        }

        #[test]
        fn inverse_round_trips(a in -3.0..3.0f64, b in 0.1..3.0f64, c in 0.0..1.0f64, u in 0.0..1.0f64) {
            // p(x) = a + b x + c x³ is strictly increasing.
            let p = Polynomial::new(vec![a, b, 0.0, c]).unwrap();
            let x = -1.0 + 2.0 * u;
            let back = p.inverse_on(p.eval(x).unwrap(), -1.0, 1.0).unwrap();
            prop_assert!(relative_eq!(back, x, epsilon = 1e-12));
        }
    }
}
