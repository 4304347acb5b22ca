//! A one-hidden-layer regressor whose sizes are in its type: no heap, no
//! run-time loop bounds, in f64 or f32. The shape of both papers' networks
//! (2-5-6 in the extra-fingers paper, 3-24-5 in the InMoov thesis)
//! and of what fits a microcontroller.

use crate::error::{Error, Result};
use crate::mlp::Activation;
use crate::regressor::Regressor;
use core::ops::{Add, Div, Mul, Sub};
use phalanx_math::{MinMaxScaler, check};

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// The float types a [`FixedRegressor`] computes in: `f32` and `f64`.
pub trait Real:
    sealed::Sealed
    + Copy
    + Default
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + core::fmt::Debug
{
    /// Nearest value of this type.
    fn from_f64(v: f64) -> Self;
    /// Widened to f64.
    fn to_f64(self) -> f64;
    /// `f(z)` of a layer's activation.
    fn activate(self, activation: Activation) -> Self;
}

impl Real for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn activate(self, activation: Activation) -> Self {
        activation.apply(self)
    }
}

impl Real for f32 {
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline]
    fn activate(self, activation: Activation) -> Self {
        match activation {
            Activation::Purelin => self,
            Activation::Tansig => crate::kernel::tanh::tanh_f32(self),
            Activation::Logsig => 1.0 / (1.0 + (-self).exp()),
            Activation::Relu => self.max(0.0),
        }
    }
}

/// `x' = (x − offset) · gain + target_min` per feature.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Scale<T, const N: usize> {
    offset: [T; N],
    gain: [T; N],
    /// `1 / gain`, rounded once from f64: the way back multiplies, since a
    /// division per output costs more than the rest of the output layer.
    inverse_gain: [T; N],
    target_min: T,
}

impl<T: Real, const N: usize> Scale<T, N> {
    fn new(s: &MinMaxScaler) -> Self {
        let (y_min, y_max) = s.target_range();
        let (mut offset, mut gain) = ([T::default(); N], [T::default(); N]);
        let mut inverse_gain = [T::default(); N];
        for j in 0..N {
            let (o, g) = if s.is_passthrough(j) {
                (y_min, 1.0)
            } else {
                (
                    s.x_min()[j],
                    (y_max - y_min) / (s.x_max()[j] - s.x_min()[j]),
                )
            };
            offset[j] = T::from_f64(o);
            gain[j] = T::from_f64(g);
            inverse_gain[j] = T::from_f64(1.0 / g);
        }
        Self {
            offset,
            gain,
            inverse_gain,
            target_min: T::from_f64(y_min),
        }
    }
}

/// A trained `I`-`H`-`O` regressor (scalers, one hidden layer, output
/// layer) in fixed-size arrays of `T`, made by [`Regressor::to_fixed`].
///
/// ```
/// use phalanx_learn::{Dataset, FixedRegressor, Regressor};
/// let data = Dataset::from_rows(2, 1, &[[0.0, 0.0, 1.0], [1.0, 2.0, 3.0], [2.0, 1.0, 0.0]])?;
/// let model = Regressor::fitnet(&data, 5, 1)?;
/// let small: FixedRegressor<f32, 2, 5, 1> = model.to_fixed()?;
/// let y = small.predict(&[1.0, 2.0])?;
/// assert!((y[0] as f64 - model.predict(&[1.0, 2.0])?[0]).abs() < 1e-4);
/// // The sizes must be the model's.
/// assert!(model.to_fixed::<f32, 2, 4, 1>().is_err());
/// # Ok::<(), phalanx_learn::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedRegressor<T, const I: usize, const H: usize, const O: usize> {
    input: Scale<T, I>,
    w1: [[T; I]; H],
    b1: [T; H],
    hidden: Activation,
    w2: [[T; H]; O],
    b2: [T; O],
    top: Activation,
    output: Scale<T, O>,
}

impl<T: Real, const I: usize, const H: usize, const O: usize> FixedRegressor<T, I, H, O> {
    /// Prediction for one sample, in target units.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite inputs.
    #[inline]
    pub fn predict(&self, input: &[T; I]) -> Result<[T; O]> {
        if let Some(index) = input.iter().position(|v| !v.to_f64().is_finite()) {
            return Err(Error::NonFinite {
                what: "input",
                index,
                value: input[index].to_f64(),
            });
        }
        let s = &self.input;
        let mut x = [T::default(); I];
        for i in 0..I {
            x[i] = (input[i] - s.offset[i]) * s.gain[i] + s.target_min;
        }
        let mut h = self.b1;
        for (hj, row) in h.iter_mut().zip(&self.w1) {
            for i in 0..I {
                *hj = *hj + row[i] * x[i];
            }
        }
        // tansig, the usual hidden layer, as a loop of its own so that it
        // vectorises; a match inside the loop would keep it scalar.
        match self.hidden {
            Activation::Tansig => {
                for z in &mut h {
                    *z = z.activate(Activation::Tansig);
                }
            }
            other => {
                for z in &mut h {
                    *z = z.activate(other);
                }
            }
        }
        let mut y = self.b2;
        for (yo, row) in y.iter_mut().zip(&self.w2) {
            for j in 0..H {
                *yo = *yo + row[j] * h[j];
            }
        }
        let s = &self.output;
        Ok(core::array::from_fn(|o| {
            (y[o].activate(self.top) - s.target_min) * s.inverse_gain[o] + s.offset[o]
        }))
    }
}

impl Regressor {
    /// A fixed-size copy in `T` (`f64`, or `f32` for a microcontroller).
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] unless the regressor has exactly one hidden
    /// layer and sizes `I`-`H`-`O`.
    pub fn to_fixed<T: Real, const I: usize, const H: usize, const O: usize>(
        &self,
    ) -> Result<FixedRegressor<T, I, H, O>> {
        let layers = self.net().layers();
        check::same_len("layers (one hidden and the output)", 2, layers.len())?;
        check::same_len("inputs", I, layers[0].inputs())?;
        check::same_len("hidden neurons", H, layers[0].outputs())?;
        check::same_len("outputs", O, layers[1].outputs())?;
        let to_t = |v: f64| T::from_f64(v);
        Ok(FixedRegressor {
            input: Scale::new(self.input_scaler()),
            w1: core::array::from_fn(|j| {
                core::array::from_fn(|i| to_t(layers[0].weights()[j * I + i]))
            }),
            b1: core::array::from_fn(|j| to_t(layers[0].bias()[j])),
            hidden: layers[0].activation(),
            w2: core::array::from_fn(|o| {
                core::array::from_fn(|j| to_t(layers[1].weights()[o * H + j]))
            }),
            b2: core::array::from_fn(|o| to_t(layers[1].bias()[o])),
            top: layers[1].activation(),
            output: Scale::new(self.output_scaler()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Dataset, Init};
    use approx::assert_relative_eq;

    #[test]
    fn fixed_copies_predict_like_the_regressor() {
        let rows: Vec<[f64; 5]> = (0..12)
            .map(|k| [k as f64, 7.0, (k as f64).cos() * 40.0, 5.0, k as f64 * 2.0])
            .collect();
        let d = Dataset::from_rows(2, 3, &rows).unwrap();
        for hidden in [Activation::Tansig, Activation::Logsig, Activation::Relu] {
            let m = Regressor::new(
                &d,
                &[4],
                &[hidden, Activation::Purelin],
                Init::NguyenWidrow { seed: 3 },
            )
            .unwrap();
            let f64_copy: FixedRegressor<f64, 2, 4, 3> = m.to_fixed().unwrap();
            let f32_copy: FixedRegressor<f32, 2, 4, 3> = m.to_fixed().unwrap();
            for x in [[0.0, 7.0], [5.5, 7.0], [11.0, 7.0], [3.0, 9.0]] {
                let want = m.predict(&x).unwrap();
                let got = f64_copy.predict(&x).unwrap();
                assert_relative_eq!(
                    &got[..],
                    want.as_slice(),
                    epsilon = 1e-12,
                    max_relative = 1e-12
                );
                let got = f32_copy.predict(&[x[0] as f32, x[1] as f32]).unwrap();
                for (g, w) in got.iter().zip(&want) {
                    assert!((f64::from(*g) - w).abs() < 1e-4 * (1.0 + w.abs()));
                }
            }
            assert!(f64_copy.predict(&[f64::NAN, 0.0]).is_err());
        }
        let deep = Regressor::new(
            &d,
            &[3, 3],
            &[Activation::Tansig, Activation::Tansig, Activation::Purelin],
            Init::NguyenWidrow { seed: 3 },
        )
        .unwrap();
        assert!(deep.to_fixed::<f64, 2, 3, 3>().is_err());
    }
}
