//! A glove's mapped outputs as a human hand: each finger's output of a
//! [`HandMapping`], as a fraction of its range, curls that finger of a
//! [`HandSkeleton`]. This is how a profile's glove (InMoov, TELESAR V,
//! extra fingers, OpenGloves) drives any URDF hand.

use crate::error::{Error, Result};
use crate::keypoints::{HandKeypoints, KEYPOINTS};
use crate::skeleton::{DigitAngles, HandSkeleton};
use phalanx_glove::HandMapping;
use phalanx_math::na::Vector3;
use phalanx_math::{Finger, Hand};

/// Each finger's output of a mapping, read as a curl of a skeleton's digit.
///
/// ```
/// use phalanx_glove::presets;
/// use phalanx_retarget::{GloveHand, HandSkeleton, TIPS};
/// let mapping = presets::inmoov::mapping();
/// let glove = GloveHand::new(&mapping, HandSkeleton::adult())?;
/// // Every InMoov servo at its low end, then at its high end (degrees).
/// let lows: Vec<f64> = mapping.outputs().iter().map(|o| o.limits().electrical().0).collect();
/// let highs: Vec<f64> = mapping.outputs().iter().map(|o| o.limits().electrical().1).collect();
/// let (open, fist) = (glove.keypoints(&lows), glove.keypoints(&highs));
/// assert!(fist.point(TIPS[1]).z < open.point(TIPS[1]).z - 0.05);
/// # Ok::<(), phalanx_retarget::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct GloveHand {
    /// Each finger's output, with its range in the output's unit.
    fingers: Hand<Option<(usize, f64, f64)>>,
    outputs: usize,
    skeleton: HandSkeleton,
}

impl GloveHand {
    /// Reads the output that curls each finger
    /// ([`HandMapping::curl_output`]: the finger-marked ones, or TELESAR
    /// V's flexion joints) onto `skeleton`.
    ///
    /// # Errors
    ///
    /// [`Error::Config`] when no output of the mapping curls a finger.
    pub fn new(mapping: &HandMapping, skeleton: HandSkeleton) -> Result<Self> {
        let fingers = Hand::from_fn(|f| {
            mapping.curl_output(f).map(|k| {
                let (lo, hi) = mapping.outputs()[k].limits().electrical();
                (k, lo, hi)
            })
        });
        if fingers.values().all(Option::is_none) {
            return Err(Error::Config(
                "no output of the glove's mapping curls a finger".into(),
            ));
        }
        Ok(Self {
            fingers,
            outputs: mapping.outputs().len(),
            skeleton,
        })
    }

    /// Reads the outputs named `names` (thumb to little; `None` leaves a
    /// finger open) onto `skeleton`, for a mapping whose own choice
    /// ([`GloveHand::new`]) is not the one wanted.
    ///
    /// # Errors
    ///
    /// [`Error::Config`] naming an output the mapping does not have, or
    /// when no finger is named.
    pub fn from_outputs(
        mapping: &HandMapping,
        names: [Option<&str>; 5],
        skeleton: HandSkeleton,
    ) -> Result<Self> {
        let mut fingers = Hand::splat(None);
        for (finger, name) in Finger::ALL.into_iter().zip(names) {
            let Some(name) = name else { continue };
            let Some(k) = mapping.outputs().iter().position(|o| o.name() == name) else {
                return Err(Error::Config(format!(
                    "the glove's mapping has no output named {name} (for the {finger})"
                )));
            };
            let (lo, hi) = mapping.outputs()[k].limits().electrical();
            fingers[finger] = Some((k, lo, hi));
        }
        if fingers.values().all(Option::is_none) {
            return Err(Error::Config("no finger named".into()));
        }
        Ok(Self {
            fingers,
            outputs: mapping.outputs().len(),
            skeleton,
        })
    }

    /// The fingers no output drives; they stay open.
    pub fn open_fingers(&self) -> Vec<Finger> {
        self.fingers
            .iter()
            .filter(|(_, o)| o.is_none())
            .map(|(f, _)| f)
            .collect()
    }

    /// The hand for the mapping's output values (one per output, each in
    /// its unit). Values past an output's range are clamped to it; a
    /// missing or non-finite value gives a lost frame (every keypoint NaN),
    /// which a retargeter holds and counts.
    pub fn keypoints(&self, values: &[f64]) -> HandKeypoints {
        let lost = || HandKeypoints::from_points([Vector3::repeat(f64::NAN); KEYPOINTS]);
        if values.len() != self.outputs {
            return lost();
        }
        let mut pose = Hand::splat(DigitAngles::default());
        for (finger, output) in self.fingers.iter() {
            if let Some(&(k, lo, hi)) = output.as_ref() {
                let v = values[k];
                if !v.is_finite() {
                    return lost();
                }
                let curl = if hi > lo { (v - lo) / (hi - lo) } else { 0.0 };
                pose[finger] = DigitAngles::curled(finger, curl);
            }
        }
        self.skeleton.keypoints(&pose).unwrap_or_else(|_| lost())
    }
}
