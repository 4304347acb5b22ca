//! The motors of the soft hand of 003_ec059cf30876ebd3.txt, finger by
//! finger: each finger has a bend motor (the flexion cable) and a lateral
//! motor (the abduction cable), so a hand's motors are a
//! `Hand<FingerMotors<T>>` and cannot be listed in the wrong order.

use phalanx_math::Hand;

/// One value for each motor of one finger.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FingerMotors<T> {
    /// The bend motor, which winds the flexion cable.
    pub bend: T,
    /// The lateral motor, which winds the abduction cable.
    pub lateral: T,
}

impl<T> FingerMotors<T> {
    /// Both values mapped by `f`, bend first.
    pub fn map<U>(self, mut f: impl FnMut(T) -> U) -> FingerMotors<U> {
        FingerMotors {
            bend: f(self.bend),
            lateral: f(self.lateral),
        }
    }

    /// Pairs of this and `other`'s values.
    pub fn zip<U>(self, other: FingerMotors<U>) -> FingerMotors<(T, U)> {
        FingerMotors {
            bend: (self.bend, other.bend),
            lateral: (self.lateral, other.lateral),
        }
    }
}

/// One value for each of the ten motors of a hand.
pub type HandMotors<T> = Hand<FingerMotors<T>>;
