//! The motors of the soft hand, finger by
//! finger: each finger has a bend motor (the flexion cable) and a lateral
//! motor (the abduction cable), so a hand's motors are a
//! `Hand<FingerMotors<T>>` and cannot be listed in the wrong order.

use phalanx_math::{Finger, Hand, Limits, Rad};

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

/// The last line before the ten motors of a hand: every angle that leaves
/// it is finite and inside its motor's limits.
///
/// An angle that is NaN or infinite is replaced by that motor's last safe
/// angle, never by a limit: a NaN clamped naively lands on the lower limit,
/// which for a lateral motor is full deflection. Before any angle has been
/// committed, the last safe angle is the one nearest 0 rad within the
/// limits (the straight, centred finger of the soft hand).
///
/// ```
/// use phalanx_control::{FingerMotors, MotorGuard};
/// use phalanx_math::{Hand, Limits, Rad};
/// let limits = Hand::splat(FingerMotors {
///     bend: Limits::same(Rad(0.0), Rad(0.95))?,
///     lateral: Limits::same(Rad(-1.2), Rad(1.2))?,
/// });
/// let mut guard = MotorGuard::new(limits);
/// let mut angles = Hand::splat(FingerMotors { bend: Rad(0.5), lateral: Rad(2.0) });
/// angles.index.lateral = Rad(f64::NAN);
/// assert_eq!(guard.commit(&mut angles), 1);
/// assert_eq!(angles.thumb.lateral, Rad(1.2)); // clamped
/// assert_eq!(angles.index.lateral, Rad(0.0)); // not -1.2
/// # Ok::<(), phalanx_math::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MotorGuard {
    limits: HandMotors<Limits<Rad>>,
    last: HandMotors<Rad>,
}

impl MotorGuard {
    /// A guard for motors with these limits.
    pub fn new(limits: HandMotors<Limits<Rad>>) -> Self {
        let last = limits.map(|m| m.map(|l| l.clamp(Rad(0.0)).0));
        Self { limits, last }
    }

    /// The motor limits.
    pub fn limits(&self) -> &HandMotors<Limits<Rad>> {
        &self.limits
    }

    /// The last safe angle of every motor.
    pub fn last(&self) -> &HandMotors<Rad> {
        &self.last
    }

    /// Replaces every non-finite angle by its motor's last safe angle;
    /// returns how many were replaced. Finite angles are left as they are.
    pub fn restore(&self, angles: &mut HandMotors<Rad>) -> usize {
        let mut replaced = 0;
        let mut restore = |angle: &mut Rad, last: Rad| {
            if !angle.0.is_finite() {
                *angle = last;
                replaced += 1;
            }
        };
        for f in Finger::ALL {
            let (a, last) = (&mut angles[f], self.last[f]);
            restore(&mut a.bend, last.bend);
            restore(&mut a.lateral, last.lateral);
        }
        replaced
    }

    /// Restores non-finite angles, clamps every angle into its limits, and
    /// remembers the result as the last safe angles; returns how many
    /// angles were not finite.
    pub fn commit(&mut self, angles: &mut HandMotors<Rad>) -> usize {
        let replaced = self.restore(angles);
        for f in Finger::ALL {
            let (a, l) = (&mut angles[f], &self.limits[f]);
            a.bend = l.bend.clamp(a.bend).0;
            a.lateral = l.lateral.clamp(a.lateral).0;
        }
        self.last = *angles;
        replaced
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Any angles, any order of commits: out of the guard comes a
        /// finite angle inside the limits, equal to the input when that was
        /// finite and inside.
        #[test]
        fn committed_angles_are_finite_and_inside(frames in proptest::collection::vec(phalanx_testkit::hostile_vec(10), 1..10)) {
            let limits = Hand::splat(FingerMotors {
                bend: Limits::same(Rad(0.0), Rad(0.95)).unwrap(),
                lateral: Limits::same(Rad(-1.2), Rad(1.2)).unwrap(),
            });
            let mut guard = MotorGuard::new(limits);
            for frame in frames {
                let mut angles = Hand::from_fn(|f| FingerMotors {
                    bend: Rad(frame[2 * f as usize]),
                    lateral: Rad(frame[2 * f as usize + 1]),
                });
                let given = angles;
                let replaced = guard.commit(&mut angles);
                let mut bad = 0;
                for f in Finger::ALL {
                    for (out, given, l) in [
                        (angles[f].bend, given[f].bend, limits[f].bend),
                        (angles[f].lateral, given[f].lateral, limits[f].lateral),
                    ] {
                        prop_assert!(l.contains(out), "{:?}", out);
                        bad += usize::from(!given.0.is_finite());
                        if l.contains(given) {
                            prop_assert_eq!(out, given);
                        }
                    }
                }
                prop_assert_eq!(replaced, bad);
            }
        }
    }
}
