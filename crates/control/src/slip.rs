//! Vision-based slip detection and compensation, Eq. (24)-(25) of
//! the soft-hand paper: a marker on the object is tracked along
//! gravity; a slip is a move of more than `THRES` within one sampling
//! interval, and each motor then closes by `k_s · |Δx|`.

#[cfg(any(doc, feature = "serde"))]
use crate::error::Error;
use crate::error::Result;
use crate::motors::{HandMotors, MotorGuard};
use phalanx_math::check;
use phalanx_math::{Finger, Limits, Rad};

/// Eq. (24): slip when `|x_t − x_{t−Δt}| > THRES`, sampled every `Δt`.
///
/// | setting | default | unit | source |
/// | --- | --- | --- | --- |
/// | `threshold` | 0.18e-3 | m | section IV-D of the soft-hand paper (0.18 mm) |
/// | `interval` | 0.2 | s | section IV-D of the soft-hand paper |
///
/// ```
/// use phalanx_control::SlipDetector;
/// let mut d = phalanx_control::presets::soft_hand::slip_detector();
/// assert_eq!(d.update(0.0), None); // first sample: nothing to compare
/// assert_eq!(d.update(0.1e-3), None); // 0.1 mm: no slip
/// assert!(d.update(0.4e-3).is_some()); // 0.3 mm in one interval: slip
/// # Ok::<(), phalanx_control::Error>(())
/// ```
///
/// Loaded through the checks of [`SlipDetector::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "DetectorData", into = "DetectorData")
)]
pub struct SlipDetector {
    threshold: f64,
    interval: f64,
    last: Option<f64>,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    SlipDetector as DetectorData {
        threshold: f64,
        interval: f64,
    }
    load(d) => Self::new(d.threshold, d.interval);
    save;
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

    /// Sampling interval, s: call [`SlipDetector::update`] this often.
    pub fn interval(&self) -> f64 {
        self.interval
    }

    /// Takes the marker position along gravity (m) of this sample; returns
    /// `|Δx|` (m) when it exceeds the threshold. A NaN or infinite sample
    /// (marker lost) is skipped: it neither reports a slip nor replaces the
    /// last good position. A jump too large for `f64` (both positions near
    /// ±f64::MAX) is no measurement either: it restarts the comparison.
    ///
    /// ```
    /// let mut slip = phalanx_control::presets::soft_hand::slip_detector();
    /// assert_eq!(slip.update(0.0100), None); // the first sample
    /// assert_eq!(slip.update(0.0101), None); // 0.1 mm: under 0.18 mm
    /// assert_eq!(slip.update(f64::NAN), None); // marker lost: skipped
    /// let drop = slip.update(0.0105).unwrap(); // 0.4 mm since the last good one
    /// assert!((drop - 0.4e-3).abs() < 1e-12);
    /// ```
    pub fn update(&mut self, x: f64) -> Option<f64> {
        if !x.is_finite() {
            return None;
        }
        let moved = self.last.map(|last| (x - last).abs());
        self.last = Some(x);
        moved.filter(|&d| d.is_finite() && d > self.threshold)
    }
}

/// One motor under slip compensation.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SlipMotor {
    /// `k_s` of Eq. (25), rad of motor per m of slip (checked by
    /// [`SlipCompensator::new`]).
    pub gain: f64,
    /// Motor limits; compensation never passes them.
    pub limits: Limits<Rad>,
}

/// Eq. (25): on a slip, every motor's angle rises by `k_s · |Δx|`, clamped
/// to its limits.
///
/// ```
/// use phalanx_control::{FingerMotors, SlipCompensator};
/// use phalanx_math::{Hand, Limits, Rad};
/// // Bend motors 0..0.95 rad, lateral ±1.2 rad.
/// let limits = Hand::splat(FingerMotors {
///     bend: Limits::same(Rad(0.0), Rad(0.95))?,
///     lateral: Limits::same(Rad(-1.2), Rad(1.2))?,
/// });
/// let mut c = phalanx_control::presets::soft_hand::slip_compensator(limits);
/// let mut motors = Hand::splat(FingerMotors { bend: Rad(0.5), lateral: Rad(0.5) });
/// c.update(0.0, &mut motors);
/// let slipped = c.update(0.5e-3, &mut motors); // 0.5 mm drop
/// assert!(slipped.is_some());
/// // Thumb bend motor: 7.75 °/mm × 0.5 mm = 3.875° more.
/// assert!((motors.thumb.bend.0 - (0.5 + 3.875f64.to_radians())).abs() < 1e-12);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "CompensatorData", into = "CompensatorData")
)]
pub struct SlipCompensator {
    detector: SlipDetector,
    motors: HandMotors<SlipMotor>,
    guard: MotorGuard,
    replaced: usize,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    SlipCompensator as CompensatorData {
        detector: SlipDetector,
        motors: HandMotors<SlipMotor>,
    }
    load(d) => Self::new(d.detector, d.motors);
    save;
}

impl SlipCompensator {
    /// A compensator over the hand's `motors`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a non-finite or negative gain.
    pub fn new(detector: SlipDetector, motors: HandMotors<SlipMotor>) -> Result<Self> {
        for m in motors.values() {
            check::non_negative("gain", m.bend.gain)?;
            check::non_negative("gain", m.lateral.gain)?;
        }
        Ok(Self::with_guard(detector, motors))
    }

    fn with_guard(detector: SlipDetector, motors: HandMotors<SlipMotor>) -> Self {
        Self {
            detector,
            guard: MotorGuard::new(motors.map(|m| m.map(|s| s.limits))),
            motors,
            replaced: 0,
        }
    }

    /// The motors.
    pub fn motors(&self) -> &HandMotors<SlipMotor> {
        &self.motors
    }

    /// One sample of the marker position (m); on a slip, raises the motor
    /// `angles` and returns `|Δx|`. Every angle is left finite and inside
    /// its limits; a NaN or infinite angle is replaced by that motor's last
    /// safe angle ([`MotorGuard`]) and counted in
    /// [`SlipCompensator::replaced`].
    pub fn update(&mut self, x: f64, angles: &mut HandMotors<Rad>) -> Option<f64> {
        let slip = self.detector.update(x);
        let restored = self.guard.restore(angles);
        if let Some(dx) = slip {
            for f in Finger::ALL {
                let (a, m) = (&mut angles[f], &self.motors[f]);
                // A gain of 0 adds exactly 0, however large the slip.
                a.bend.0 += if m.bend.gain > 0.0 {
                    m.bend.gain * dx
                } else {
                    0.0
                };
                a.lateral.0 += if m.lateral.gain > 0.0 {
                    m.lateral.gain * dx
                } else {
                    0.0
                };
            }
        }
        self.replaced = restored + self.guard.commit(angles);
        slip
    }

    /// Motor angles that were NaN or infinite in the last update (and were
    /// replaced by their last safe angle).
    pub fn replaced(&self) -> usize {
        self.replaced
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::motors::FingerMotors;
    use approx::assert_relative_eq;
    use phalanx_math::Hand;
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
    pub(crate) fn motor_limits() -> HandMotors<Limits<Rad>> {
        Hand::splat(FingerMotors {
            bend: Limits::same(Rad(0.0), Rad(0.95)).unwrap(),
            lateral: Limits::same(Rad(-1.2), Rad(1.2)).unwrap(),
        })
    }

    #[test]
    fn gains_of_the_paper() {
        let c = crate::presets::soft_hand::slip_compensator(motor_limits());
        let m = c.motors();
        assert_relative_eq!(
            m.thumb.bend.gain,
            7.75f64.to_radians() * 1e3,
            epsilon = 1e-9
        );
        assert_relative_eq!(
            m.index.bend.gain,
            9.46f64.to_radians() * 1e3,
            epsilon = 1e-9
        );
        assert_eq!(m.thumb.lateral.gain, 0.0);
        assert_eq!(m.ring.lateral.limits, motor_limits().ring.lateral);
        let mut bad = *m;
        bad.ring.bend.gain = f64::NAN;
        assert!(SlipCompensator::new(crate::presets::soft_hand::slip_detector(), bad).is_err());
    }

    #[test]
    fn a_huge_slip_moves_no_lateral_motor() {
        // Before, a jump of 2e308 made |Δx| = inf, 0 × inf = NaN, and the
        // clamp sent every lateral motor to its lower limit.
        let mut c = crate::presets::soft_hand::slip_compensator(motor_limits());
        let mut motors = Hand::splat(FingerMotors {
            bend: Rad(0.5),
            lateral: Rad(0.3),
        });
        c.update(-1e308, &mut motors);
        assert_eq!(c.update(1e308, &mut motors), None);
        c.update(-1e307, &mut motors);
        assert!(motors.values().all(|m| m.lateral == Rad(0.3)));
        // A NaN angle holds that motor's last safe angle.
        motors.ring.lateral = Rad(f64::NAN);
        c.update(-1e307, &mut motors);
        assert_eq!(motors.ring.lateral, Rad(0.3));
        assert_eq!(c.replaced(), 1);
    }

    #[cfg(feature = "serde")]
    #[test]
    fn detector_loads_through_its_checks() {
        let d: SlipDetector =
            serde_json::from_str(r#"{"threshold":0.00018,"interval":0.2}"#).unwrap();
        assert_eq!(d, crate::presets::soft_hand::slip_detector());
        assert!(
            serde_json::from_str::<SlipDetector>(r#"{"threshold":-1,"interval":0.2}"#).is_err()
        );
        let c = crate::presets::soft_hand::slip_compensator(motor_limits());
        let back: SlipCompensator =
            serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
    }

    proptest! {
        #[test]
        fn compensation_never_leaves_the_limits(xs in phalanx_testkit::hostile_vec(1..40), start in phalanx_testkit::hostile_vec(10)) {
            let mut c = crate::presets::soft_hand::slip_compensator(motor_limits());
            let mut motors = Hand::from_fn(|f| FingerMotors {
                bend: Rad(start[2 * f as usize]),
                lateral: Rad(start[2 * f as usize + 1]),
            });
            for x in xs {
                c.update(x, &mut motors);
                for f in Finger::ALL {
                    let (a, m) = (motors[f], c.motors()[f]);
                    prop_assert!(m.bend.limits.contains(a.bend));
                    prop_assert!(m.lateral.limits.contains(a.lateral));
                }
            }
        }
    }
}
