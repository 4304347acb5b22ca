//! Per-channel health checks: the "faulty bend sensor" and "no calibration"
//! detection that section 2.1 of the TELESAR V paper mentions.

use crate::calibration::ChannelCalibration;
use crate::error::{Error, Result};
use phalanx_math::check;

/// What is wrong with a channel, if anything. Several faults can hold at
/// once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Health {
    /// The reading was NaN or infinite.
    pub non_finite: bool,
    /// The reading sits at the low rail: a shorted sensor or an open fixed
    /// resistor, depending on the divider.
    pub pinned_low: bool,
    /// The reading sits at the high rail: an open sensor or a broken wire.
    pub pinned_high: bool,
    /// The reading has not changed by more than the tolerance for the whole
    /// window: a stuck sensor or a frozen converter.
    pub stuck: bool,
    /// The reading is outside the calibrated range by more than the margin:
    /// the sensor moved in the glove, or the calibration is stale.
    pub out_of_range: bool,
    /// The channel has no calibration.
    pub uncalibrated: bool,
}

impl Health {
    /// True when no fault is set.
    pub fn is_ok(&self) -> bool {
        *self == Self::default()
    }
}

/// Thresholds of the fault checks, in the raw unit of the channel (counts
/// or volts).
///
/// | setting | default | meaning |
/// | --- | --- | --- |
/// | `rail_low` | none | readings at or below are `pinned_low` |
/// | `rail_high` | none | readings at or above are `pinned_high` |
/// | `stuck_samples` | 0 (off) | window length, samples ([`FaultDetector::check`]) |
/// | `stuck_seconds` | 0 (off) | window length, seconds ([`FaultDetector::check_at`]) |
/// | `stuck_tolerance` | 0 | largest change that still counts as no change |
/// | `range_margin` | 0.25 | allowed excursion beyond the calibrated range, as a fraction of its span |
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FaultSettings {
    /// Low rail, raw units.
    pub rail_low: Option<f64>,
    /// High rail, raw units.
    pub rail_high: Option<f64>,
    /// Samples without change before a channel is `stuck`; 0 disables.
    pub stuck_samples: u32,
    /// Seconds without change before a channel is `stuck`, for streams
    /// checked with their frame times; 0 disables (then `stuck_samples`
    /// counts instead).
    #[cfg_attr(feature = "serde", serde(default))]
    pub stuck_seconds: f64,
    /// Change at or below this counts as no change, raw units.
    pub stuck_tolerance: f64,
    /// Excursion beyond the calibrated range that counts as
    /// `out_of_range`, as a fraction of the calibrated span.
    pub range_margin: f64,
}

impl Default for FaultSettings {
    fn default() -> Self {
        Self {
            rail_low: None,
            rail_high: None,
            stuck_samples: 0,
            stuck_seconds: 0.0,
            stuck_tolerance: 0.0,
            range_margin: 0.25,
        }
    }
}

impl FaultSettings {
    /// Settings for a 10-bit ADC channel sampled at `sample_hz`: rails at 2
    /// and 1021 counts, stuck after two seconds (of samples, or of frame
    /// time) within one count.
    pub fn adc_10bit(sample_hz: u32) -> Self {
        Self {
            rail_low: Some(2.0),
            rail_high: Some(1021.0),
            stuck_samples: sample_hz.saturating_mul(2),
            stuck_seconds: 2.0,
            stuck_tolerance: 1.0,
            range_margin: 0.25,
        }
    }

    /// Checks the settings.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for non-finite rails, rails that cross, a
    /// negative or non-finite tolerance or margin.
    pub fn validate(&self) -> Result<()> {
        for (name, rail) in [("rail_low", self.rail_low), ("rail_high", self.rail_high)] {
            if let Some(value) = rail.filter(|v| !v.is_finite()) {
                return Err(Error::InvalidParameter {
                    name,
                    value,
                    reason: "must be finite",
                });
            }
        }
        if let (Some(lo), Some(hi)) = (self.rail_low, self.rail_high)
            && lo >= hi
        {
            return Err(Error::InvalidParameter {
                name: "rail_low",
                value: lo,
                reason: "must be below rail_high",
            });
        }
        for (name, value) in [
            ("stuck_seconds", self.stuck_seconds),
            ("stuck_tolerance", self.stuck_tolerance),
            ("range_margin", self.range_margin),
        ] {
            check::non_negative(name, value)?;
        }
        Ok(())
    }
}

/// The fault checks of one channel, with the little state the stuck check
/// needs (no buffer: a reference value and a counter).
///
/// ```
/// use phalanx_sensors::{FaultDetector, FaultSettings};
/// let mut d = FaultDetector::new(FaultSettings::adc_10bit(50))?;
/// assert!(d.check(1023.0, None).pinned_high);
/// assert!(d.check(f64::NAN, None).non_finite);
/// assert!(d.check(500.0, None).uncalibrated);
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultDetector {
    settings: FaultSettings,
    reference: Option<f64>,
    unchanged: u32,
    /// When the reference was taken, for [`FaultDetector::check_at`].
    since_s: f64,
}

impl FaultDetector {
    /// A detector with the given thresholds.
    ///
    /// # Errors
    ///
    /// As [`FaultSettings::validate`].
    pub fn new(settings: FaultSettings) -> Result<Self> {
        settings.validate()?;
        Ok(Self {
            settings,
            reference: None,
            unchanged: 0,
            since_s: 0.0,
        })
    }

    /// The thresholds.
    pub fn settings(&self) -> &FaultSettings {
        &self.settings
    }

    /// Checks one raw reading against the calibration of its channel;
    /// the stuck check counts samples (`stuck_samples`).
    #[inline]
    pub fn check(&mut self, raw: f64, calibration: Option<&ChannelCalibration>) -> Health {
        self.check_with(None, raw, calibration)
    }

    /// Checks one raw reading taken at `time_s` seconds (any origin,
    /// rising); the stuck check counts time (`stuck_seconds`, or
    /// `stuck_samples` when that is 0), so a stream with jitter or gaps is
    /// judged by how long a reading held, not by how many frames came. A
    /// non-finite time counts as no time passing.
    ///
    /// ```
    /// use phalanx_sensors::{FaultDetector, FaultSettings};
    /// let mut d = FaultDetector::new(FaultSettings::adc_10bit(50))?;
    /// // Five frames over three seconds, all at 500 counts: stuck after 2 s.
    /// let stuck: Vec<bool> = [0.0, 0.5, 1.0, 2.5, 3.0]
    ///     .iter()
    ///     .map(|&t| d.check_at(t, 500.0, None).stuck)
    ///     .collect();
    /// assert_eq!(stuck, [false, false, false, true, true]);
    /// # Ok::<(), phalanx_sensors::Error>(())
    /// ```
    #[inline]
    pub fn check_at(
        &mut self,
        time_s: f64,
        raw: f64,
        calibration: Option<&ChannelCalibration>,
    ) -> Health {
        self.check_with(Some(time_s), raw, calibration)
    }

    fn check_with(
        &mut self,
        time_s: Option<f64>,
        raw: f64,
        calibration: Option<&ChannelCalibration>,
    ) -> Health {
        let s = &self.settings;
        let mut health = Health {
            uncalibrated: calibration.is_none(),
            ..Health::default()
        };
        if !raw.is_finite() {
            health.non_finite = true;
            return health;
        }
        health.pinned_low = s.rail_low.is_some_and(|lo| raw <= lo);
        health.pinned_high = s.rail_high.is_some_and(|hi| raw >= hi);
        if let Some(c) = calibration {
            let (lo, hi) = c.raw_range();
            let margin = s.range_margin * (hi - lo);
            health.out_of_range = raw < lo - margin || raw > hi + margin;
        }
        let by_time = time_s.filter(|_| s.stuck_seconds > 0.0);
        if s.stuck_samples > 0 || by_time.is_some() {
            let now = by_time.filter(|t| t.is_finite()).unwrap_or(self.since_s);
            match self.reference {
                Some(r) if (raw - r).abs() <= s.stuck_tolerance => {
                    self.unchanged = self.unchanged.saturating_add(1);
                }
                _ => {
                    self.reference = Some(raw);
                    self.unchanged = 0;
                    self.since_s = now;
                }
            }
            health.stuck = match by_time {
                Some(_) => now - self.since_s >= s.stuck_seconds,
                None => self.unchanged >= s.stuck_samples,
            };
        }
        health
    }

    /// Forgets the stuck-check state.
    pub fn reset(&mut self) {
        self.reference = None;
        self.unchanged = 0;
        self.since_s = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::Direction;

    fn calibration() -> ChannelCalibration {
        ChannelCalibration::new("index", 300.0, 700.0, 110.0, Direction::Inverted).unwrap()
    }

    #[test]
    fn any_rate_gives_settings() {
        // 2 × u32::MAX overflowed (a panic in debug builds).
        let s = FaultSettings::adc_10bit(u32::MAX);
        assert_eq!(s.stuck_samples, u32::MAX);
        assert!(s.validate().is_ok());
    }

    #[test]
    fn rails() {
        let mut d = FaultDetector::new(FaultSettings::adc_10bit(50)).unwrap();
        let c = calibration();
        assert!(d.check(0.0, Some(&c)).pinned_low);
        assert!(d.check(1023.0, Some(&c)).pinned_high);
        assert!(d.check(500.0, Some(&c)).is_ok());
    }

    #[test]
    fn stuck_after_window() {
        let mut d = FaultDetector::new(FaultSettings {
            stuck_samples: 3,
            stuck_tolerance: 0.5,
            ..FaultSettings::default()
        })
        .unwrap();
        let c = calibration();
        let flags: Vec<bool> = [400.0, 400.2, 399.8, 400.1, 400.0, 420.0, 420.0]
            .iter()
            .map(|&x| d.check(x, Some(&c)).stuck)
            .collect();
        assert_eq!(flags, [false, false, false, true, true, false, false]);
    }

    #[test]
    fn out_of_calibrated_range_beyond_margin() {
        let mut d = FaultDetector::new(FaultSettings::default()).unwrap();
        let c = calibration();
        assert!(!d.check(750.0, Some(&c)).out_of_range); // within 25 % of the 400 span
        assert!(d.check(850.0, Some(&c)).out_of_range);
        assert!(d.check(150.0, Some(&c)).out_of_range);
    }

    #[test]
    fn non_finite_and_uncalibrated() {
        let mut d = FaultDetector::new(FaultSettings::default()).unwrap();
        let h = d.check(f64::INFINITY, None);
        assert!(h.non_finite && h.uncalibrated && !h.is_ok());
    }

    #[test]
    fn rejects_bad_settings() {
        let bad = FaultSettings {
            stuck_seconds: -1.0,
            ..FaultSettings::default()
        };
        assert!(matches!(
            FaultDetector::new(bad),
            Err(Error::InvalidParameter {
                name: "stuck_seconds",
                ..
            })
        ));
        let bad = FaultSettings {
            rail_low: Some(10.0),
            rail_high: Some(5.0),
            ..FaultSettings::default()
        };
        assert!(matches!(
            FaultDetector::new(bad),
            Err(Error::InvalidParameter {
                name: "rail_low",
                ..
            })
        ));
        let bad = FaultSettings {
            range_margin: f64::NAN,
            ..FaultSettings::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(Error::InvalidParameter {
                name: "range_margin",
                ..
            })
        ));
    }

    #[test]
    fn stuck_by_time_ignores_how_many_frames_came() {
        let settings = FaultSettings {
            stuck_samples: 1000,
            stuck_seconds: 1.0,
            stuck_tolerance: 0.5,
            ..FaultSettings::default()
        };
        let mut d = FaultDetector::new(settings).unwrap();
        // Many frames in half a second: not stuck by time, though past a
        // sample count of 3 would be.
        for k in 0..100 {
            assert!(!d.check_at(f64::from(k) * 0.005, 400.0, None).stuck);
        }
        assert!(d.check_at(1.0, 400.2, None).stuck);
        // A change restarts the window; a NaN time does not advance it.
        assert!(!d.check_at(1.1, 410.0, None).stuck);
        assert!(!d.check_at(f64::NAN, 410.0, None).stuck);
        assert!(d.check_at(2.1, 410.0, None).stuck);
        // Without stuck_seconds the samples are counted even with times.
        let mut d = FaultDetector::new(FaultSettings {
            stuck_samples: 2,
            ..FaultSettings::default()
        })
        .unwrap();
        let flags: Vec<bool> = (0..4)
            .map(|k| d.check_at(f64::from(k) * 100.0, 5.0, None).stuck)
            .collect();
        assert_eq!(flags, [false, false, true, true]);
    }
}
