//! A human hand skeleton: joint angles, as a glove measures them, turned
//! into the 21 keypoints a [`crate::Retargeter`] reads, so a glove drives
//! any robot hand the way a hand tracker does.
//!
//! Each digit is planar: its three joints bend about one axis. A finger
//! spreads in the palm plane at its knuckle and curls toward the palm (+x
//! of the hand frame); the thumb tilts out of the palm by its abduction
//! and curls across it in that tilted plane. That is coarser than a real
//! thumb, and enough for the vectors and fingertip pairs retargeting
//! compares.

use crate::error::{Error, Result};
use crate::keypoints::{HandKeypoints, KEYPOINTS, WRIST};
use phalanx_math::na::Vector3;
use phalanx_math::{Finger, Hand};

/// One digit's bones: where it starts, which way it points when straight,
/// and its three bone lengths (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Digit {
    /// The thumb's carpometacarpal joint or a finger's knuckle (mcp), in
    /// the hand frame (m).
    pub base: Vector3<f64>,
    /// The direction of the straight digit with no spread, in the palm
    /// plane (x = 0); made a unit vector by [`HandSkeleton::new`].
    pub direction: Vector3<f64>,
    /// The three bones from the base to the tip (m): metacarpal, proximal
    /// and distal phalanx for the thumb; proximal, middle and distal
    /// phalanx for a finger.
    pub bones: [f64; 3],
}

/// One digit's angles (rad), as a glove or its mapping gives them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DigitAngles {
    /// Flexion of the three joints from the base out (the thumb's cmc, mcp
    /// and ip; a finger's mcp, pip and dip); positive curls the digit
    /// toward the palm, 0 is straight.
    pub flexion: [f64; 3],
    /// A finger's spread in the palm plane, positive toward the thumb; the
    /// thumb's palmar abduction, positive out of the palm.
    pub spread: f64,
}

/// Ranges of motion (rad) that [`DigitAngles::curled`] spreads a curl
/// over: the typical active flexion of an adult's joints (thumb cmc 15°,
/// mcp 55°, ip 80°; finger mcp 90°, pip 100°, dip 80°).
const THUMB_RANGE: [f64; 3] = [0.262, 0.960, 1.396];
const FINGER_RANGE: [f64; 3] = [1.571, 1.745, 1.396];

impl DigitAngles {
    /// The angles of a digit curled by `curl` (0 open, 1 a fist), each
    /// joint the same fraction of its typical range, as a glove with one
    /// bend sensor per finger (OpenGloves, the InMoov glove, the
    /// extra-fingers glove) measures it. `curl` is clamped into [0, 1]; NaN
    /// gives the open hand.
    pub fn curled(finger: Finger, curl: f64) -> Self {
        let c = if curl.is_nan() {
            0.0
        } else {
            curl.clamp(0.0, 1.0)
        };
        let range = match finger {
            Finger::Thumb => THUMB_RANGE,
            _ => FINGER_RANGE,
        };
        Self {
            flexion: range.map(|r| c * r),
            spread: 0.0,
        }
    }
}

/// Keypoint indices of each digit's base; the next three follow it.
fn first_keypoint(finger: Finger) -> usize {
    match finger {
        Finger::Thumb => 1,
        Finger::Index => 5,
        Finger::Middle => 9,
        Finger::Ring => 13,
        Finger::Little => 17,
    }
}

/// A right hand's bones, in the hand frame of [`HandKeypoints`].
///
/// ```
/// use phalanx_retarget::{DigitAngles, HandSkeleton, TIPS};
/// use phalanx_math::{Finger, Hand};
/// let hand = HandSkeleton::adult();
/// let open = hand.keypoints(&Hand::splat(DigitAngles::default()))?;
/// let fist = hand.keypoints(&Hand::from_fn(|f| DigitAngles::curled(f, 1.0)))?;
/// // In a fist the index's middle joint (pip, keypoint 6) stands out
/// // of the palm (+x) and its tip comes back toward the wrist.
/// assert!(open.point(6).x.abs() < 1e-12 && fist.point(6).x > 0.02);
/// assert!(fist.point(TIPS[1]).z < open.point(TIPS[1]).z - 0.05);
/// # Ok::<(), phalanx_retarget::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct HandSkeleton {
    digits: Hand<Digit>,
}

/// The names of each digit's bone, base and direction, thumb first.
const FIELDS: [[&str; 3]; 5] = [
    ["thumb bone", "thumb base", "thumb direction"],
    ["index bone", "index base", "index direction"],
    ["middle bone", "middle base", "middle direction"],
    ["ring bone", "ring base", "ring direction"],
    ["little bone", "little base", "little direction"],
];

/// Largest distance (m) from the wrist a bone may reach: a hand ten times
/// an adult's is not a hand, and its keypoints would read as garbage.
const MAX_REACH: f64 = 2.0;

impl HandSkeleton {
    /// An adult right hand: the mean bone lengths and knuckle positions of
    /// the hand in the shared 300-frame sequence (an adult's, as MediaPipe
    /// measures it): wrist to middle knuckle 9.6 cm, middle finger 8.8 cm.
    /// Fingers point along their metacarpals; the thumb 36° from the
    /// middle finger's line.
    pub fn adult() -> Self {
        let finger = |base: [f64; 3], bones: [f64; 3]| {
            let b = Vector3::from(base);
            Digit {
                base: b,
                direction: Vector3::new(0.0, b.y, b.z).normalize(),
                bones,
            }
        };
        let digits = Hand::from_fn(|f| match f {
            Finger::Thumb => Digit {
                base: Vector3::new(0.0094, 0.0303, 0.0250),
                direction: Vector3::new(0.0, 0.5878, 0.8090),
                bones: [0.0342, 0.0356, 0.0319],
            },
            Finger::Index => finger([0.0, 0.0263, 0.0942], [0.0285, 0.0197, 0.0282]),
            Finger::Middle => finger([0.0, 0.0, 0.0955], [0.0383, 0.0251, 0.0247]),
            Finger::Ring => finger([0.0088, -0.0203, 0.0893], [0.0309, 0.0228, 0.0230]),
            Finger::Little => finger([0.0164, -0.0356, 0.0733], [0.0222, 0.0214, 0.0195]),
        });
        Self { digits }
    }

    /// A skeleton of these digits (a user's own measurements).
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a value that is not finite;
    /// [`Error::InvalidParameter`] naming the digit for a bone not in
    /// (0, 0.3] m, a base beyond 2 m of the wrist, or a direction that is
    /// not in the palm plane or has no length.
    pub fn new(digits: Hand<Digit>) -> Result<Self> {
        let mut checked = digits;
        for (finger, d) in digits.iter() {
            let values = d.base.iter().chain(d.direction.iter()).chain(&d.bones);
            if let Some(&value) = values.clone().find(|v| !v.is_finite()) {
                return Err(Error::NonFinite {
                    what: "skeleton digit",
                    index: finger as usize,
                    value,
                });
            }
            let [bone, base, direction] = FIELDS[finger as usize];
            let bad = |name: &'static str, value: f64, reason: &'static str| {
                Err(Error::InvalidParameter {
                    name,
                    value,
                    reason,
                })
            };
            if let Some(&b) = d.bones.iter().find(|&&b| !(b > 0.0 && b <= 0.3)) {
                return bad(bone, b, "must lie in (0, 0.3] m");
            }
            if d.base.norm() > MAX_REACH {
                return bad(base, d.base.norm(), "must lie within 2 m of the wrist");
            }
            let n = d.direction.norm();
            if n <= 1e-9 || d.direction.x.abs() > 1e-9 * n.max(1.0) {
                return bad(
                    direction,
                    d.direction.x,
                    "must be a non-zero vector in the palm plane (x = 0)",
                );
            }
            checked[finger].direction = d.direction / n;
        }
        Ok(Self { digits: checked })
    }

    /// The same hand scaled by `factor` (a user's hand length over the
    /// adult default's), bones and knuckles alike.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a factor not in (0, 3].
    pub fn scaled(&self, factor: f64) -> Result<Self> {
        if !(factor > 0.0 && factor <= 3.0) {
            return Err(Error::InvalidParameter {
                name: "skeleton scale",
                value: factor,
                reason: "must lie in (0, 3]",
            });
        }
        Self::new(self.digits.map(|d| Digit {
            base: d.base * factor,
            direction: d.direction,
            bones: d.bones.map(|b| b * factor),
        }))
    }

    /// The digits.
    pub fn digits(&self) -> &Hand<Digit> {
        &self.digits
    }

    /// The 21 keypoints of the hand at `angles`, in the hand frame.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] naming the digit for an angle that is not
    /// finite (a glove's lost channel: the caller holds its last frame).
    pub fn keypoints(&self, angles: &Hand<DigitAngles>) -> Result<HandKeypoints> {
        let x = Vector3::x();
        let mut points = [Vector3::zeros(); KEYPOINTS];
        points[WRIST] = Vector3::zeros();
        for (finger, d) in self.digits.iter() {
            let a = angles[finger];
            if let Some(&value) = a.flexion.iter().chain([&a.spread]).find(|v| !v.is_finite()) {
                return Err(Error::NonFinite {
                    what: "digit angles",
                    index: finger as usize,
                    value,
                });
            }
            // The straight digit's direction, and the direction its bones
            // turn toward as they flex (both unit, at right angles).
            let (straight, bend) = if finger == Finger::Thumb {
                let (s, c) = a.spread.sin_cos();
                let straight = d.direction * c + x * s;
                let normal = x * c - d.direction * s;
                (straight, normal.cross(&straight))
            } else {
                // A spread toward +y turns the digit about -x.
                let (s, c) = a.spread.sin_cos();
                let side = d.direction.cross(&x);
                (d.direction * c + side * s, x)
            };
            let k = first_keypoint(finger);
            let mut at = d.base;
            points[k] = at;
            let mut total = 0.0;
            for (i, (&bone, &flex)) in d.bones.iter().zip(&a.flexion).enumerate() {
                // Angles far past a turn are wrapped so the sum stays exact.
                total = (total + flex % core::f64::consts::TAU) % core::f64::consts::TAU;
                let (s, c) = total.sin_cos();
                at += (straight * c + bend * s) * bone;
                points[k + i + 1] = at;
            }
        }
        Ok(HandKeypoints::from_points(points))
    }
}
