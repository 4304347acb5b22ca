//! Min–max scaling with the semantics of MATLAB's `mapminmax`, the
//! normalisation of Eq. (11) of the extra-fingers paper.
//!
//! Data matrices are `samples × features` (one sample per row), the usual
//! layout in Rust; MATLAB stores features as rows, so where its documentation
//! says "row" read "column" here.

use crate::check;
use crate::error::{Error, Result};
use crate::na::{Dim, Matrix, Storage, StorageMut};

/// Features whose gain would exceed this are treated as constant, as in
/// `mapminmax` (its `abs(gain) > 1e10` test).
const MAX_GAIN: f64 = 1e10;

/// Per-feature affine map of `[x_min, x_max]` onto `[y_min, y_max]`
/// (default `[-1, 1]`).
///
/// `y = (y_max − y_min) · (x − x_min) / (x_max − x_min) + y_min`. A feature
/// that does not vary (`x_max = x_min`, or a gain above 1e10) passes through
/// unchanged, as in MATLAB. Values outside the fitted range map outside the
/// target range; nothing is clamped.
///
/// ```
/// use phalanx_math::{MinMaxScaler, na::DMatrix};
/// // Two flex channels, three samples.
/// let data = DMatrix::from_row_slice(3, 2, &[0.0, 10.0,
///                                            50.0, 10.0,
///                                            100.0, 10.0]);
/// let scaler = MinMaxScaler::fit(&data)?;
/// let mut sample = [75.0, 10.0];
/// scaler.apply(&mut sample)?;
/// assert_eq!(sample, [0.5, 10.0]); // the constant channel passes through
/// scaler.reverse(&mut sample)?;
/// assert_eq!(sample, [75.0, 10.0]);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "ScalerData"))]
pub struct MinMaxScaler {
    x_min: Vec<f64>,
    x_max: Vec<f64>,
    y_min: f64,
    y_max: f64,
    /// Derived from the fields above; rebuilt on deserialisation.
    #[cfg_attr(feature = "serde", serde(skip_serializing))]
    gain: Vec<f64>,
    /// Derived: `x_min`, or `y_min` for a pass-through feature.
    #[cfg_attr(feature = "serde", serde(skip_serializing))]
    offset: Vec<f64>,
}

#[cfg(feature = "serde")]
crate::checked_serde! {
    MinMaxScaler as ScalerData {
        x_min: Vec<f64>,
        x_max: Vec<f64>,
        y_min: f64,
        y_max: f64,
    }
    load(d) => MinMaxScaler::from_ranges(d.x_min, d.x_max, d.y_min, d.y_max);
}

impl MinMaxScaler {
    /// Fits each column of `data` (`samples × features`) onto `[-1, 1]`.
    ///
    /// ```
    /// use phalanx_math::MinMaxScaler;
    /// use phalanx_math::na::DMatrix;
    /// // Two flex channels in ADC counts, three samples.
    /// let data = DMatrix::from_row_slice(3, 2, &[200.0, 10.0, 600.0, 30.0, 1000.0, 50.0]);
    /// let s = MinMaxScaler::fit(&data)?;
    /// let mut row = [600.0, 50.0];
    /// s.apply(&mut row)?;
    /// assert_eq!(row, [0.0, 1.0]);
    /// # Ok::<(), phalanx_math::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// See [`MinMaxScaler::fit_with_range`].
    pub fn fit<R: Dim, C: Dim, S: Storage<f64, R, C>>(data: &Matrix<f64, R, C, S>) -> Result<Self> {
        Self::fit_with_range(data, -1.0, 1.0)
    }

    /// Fits each column of `data` onto `[y_min, y_max]`.
    ///
    /// # Errors
    ///
    /// [`Error::Empty`] for a matrix without rows or columns,
    /// [`Error::NonFinite`] for NaN or infinite data (index in column-major
    /// order), [`Error::DegenerateRange`] unless `y_min < y_max`.
    pub fn fit_with_range<R: Dim, C: Dim, S: Storage<f64, R, C>>(
        data: &Matrix<f64, R, C, S>,
        y_min: f64,
        y_max: f64,
    ) -> Result<Self> {
        if data.nrows() == 0 || data.ncols() == 0 {
            return Err(Error::Empty { what: "data" });
        }
        if let Some(index) = data.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                what: "data",
                index,
                value: data[index],
            });
        }
        let x_min = data.column_iter().map(|c| c.min()).collect();
        let x_max = data.column_iter().map(|c| c.max()).collect();
        Self::from_ranges(x_min, x_max, y_min, y_max)
    }

    /// A scaler from known input ranges, for example a sensor's calibrated
    /// span.
    ///
    /// # Errors
    ///
    /// [`Error::Empty`] with no features, [`Error::LengthMismatch`] if
    /// `x_min` and `x_max` differ in length, [`Error::NonFinite`] for NaN or
    /// infinite bounds, [`Error::DegenerateRange`] if some `x_min > x_max`,
    /// unless `y_min < y_max`, or for a span (`x_max − x_min`,
    /// `y_max − y_min`) beyond `f64` or so wide that its gain underflows
    /// to 0 (a gain of 0 could not be reversed).
    pub fn from_ranges(x_min: Vec<f64>, x_max: Vec<f64>, y_min: f64, y_max: f64) -> Result<Self> {
        if x_min.is_empty() {
            return Err(Error::Empty { what: "x_min" });
        }
        check::same_len("x_max", x_min.len(), x_max.len())?;
        check::all_finite("x_min", &x_min)?;
        check::all_finite("x_max", &x_max)?;
        check::all_finite("target range", [y_min, y_max])?;
        if y_min >= y_max {
            return Err(Error::DegenerateRange {
                min: y_min,
                max: y_max,
            });
        }
        if !(y_max - y_min).is_finite() {
            return Err(Error::DegenerateRange {
                min: y_min,
                max: y_max,
            });
        }
        let unusable = |lo: f64, hi: f64| {
            lo > hi
                || !(hi - lo).is_finite()
                || feature_gain(lo, hi, y_min, y_max).is_some_and(|g| g == 0.0)
        };
        if let Some((&min, &max)) = x_min
            .iter()
            .zip(&x_max)
            .find(|&(&lo, &hi)| unusable(lo, hi))
        {
            return Err(Error::DegenerateRange { min, max });
        }
        let (gain, offset) = x_min
            .iter()
            .zip(&x_max)
            .map(|(&lo, &hi)| match feature_gain(lo, hi, y_min, y_max) {
                Some(gain) => (gain, lo),
                None => (1.0, y_min),
            })
            .unzip();
        Ok(Self {
            x_min,
            x_max,
            y_min,
            y_max,
            gain,
            offset,
        })
    }

    /// Number of features.
    pub fn features(&self) -> usize {
        self.x_min.len()
    }

    /// Fitted minimum of each feature.
    pub fn x_min(&self) -> &[f64] {
        &self.x_min
    }

    /// Fitted maximum of each feature.
    pub fn x_max(&self) -> &[f64] {
        &self.x_max
    }

    /// Target range `(y_min, y_max)`.
    pub fn target_range(&self) -> (f64, f64) {
        (self.y_min, self.y_max)
    }

    /// Whether feature `j` did not vary when fitted and passes through
    /// unchanged (false for an index past the last feature).
    pub fn is_passthrough(&self, j: usize) -> bool {
        match (self.x_min.get(j), self.x_max.get(j)) {
            (Some(&lo), Some(&hi)) => feature_gain(lo, hi, self.y_min, self.y_max).is_none(),
            _ => false,
        }
    }

    /// Scales one sample in place.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] unless `values` has one entry per feature,
    /// [`Error::NonFinite`] for NaN or infinite entries, or entries so far
    /// outside the fitted range that their scaled values overflow (nothing
    /// is written).
    #[inline]
    pub fn apply(&self, values: &mut [f64]) -> Result<()> {
        self.map_sample(values, |v, g, o| (v - o) * g + self.y_min)
    }

    /// Undoes [`MinMaxScaler::apply`] on one sample in place.
    ///
    /// # Errors
    ///
    /// As [`MinMaxScaler::apply`].
    #[inline]
    pub fn reverse(&self, values: &mut [f64]) -> Result<()> {
        self.map_sample(values, |v, g, o| (v - self.y_min) / g + o)
    }

    /// `f(value, gain, offset)` on every entry, written only when every
    /// input and result is finite.
    #[inline]
    fn map_sample(&self, values: &mut [f64], f: impl Fn(f64, f64, f64) -> f64) -> Result<()> {
        check::same_len("sample", self.features(), values.len())?;
        check::all_finite("sample", &*values)?;
        let mapped = || {
            values
                .iter()
                .zip(&self.gain)
                .zip(&self.offset)
                .map(|((&v, &g), &o)| f(v, g, o))
        };
        check::all_finite("scaled sample", mapped())?;
        for ((v, g), o) in values.iter_mut().zip(&self.gain).zip(&self.offset) {
            *v = f(*v, *g, *o);
        }
        Ok(())
    }

    /// Scales every row of a `samples × features` matrix in place.
    ///
    /// # Errors
    ///
    /// [`Error::ShapeMismatch`] unless the matrix has one column per
    /// feature, [`Error::NonFinite`] for NaN or infinite entries or scaled
    /// values (nothing is written).
    pub fn apply_matrix<R: Dim, C: Dim, S: StorageMut<f64, R, C>>(
        &self,
        data: &mut Matrix<f64, R, C, S>,
    ) -> Result<()> {
        self.map_matrix(data, |v, g, o| (v - o) * g + self.y_min)
    }

    /// Undoes [`MinMaxScaler::apply_matrix`].
    ///
    /// # Errors
    ///
    /// As [`MinMaxScaler::apply_matrix`].
    pub fn reverse_matrix<R: Dim, C: Dim, S: StorageMut<f64, R, C>>(
        &self,
        data: &mut Matrix<f64, R, C, S>,
    ) -> Result<()> {
        self.map_matrix(data, |v, g, o| (v - self.y_min) / g + o)
    }

    /// [`MinMaxScaler::map_sample`] on every row of a matrix.
    fn map_matrix<R: Dim, C: Dim, S: StorageMut<f64, R, C>>(
        &self,
        data: &mut Matrix<f64, R, C, S>,
        f: impl Fn(f64, f64, f64) -> f64,
    ) -> Result<()> {
        self.check_matrix(data)?;
        let per_column = self.gain.iter().zip(&self.offset);
        for (column, (&g, &o)) in data.column_iter().zip(per_column.clone()) {
            check::all_finite("scaled data", column.iter().map(|&v| f(v, g, o)))?;
        }
        for (mut column, (&g, &o)) in data.column_iter_mut().zip(per_column) {
            column.apply(|v| *v = f(*v, g, o));
        }
        Ok(())
    }

    fn check_matrix<R: Dim, C: Dim, S: Storage<f64, R, C>>(
        &self,
        data: &Matrix<f64, R, C, S>,
    ) -> Result<()> {
        if data.ncols() != self.features() {
            return Err(Error::ShapeMismatch {
                what: "data",
                expected_rows: data.nrows(),
                expected_cols: self.features(),
                rows: data.nrows(),
                cols: data.ncols(),
            });
        }
        match data.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(index) => Err(Error::NonFinite {
                what: "data",
                index,
                value: data[index],
            }),
        }
    }
}

/// Gain of a feature spanning `[lo, hi]`, or `None` when it is treated as
/// constant.
fn feature_gain(lo: f64, hi: f64, y_min: f64, y_max: f64) -> Option<f64> {
    let gain = (y_max - y_min) / (hi - lo);
    (gain.is_finite() && gain.abs() <= MAX_GAIN).then_some(gain)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::na::DMatrix;
    use approx::{assert_relative_eq, relative_eq};
    use proptest::prelude::*;

    #[test]
    fn maps_range_onto_minus_one_one() {
        // Flex maxima of the extra-fingers paper after inversion: x1 up to 140, x2 up to 110.
        let data = DMatrix::from_row_slice(3, 2, &[0.0, 10.0, 70.0, 60.0, 140.0, 110.0]);
        let s = MinMaxScaler::fit(&data).unwrap();
        let mut lo = [0.0, 10.0];
        let mut hi = [140.0, 110.0];
        s.apply(&mut lo).unwrap();
        s.apply(&mut hi).unwrap();
        assert_eq!(lo, [-1.0, -1.0]);
        assert_eq!(hi, [1.0, 1.0]);
        let mut mid = [70.0, 60.0];
        s.apply(&mut mid).unwrap();
        assert_relative_eq!(mid[0], 0.0);
        assert_relative_eq!(mid[1], 0.0);
    }

    #[test]
    fn eq11_of_000_with_custom_range() {
        let data = DMatrix::from_row_slice(2, 1, &[2.0, 6.0]);
        let s = MinMaxScaler::fit_with_range(&data, 0.0, 10.0).unwrap();
        let mut v = [3.0];
        s.apply(&mut v).unwrap();
        // y = (ymax − ymin)(x − xmin)/(xmax − xmin) + ymin = 10 · 1/4
        assert_relative_eq!(v[0], 2.5);
        // Outside the fitted range: extrapolated, not clamped.
        let mut v = [8.0];
        s.apply(&mut v).unwrap();
        assert_relative_eq!(v[0], 15.0);
    }

    #[test]
    fn constant_feature_passes_through() {
        let data = DMatrix::from_row_slice(2, 2, &[5.0, 1.0, 5.0, 2.0]);
        let s = MinMaxScaler::fit(&data).unwrap();
        assert!(s.is_passthrough(0));
        assert!(!s.is_passthrough(1));
        let mut v = [7.5, 1.5];
        s.apply(&mut v).unwrap();
        assert_eq!(v[0], 7.5);
        assert_relative_eq!(v[1], 0.0);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(
            MinMaxScaler::fit(&DMatrix::<f64>::zeros(0, 2)),
            Err(Error::Empty { .. })
        ));
        let data = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, f64::NAN, 2.0]);
        assert!(matches!(
            MinMaxScaler::fit(&data),
            Err(Error::NonFinite { index: 1, .. })
        ));
        let data = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        assert!(matches!(
            MinMaxScaler::fit_with_range(&data, 1.0, 1.0),
            Err(Error::DegenerateRange { .. })
        ));
        assert!(matches!(
            MinMaxScaler::from_ranges(vec![2.0], vec![1.0], -1.0, 1.0),
            Err(Error::DegenerateRange { min: 2.0, max: 1.0 })
        ));
        let s = MinMaxScaler::fit(&data).unwrap();
        let mut wrong = [0.0, 1.0];
        assert!(matches!(
            s.apply(&mut wrong),
            Err(Error::LengthMismatch { .. })
        ));
        let mut nan = [f64::NAN];
        assert!(matches!(s.reverse(&mut nan), Err(Error::NonFinite { .. })));
        let mut m = DMatrix::<f64>::zeros(3, 2);
        assert!(matches!(
            s.apply_matrix(&mut m),
            Err(Error::ShapeMismatch { .. })
        ));
    }

    #[cfg(feature = "serde")]
    #[test]
    fn serde_round_trip_is_exact() {
        let data = DMatrix::from_row_slice(3, 2, &[0.1, 3.0, 0.7, 3.0, 1.3, 3.0]);
        let s = MinMaxScaler::fit(&data).unwrap();
        let back: MinMaxScaler = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
        let bad = r#"{"x_min":[1.0],"x_max":[0.0],"y_min":-1.0,"y_max":1.0}"#;
        assert!(serde_json::from_str::<MinMaxScaler>(bad).is_err());
    }

    #[test]
    fn ranges_beyond_f64_are_refused() {
        // Before, a span of 2e308 gave gain 0 and reverse() returned inf.
        assert!(matches!(
            MinMaxScaler::from_ranges(vec![-1e308], vec![1e308], -1.0, 1.0),
            Err(Error::DegenerateRange { .. })
        ));
        assert!(MinMaxScaler::from_ranges(vec![0.0], vec![1.0], -1e308, 1e308).is_err());
        let s = MinMaxScaler::from_ranges(vec![0.0], vec![1.0], -1.0, 1.0).unwrap();
        let mut far = [1e308];
        assert!(matches!(s.apply(&mut far), Err(Error::NonFinite { .. })));
        assert_eq!(far, [1e308]);
    }

    proptest! {
        #[test]
        fn hostile_scalers_give_finite_values_or_refuse(
            lo in phalanx_testkit::hostile_f64(),
            hi in phalanx_testkit::hostile_f64(),
            y in phalanx_testkit::hostile_vec(2),
            v in phalanx_testkit::hostile_f64(),
        ) {
            if let Ok(s) = MinMaxScaler::from_ranges(vec![lo], vec![hi], y[0], y[1]) {
                let mut x = [v];
                if s.apply(&mut x).is_ok() {
                    prop_assert!(x[0].is_finite());
                }
                let mut x = [v];
                if s.reverse(&mut x).is_ok() {
                    prop_assert!(x[0].is_finite());
                }
            }
        }
        #[test]
        fn reverse_undoes_apply(
            rows in proptest::collection::vec(proptest::collection::vec(-1e3..1e3f64, 3), 2..8),
            sample in proptest::collection::vec(-2e3..2e3f64, 3),
            y_min in -5.0..0.0f64,
            span in 0.1..10.0f64,
        ) {
            let flat: Vec<f64> = rows.concat();
            let data = DMatrix::from_row_slice(rows.len(), 3, &flat);
            let s = MinMaxScaler::fit_with_range(&data, y_min, y_min + span).unwrap();
            let mut v = sample.clone();
            s.apply(&mut v).unwrap();
            s.reverse(&mut v).unwrap();
            for (a, b) in v.iter().zip(&sample) {
                prop_assert!(relative_eq!(*a, *b, epsilon = 1e-9 * (1.0 + b.abs())));
            }
            // Fitted data lands inside the target range.
            let mut scaled = data.clone();
            s.apply_matrix(&mut scaled).unwrap();
            for (j, col) in scaled.column_iter().enumerate() {
                if !s.is_passthrough(j) {
                    prop_assert!(col.min() >= y_min - 1e-12 && col.max() <= y_min + span + 1e-12);
                }
            }
            s.reverse_matrix(&mut scaled).unwrap();
            prop_assert!(relative_eq!(scaled, data, epsilon = 1e-9));
        }
    }
}
