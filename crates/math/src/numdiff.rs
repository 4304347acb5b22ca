//! Central-difference Jacobians, the reference that analytic Jacobians of
//! chains, soft fingers and networks are tested against.

use crate::check;
use crate::error::{Error, Result};
use crate::na::DMatrix;

/// Default relative step: the cube root of machine epsilon, which balances
/// truncation error (`O(h²)`) against round-off (`O(ε/h)`) for central
/// differences.
pub const DEFAULT_DIFF_STEP: f64 = 6.055_454_452_393_343e-6;

/// Jacobian `∂f/∂x` (`outputs × x.len()`) of `f` at `x` by central
/// differences with the default step ([`DEFAULT_DIFF_STEP`]).
///
/// `f(x, out)` writes `outputs` values into `out`. Its error is of order
/// `h² · f'''`, about `1e-10` relative for smooth functions of unit scale.
///
/// ```
/// use phalanx_math::central_difference_jacobian;
/// // f(x, y) = (x·y, sin x)
/// let f = |x: &[f64], out: &mut [f64]| { out[0] = x[0] * x[1]; out[1] = x[0].sin(); };
/// let j = central_difference_jacobian(f, &[0.5, 2.0], 2)?;
/// assert!((j[(0, 1)] - 0.5).abs() < 1e-9);
/// assert!((j[(1, 0)] - 0.5f64.cos()).abs() < 1e-9);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
///
/// # Errors
///
/// See [`central_difference_jacobian_with_step`].
pub fn central_difference_jacobian<F>(f: F, x: &[f64], outputs: usize) -> Result<DMatrix<f64>>
where
    F: FnMut(&[f64], &mut [f64]),
{
    central_difference_jacobian_with_step(f, x, outputs, DEFAULT_DIFF_STEP)
}

/// Central-difference Jacobian with relative step `step`: coordinate `i` is
/// perturbed by `± step · max(1, |x_i|)`.
///
/// # Errors
///
/// [`Error::InvalidParameter`] if `step` is not positive and finite,
/// [`Error::Empty`] if `x` is empty or `outputs` is zero,
/// [`Error::NonFinite`] if `x`, any evaluation of `f` or a difference
/// quotient is NaN or infinite, [`Error::TooLarge`] for more than 2²⁸
/// Jacobian entries.
pub fn central_difference_jacobian_with_step<F>(
    mut f: F,
    x: &[f64],
    outputs: usize,
    step: f64,
) -> Result<DMatrix<f64>>
where
    F: FnMut(&[f64], &mut [f64]),
{
    check::positive("step", step)?;
    if x.is_empty() {
        return Err(Error::Empty { what: "x" });
    }
    if outputs == 0 {
        return Err(Error::Empty { what: "outputs" });
    }
    check::all_finite("x", x)?;
    check::size("Jacobian entries", &[outputs, x.len()], 1 << 28)?;

    let mut jacobian = DMatrix::zeros(outputs, x.len());
    let mut probe = x.to_vec();
    let mut plus = vec![0.0; outputs];
    let mut minus = vec![0.0; outputs];
    for i in 0..x.len() {
        let xi = x[i];
        let h = step * xi.abs().max(1.0);
        probe[i] = xi + h;
        let h_plus = probe[i] - xi;
        f(&probe, &mut plus);
        probe[i] = xi - h;
        let h_minus = xi - probe[i];
        f(&probe, &mut minus);
        probe[i] = xi;
        check::all_finite("f(x + h)", &plus)?;
        check::all_finite("f(x - h)", &minus)?;
        // The representable steps, not the requested one, divide the difference.
        let span = h_plus + h_minus;
        for (r, (p, m)) in plus.iter().zip(&minus).enumerate() {
            jacobian[(r, i)] = (p - m) / span;
        }
    }
    check::all_finite("Jacobian", jacobian.iter())?;
    Ok(jacobian)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn recovers_analytic_jacobian() {
        let f = |x: &[f64], out: &mut [f64]| {
            out[0] = x[0].powi(3) + x[1] * x[2];
            out[1] = (x[0] * x[2]).exp();
        };
        let x = [0.3, -1.2, 0.7];
        let j = central_difference_jacobian(f, &x, 2).unwrap();
        let expected = DMatrix::from_row_slice(
            2,
            3,
            &[
                3.0 * x[0] * x[0],
                x[2],
                x[1],
                x[2] * (x[0] * x[2]).exp(),
                0.0,
                x[0] * (x[0] * x[2]).exp(),
            ],
        );
        assert_relative_eq!(j, expected, epsilon = 1e-9);
    }

    #[test]
    fn scales_step_with_large_coordinates() {
        // At x = 1e6 an absolute step of 6e-6 would be lost in round-off.
        let f = |x: &[f64], out: &mut [f64]| out[0] = x[0] * x[0];
        let j = central_difference_jacobian(f, &[1e6], 1).unwrap();
        assert_relative_eq!(j[(0, 0)], 2e6, max_relative = 1e-9);
    }

    #[test]
    fn rejects_bad_input() {
        let f = |x: &[f64], out: &mut [f64]| out[0] = x[0];
        assert!(matches!(
            central_difference_jacobian(f, &[], 1),
            Err(Error::Empty { what: "x" })
        ));
        assert!(matches!(
            central_difference_jacobian(f, &[1.0], 0),
            Err(Error::Empty { what: "outputs" })
        ));
        assert!(matches!(
            central_difference_jacobian(f, &[f64::NAN], 1),
            Err(Error::NonFinite { what: "x", .. })
        ));
        assert!(matches!(
            central_difference_jacobian_with_step(f, &[1.0], 1, 0.0),
            Err(Error::InvalidParameter { name: "step", .. })
        ));
        let sqrt = |x: &[f64], out: &mut [f64]| out[0] = x[0].sqrt();
        assert!(matches!(
            central_difference_jacobian(sqrt, &[0.0], 1),
            Err(Error::NonFinite {
                what: "f(x - h)",
                ..
            })
        ));
    }
}
