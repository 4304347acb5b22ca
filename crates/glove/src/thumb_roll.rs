//! Thumb roll from four bend sensors, for the glove of
//! the TELESAR V paper, which computes the roll "with a numerical
//! calculation combining the effect of sensors 1, 2, 3, 10" and does not
//! print the calculation. This is ours:
//!
//! ```text
//! roll = max · n₁₀ · (1 + n₁ + n₂ + (1 − n₃)) / 4
//! ```
//!
//! with every `n` the calibrated bend in 0..1 (clamped there): sensor 10
//! (opposition) gates the roll, as an unopposed thumb lying in the palm's
//! plane has no pad to turn towards the fingers; an opposed thumb rolls
//! half way at once, and the rest comes in quarters from the flexion of
//! its knuckle (sensor 1) and middle joint (sensor 2), which bring the pad
//! towards the fingertips, and from the thumb closing on the index
//! (sensor 3, thumb–index spread, read inverted). Full roll is the
//! tip-to-tip pinch: opposed, flexed, closed on the index.

#[cfg(any(doc, feature = "serde"))]
use crate::error::Error;
use crate::error::Result;
use phalanx_math::check;

/// The channels behind the roll and its full value. Built by
/// [`ThumbRoll::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "RollData", into = "RollData"))]
pub struct ThumbRoll {
    opposition: usize,
    knuckle: usize,
    middle: usize,
    spread: usize,
    max: f64,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    ThumbRoll as RollData {
        opposition: usize,
        knuckle: usize,
        middle: usize,
        spread: usize,
        max: f64,
    }
    load(d) => Self::new([d.opposition, d.knuckle, d.middle, d.spread], d.max);
    save;
}

/// Largest full roll [`ThumbRoll::new`] takes, in the output's unit: a
/// turn in radians, and far more than any thumb in degrees.
const MAX_ROLL: f64 = 360.0;

impl ThumbRoll {
    /// Roll from the channels `[opposition, knuckle, middle, spread]`
    /// (frame indices of sensors 10, 1, 2 and 3 on the TELESAR V paper's glove), reaching
    /// `max` (the output's unit) at full roll.
    ///
    /// ```
    /// use phalanx_glove::ThumbRoll;
    /// let roll = ThumbRoll::new([9, 0, 1, 2], 45.0)?;
    /// // Opposed, flexed and closed on the index: full roll.
    /// assert_eq!(roll.roll(1.0, 1.0, 1.0, 0.0), 45.0);
    /// // Not opposed: none, however the thumb flexes.
    /// assert_eq!(roll.roll(0.0, 1.0, 1.0, 0.0), 0.0);
    /// # Ok::<(), phalanx_glove::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a `max` that is not finite or
    /// beyond ±360.
    pub fn new(channels: [usize; 4], max: f64) -> Result<Self> {
        let [opposition, knuckle, middle, spread] = channels;
        Ok(Self {
            opposition,
            knuckle,
            middle,
            spread,
            max: check::in_range(
                "max",
                check::finite("max", max)?,
                (-MAX_ROLL, MAX_ROLL),
                "must lie within ±360",
            )?,
        })
    }

    /// The channels `[opposition, knuckle, middle, spread]`.
    pub fn channels(&self) -> [usize; 4] {
        [self.opposition, self.knuckle, self.middle, self.spread]
    }

    /// Full roll, the output's unit.
    pub fn max(&self) -> f64 {
        self.max
    }

    /// The roll for calibrated bends (each clamped to 0..1; NaN reads as
    /// 0, so the result is always finite and between 0 and `max`).
    pub fn roll(&self, opposition: f64, knuckle: f64, middle: f64, spread: f64) -> f64 {
        let unit = |n: f64| if n.is_nan() { 0.0 } else { n.clamp(0.0, 1.0) };
        let pad = 1.0 + unit(knuckle) + unit(middle) + (1.0 - unit(spread));
        self.max * unit(opposition) * pad / 4.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn roll() -> ThumbRoll {
        ThumbRoll::new([9, 0, 1, 2], 45.0).unwrap()
    }

    #[test]
    fn synthetic_poses() {
        let r = roll();
        // Open hand: thumb in the palm's plane, next to the index.
        assert_eq!(r.roll(0.0, 0.0, 0.0, 0.0), 0.0);
        // Opposed but straight and next to the index: half roll.
        assert_eq!(r.roll(1.0, 0.0, 0.0, 0.0), 22.5);
        // Opposed, straight, spread wide from the index: a quarter.
        assert_eq!(r.roll(1.0, 0.0, 0.0, 1.0), 11.25);
        // Tip-to-tip pinch: full roll; half opposed: half of it.
        assert_eq!(r.roll(1.0, 1.0, 1.0, 0.0), 45.0);
        assert_eq!(r.roll(0.5, 1.0, 1.0, 0.0), 22.5);
        // A fist with the thumb over the fingers: opposed and flexed.
        assert_eq!(r.roll(1.0, 1.0, 1.0, 0.5), 39.375);
    }

    #[test]
    fn max_is_checked() {
        assert!(ThumbRoll::new([0, 1, 2, 3], f64::NAN).is_err());
        assert!(ThumbRoll::new([0, 1, 2, 3], 1e308).is_err());
        assert!(ThumbRoll::new([0, 1, 2, 3], -0.5).is_ok());
    }

    proptest! {
        #[test]
        fn bounded_and_monotone(
            o in phalanx_testkit::hostile_f64(), k in phalanx_testkit::hostile_f64(),
            m in phalanx_testkit::hostile_f64(), s in phalanx_testkit::hostile_f64(),
            d in 0.0..0.5f64,
        ) {
            let r = roll();
            let v = r.roll(o, k, m, s);
            prop_assert!((0.0..=45.0).contains(&v));
            // More opposition or flexion never rolls less; more spread never more.
            prop_assert!(r.roll(o + d, k, m, s) >= v - 1e-12 || o.is_nan());
            prop_assert!(r.roll(o, k + d, m, s) >= v - 1e-12 || k.is_nan());
            prop_assert!(r.roll(o, k, m + d, s) >= v - 1e-12 || m.is_nan());
            prop_assert!(r.roll(o, k, m, s + d) <= v + 1e-12 || s.is_nan());
        }
    }
}
