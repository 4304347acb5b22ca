//! Force-sensitive resistor calibration: a polynomial from ADC counts to
//! force, fitted to pairs (counts, applied mass), as in Fig. 9 of
//! the extra-fingers paper.

use crate::error::{Error, Result};
use phalanx_math::check;
use phalanx_math::{Monotonicity, OutOfRange, PolyFit, Polynomial};

/// Standard gravity, m/s², to turn a calibration mass into a force.
pub const STANDARD_GRAVITY: f64 = 9.806_65;

/// A force reading and whether its counts lay outside the fitted range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceReading {
    /// Force, newtons.
    pub newtons: f64,
    /// Where the counts lay relative to the fitted range.
    pub range: crate::RangeStatus,
}

/// A fitted FSR curve, trusted on the range of counts it was fitted on and
/// increasing there.
///
/// ```
/// use phalanx_sensors::FsrCalibration;
/// // Counts read under known masses (grams); a quadratic response.
/// let counts = [100.0, 200.0, 300.0, 400.0, 500.0, 600.0];
/// let grams: Vec<f64> = counts.iter().map(|c: &f64| 0.004 * c * c).collect();
/// let fsr = FsrCalibration::fit(&counts, &grams, 2)?;
/// let f = fsr.force(400.0)?;
/// assert!((f.newtons - 0.64 * 9.80665).abs() < 1e-9);
/// // The count at which the hold threshold of the extra-fingers paper (9.3 N) is reached.
/// let threshold = fsr.counts_for_force(9.3)?;
/// assert!((fsr.force(threshold)?.newtons - 9.3).abs() < 1e-9);
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
///
/// Loaded through the checks of [`FsrCalibration::from_polynomial`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "FsrData", into = "FsrData"))]
pub struct FsrCalibration {
    /// Force in newtons as a polynomial of counts.
    newtons: Polynomial,
    min_counts: f64,
    max_counts: f64,
    out_of_range: OutOfRange,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    FsrCalibration as FsrData {
        newtons: Polynomial,
        min_counts: f64,
        max_counts: f64,
        out_of_range: OutOfRange,
    }
    load(d) => {
        Ok(
            Self::from_polynomial(d.newtons, (d.min_counts, d.max_counts))?
                .with_out_of_range(d.out_of_range),
        )
    };
    save;
}

impl FsrCalibration {
    /// Fits force (from mass in grams, times standard gravity) against ADC
    /// counts with a polynomial of the given degree.
    ///
    /// # Errors
    ///
    /// The fitting errors of [`Polynomial::fit`] (too few points, NaN,
    /// ill-conditioned), and [`Error::NotMonotone`] if the fitted force does
    /// not rise over the fitted range of counts.
    pub fn fit(adc_counts: &[f64], grams: &[f64], degree: usize) -> Result<Self> {
        let newtons: Vec<f64> = grams.iter().map(|g| g * 1e-3 * STANDARD_GRAVITY).collect();
        let PolyFit {
            polynomial,
            x_min,
            x_max,
            ..
        } = Polynomial::fit(adc_counts, &newtons, degree)?;
        Self::from_polynomial(polynomial, (x_min, x_max))
    }

    /// A curve from a known polynomial (newtons of counts), trusted on
    /// `counts_range`.
    ///
    /// # Errors
    ///
    /// [`Error::NotMonotone`] unless the range is finite with `min < max` and
    /// the force rises over it to finite values.
    pub fn from_polynomial(newtons: Polynomial, counts_range: (f64, f64)) -> Result<Self> {
        let (min_counts, max_counts) = counts_range;
        let not_monotone = Error::NotMonotone {
            min_counts,
            max_counts,
        };
        let rising = min_counts < max_counts
            && newtons.eval(min_counts).is_ok()
            && newtons.eval(max_counts).is_ok()
            && matches!(
                newtons.monotonicity(min_counts, max_counts),
                Ok(Monotonicity::Increasing)
            );
        if !rising {
            return Err(not_monotone);
        }
        Ok(Self {
            newtons,
            min_counts,
            max_counts,
            out_of_range: OutOfRange::Clamp,
        })
    }

    /// The same curve with another policy for counts outside the fitted
    /// range. The default clamps to the end of the range and reports it in
    /// [`ForceReading::range`]; `Extrapolate` continues the polynomial,
    /// which a cubic fit rarely survives; `Error` refuses.
    pub fn with_out_of_range(mut self, policy: OutOfRange) -> Self {
        self.out_of_range = policy;
        self
    }

    /// Fitted range of counts.
    pub fn counts_range(&self) -> (f64, f64) {
        (self.min_counts, self.max_counts)
    }

    /// The fitted polynomial, newtons of counts.
    pub fn polynomial(&self) -> &Polynomial {
        &self.newtons
    }

    /// Force for a reading in counts.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite counts, or an extrapolated
    /// force beyond `f64`; [`Error::OutOfCalibratedRange`] outside the range
    /// under [`OutOfRange::Error`].
    pub fn force(&self, adc_counts: f64) -> Result<ForceReading> {
        check::finite("fsr counts", adc_counts)?;
        let range = if adc_counts < self.min_counts {
            crate::RangeStatus::Below
        } else if adc_counts > self.max_counts {
            crate::RangeStatus::Above
        } else {
            crate::RangeStatus::Inside
        };
        let counts = match (range, self.out_of_range) {
            (crate::RangeStatus::Inside, _) | (_, OutOfRange::Extrapolate) => adc_counts,
            (_, OutOfRange::Clamp) => adc_counts.clamp(self.min_counts, self.max_counts),
            (_, OutOfRange::Error) => {
                return Err(Error::OutOfCalibratedRange {
                    value: adc_counts,
                    min: self.min_counts,
                    max: self.max_counts,
                });
            }
        };
        Ok(ForceReading {
            newtons: self.newtons.eval(counts)?,
            range,
        })
    }

    /// The counts at which the curve reaches `newtons`: turns a force
    /// threshold into a count threshold that a microcontroller can compare
    /// against without evaluating the polynomial.
    ///
    /// # Errors
    ///
    /// [`Error::OutOfCalibratedRange`] (through phalanx-math) if the force is
    /// outside what the fitted range produces, [`Error::NonFinite`] for NaN.
    pub fn counts_for_force(&self, newtons: f64) -> Result<f64> {
        check::finite("force", newtons)?;
        let (lo, hi) = (
            self.newtons.eval(self.min_counts)?,
            self.newtons.eval(self.max_counts)?,
        );
        if !(lo..=hi).contains(&newtons) {
            return Err(Error::OutOfCalibratedRange {
                value: newtons,
                min: lo,
                max: hi,
            });
        }
        Ok(self
            .newtons
            .inverse_on(newtons, self.min_counts, self.max_counts)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn cubic_fsr() -> FsrCalibration {
        // A stiffening response, grams = 1e-6 c³ + 0.5 c, over 50..900 counts.
        let counts: Vec<f64> = (0..12).map(|i| 50.0 + 77.27 * i as f64).collect();
        let grams: Vec<f64> = counts.iter().map(|c| 1e-6 * c * c * c + 0.5 * c).collect();
        FsrCalibration::fit(&counts, &grams, 3).unwrap()
    }

    #[test]
    fn force_in_newtons_from_grams() {
        let fsr = cubic_fsr();
        let c = 500.0;
        let grams = 1e-6 * c * c * c + 0.5 * c;
        assert_relative_eq!(
            fsr.force(c).unwrap().newtons,
            grams * 1e-3 * STANDARD_GRAVITY,
            max_relative = 1e-9
        );
    }

    #[test]
    fn does_not_extrapolate_silently() {
        let fsr = cubic_fsr();
        let (_, hi) = fsr.counts_range();
        let above = fsr.force(1000.0).unwrap();
        assert_eq!(above.range, crate::RangeStatus::Above);
        assert_relative_eq!(above.newtons, fsr.force(hi).unwrap().newtons);
        let strict = fsr.clone().with_out_of_range(OutOfRange::Error);
        assert!(matches!(
            strict.force(10.0),
            Err(Error::OutOfCalibratedRange { .. })
        ));
        assert!(matches!(fsr.force(f64::NAN), Err(Error::NonFinite { .. })));
    }

    #[cfg(feature = "serde")]
    #[test]
    fn loading_checks_the_curve() {
        let fsr = cubic_fsr();
        let json = serde_json::to_string(&fsr).unwrap();
        assert_eq!(serde_json::from_str::<FsrCalibration>(&json).unwrap(), fsr);
        // A reversed range used to load and then panic in `clamp`.
        let reversed = json.replace("\"min_counts\":50.0", "\"min_counts\":5000.0");
        assert_ne!(reversed, json);
        assert!(serde_json::from_str::<FsrCalibration>(&reversed).is_err());
        let falling = Polynomial::new(vec![1.0, -1.0]).unwrap();
        assert!(matches!(
            FsrCalibration::from_polynomial(falling, (0.0, 1.0)),
            Err(Error::NotMonotone { .. })
        ));
    }

    proptest::proptest! {
        #[test]
        fn hostile_counts_give_finite_force_or_refuse(x in phalanx_testkit::hostile_f64(), extrapolate in proptest::bool::ANY) {
            let mut fsr = cubic_fsr();
            if extrapolate {
                fsr = fsr.with_out_of_range(OutOfRange::Extrapolate);
            }
            if let Ok(f) = fsr.force(x) {
                proptest::prop_assert!(f.newtons.is_finite());
            }
            if let Ok(c) = fsr.counts_for_force(x) {
                let (lo, hi) = fsr.counts_range();
                proptest::prop_assert!(lo <= c && c <= hi);
            }
        }
    }

    #[test]
    fn threshold_of_000_becomes_counts() {
        let fsr = cubic_fsr();
        let counts = fsr.counts_for_force(9.3).unwrap();
        assert_relative_eq!(fsr.force(counts).unwrap().newtons, 9.3, epsilon = 1e-9);
        assert!(matches!(
            fsr.counts_for_force(1e3),
            Err(Error::OutOfCalibratedRange { .. })
        ));
    }

    #[test]
    fn rejects_a_curve_that_dips() {
        // Force that falls at high counts (a saturating, then folding sensor).
        let counts: Vec<f64> = (0..10).map(|i| 100.0 * i as f64).collect();
        let grams: Vec<f64> = counts.iter().map(|c| c * (1000.0 - c) * 1e-2).collect();
        assert!(matches!(
            FsrCalibration::fit(&counts, &grams, 2),
            Err(Error::NotMonotone { .. })
        ));
        assert!(matches!(
            FsrCalibration::fit(&[1.0, 2.0], &[1.0, 2.0], 3),
            Err(Error::Math(phalanx_math::Error::TooFewPoints { .. }))
        ));
    }
}
