//! The hand as a type: a [`Finger`] enum and a per-finger container
//! [`Hand`], so that a per-finger value can never be read in the wrong
//! finger order.
//!
//! The papers list fingers in two orders: thumb first (the gloves and servos of
//! the extra-fingers paper, the TELESAR V paper and the InMoov thesis) and
//! index first with the thumb last (Appendix C of the InMoov thesis). A `Hand`
//! is indexed by finger, not by position; arrays enter and leave it only
//! through a named [`Order`].

use core::fmt;
use core::ops::{Index, IndexMut};

/// One finger of a five-fingered hand.
///
/// Serde and [`Finger::name`] use the lower-case anatomical names; the
/// InMoov thesis's "pinky" is read as [`Finger::Little`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Finger {
    /// The thumb.
    Thumb,
    /// The index finger.
    Index,
    /// The middle finger.
    Middle,
    /// The ring finger.
    Ring,
    /// The little finger ("pinky" in the InMoov thesis).
    #[cfg_attr(feature = "serde", serde(alias = "pinky"))]
    Little,
}

impl Finger {
    /// Every finger, thumb to little (the order of [`Hand::iter`]).
    pub const ALL: [Finger; 5] = [
        Finger::Thumb,
        Finger::Index,
        Finger::Middle,
        Finger::Ring,
        Finger::Little,
    ];

    /// The lower-case name: `thumb`, `index`, `middle`, `ring`, `little`.
    pub const fn name(self) -> &'static str {
        match self {
            Finger::Thumb => "thumb",
            Finger::Index => "index",
            Finger::Middle => "middle",
            Finger::Ring => "ring",
            Finger::Little => "little",
        }
    }

    /// The finger of a name, as [`Finger::name`] spells it (or `pinky`),
    /// ignoring case.
    ///
    /// # Errors
    ///
    /// [`crate::Error::UnknownName`] for any other name.
    pub fn from_name(name: &str) -> crate::Result<Self> {
        let lower = name.trim().to_ascii_lowercase();
        match lower.as_str() {
            "pinky" => Ok(Finger::Little),
            _ => Finger::ALL
                .into_iter()
                .find(|f| f.name() == lower)
                .ok_or_else(|| crate::Error::UnknownName {
                    what: "finger",
                    name: name.to_string(),
                }),
        }
    }
}

impl fmt::Display for Finger {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

/// A named order of the five fingers, the only way arrays enter or leave a
/// [`Hand`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Order {
    /// Thumb, index, middle, ring, little: the gloves' frames and the servo
    /// outputs of the extra-fingers paper, the TELESAR V paper and the InMoov thesis.
    ThumbToLittle,
    /// Index, middle, ring, little (pinky), thumb: the pattern columns of
    /// Appendix C of the InMoov thesis.
    AppendixC,
}

impl Order {
    /// The fingers in this order.
    pub const fn fingers(self) -> [Finger; 5] {
        match self {
            Order::ThumbToLittle => Finger::ALL,
            Order::AppendixC => [
                Finger::Index,
                Finger::Middle,
                Finger::Ring,
                Finger::Little,
                Finger::Thumb,
            ],
        }
    }

    /// Where `finger` stands in this order (0 to 4).
    pub const fn position(self, finger: Finger) -> usize {
        match (self, finger) {
            (Order::ThumbToLittle, f) => f as usize,
            (Order::AppendixC, Finger::Thumb) => 4,
            (Order::AppendixC, f) => f as usize - 1,
        }
    }
}

/// One value per finger.
///
/// Fields are public and named, so `hand.thumb` reads as it should;
/// [`Hand::iter`] goes thumb to little; serde writes a map keyed by finger
/// name. There is no conversion from a bare array: use
/// [`Hand::from_order`].
///
/// ```
/// use phalanx_math::{Finger, Hand, Order};
///
/// // An InMoov grasp pattern as Appendix C of the InMoov thesis lists it.
/// let pattern = Hand::from_order(Order::AppendixC, [53.0, 105.0, 85.0, 30.0, 70.0]);
/// assert_eq!(pattern.thumb, 70.0);
/// assert_eq!(pattern[Finger::Index], 53.0);
/// // The same pattern in the servo order of the glove, thumb first.
/// assert_eq!(pattern.to_order(Order::ThumbToLittle), [70.0, 53.0, 105.0, 85.0, 30.0]);
/// ```
///
/// A bare array does not become a hand, so neither order can be assumed:
///
/// ```compile_fail
/// let pattern: phalanx_math::Hand<f64> = [53.0, 105.0, 85.0, 30.0, 70.0].into();
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Hand<T> {
    /// The thumb's value.
    pub thumb: T,
    /// The index finger's value.
    pub index: T,
    /// The middle finger's value.
    pub middle: T,
    /// The ring finger's value.
    pub ring: T,
    /// The little finger's value.
    #[cfg_attr(feature = "serde", serde(alias = "pinky"))]
    pub little: T,
}

impl<T> Hand<T> {
    /// A hand whose value for each finger is `f(finger)`, called thumb to
    /// little.
    pub fn from_fn(mut f: impl FnMut(Finger) -> T) -> Self {
        Self {
            thumb: f(Finger::Thumb),
            index: f(Finger::Index),
            middle: f(Finger::Middle),
            ring: f(Finger::Ring),
            little: f(Finger::Little),
        }
    }

    /// A hand from an array listed in `order`.
    pub fn from_order(order: Order, values: [T; 5]) -> Self {
        let [a, b, c, d, e] = values;
        match order {
            Order::ThumbToLittle => Self {
                thumb: a,
                index: b,
                middle: c,
                ring: d,
                little: e,
            },
            Order::AppendixC => Self {
                index: a,
                middle: b,
                ring: c,
                little: d,
                thumb: e,
            },
        }
    }

    /// The values as an array listed in `order`.
    pub fn into_order(self, order: Order) -> [T; 5] {
        let Self {
            thumb,
            index,
            middle,
            ring,
            little,
        } = self;
        match order {
            Order::ThumbToLittle => [thumb, index, middle, ring, little],
            Order::AppendixC => [index, middle, ring, little, thumb],
        }
    }

    /// A hand of references to these values.
    pub fn as_ref(&self) -> Hand<&T> {
        Hand {
            thumb: &self.thumb,
            index: &self.index,
            middle: &self.middle,
            ring: &self.ring,
            little: &self.little,
        }
    }

    /// Each value mapped by `f`.
    pub fn map<U>(self, mut f: impl FnMut(T) -> U) -> Hand<U> {
        Hand {
            thumb: f(self.thumb),
            index: f(self.index),
            middle: f(self.middle),
            ring: f(self.ring),
            little: f(self.little),
        }
    }

    /// Pairs of this hand's and `other`'s values, finger by finger.
    pub fn zip<U>(self, other: Hand<U>) -> Hand<(T, U)> {
        Hand {
            thumb: (self.thumb, other.thumb),
            index: (self.index, other.index),
            middle: (self.middle, other.middle),
            ring: (self.ring, other.ring),
            little: (self.little, other.little),
        }
    }

    /// `(finger, value)`, thumb to little.
    pub fn iter(&self) -> impl Iterator<Item = (Finger, &T)> {
        Finger::ALL.into_iter().map(move |f| (f, &self[f]))
    }

    /// The values, thumb to little.
    pub fn values(&self) -> impl Iterator<Item = &T> {
        Finger::ALL.into_iter().map(move |f| &self[f])
    }
}

impl<T: Clone> Hand<T> {
    /// The same value for every finger.
    pub fn splat(value: T) -> Self {
        Self::from_fn(|_| value.clone())
    }

    /// The values as an array listed in `order`.
    pub fn to_order(&self, order: Order) -> [T; 5] {
        order.fingers().map(|f| self[f].clone())
    }
}

impl<T> Index<Finger> for Hand<T> {
    type Output = T;
    fn index(&self, finger: Finger) -> &T {
        match finger {
            Finger::Thumb => &self.thumb,
            Finger::Index => &self.index,
            Finger::Middle => &self.middle,
            Finger::Ring => &self.ring,
            Finger::Little => &self.little,
        }
    }
}

impl<T> IndexMut<Finger> for Hand<T> {
    fn index_mut(&mut self, finger: Finger) -> &mut T {
        match finger {
            Finger::Thumb => &mut self.thumb,
            Finger::Index => &mut self.index,
            Finger::Middle => &mut self.middle,
            Finger::Ring => &mut self.ring,
            Finger::Little => &mut self.little,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn orders_list_every_finger_once_and_agree_with_position() {
        for order in [Order::ThumbToLittle, Order::AppendixC] {
            let fingers = order.fingers();
            for (k, f) in fingers.iter().enumerate() {
                assert_eq!(order.position(*f), k, "{order:?} {f}");
            }
            let mut sorted = fingers;
            sorted.sort();
            assert_eq!(sorted, Finger::ALL);
        }
        assert_eq!(Order::AppendixC.fingers()[4], Finger::Thumb);
        assert_eq!(Order::AppendixC.fingers()[3], Finger::Little);
    }

    #[test]
    fn names_round_trip_and_pinky_is_little() {
        for f in Finger::ALL {
            assert_eq!(Finger::from_name(f.name()).unwrap(), f);
            assert_eq!(f.to_string(), f.name());
            assert_eq!(format!("{f:<7}|").len(), 8);
        }
        assert_eq!(Finger::from_name("Pinky").unwrap(), Finger::Little);
        assert!(matches!(
            Finger::from_name("toe"),
            Err(crate::Error::UnknownName { what: "finger", .. })
        ));
    }

    #[test]
    fn iteration_is_thumb_to_little() {
        let h = Hand::from_order(Order::AppendixC, [1, 2, 3, 4, 5]);
        let listed: Vec<(Finger, i32)> = h.iter().map(|(f, v)| (f, *v)).collect();
        assert_eq!(
            listed,
            [
                (Finger::Thumb, 5),
                (Finger::Index, 1),
                (Finger::Middle, 2),
                (Finger::Ring, 3),
                (Finger::Little, 4)
            ]
        );
    }

    #[cfg(feature = "serde")]
    #[test]
    fn serde_by_finger_name() {
        let h = Hand::from_order(Order::ThumbToLittle, [1.0, 2.0, 3.0, 4.0, 5.0]);
        let json = serde_json::to_string(&h).unwrap();
        assert_eq!(
            json,
            r#"{"thumb":1.0,"index":2.0,"middle":3.0,"ring":4.0,"little":5.0}"#
        );
        let pinky = r#"{"index":2.0,"thumb":1.0,"pinky":5.0,"ring":4.0,"middle":3.0}"#;
        assert_eq!(serde_json::from_str::<Hand<f64>>(pinky).unwrap(), h);
        let missing = r#"{"thumb":1.0,"index":2.0,"middle":3.0,"ring":4.0}"#;
        assert!(serde_json::from_str::<Hand<f64>>(missing).is_err());
        let extra = r#"{"thumb":1,"index":2,"middle":3,"ring":4,"little":5,"toe":6}"#;
        assert!(serde_json::from_str::<Hand<f64>>(extra).is_err());
        let f: Finger = serde_json::from_str(r#""pinky""#).unwrap();
        assert_eq!(f, Finger::Little);
    }

    proptest! {
        #[test]
        fn from_order_and_to_order_are_inverse(values in proptest::array::uniform5(any::<i64>())) {
            for order in [Order::ThumbToLittle, Order::AppendixC] {
                let h = Hand::from_order(order, values);
                prop_assert_eq!(h.to_order(order), values);
                prop_assert_eq!(h.into_order(order), values);
                for (k, f) in order.fingers().into_iter().enumerate() {
                    prop_assert_eq!(h[f], values[k]);
                }
            }
            // Between the two orders, every value follows its finger.
            let h = Hand::from_order(Order::AppendixC, values);
            let thumb_first = h.to_order(Order::ThumbToLittle);
            prop_assert_eq!(thumb_first[0], values[4]);
            prop_assert_eq!(&thumb_first[1..], &values[..4]);
        }
    }
}
