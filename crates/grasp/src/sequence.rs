//! Grasp sequencing of the InMoov hand (section 4.3 of
//! 002_e7a614811c84d710.txt): the thumb closes first, then the other
//! fingers, each at its own speed in degrees per second, stopping at the
//! predicted angle.

use crate::error::{Error, Result};

/// Timed setpoints from an open hand to a grasp pattern.
///
/// Fingers in the order index, middle, ring, pinky, thumb (Appendix C).
/// The thumb moves from `t = 0` until it reaches its target; the others
/// start when it arrives and move together, each at its own speed.
///
/// ```
/// use phalanx_grasp::GraspSequence;
/// // C1's pattern at 30 °/s for every finger.
/// let s = GraspSequence::new([0.0; 5], [53.0, 105.0, 85.0, 30.0, 70.0], [30.0; 5])?;
/// assert_eq!(s.finger_start_s(), 70.0 / 30.0); // thumb first
/// let early = s.at(1.0);
/// assert_eq!((early[0], early[4]), (0.0, 30.0)); // index waits, thumb moves
/// assert_eq!(s.at(1e3), [53.0, 105.0, 85.0, 30.0, 70.0]); // and all stop on target
/// # Ok::<(), phalanx_grasp::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspSequence {
    start: [f64; 5],
    target: [f64; 5],
    speed: [f64; 5],
}

const THUMB: usize = 4;

impl GraspSequence {
    /// From `start` to `target` angles (degrees) at `speed_deg_s` per finger.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for non-finite angles or speeds that
    /// are not positive.
    pub fn new(start: [f64; 5], target: [f64; 5], speed_deg_s: [f64; 5]) -> Result<Self> {
        for v in start.iter().chain(&target) {
            if !v.is_finite() {
                return Err(Error::InvalidParameter {
                    name: "angle",
                    value: *v,
                    reason: "must be finite",
                });
            }
        }
        for &s in &speed_deg_s {
            if !(s.is_finite() && s > 0.0) {
                return Err(Error::InvalidParameter {
                    name: "speed_deg_s",
                    value: s,
                    reason: "must be positive and finite",
                });
            }
        }
        Ok(Self {
            start,
            target,
            speed: speed_deg_s,
        })
    }

    fn travel_s(&self, k: usize) -> f64 {
        (self.target[k] - self.start[k]).abs() / self.speed[k]
    }

    /// When the thumb arrives and the other fingers start, s.
    pub fn finger_start_s(&self) -> f64 {
        self.travel_s(THUMB)
    }

    /// When the last finger arrives, s.
    pub fn duration_s(&self) -> f64 {
        let t0 = self.finger_start_s();
        (0..THUMB).map(|k| t0 + self.travel_s(k)).fold(t0, f64::max)
    }

    /// The setpoints at time `t_s` (before 0: the start; NaN: the start);
    /// from [`GraspSequence::duration_s`] on, exactly the target.
    pub fn at(&self, t_s: f64) -> [f64; 5] {
        let t = if t_s.is_nan() { 0.0 } else { t_s.max(0.0) };
        if t >= self.duration_s() {
            return self.target;
        }
        let t0 = self.finger_start_s();
        core::array::from_fn(|k| {
            let elapsed = if k == THUMB { t } else { (t - t0).max(0.0) };
            if elapsed >= self.travel_s(k) {
                return self.target[k];
            }
            self.start[k] + (self.speed[k] * elapsed).copysign(self.target[k] - self.start[k])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn thumb_first_then_each_at_its_speed() {
        let s = GraspSequence::new(
            [0.0; 5],
            [60.0, 120.0, 30.0, 0.0, 40.0],
            [30.0, 60.0, 10.0, 20.0, 20.0],
        )
        .unwrap();
        assert_eq!(s.finger_start_s(), 2.0);
        assert_eq!(s.at(1.0), [0.0, 0.0, 0.0, 0.0, 20.0]);
        assert_eq!(s.at(3.0), [30.0, 60.0, 10.0, 0.0, 40.0]);
        assert_eq!(s.duration_s(), 5.0); // ring: 30° at 10°/s after 2 s
        assert_eq!(s.at(10.0), [60.0, 120.0, 30.0, 0.0, 40.0]);
        assert!(GraspSequence::new([0.0; 5], [1.0; 5], [0.0; 5]).is_err());
    }

    proptest! {
        #[test]
        fn setpoints_move_monotonically_and_never_overshoot(target in proptest::array::uniform5(0.0f64..180.0), speed in proptest::array::uniform5(1.0f64..200.0), t in proptest::collection::vec(0.0f64..20.0, 2..20)) {
            let s = GraspSequence::new([10.0; 5], target, speed).unwrap();
            let mut ts = t.clone();
            ts.sort_by(f64::total_cmp);
            let mut last = s.at(0.0);
            for &ti in &ts {
                let now = s.at(ti);
                for k in 0..5 {
                    let (lo, hi) = (10f64.min(target[k]), 10f64.max(target[k]));
                    prop_assert!(now[k] >= lo - 1e-9 && now[k] <= hi + 1e-9);
                    prop_assert!((now[k] - 10.0).abs() >= (last[k] - 10.0).abs() - 1e-9);
                    if k != 4 && ti < s.finger_start_s() {
                        prop_assert_eq!(now[k], 10.0);
                    }
                }
                last = now;
            }
        }
    }
}
