//! The coupled planar finger of TELESAR V, Eq. (2)-(3) of
//! the TELESAR V paper, and its closed-form inverse kinematics.
//!
//! Three links in a plane (45, 30 and 25 mm from the palm outward, as
//! Eq. (2)-(3) print them), three joints of which the last follows the
//! middle one at a fixed ratio (0.7 in section 3.1): two joint values,
//! `[θ_mcp, θ_pip]`, place the tip. Numerical IK struggles with the
//! coupling (the paper says so); the closed form uses that the tip's
//! distance from the first joint depends on `θ_pip` alone.

use crate::chain::{Joint, SerialChain};
use crate::error::{Error, Result};
use crate::ik::{Deadline, IkModel, IkReport, IkSolver, IkStatus};
use phalanx_math::check;
use phalanx_math::na::{Isometry3, Translation3, UnitQuaternion, Vector2, Vector3};
use phalanx_math::{Coupling, JointType, Limits};

/// A planar three-link finger whose last joint is coupled to the middle one.
///
/// Built by [`CoupledPlanarFinger::new`], and loaded through its checks.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "PlanarData", into = "PlanarData"))]
pub struct CoupledPlanarFinger {
    lengths: [f64; 3],
    coupling: f64,
    mcp_limits: (f64, f64),
    pip_limits: (f64, f64),
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    CoupledPlanarFinger as PlanarData {
        lengths: [f64; 3],
        coupling: f64,
        mcp_limits: (f64, f64),
        pip_limits: (f64, f64),
    }
    load(d) => Self::new(d.lengths, d.coupling, d.mcp_limits, d.pip_limits);
    save;
}

/// The outcome of [`CoupledPlanarFinger::solve`]: [`IkReport`]'s fields
/// with the joints as an array (`IkReport::from` converts).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarIkReport {
    /// `Converged` when the tip reaches the target; `Unreachable` when the
    /// target is outside the reach the limits allow, with the closest
    /// reachable joints.
    pub status: IkStatus,
    /// `[θ_mcp, θ_pip]`, rad, within the limits.
    pub q: [f64; 2],
    /// Distance from the tip to the target, metres.
    pub position_error: f64,
}

/// Longest link [`CoupledPlanarFinger::new`] accepts, metres: far beyond
/// any finger, and small enough that no sum of three overflows.
const MAX_LINK: f64 = 1e3;

impl CoupledPlanarFinger {
    /// A finger of link `lengths` (metres, palm outward), with
    /// `θ_dip = coupling · θ_pip` and electrical limits (rad) of `θ_mcp` and
    /// `θ_pip`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a length that is not positive, finite
    /// and at most 1 km, a coupling outside ±100, or limits that are not
    /// ordered within ±2π.
    pub fn new(
        lengths: [f64; 3],
        coupling: f64,
        mcp_limits: (f64, f64),
        pip_limits: (f64, f64),
    ) -> Result<Self> {
        for l in lengths {
            check::in_range(
                "lengths",
                check::positive("lengths", l)?,
                (0.0, MAX_LINK),
                "must be at most 1 km",
            )?;
        }
        let turn = std::f64::consts::TAU;
        for (name, (lo, hi)) in [("mcp_limits", mcp_limits), ("pip_limits", pip_limits)] {
            check::ordered(name, (lo, hi))?;
            for end in [lo, hi] {
                check::in_range(name, end, (-turn, turn), "must lie within ±2π")?;
            }
        }
        Ok(Self {
            lengths,
            coupling: check::in_range(
                "coupling",
                coupling,
                (-100.0, 100.0),
                "must lie within ±100",
            )?,
            mcp_limits,
            pip_limits,
        })
    }

    /// Link lengths from the palm outward, metres.
    pub fn lengths(&self) -> [f64; 3] {
        self.lengths
    }

    /// `θ_dip = coupling · θ_pip`.
    pub fn coupling(&self) -> f64 {
        self.coupling
    }

    /// Electrical limits of `θ_mcp` and of `θ_pip`, rad.
    pub fn limits(&self) -> [(f64, f64); 2] {
        [self.mcp_limits, self.pip_limits]
    }

    /// The tip `[x, y]` (metres) for `[θ_mcp, θ_pip]`, Eq. (2)-(3).
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite angles, or angles so large
    /// that their sums overflow.
    pub fn fingertip(&self, q: [f64; 2]) -> Result<Vector2<f64>> {
        check::all_finite("q", q)?;
        let tip = self.tip(q);
        check::all_finite("fingertip", tip.as_slice())?;
        Ok(tip)
    }

    /// Eq. (2)-(3) for angles known to be finite and moderate (within the
    /// limits, which `new` keeps within ±2π).
    fn tip(&self, q: [f64; 2]) -> Vector2<f64> {
        let [l1, l2, l3] = self.lengths;
        let a1 = q[0];
        let a2 = a1 + q[1];
        let a3 = a2 + self.coupling * q[1];
        Vector2::new(
            l1 * a1.cos() + l2 * a2.cos() + l3 * a3.cos(),
            l1 * a1.sin() + l2 * a2.sin() + l3 * a3.sin(),
        )
    }

    /// The tip in the frame of the first joint at `θ_mcp = 0`.
    fn local_tip(&self, pip: f64) -> Vector2<f64> {
        self.tip([0.0, pip])
    }

    /// Joint values that put the tip at `target` (metres, finger plane).
    ///
    /// The reach `ρ(θ_pip) = |tip at θ_mcp = 0|` is solved for `θ_pip` by
    /// bisection over the limits (exact to round-off; ρ is monotone on each
    /// side of zero for the TELESAR lengths, and flexion, `θ_pip ≥ 0`, is
    /// tried first), then `θ_mcp` is the angle between the target and that
    /// tip. A target out of reach gets the closest reachable point.
    ///
    /// ```
    /// use phalanx_kinematics::{planar::CoupledPlanarFinger, IkStatus};
    /// let f = phalanx_kinematics::presets::telesar::finger();
    /// let target = f.fingertip([0.4, 0.9])?;
    /// let r = f.solve(target)?;
    /// assert_eq!(r.status, IkStatus::Converged);
    /// assert!((r.q[0] - 0.4).abs() < 1e-9 && (r.q[1] - 0.9).abs() < 1e-9);
    /// # Ok::<(), phalanx_kinematics::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite target,
    /// [`Error::InvalidParameter`] for one beyond
    /// [`crate::MAX_TARGET_DISTANCE`].
    ///
    /// A convenience for code that holds the finger's type: [`PlanarIk`]
    /// runs the same closed form through [`IkSolver`].
    pub fn solve(&self, target: Vector2<f64>) -> Result<PlanarIkReport> {
        crate::ik::check_target(target.as_slice())?;
        let r = target.norm();
        let reach = |pip: f64| self.local_tip(pip).norm();
        // Candidate θ_pip on the flexion side first, then extension.
        let (lo, hi) = self.pip_limits;
        let sides = [(0.0f64.max(lo), hi), (lo, 0.0f64.min(hi))];
        let mut best: Option<PlanarIkReport> = None;
        for (a, b) in sides {
            if a >= b {
                continue;
            }
            let pip = bisect_reach(&reach, a, b, r);
            let tip = self.local_tip(pip);
            let mcp =
                (target.y.atan2(target.x) - tip.y.atan2(tip.x)).rem_euclid(std::f64::consts::TAU);
            // Bring θ_mcp into (−π, π] and then into its limits.
            let mcp = if mcp > std::f64::consts::PI {
                mcp - std::f64::consts::TAU
            } else {
                mcp
            };
            let mcp = mcp.clamp(self.mcp_limits.0, self.mcp_limits.1);
            let q = [mcp, pip];
            let residual = (self.tip(q) - target).norm();
            let report = PlanarIkReport {
                status: if residual <= 1e-9 {
                    IkStatus::Converged
                } else {
                    IkStatus::Unreachable
                },
                q,
                position_error: residual,
            };
            if report.status == IkStatus::Converged {
                return Ok(report);
            }
            if best.is_none_or(|b| report.position_error < b.position_error) {
                best = Some(report);
            }
        }
        best.ok_or(Error::InvalidParameter {
            name: "pip_limits",
            value: self.pip_limits.0,
            reason: "the θ_pip range is empty",
        })
    }

    /// The same finger as a [`SerialChain`] in the x–y plane (z axes out of
    /// the plane), the last joint a mimic of the middle one; its tool is
    /// the tip.
    ///
    /// # Errors
    ///
    /// As [`SerialChain::new`] for invalid limits.
    pub fn to_chain(&self) -> Result<SerialChain> {
        let along = |l: f64| {
            Isometry3::from_parts(Translation3::new(l, 0.0, 0.0), UnitQuaternion::identity())
        };
        let joint = |name: &str, origin, limits: Option<(f64, f64)>, mimic| {
            Ok::<_, Error>(Joint {
                name: name.to_string(),
                kind: JointType::Revolute,
                origin,
                axis: Vector3::z_axis(),
                limits: limits.map(|(lo, hi)| Limits::same(lo, hi)).transpose()?,
                mimic,
            })
        };
        let [l1, l2, l3] = self.lengths;
        SerialChain::new(
            vec![
                joint("mcp", Isometry3::identity(), Some(self.mcp_limits), None)?,
                joint("pip", along(l1), Some(self.pip_limits), None)?,
                joint(
                    "dip",
                    along(l2),
                    None,
                    Some(Coupling::new("pip", self.coupling, 0.0)?),
                )?,
            ],
            Isometry3::identity(),
            along(l3),
        )
    }
}

/// θ in `[a, b]` whose reach is closest to `r`, by bisection on the
/// monotone reach.
fn bisect_reach(reach: &impl Fn(f64) -> f64, a: f64, b: f64, r: f64) -> f64 {
    let (ra, rb) = (reach(a), reach(b));
    // Outside the reachable span: the nearer end.
    let (lo_r, hi_r) = (ra.min(rb), ra.max(rb));
    if r <= lo_r {
        return if ra <= rb { a } else { b };
    }
    if r >= hi_r {
        return if ra >= rb { a } else { b };
    }
    let decreasing = ra > rb;
    let (mut a, mut b) = (a, b);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if (reach(m) > r) == decreasing {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The closed form of [`CoupledPlanarFinger::solve`] as an [`IkSolver`]:
/// the start is not needed and is ignored; converged within 1 nm of the
/// target.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlanarIk;

impl IkModel for CoupledPlanarFinger {
    fn dof(&self) -> usize {
        2
    }

    // The constructor checks both ranges finite and ordered.
    fn joint_limits(&self) -> Vec<Option<Limits>> {
        [self.mcp_limits, self.pip_limits]
            .map(|(lo, hi)| Limits::same(lo, hi).ok())
            .to_vec()
    }
}

impl IkSolver for PlanarIk {
    type Model = CoupledPlanarFinger;
    type Target = Vector2<f64>;

    /// # Errors
    ///
    /// As [`CoupledPlanarFinger::solve`].
    /// Closed form: a fixed amount of work, so the deadline is not needed.
    fn solve_by(
        &self,
        finger: &CoupledPlanarFinger,
        target: &Vector2<f64>,
        _start: &[f64],
        _deadline: Deadline,
    ) -> Result<IkReport> {
        Ok(finger.solve(*target)?.into())
    }
}

/// The closed form's outcome as the one IK report: one iteration, one
/// attempt, no orientation.
impl From<PlanarIkReport> for IkReport {
    fn from(r: PlanarIkReport) -> Self {
        IkReport::closed_form(r.status, &r.q, r.position_error)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn both_driven_joints_have_the_finger_limits() {
        let f = crate::presets::telesar::finger();
        let limits = f.joint_limits();
        assert_eq!(limits[0].unwrap().electrical(), f.mcp_limits);
        assert_eq!(limits[1].unwrap().electrical(), f.pip_limits);
    }

    #[test]
    fn eq2_3_values() {
        let f = crate::presets::telesar::finger();
        let straight = f.fingertip([0.0, 0.0]).unwrap();
        assert_relative_eq!(straight, Vector2::new(0.100, 0.0), epsilon = 1e-15);
        // θ_mcp = 90°, θ_pip = 0: the finger points along y.
        assert_relative_eq!(
            f.fingertip([std::f64::consts::FRAC_PI_2, 0.0]).unwrap(),
            Vector2::new(0.0, 0.100),
            epsilon = 1e-15
        );
    }

    #[test]
    fn chain_matches_the_closed_form() {
        let f = crate::presets::telesar::finger();
        let chain = f.to_chain().unwrap();
        assert_eq!(chain.dof(), 2);
        let q = [0.7, 0.5];
        let tip = chain.fk(&q).unwrap().translation.vector;
        assert_relative_eq!(
            Vector2::new(tip.x, tip.y),
            f.fingertip(q).unwrap(),
            epsilon = 1e-15
        );
    }

    #[test]
    fn out_of_reach_gives_the_closest_point() {
        let f = crate::presets::telesar::finger();
        let r = f.solve(Vector2::new(0.5, 0.0)).unwrap();
        assert_eq!(r.status, IkStatus::Unreachable);
        assert_relative_eq!(r.position_error, 0.4, epsilon = 1e-9);
        assert!(matches!(
            f.solve(Vector2::new(f64::NAN, 0.0)),
            Err(Error::NonFinite { .. })
        ));
    }

    #[test]
    fn fingers_are_checked_when_built_and_loaded() {
        let t = crate::presets::telesar::finger();
        let [mcp, pip] = t.limits();
        assert_eq!(
            CoupledPlanarFinger::new(t.lengths(), t.coupling(), mcp, pip),
            Ok(t)
        );
        // Before, reversed limits loaded and then panicked in `clamp`.
        assert!(CoupledPlanarFinger::new(t.lengths(), 0.7, (1.0, 0.0), pip).is_err());
        assert!(CoupledPlanarFinger::new([0.0, 0.03, 0.025], 0.7, mcp, pip).is_err());
        assert!(CoupledPlanarFinger::new(t.lengths(), 1e308, mcp, pip).is_err());
        assert!(CoupledPlanarFinger::new(t.lengths(), 0.7, mcp, (-1e308, 1.0)).is_err());
        #[cfg(feature = "serde")]
        {
            let json = serde_json::to_string(&t).unwrap();
            assert_eq!(
                serde_json::from_str::<CoupledPlanarFinger>(&json).unwrap(),
                t
            );
            let reversed = json.replace("\"pip_limits\":[0.0,", "\"pip_limits\":[3.0,");
            assert_ne!(reversed, json);
            assert!(serde_json::from_str::<CoupledPlanarFinger>(&reversed).is_err());
        }
        assert!(t.fingertip([1e308, 1e308]).is_err());
        assert!(t.fingertip([f64::NAN, 0.0]).is_err());
    }

    proptest! {
        #[test]
        fn hostile_targets_give_finite_joints_within_limits(x in phalanx_testkit::hostile_f64(), y in phalanx_testkit::hostile_f64()) {
            let f = crate::presets::telesar::finger();
            if let Ok(r) = f.solve(Vector2::new(x, y)) {
                let [mcp, pip] = f.limits();
                prop_assert!(phalanx_testkit::within(r.q[0], mcp) && phalanx_testkit::within(r.q[1], pip));
                prop_assert!(r.position_error.is_finite());
            }
        }
        #[test]
        fn round_trip_within_limits(u in 0.0..1.0f64, v in 0.0..1.0f64) {
            let f = crate::presets::telesar::finger();
            let q = [
                f.mcp_limits.0 + u * (f.mcp_limits.1 - f.mcp_limits.0),
                f.pip_limits.0 + v * (f.pip_limits.1 - f.pip_limits.0),
            ];
            let r = f.solve(f.fingertip(q).unwrap()).unwrap();
            prop_assert_eq!(r.status, IkStatus::Converged);
            prop_assert!((f.fingertip(r.q).unwrap() - f.fingertip(q).unwrap()).norm() < 1e-9);
            prop_assert!(r.q[0] >= f.mcp_limits.0 && r.q[0] <= f.mcp_limits.1);
            prop_assert!(r.q[1] >= f.pip_limits.0 && r.q[1] <= f.pip_limits.1);
        }
    }
}
