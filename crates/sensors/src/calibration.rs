//! Min/max bend calibration, Eq. (1) of the TELESAR V paper:
//! `bend = (raw − raw_min) / (raw_max − raw_min) · Max`.

use crate::error::{Error, Result};
use phalanx_math::OutOfRange;
use phalanx_math::check;

/// Which way the raw signal moves as the finger flexes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Direction {
    /// Raw value rises with flexion: Eq. (1) as written.
    #[default]
    Rising,
    /// Raw value falls with flexion, and is inverted so that the bend still
    /// rises: `bend = (raw_max − raw) / (raw_max − raw_min) · Max`. The ADC
    /// of the extra-fingers paper and the volts of Table 3.1 of
    /// the InMoov thesis both fall as the finger bends.
    Inverted,
}

/// Where a raw reading lay relative to the calibrated range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum RangeStatus {
    /// Inside `[raw_min, raw_max]`.
    #[default]
    Inside,
    /// Below `raw_min`.
    Below,
    /// Above `raw_max`.
    Above,
}

/// A normalised bend and where its raw reading lay.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Normalised {
    /// Bend in `[0, full_scale]` under the clamp policy.
    pub value: f64,
    /// Whether the raw value was outside the calibrated range (and so was
    /// clamped or extrapolated).
    pub range: RangeStatus,
}

/// The frozen calibration of one channel.
///
/// ```
/// use phalanx_sensors::{ChannelCalibration, Direction, RangeStatus};
/// // Thumb of Table 3.1 of the InMoov thesis: 0.651 V flat, 0.355 V fully bent.
/// let c = ChannelCalibration::new("thumb", 0.355, 0.651, 1.0, Direction::Inverted)?;
/// assert!((c.normalise(0.503)?.value - 0.5).abs() < 1e-12);
/// let flat_plus = c.normalise(0.70)?; // beyond the flat bound
/// assert_eq!((flat_plus.value, flat_plus.range), (0.0, RangeStatus::Above));
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "ChannelData"))]
pub struct ChannelCalibration {
    channel: String,
    raw_min: f64,
    raw_max: f64,
    full_scale: f64,
    direction: Direction,
    out_of_range: OutOfRange,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    ChannelCalibration as ChannelData {
        channel: String,
        raw_min: f64,
        raw_max: f64,
        full_scale: f64,
        direction: Direction,
        out_of_range: OutOfRange,
    }
    load(d) => {
        Ok(
            ChannelCalibration::new(d.channel, d.raw_min, d.raw_max, d.full_scale, d.direction)?
                .with_out_of_range(d.out_of_range),
        )
    };
}

impl ChannelCalibration {
    /// A calibration from the recorded extremes of a channel. `full_scale`
    /// is the `Max` of Eq. (1): the bend reported at full flexion.
    /// Readings outside the range are clamped (see
    /// [`ChannelCalibration::with_out_of_range`]).
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite bounds,
    /// [`Error::InvalidParameter`] for a bound beyond
    /// ±[`check::MAX_MAGNITUDE`] (the span would overflow),
    /// [`Error::DegenerateCalibration`] unless `raw_min < raw_max`,
    /// [`Error::InvalidParameter`] unless `full_scale` is positive and finite.
    pub fn new(
        channel: impl Into<String>,
        raw_min: f64,
        raw_max: f64,
        full_scale: f64,
        direction: Direction,
    ) -> Result<Self> {
        let channel = channel.into();
        check::all_magnitudes("calibration bounds", [raw_min, raw_max])?;
        if raw_min >= raw_max {
            return Err(Error::DegenerateCalibration {
                channel,
                min: raw_min,
                max: raw_max,
            });
        }
        Ok(Self {
            channel,
            raw_min,
            raw_max,
            full_scale: check::positive("full_scale", full_scale)?,
            direction,
            out_of_range: OutOfRange::Clamp,
        })
    }

    /// The same calibration with another policy for readings outside
    /// `[raw_min, raw_max]`: clamp (default), extrapolate, or refuse.
    pub fn with_out_of_range(mut self, policy: OutOfRange) -> Self {
        self.out_of_range = policy;
        self
    }

    /// Channel name.
    pub fn channel(&self) -> &str {
        &self.channel
    }

    /// Calibrated `(raw_min, raw_max)`.
    pub fn raw_range(&self) -> (f64, f64) {
        (self.raw_min, self.raw_max)
    }

    /// The `Max` of Eq. (1).
    pub fn full_scale(&self) -> f64 {
        self.full_scale
    }

    /// Which way the raw signal moves with flexion.
    pub fn direction(&self) -> Direction {
        self.direction
    }

    /// The out-of-range policy.
    pub fn out_of_range(&self) -> OutOfRange {
        self.out_of_range
    }

    /// Where `raw` lies relative to the calibrated range (NaN counts as
    /// inside; check finiteness first).
    pub fn range_status(&self, raw: f64) -> RangeStatus {
        if raw < self.raw_min {
            RangeStatus::Below
        } else if raw > self.raw_max {
            RangeStatus::Above
        } else {
            RangeStatus::Inside
        }
    }

    /// The normalised bend of a raw reading, Eq. (1) of
    /// the TELESAR V paper.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite reading (or, under
    /// [`OutOfRange::Extrapolate`], one so far out that the bend overflows),
    /// and [`Error::OutOfCalibratedRange`] outside the range under
    /// [`OutOfRange::Error`].
    #[inline]
    pub fn normalise(&self, raw: f64) -> Result<Normalised> {
        check::finite("raw reading", raw)?;
        let range = self.range_status(raw);
        let raw = match (range, self.out_of_range) {
            (RangeStatus::Inside, _) | (_, OutOfRange::Extrapolate) => raw,
            (_, OutOfRange::Clamp) => raw.clamp(self.raw_min, self.raw_max),
            (_, OutOfRange::Error) => {
                return Err(Error::OutOfCalibratedRange {
                    value: raw,
                    min: self.raw_min,
                    max: self.raw_max,
                });
            }
        };
        let fraction = match self.direction {
            Direction::Rising => (raw - self.raw_min) / (self.raw_max - self.raw_min),
            Direction::Inverted => (self.raw_max - raw) / (self.raw_max - self.raw_min),
        };
        let value = check::finite("normalised bend", fraction * self.full_scale)?;
        Ok(Normalised {
            // Round-off must not leave [0, Max] when clamping.
            value: if self.out_of_range == OutOfRange::Clamp {
                value.clamp(0.0, self.full_scale)
            } else {
                value
            },
            range,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn eq1_rising_and_inverted() {
        let rising = ChannelCalibration::new("x", 100.0, 300.0, 140.0, Direction::Rising).unwrap();
        assert_relative_eq!(rising.normalise(150.0).unwrap().value, 35.0);
        let inverted =
            ChannelCalibration::new("x", 100.0, 300.0, 140.0, Direction::Inverted).unwrap();
        assert_relative_eq!(inverted.normalise(150.0).unwrap().value, 105.0);
        assert_relative_eq!(inverted.normalise(300.0).unwrap().value, 0.0);
        assert_relative_eq!(inverted.normalise(100.0).unwrap().value, 140.0);
    }

    #[test]
    fn out_of_range_policies() {
        let c = ChannelCalibration::new("index", 0.421, 0.651, 1.0, Direction::Inverted).unwrap();
        let below = c.normalise(0.3).unwrap();
        assert_eq!((below.value, below.range), (1.0, RangeStatus::Below));
        let c = c.with_out_of_range(OutOfRange::Extrapolate);
        let below = c.normalise(0.306).unwrap();
        assert_relative_eq!(below.value, 1.5, epsilon = 1e-12);
        assert_eq!(below.range, RangeStatus::Below);
        let c = c.with_out_of_range(OutOfRange::Error);
        assert!(matches!(
            c.normalise(0.7),
            Err(Error::OutOfCalibratedRange { .. })
        ));
        assert!(matches!(
            c.normalise(f64::NAN),
            Err(Error::NonFinite { .. })
        ));
    }

    #[test]
    fn rejects_bad_calibrations() {
        assert!(matches!(
            ChannelCalibration::new("ring", 0.5, 0.5, 1.0, Direction::Rising),
            Err(Error::DegenerateCalibration { ref channel, .. }) if channel == "ring"
        ));
        assert!(matches!(
            ChannelCalibration::new("ring", f64::NAN, 0.5, 1.0, Direction::Rising),
            Err(Error::NonFinite { .. })
        ));
        assert!(matches!(
            ChannelCalibration::new("ring", 0.0, 0.5, 0.0, Direction::Rising),
            Err(Error::InvalidParameter {
                name: "full_scale",
                ..
            })
        ));
    }

    #[test]
    fn spans_beyond_f64_are_refused() {
        // A span of 2e308 used to normalise every reading to NaN.
        assert!(matches!(
            ChannelCalibration::new("x", -1e308, 1e308, 1.0, Direction::Rising),
            Err(Error::InvalidParameter { value, .. }) if value == -1e308
        ));
        let c = ChannelCalibration::new("x", 0.0, 1e-300, 1e300, Direction::Rising)
            .unwrap()
            .with_out_of_range(OutOfRange::Extrapolate);
        assert!(matches!(c.normalise(1.0), Err(Error::NonFinite { .. })));
    }

    proptest! {
        #[test]
        fn hostile_calibrations_normalise_to_finite_or_refuse(
            lo in phalanx_testkit::hostile_f64(),
            hi in phalanx_testkit::hostile_f64(),
            full in phalanx_testkit::hostile_f64(),
            x in phalanx_testkit::hostile_f64(),
            policy in proptest::sample::select(vec![OutOfRange::Clamp, OutOfRange::Extrapolate, OutOfRange::Error]),
        ) {
            if let Ok(c) = ChannelCalibration::new("x", lo, hi, full, Direction::Inverted) {
                let c = c.with_out_of_range(policy);
                if let Ok(n) = c.normalise(x) {
                    prop_assert!(n.value.is_finite());
                    if policy != OutOfRange::Extrapolate {
                        prop_assert!(0.0 <= n.value && n.value <= full);
                    }
                }
            }
        }
    }

    proptest! {
        #[test]
        fn clamped_bend_stays_in_range(
            lo in -1e4..1e4f64, span in 1e-6..1e4f64, full in 1e-3..1e3f64,
            raw in proptest::num::f64::NORMAL | proptest::num::f64::SUBNORMAL | proptest::num::f64::ZERO,
            inverted in any::<bool>(),
        ) {
            let dir = if inverted { Direction::Inverted } else { Direction::Rising };
            let c = ChannelCalibration::new("c", lo, lo + span, full, dir).unwrap();
            let n = c.normalise(raw).unwrap();
            prop_assert!((0.0..=full).contains(&n.value));
            prop_assert_eq!(n.range == RangeStatus::Inside, (lo..=lo + span).contains(&raw));
        }
    }
}
