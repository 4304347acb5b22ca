//! Grasp sequencing of the InMoov hand (section 4.2.2 of
//! the InMoov thesis): the thumb closes first, then the other
//! fingers, each at its own speed in degrees per second, stopping at the
//! predicted angle.

use crate::error::Result;
use phalanx_math::{Clamp, Deg, Finger, Hand, Limits, check};

/// Timed setpoints from an open hand to a grasp pattern.
///
/// The thumb moves from `t = 0` until it reaches its target; the others
/// start when it arrives and move together, each at its own speed. Start
/// and target are clamped into the servos' electrical limits when the
/// sequence is made, so every setpoint lies inside them.
///
/// ```
/// use phalanx_grasp::{GraspSequence, KnowledgeBase};
/// use phalanx_math::{Deg, Hand, Order};
/// let limits = *phalanx_grasp::presets::inmoov::knowledge_base().servo_limits();
/// // C1's pattern at 30 °/s for every finger.
/// let c1 = Hand::from_order(Order::AppendixC, [53.0, 105.0, 85.0, 30.0, 70.0]).map(Deg);
/// let s = GraspSequence::new(Hand::splat(Deg(0.0)), c1, Hand::splat(30.0), &limits)?;
/// assert_eq!(s.finger_start_s(), 70.0 / 30.0); // thumb first
/// let early = s.at(1.0);
/// assert_eq!((early.index, early.thumb), (Deg(0.0), Deg(30.0))); // index waits, thumb moves
/// assert_eq!(s.at(1e3), c1); // and all stop on target
/// # Ok::<(), phalanx_grasp::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspSequence {
    start: Hand<Deg>,
    target: Hand<Deg>,
    speed: Hand<f64>,
    clamped: Hand<bool>,
}

impl GraspSequence {
    /// From `start` to `target` angles at `speed_deg_s` (degrees per
    /// second) per finger, for servos with `limits`; both poses are clamped
    /// into the electrical limits ([`GraspSequence::clamped`] says where).
    ///
    /// # Errors
    ///
    /// [`crate::Error::NonFinite`] for non-finite angles,
    /// [`crate::Error::InvalidParameter`] for speeds that are not positive.
    pub fn new(
        start: Hand<Deg>,
        target: Hand<Deg>,
        speed_deg_s: Hand<f64>,
        limits: &Hand<Limits<Deg>>,
    ) -> Result<Self> {
        let angles = start.values().chain(target.values()).map(|a| a.0);
        check::all_finite("start and target angles, deg", angles)?;
        for &s in speed_deg_s.values() {
            check::positive("speed_deg_s", s)?;
        }
        let clamp = |pose: Hand<Deg>| Hand::from_fn(|f| limits[f].clamp(pose[f]));
        let (start, target) = (clamp(start), clamp(target));
        Ok(Self {
            clamped: Hand::from_fn(|f| start[f].1 != Clamp::None || target[f].1 != Clamp::None),
            start: start.map(|(a, _)| a),
            target: target.map(|(a, _)| a),
            speed: speed_deg_s,
        })
    }

    /// Fingers whose start or target lay outside the limits and were
    /// clamped.
    pub fn clamped(&self) -> Hand<bool> {
        self.clamped
    }

    fn travel_s(&self, f: Finger) -> f64 {
        (self.target[f].0 - self.start[f].0).abs() / self.speed[f]
    }

    /// When the thumb arrives and the other fingers start, s.
    pub fn finger_start_s(&self) -> f64 {
        self.travel_s(Finger::Thumb)
    }

    /// When the last finger arrives, s.
    pub fn duration_s(&self) -> f64 {
        let t0 = self.finger_start_s();
        Finger::ALL
            .into_iter()
            .filter(|&f| f != Finger::Thumb)
            .map(|f| t0 + self.travel_s(f))
            .fold(t0, f64::max)
    }

    /// The setpoints at time `t_s` (before 0: the start; NaN: the start);
    /// from [`GraspSequence::duration_s`] on, exactly the target.
    pub fn at(&self, t_s: f64) -> Hand<Deg> {
        let t = if t_s.is_nan() { 0.0 } else { t_s.max(0.0) };
        if t >= self.duration_s() {
            return self.target;
        }
        let t0 = self.finger_start_s();
        Hand::from_fn(|f| {
            let elapsed = if f == Finger::Thumb {
                t
            } else {
                (t - t0).max(0.0)
            };
            if elapsed >= self.travel_s(f) {
                return self.target[f];
            }
            let (start, target) = (self.start[f].0, self.target[f].0);
            Deg(start + (self.speed[f] * elapsed).copysign(target - start))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Five values listed index first, as Appendix C lists a pattern.
    fn c(values: [f64; 5]) -> Hand<f64> {
        Hand::from_order(phalanx_math::Order::AppendixC, values)
    }

    fn deg(values: [f64; 5]) -> Hand<Deg> {
        c(values).map(Deg)
    }

    fn travel() -> Hand<Limits<Deg>> {
        Hand::splat(Limits::same(Deg(0.0), Deg(180.0)).unwrap())
    }

    #[test]
    fn setpoints_never_leave_the_limits() {
        // Before, a target of 1e9° went to the servo as it was.
        let s = GraspSequence::new(
            Hand::splat(Deg(0.0)),
            Hand::splat(Deg(1e9)),
            Hand::splat(1e-300),
            &travel(),
        )
        .unwrap();
        assert_eq!(s.clamped(), Hand::splat(true));
        for t in [0.0, 1.0, 1e300, f64::INFINITY, f64::NAN] {
            assert!(
                s.at(t).values().all(|a| (0.0..=180.0).contains(&a.0)),
                "{t}"
            );
        }
    }

    #[test]
    fn thumb_first_then_each_at_its_speed() {
        let s = GraspSequence::new(
            Hand::splat(Deg(0.0)),
            deg([60.0, 120.0, 30.0, 0.0, 40.0]),
            c([30.0, 60.0, 10.0, 20.0, 20.0]),
            &travel(),
        )
        .unwrap();
        assert_eq!(s.finger_start_s(), 2.0);
        assert_eq!(s.at(1.0), deg([0.0, 0.0, 0.0, 0.0, 20.0]));
        assert_eq!(s.at(3.0), deg([30.0, 60.0, 10.0, 0.0, 40.0]));
        assert_eq!(s.duration_s(), 5.0); // ring: 30° at 10°/s after 2 s
        assert_eq!(s.at(10.0), deg([60.0, 120.0, 30.0, 0.0, 40.0]));
        let zero = Hand::splat(Deg(0.0));
        assert!(
            GraspSequence::new(zero, Hand::splat(Deg(1.0)), Hand::splat(0.0), &travel()).is_err()
        );
        assert!(
            GraspSequence::new(
                zero,
                Hand::splat(Deg(f64::NAN)),
                Hand::splat(1.0),
                &travel()
            )
            .is_err()
        );
    }

    proptest! {
        #[test]
        fn setpoints_move_monotonically_and_never_overshoot(target in proptest::array::uniform5(0.0f64..180.0), speed in proptest::array::uniform5(1.0f64..200.0), t in proptest::collection::vec(0.0f64..20.0, 2..20)) {
            let (target, speed) = (deg(target), c(speed));
            let s = GraspSequence::new(Hand::splat(Deg(10.0)), target, speed, &travel()).unwrap();
            let mut ts = t.clone();
            ts.sort_by(f64::total_cmp);
            let mut last = s.at(0.0);
            for &ti in &ts {
                let now = s.at(ti);
                for f in Finger::ALL {
                    let (now, last, target) = (now[f].0, last[f].0, target[f].0);
                    let (lo, hi) = (10f64.min(target), 10f64.max(target));
                    prop_assert!(now >= lo - 1e-9 && now <= hi + 1e-9);
                    prop_assert!((now - 10.0).abs() >= (last - 10.0).abs() - 1e-9);
                    if f != Finger::Thumb && ti < s.finger_start_s() {
                        prop_assert_eq!(now, 10.0);
                    }
                }
                last = now;
            }
        }
    }
}
