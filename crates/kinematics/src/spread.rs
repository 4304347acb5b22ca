//! The planar finger with its abduction: section 3.1 of
//! the TELESAR V paper says the thumb, index, ring and little fingers
//! "can move on the z-direction", that the z motion "was fixed and it was
//! later added to the calculations" of Eq. (2)-(3). [`SpreadFinger`] adds
//! it: one revolute joint at the finger's base turns the plane of the
//! coupled planar chain about the axis the fingers flex towards.
//!
//! Frames: the finger's plane at zero spread is x–y of its base frame (x
//! along the straight finger, y the side it flexes to); a spread `ψ` turns
//! the plane about y so that the straight tip moves to `+z` for `ψ > 0`.
//! The inverse is closed form: `ψ` is the azimuth of the target about y,
//! the rest is [`CoupledPlanarFinger::solve`] in the turned plane.

use crate::chain::{Joint, SerialChain};
#[cfg(any(doc, feature = "serde"))]
use crate::error::Error;
use crate::error::Result;
use crate::ik::{IkReport, IkStatus};
use crate::planar::CoupledPlanarFinger;
use phalanx_math::check;
use phalanx_math::na::{Isometry3, Vector2, Vector3};
use phalanx_math::{JointType, Limits};

/// A coupled planar finger on an abduction joint.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "SpreadData", into = "SpreadData"))]
pub struct SpreadFinger {
    planar: CoupledPlanarFinger,
    spread_limits: (f64, f64),
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    SpreadFinger as SpreadData {
        planar: CoupledPlanarFinger,
        spread_limits: (f64, f64),
    }
    load(d) => Self::new(d.planar, d.spread_limits);
    save;
}

/// The outcome of [`SpreadFinger::solve`]: [`IkReport`]'s fields with the
/// joints as an array (`IkReport::from` converts).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpreadIkReport {
    /// `Converged` within 1 nm of the target, else `Unreachable` with the
    /// closest joints found.
    pub status: IkStatus,
    /// `[ψ, θ_mcp, θ_pip]`, rad, within the limits.
    pub q: [f64; 3],
    /// Distance from the tip to the target, metres.
    pub position_error: f64,
}

/// The closed form's outcome as the one IK report: one iteration, one
/// attempt, no orientation.
impl From<SpreadIkReport> for IkReport {
    fn from(r: SpreadIkReport) -> Self {
        IkReport::closed_form(r.status, &r.q, r.position_error)
    }
}

impl SpreadFinger {
    /// `planar` on a spread joint with limits `spread_limits` (rad); a
    /// finger that does not spread (TELESAR's middle finger) has `(0, 0)`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for limits that are not ordered or not
    /// within ±π/2 (past a right angle the azimuth of a target no longer
    /// names one spread).
    pub fn new(planar: CoupledPlanarFinger, spread_limits: (f64, f64)) -> Result<Self> {
        check::ordered("spread_limits", spread_limits)?;
        for end in [spread_limits.0, spread_limits.1] {
            check::in_range(
                "spread_limits",
                end,
                (-core::f64::consts::FRAC_PI_2, core::f64::consts::FRAC_PI_2),
                "must lie within ±π/2",
            )?;
        }
        Ok(Self {
            planar,
            spread_limits,
        })
    }

    /// The finger in its plane.
    pub fn planar(&self) -> &CoupledPlanarFinger {
        &self.planar
    }

    /// Limits of the spread `ψ`, rad.
    pub fn spread_limits(&self) -> (f64, f64) {
        self.spread_limits
    }

    /// The tip (metres, base frame) for `[ψ, θ_mcp, θ_pip]`: Eq. (2)-(3)
    /// in the plane turned by `ψ`.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite angles.
    pub fn fingertip(&self, q: [f64; 3]) -> Result<Vector3<f64>> {
        check::all_finite("q", q)?;
        let p = self.planar.fingertip([q[1], q[2]])?;
        Ok(Self::turn(q[0], p))
    }

    fn turn(psi: f64, p: Vector2<f64>) -> Vector3<f64> {
        let (s, c) = psi.sin_cos();
        Vector3::new(p.x * c, p.y, p.x * s)
    }

    /// Joints that put the tip at `target` (metres, base frame).
    ///
    /// ```
    /// use phalanx_kinematics::{presets::telesar, IkStatus};
    /// use phalanx_math::Finger;
    /// let little = telesar::spread_finger(Finger::Little);
    /// let goal = little.fingertip([0.2, 0.5, 0.8])?;
    /// let r = little.solve(goal)?;
    /// assert_eq!(r.status, IkStatus::Converged);
    /// assert!((r.q[0] - 0.2).abs() < 1e-9);
    /// # Ok::<(), phalanx_kinematics::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// As [`CoupledPlanarFinger::solve`] for NaN, infinite or far targets.
    ///
    /// A convenience, exact and closed form; [`SpreadFinger::to_chain`]
    /// gives the same finger to any [`crate::IkSolver`].
    pub fn solve(&self, target: Vector3<f64>) -> Result<SpreadIkReport> {
        crate::ik::check_target(target.as_slice())?;
        // The azimuth about y; a tip curled behind the base (x < 0) lies in
        // the same plane as its mirror, so the half-plane x ≥ 0 names ψ.
        let psi = if target.x == 0.0 && target.z == 0.0 {
            0.0
        } else if target.x >= 0.0 {
            target.z.atan2(target.x)
        } else {
            (-target.z).atan2(-target.x)
        };
        let psi = psi.clamp(self.spread_limits.0, self.spread_limits.1);
        let (s, c) = psi.sin_cos();
        let in_plane = Vector2::new(target.x * c + target.z * s, target.y);
        let planar = self.planar.solve(in_plane)?;
        let q = [psi, planar.q[0], planar.q[1]];
        let residual = (self.fingertip(q)? - target).norm();
        Ok(SpreadIkReport {
            status: if residual <= 1e-9 {
                IkStatus::Converged
            } else {
                IkStatus::Unreachable
            },
            q,
            position_error: residual,
        })
    }

    /// The same finger as a [`SerialChain`]: the spread joint (axis −y, so
    /// that `ψ > 0` moves the tip to `+z`) then the planar chain of
    /// [`CoupledPlanarFinger::to_chain`].
    ///
    /// # Errors
    ///
    /// As [`SerialChain::new`].
    pub fn to_chain(&self) -> Result<SerialChain> {
        let planar = self.planar.to_chain()?;
        let mut joints = vec![Joint {
            name: "spread".to_string(),
            kind: JointType::Revolute,
            origin: Isometry3::identity(),
            axis: -Vector3::y_axis(),
            limits: Some(Limits::same(self.spread_limits.0, self.spread_limits.1)?),
            mimic: None,
        }];
        joints.extend(planar.joints().iter().cloned());
        SerialChain::new(joints, *planar.base(), *planar.tool())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_report_converts_to_the_one_ik_report() {
        let f = crate::presets::telesar::spread_finger(phalanx_math::Finger::Index);
        let goal = f.fingertip([0.1, 0.3, 0.5]).unwrap();
        let r = f.solve(goal).unwrap();
        let one = IkReport::from(r);
        assert_eq!(one.q, r.q.to_vec());
        assert_eq!(
            (one.status, one.position_error),
            (r.status, r.position_error)
        );
        assert_eq!(
            (one.orientation_error, one.iterations, one.attempts),
            (0.0, 1, 1)
        );
    }
    use crate::presets::telesar;
    use approx::assert_relative_eq;
    use phalanx_math::Finger;
    use proptest::prelude::*;

    #[test]
    fn zero_spread_is_equation_2_3() {
        let f = telesar::spread_finger(Finger::Index);
        let q = [0.3, 0.7];
        let p = f.planar().fingertip(q).unwrap();
        let t = f.fingertip([0.0, q[0], q[1]]).unwrap();
        assert_relative_eq!(t, Vector3::new(p.x, p.y, 0.0), epsilon = 1e-15);
        // The straight finger spread by 15°: 100 mm at 15° towards +z.
        let t = f.fingertip([15f64.to_radians(), 0.0, 0.0]).unwrap();
        assert_relative_eq!(t.z, 0.1 * 15f64.to_radians().sin(), epsilon = 1e-12);
        assert_relative_eq!(t.x, 0.1 * 15f64.to_radians().cos(), epsilon = 1e-12);
    }

    #[test]
    fn chain_matches_the_closed_form() {
        let f = telesar::spread_finger(Finger::Ring);
        let chain = f.to_chain().unwrap();
        for q in [[0.0, 0.0, 0.0], [0.2, 0.4, 1.1], [0.1, -0.5, 1.9]] {
            let closed = f.fingertip(q).unwrap();
            let by_chain = chain.fk(&q).unwrap().translation.vector;
            assert_relative_eq!(closed, by_chain, epsilon = 1e-12);
        }
    }

    #[test]
    fn the_middle_finger_does_not_spread() {
        let middle = telesar::spread_finger(Finger::Middle);
        assert_eq!(middle.spread_limits(), (0.0, 0.0));
        // A target off its plane is unreachable; the closest point is in-plane.
        let r = middle.solve(Vector3::new(0.08, 0.02, 0.01)).unwrap();
        assert_eq!(r.status, IkStatus::Unreachable);
        assert_eq!(r.q[0], 0.0);
        assert_relative_eq!(r.position_error, 0.01, epsilon = 1e-9);
    }

    #[test]
    fn limits_are_checked() {
        let p = crate::presets::telesar::finger();
        assert!(SpreadFinger::new(p, (0.2, 0.1)).is_err());
        assert!(SpreadFinger::new(p, (0.0, 2.0)).is_err());
        assert!(SpreadFinger::new(p, (f64::NAN, 0.0)).is_err());
    }

    proptest! {
        #[test]
        fn round_trip_within_limits(u in 0.0..1.0f64, v in 0.0..1.0f64, w in 0.0..1.0f64) {
            for finger in [Finger::Index, Finger::Ring, Finger::Little] {
                let f = telesar::spread_finger(finger);
                let lerp = |(lo, hi): (f64, f64), t: f64| lo + t * (hi - lo);
                let [mcp, pip] = f.planar().limits();
                let q = [lerp(f.spread_limits(), u), lerp(mcp, v), lerp(pip, w)];
                let r = f.solve(f.fingertip(q).unwrap()).unwrap();
                prop_assert_eq!(r.status, IkStatus::Converged);
                prop_assert!(r.position_error < 1e-9);
                prop_assert!(r.q[0] >= f.spread_limits().0 && r.q[0] <= f.spread_limits().1);
            }
        }

        #[test]
        fn hostile_targets_give_finite_joints(x in phalanx_testkit::hostile_f64(), y in phalanx_testkit::hostile_f64(), z in phalanx_testkit::hostile_f64()) {
            let f = telesar::spread_finger(Finger::Index);
            if let Ok(r) = f.solve(Vector3::new(x, y, z)) {
                prop_assert!(r.q.iter().all(|v| v.is_finite()));
                prop_assert!(r.position_error.is_finite());
                let (lo, hi) = f.spread_limits();
                prop_assert!(r.q[0] >= lo && r.q[0] <= hi);
            }
        }
    }
}
