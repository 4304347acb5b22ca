//! Piecewise-linear 1-D lookup tables, such as the servo-to-joint-angle
//! tables of Table 2.1 of the InMoov thesis.

use crate::check;
use crate::error::{Error, Result};

/// What a [`Table1d`] does with a query outside `[x_first, x_last]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum OutOfRange {
    /// Return the value at the nearest end of the table.
    #[default]
    Clamp,
    /// Continue the first or last segment.
    Extrapolate,
    /// Refuse with [`Error::OutOfRange`].
    Error,
}

/// A piecewise-linear function through knots `(x[i], y[i])` with strictly
/// increasing `x`.
///
/// ```
/// use phalanx_math::{OutOfRange, Table1d};
/// let t = Table1d::new(vec![0.0, 90.0, 180.0], vec![0.0, 30.0, 90.0], OutOfRange::Clamp)?;
/// assert_eq!(t.eval(45.0)?, 15.0);
/// assert_eq!(t.eval(200.0)?, 90.0); // clamped
/// assert_eq!(t.inverse()?.eval(60.0)?, 135.0);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "TableData"))]
pub struct Table1d {
    x: Vec<f64>,
    y: Vec<f64>,
    out_of_range: OutOfRange,
}

// Unchecked form of a table, which deserialisation validates.
#[cfg(feature = "serde")]
crate::checked_serde! {
    Table1d as TableData {
        x: Vec<f64>,
        y: Vec<f64>,
        out_of_range: OutOfRange,
    }
    load(data) => Table1d::new(data.x, data.y, data.out_of_range);
}

impl Table1d {
    /// A table through the given knots.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] if `x` and `y` differ in length,
    /// [`Error::TooFewPoints`] for fewer than two knots,
    /// [`Error::NonFinite`] for NaN or infinite knots, and
    /// [`Error::NotIncreasing`] unless `x` is strictly increasing with gaps
    /// that are finite.
    pub fn new(x: Vec<f64>, y: Vec<f64>, out_of_range: OutOfRange) -> Result<Self> {
        check::same_len("y", x.len(), y.len())?;
        if x.len() < 2 {
            return Err(Error::TooFewPoints {
                what: "table",
                needed: 2,
                got: x.len(),
            });
        }
        check::all_finite("x", &x)?;
        check::all_finite("y", &y)?;
        // Each segment's width must be finite too, or t = (x − x0) / width
        // collapses to 0 across it.
        if let Some(i) = x
            .windows(2)
            .position(|w| !(w[1] > w[0] && (w[1] - w[0]).is_finite()))
        {
            return Err(Error::NotIncreasing {
                what: "x",
                index: i + 1,
                previous: x[i],
                value: x[i + 1],
            });
        }
        Ok(Self { x, y, out_of_range })
    }

    /// Knot abscissae, strictly increasing.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// Knot values.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// The out-of-range policy.
    pub fn out_of_range(&self) -> OutOfRange {
        self.out_of_range
    }

    /// The same knots under another out-of-range policy.
    pub fn with_out_of_range(mut self, policy: OutOfRange) -> Self {
        self.out_of_range = policy;
        self
    }

    /// `(x_first, x_last)`.
    pub fn domain(&self) -> (f64, f64) {
        (self.x[0], self.x[self.x.len() - 1])
    }

    /// Whether `x` lies inside the table (ends included).
    pub fn contains(&self, x: f64) -> bool {
        let (lo, hi) = self.domain();
        (lo..=hi).contains(&x)
    }

    /// The interpolated value at `x`, with the table's out-of-range policy.
    ///
    /// Inside the table the result always lies between the values of the two
    /// surrounding knots.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite `x`, or an extrapolated
    /// value beyond `f64`; [`Error::OutOfRange`] outside the table under
    /// [`OutOfRange::Error`].
    pub fn eval(&self, x: f64) -> Result<f64> {
        if !x.is_finite() {
            return Err(Error::NonFinite {
                what: "query",
                index: 0,
                value: x,
            });
        }
        let n = self.x.len();
        let (lo, hi) = self.domain();
        if !(lo..=hi).contains(&x) {
            match self.out_of_range {
                OutOfRange::Clamp => return Ok(if x < lo { self.y[0] } else { self.y[n - 1] }),
                OutOfRange::Error => {
                    return Err(Error::OutOfRange {
                        value: x,
                        min: lo,
                        max: hi,
                    });
                }
                OutOfRange::Extrapolate => {}
            }
        }
        // Segment i spans [x[i], x[i+1]]; the end segments extend outward.
        let i = self.x.partition_point(|&v| v <= x).clamp(1, n - 1) - 1;
        let (x0, x1, y0, y1) = (self.x[i], self.x[i + 1], self.y[i], self.y[i + 1]);
        let t = (x - x0) / (x1 - x0);
        if (0.0..=1.0).contains(&t) {
            // A convex combination cannot overflow, and round-off must not
            // step outside the segment's values.
            let y = (1.0 - t) * y0 + t * y1;
            Ok(y.clamp(y0.min(y1), y0.max(y1)))
        } else {
            // Extrapolated far enough, the line leaves f64.
            Ok(check::finite(
                "extrapolated table value",
                y0 + t * (y1 - y0),
            )?)
        }
    }

    /// Whether the knot values strictly increase or strictly decrease.
    pub fn is_strictly_monotone(&self) -> bool {
        self.y.windows(2).all(|w| w[1] > w[0]) || self.y.windows(2).all(|w| w[1] < w[0])
    }

    /// The inverse table, mapping values back to abscissae, with the same
    /// out-of-range policy.
    ///
    /// # Errors
    ///
    /// [`Error::NotMonotone`] unless the knot values are strictly monotone.
    pub fn inverse(&self) -> Result<Self> {
        if !self.is_strictly_monotone() {
            return Err(Error::NotMonotone { what: "table" });
        }
        let (mut x, mut y) = (self.y.clone(), self.x.clone());
        if x[0] > x[x.len() - 1] {
            x.reverse();
            y.reverse();
        }
        Ok(Self {
            x,
            y,
            out_of_range: self.out_of_range,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn table(policy: OutOfRange) -> Table1d {
        Table1d::new(vec![0.0, 1.0, 3.0], vec![10.0, 20.0, 0.0], policy).unwrap()
    }

    #[test]
    fn interpolates_inside() {
        let t = table(OutOfRange::Error);
        assert_relative_eq!(t.eval(0.5).unwrap(), 15.0);
        assert_relative_eq!(t.eval(2.0).unwrap(), 10.0);
        assert_relative_eq!(t.eval(3.0).unwrap(), 0.0);
        assert_relative_eq!(t.eval(0.0).unwrap(), 10.0);
    }

    #[test]
    fn out_of_range_policies() {
        assert_relative_eq!(table(OutOfRange::Clamp).eval(-5.0).unwrap(), 10.0);
        assert_relative_eq!(table(OutOfRange::Clamp).eval(7.0).unwrap(), 0.0);
        assert_relative_eq!(table(OutOfRange::Extrapolate).eval(-1.0).unwrap(), 0.0);
        assert_relative_eq!(table(OutOfRange::Extrapolate).eval(4.0).unwrap(), -10.0);
        assert_eq!(
            table(OutOfRange::Error).eval(3.5),
            Err(Error::OutOfRange {
                value: 3.5,
                min: 0.0,
                max: 3.0
            })
        );
        assert!(matches!(
            table(OutOfRange::Clamp).eval(f64::NAN),
            Err(Error::NonFinite { .. })
        ));
    }

    #[test]
    fn rejects_bad_tables() {
        assert!(matches!(
            Table1d::new(vec![0.0, 1.0, 1.0], vec![0.0; 3], OutOfRange::Clamp),
            Err(Error::NotIncreasing { index: 2, .. })
        ));
        assert!(matches!(
            Table1d::new(vec![0.0], vec![0.0], OutOfRange::Clamp),
            Err(Error::TooFewPoints { .. })
        ));
        assert!(matches!(
            Table1d::new(vec![0.0, 1.0], vec![0.0], OutOfRange::Clamp),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            Table1d::new(vec![0.0, 1.0], vec![0.0, f64::NAN], OutOfRange::Clamp),
            Err(Error::NonFinite {
                what: "y",
                index: 1,
                ..
            })
        ));
    }

    #[test]
    fn inverse_of_decreasing_table() {
        let t = Table1d::new(vec![0.0, 1.0, 2.0], vec![5.0, 3.0, 0.0], OutOfRange::Clamp).unwrap();
        let inv = t.inverse().unwrap();
        assert_eq!(inv.x(), &[0.0, 3.0, 5.0]);
        assert_relative_eq!(inv.eval(4.0).unwrap(), 0.5);
        assert!(matches!(
            table(OutOfRange::Clamp).inverse(),
            Err(Error::NotMonotone { .. })
        ));
    }

    #[cfg(feature = "serde")]
    #[test]
    fn deserialisation_validates() {
        let json = serde_json::to_string(&table(OutOfRange::Extrapolate)).unwrap();
        let back: Table1d = serde_json::from_str(&json).unwrap();
        assert_eq!(back, table(OutOfRange::Extrapolate));
        let bad = r#"{"x":[0.0,0.0],"y":[1.0,2.0],"out_of_range":"Clamp"}"#;
        assert!(serde_json::from_str::<Table1d>(bad).is_err());
        // A misspelt key is refused, not defaulted or dropped.
        let typo = r#"{"x":[0.0,1.0],"y":[1.0,2.0],"out_of_range":"Clamp","ys":[]}"#;
        let e = serde_json::from_str::<Table1d>(typo).unwrap_err();
        assert!(e.to_string().contains("unknown field `ys`"), "{e}");
    }

    proptest! {
        /// Any table that builds, any query, any policy: an error or a
        /// finite value (inside the knot values unless extrapolating).
        #[test]
        fn hostile_tables_give_finite_values_or_refuse(
            x in phalanx_testkit::hostile_vec(2..5),
            y in phalanx_testkit::hostile_vec(2..5),
            q in phalanx_testkit::hostile_f64(),
            policy in proptest::sample::select(vec![OutOfRange::Clamp, OutOfRange::Extrapolate, OutOfRange::Error]),
        ) {
            let n = x.len().min(y.len());
            if let Ok(t) = Table1d::new(x[..n].to_vec(), y[..n].to_vec(), policy)
                && let Ok(v) = t.eval(q)
            {
                prop_assert!(v.is_finite());
                if policy != OutOfRange::Extrapolate {
                    let lo = y[..n].iter().copied().fold(f64::INFINITY, f64::min);
                    let hi = y[..n].iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    prop_assert!(lo <= v && v <= hi);
                }
            }
        }
    }

    proptest! {
        #[test]
        fn stays_between_neighbouring_knots(
            steps in proptest::collection::vec(1e-3..10.0f64, 2..12),
            values in proptest::collection::vec(-100.0..100.0f64, 12),
            u in 0.0..1.0f64,
        ) {
            let mut x = vec![0.0];
            for s in &steps { x.push(x[x.len() - 1] + s); }
            let y = values[..x.len()].to_vec();
            let t = Table1d::new(x.clone(), y.clone(), OutOfRange::Error).unwrap();
            let q = x[x.len() - 1] * u;
            let v = t.eval(q).unwrap();
            let i = x.windows(2).position(|w| w[0] <= q && q <= w[1]).unwrap();
            prop_assert!(v >= y[i].min(y[i + 1]) && v <= y[i].max(y[i + 1]));
        }

        #[test]
        fn inverse_round_trips(
            steps in proptest::collection::vec(1e-2..10.0f64, 1..10),
            rises in proptest::collection::vec(1e-2..10.0f64, 10),
            u in 0.0..1.0f64,
        ) {
            let mut x = vec![0.0];
            let mut y = vec![0.0];
            for (s, r) in steps.iter().zip(&rises) {
                x.push(x[x.len() - 1] + s);
                y.push(y[y.len() - 1] - r);
            }
            let t = Table1d::new(x.clone(), y, OutOfRange::Error).unwrap();
            let q = x[x.len() - 1] * u;
            let back = t.inverse().unwrap().eval(t.eval(q).unwrap()).unwrap();
            prop_assert!((back - q).abs() <= 1e-9 * (1.0 + q.abs()));
        }
    }
}
