//! Vision-based slip detection and compensation, Eq. (24)-(25) of
//! 003_ec059cf30876ebd3.txt: a marker on the object is tracked along
//! gravity; a slip is a move of more than `THRES` within one sampling
//! interval, and each motor then closes by `k_s · |Δx|`.

use crate::error::{Error, Result};
use phalanx_math::check;

/// Eq. (24): slip when `|x_t − x_{t−Δt}| > THRES`, sampled every `Δt`.
///
/// | setting | default | unit | source |
/// | --- | --- | --- | --- |
/// | `threshold` | 0.18e-3 | m | section IV-D of 003 (0.18 mm) |
/// | `interval` | 0.2 | s | section IV-D of 003 |
///
/// ```
/// use phalanx_control::SlipDetector;
/// let mut d = SlipDetector::soft_hand();
/// assert_eq!(d.update(0.0), None); // first sample: nothing to compare
/// assert_eq!(d.update(0.1e-3), None); // 0.1 mm: no slip
/// assert!(d.update(0.4e-3).is_some()); // 0.3 mm in one interval: slip
/// # Ok::<(), phalanx_control::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SlipDetector {
    threshold: f64,
    interval: f64,
    #[cfg_attr(feature = "serde", serde(skip))]
    last: Option<f64>,
}

impl SlipDetector {
    /// A detector with threshold (m) and sampling interval (s).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless both are positive and finite.
    pub fn new(threshold: f64, interval: f64) -> Result<Self> {
        Ok(Self {
            threshold: check::positive("threshold", threshold)?,
            interval: check::positive("interval", interval)?,
            last: None,
        })
    }

    /// 0.18 mm within 0.2 s, the water-filling experiment of 003.
    pub fn soft_hand() -> Self {
        Self {
            threshold: 0.18e-3,
            interval: 0.2,
            last: None,
        }
    }

    /// Sampling interval, s: call [`SlipDetector::update`] this often.
    pub fn interval(&self) -> f64 {
        self.interval
    }

    /// Takes the marker position along gravity (m) of this sample; returns
    /// `|Δx|` (m) when it exceeds the threshold. A NaN or infinite sample
    /// (marker lost) is skipped: it neither reports a slip nor replaces the
    /// last good position.
    pub fn update(&mut self, x: f64) -> Option<f64> {
        if !x.is_finite() {
            return None;
        }
        let moved = self.last.map(|last| (x - last).abs());
        self.last = Some(x);
        moved.filter(|&d| d > self.threshold)
    }
}

/// One motor under slip compensation.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SlipMotor {
    /// `k_s` of Eq. (25), rad of motor per m of slip.
    pub gain: f64,
    /// Motor limits `(lower, upper)`, rad; compensation never passes them.
    pub limits: (f64, f64),
}

/// Eq. (25): on a slip, every motor's angle rises by `k_s · |Δx|`, clamped
/// to its limits.
///
/// ```
/// use phalanx_control::SlipCompensator;
/// // Bend motors 0..0.95 rad, lateral ±1.2 rad, thumb first.
/// let limits: Vec<(f64, f64)> = (0..10).map(|k| if k % 2 == 0 { (0.0, 0.95) } else { (-1.2, 1.2) }).collect();
/// let mut c = SlipCompensator::soft_hand(&limits)?;
/// let mut motors = [0.5; 10]; // bend and lateral motors of five fingers, rad
/// c.update(0.0, &mut motors)?;
/// let slipped = c.update(0.5e-3, &mut motors)?; // 0.5 mm drop
/// assert!(slipped.is_some());
/// // Thumb bend motor: 7.75 °/mm × 0.5 mm = 3.875° more.
/// assert!((motors[0] - (0.5 + 3.875f64.to_radians())).abs() < 1e-12);
/// # Ok::<(), phalanx_control::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SlipCompensator {
    detector: SlipDetector,
    motors: Vec<SlipMotor>,
}

impl SlipCompensator {
    /// A compensator over `motors`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a non-finite or negative gain or bad
    /// limits.
    pub fn new(detector: SlipDetector, motors: Vec<SlipMotor>) -> Result<Self> {
        for m in &motors {
            if !(m.gain.is_finite() && m.gain >= 0.0) {
                return Err(Error::InvalidParameter {
                    name: "gain",
                    value: m.gain,
                    reason: "k_s must be finite and not negative",
                });
            }
            check::ordered("motor limits", m.limits)?;
        }
        Ok(Self { detector, motors })
    }

    /// The soft hand of 003 with its ten motors' limits (rad): thumb, then
    /// four fingers, each `[bend, lateral]` motor. `k_s` = 7.75 (thumb) and
    /// 9.46 (fingers), read as degrees of motor per millimetre of slip (the
    /// paper gives no unit; its Fig. 16 plots motor angles in degrees and
    /// displacement in mm). The paper compensates by closing the fingers,
    /// so the gain acts on the bend motors; lateral motors get 0.
    ///
    /// The limits follow from the hand's kinematics (the motor angles at
    /// full bending and at ±full abduction), which
    /// `phalanx::presets::soft_hand::motor_limits()` computes.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] unless there are ten limits;
    /// [`Error::InvalidParameter`] for a non-finite or reversed one.
    pub fn soft_hand(motor_limits: &[(f64, f64)]) -> Result<Self> {
        check::same_len("soft-hand motor limits", 10, motor_limits.len())?;
        let per_mm = |k: f64| k.to_radians() / 1e-3;
        let motors = motor_limits
            .iter()
            .enumerate()
            .map(|(k, &limits)| SlipMotor {
                gain: match k {
                    0 => per_mm(7.75),
                    _ if k % 2 == 0 => per_mm(9.46),
                    _ => 0.0,
                },
                limits,
            })
            .collect();
        Self::new(SlipDetector::soft_hand(), motors)
    }

    /// The motors.
    pub fn motors(&self) -> &[SlipMotor] {
        &self.motors
    }

    /// One sample of the marker position (m); on a slip, raises
    /// `motor_angles` (rad) and returns `|Δx|`. Every angle is left inside
    /// its limits (a NaN angle is set to the lower limit).
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for the wrong number of angles.
    pub fn update(&mut self, x: f64, motor_angles: &mut [f64]) -> Result<Option<f64>> {
        check::same_len("motor angles", self.motors.len(), motor_angles.len())?;
        let slip = self.detector.update(x);
        for (a, m) in motor_angles.iter_mut().zip(&self.motors) {
            let raised = *a + m.gain * slip.unwrap_or(0.0);
            *a = if raised.is_nan() {
                m.limits.0
            } else {
                raised.clamp(m.limits.0, m.limits.1)
            };
        }
        Ok(slip)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn threshold_is_strict_and_lost_markers_are_skipped() {
        let mut d = SlipDetector::new(1.0, 0.2).unwrap();
        d.update(0.0);
        assert_eq!(d.update(1.0), None); // exactly THRES: no slip (Eq. 24 is strict)
        assert_eq!(d.update(f64::NAN), None);
        assert_eq!(d.update(2.5), Some(1.5)); // compared with the last good sample
        assert!(SlipDetector::new(0.0, 0.2).is_err());
    }

    /// Bend motors 0..0.95 rad, lateral ±1.2 rad: the shape of the soft
    /// hand's limits (the facade's preset computes the real ones).
    pub(crate) fn motor_limits() -> Vec<(f64, f64)> {
        (0..10)
            .map(|k| if k % 2 == 0 { (0.0, 0.95) } else { (-1.2, 1.2) })
            .collect()
    }

    #[test]
    fn gains_of_the_paper() {
        let c = SlipCompensator::soft_hand(&motor_limits()).unwrap();
        assert_eq!(c.motors().len(), 10);
        assert_relative_eq!(
            c.motors()[0].gain,
            7.75f64.to_radians() * 1e3,
            epsilon = 1e-9
        );
        assert_relative_eq!(
            c.motors()[2].gain,
            9.46f64.to_radians() * 1e3,
            epsilon = 1e-9
        );
        assert_eq!(c.motors()[1].gain, 0.0);
        assert_eq!(c.motors()[3].limits, (-1.2, 1.2));
        assert!(SlipCompensator::soft_hand(&motor_limits()[..9]).is_err());
    }

    proptest! {
        #[test]
        fn compensation_never_leaves_the_limits(xs in proptest::collection::vec(proptest::num::f64::ANY, 1..40), start in proptest::collection::vec(-10.0f64..10.0, 10)) {
            let mut c = SlipCompensator::soft_hand(&motor_limits()).unwrap();
            let mut motors = start.clone();
            for x in xs {
                c.update(x, &mut motors).unwrap();
                for (a, m) in motors.iter().zip(c.motors()) {
                    prop_assert!(*a >= m.limits.0 && *a <= m.limits.1);
                }
            }
        }
    }
}
