//! Jacobian inverse kinematics of the soft finger, Eq. (12)-(13) of
//! the soft-hand paper.
//!
//! The cable makes the flexion joints move together (`q_a = q_b = q_c`), so
//! the reachable fingertips form a surface with two coordinates: the
//! fingertip bending angle θ (the sum of the flexion angles) and the
//! abduction angle `q_d`. The solver iterates Eq. (12) on those two
//! coordinates, `Δx = J⁺ ΔP` with `J = J_P S` (S spreads θ over the flexion
//! joints), damped Levenberg–Marquardt style and kept inside the joint
//! limits, then maps the joints to motor angles with Eq. (13). A target off
//! the surface ends at the closest point the iteration reaches, with status
//! [`IkStatus::Unreachable`].

use super::{FlexionJoints, SoftFinger};
use crate::error::{Error, Result};
use crate::ik::{DEFAULT_IK_TIME_BUDGET, Deadline, IkModel, IkReport, IkSolver, IkStatus};
use phalanx_math::damped_least_squares;
use phalanx_math::na::{Matrix3x2, Vector2, Vector3};
use phalanx_math::{Limits, check};

/// Jacobian IK of the soft finger, Eq. (12)-(13) of the soft-hand paper: its settings,
/// for [`SoftFinger::solve_ik`] (grid-seeded) and, as an [`IkSolver`],
/// one damped solve from a start.
///
/// | setting | default | unit | meaning |
/// | --- | --- | --- | --- |
/// | `tolerance` | 1e-6 | m | converged when the fingertip is this close |
/// | `max_iterations` | 100 | | iteration budget |
/// | `initial_damping` | 1e-3 | m/rad | λ of the first damped step |
///
/// Settings are checked when they are set, and when loaded.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "SoftIkData"))]
pub struct SoftIk {
    tolerance: f64,
    max_iterations: usize,
    initial_damping: f64,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    SoftIk as SoftIkData {
        tolerance: f64,
        max_iterations: usize,
        initial_damping: f64,
    }
    load(d) => {
        Ok(Self::default()
            .with_tolerance(d.tolerance)?
            .with_initial_damping(d.initial_damping)?
            .with_max_iterations(d.max_iterations))
    };
}

impl Default for SoftIk {
    fn default() -> Self {
        Self {
            tolerance: 1e-6,
            max_iterations: 100,
            initial_damping: 1e-3,
        }
    }
}

impl SoftIk {
    /// Position tolerance, m.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless it lies in
    /// [`TOLERANCE_RANGE`](crate::TOLERANCE_RANGE).
    pub fn with_tolerance(mut self, tolerance: f64) -> Result<Self> {
        self.tolerance = crate::ik::check_tolerance("tolerance", tolerance)?;
        Ok(self)
    }

    /// Damping of the first step, m/rad.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless in (0, [`MAX_INITIAL_DAMPING`]]:
    /// a first step damped more is too short to tell progress from a stall.
    pub fn with_initial_damping(mut self, damping: f64) -> Result<Self> {
        self.initial_damping = check::in_range(
            "initial_damping",
            check::positive("initial_damping", damping)?,
            (0.0, MAX_INITIAL_DAMPING),
            "must be at most MAX_INITIAL_DAMPING (0.1 m/rad)",
        )?;
        Ok(self)
    }

    /// Iteration budget.
    pub fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// Position tolerance, m.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }
}

/// The outcome of a soft-finger IK solve: [`IkReport`]'s fields with the
/// joints as an array, and the motors and fingertip they give
/// (`IkReport::from` converts).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftIkReport {
    /// How the solve ended.
    pub status: IkStatus,
    /// Joint angles `[q_a, q_b, q_c, q_d]`, rad, within the limits.
    pub q: [f64; 4],
    /// Motor angles `[q_mb, q_ml]`, rad, from Eq. (13).
    pub motors: [f64; 2],
    /// Fingertip at `q`, metres.
    pub fingertip: Vector3<f64>,
    /// Distance from the fingertip to the target, metres.
    pub position_error: f64,
    /// Iterations used.
    pub iterations: usize,
}

/// The coarse grid of [`SoftFinger::solve_ik`]'s seeds: bending and
/// abduction samples across the limits.
const SEED_GRID: (usize, usize) = (12, 7);

/// How many of the nearest grid points are tried as starts.
const SEEDS_TRIED: usize = 3;

/// Largest initial damping [`SoftIk::with_initial_damping`] accepts, m/rad
/// (the default is 1e-3).
pub const MAX_INITIAL_DAMPING: f64 = 0.1;

/// Largest damping of a soft-finger step, m/rad: a step this damped moves
/// the joints by less than a thousandth of the residual, so no larger
/// damping can still help.
const MAX_DAMPING: f64 = 1e3;

/// Damping raises per iteration: from 1e-9 to [`MAX_DAMPING`] by factors
/// of 10 is 12 raises.
const MAX_DAMPING_RAISES: usize = 14;

impl SoftFinger {
    /// Solves for the joint and motor angles that put the fingertip at
    /// `target` (metres, finger frame).
    ///
    /// The fingertip surface folds back on itself at high bending, where
    /// two abduction angles put the tip within a fraction of a millimetre
    /// of each other, so a single start can settle in the wrong fold. The
    /// solver therefore evaluates a coarse 12 × 7 grid over the limits,
    /// starts from the three grid points nearest the target, and returns
    /// the first converged solve, or the closest one.
    ///
    /// ```
    /// use phalanx_kinematics::{presets::soft_hand, IkStatus, SoftIk};
    /// let f = soft_hand::finger();
    /// let target = f.fingertip(&f.constrained(1.4, 0.2)?)?;
    /// let r = f.solve_ik(&target, &SoftIk::default())?;
    /// assert_eq!(r.status, IkStatus::Converged);
    /// assert!(r.position_error < 1e-6);
    /// # Ok::<(), phalanx_kinematics::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite target,
    pub fn solve_ik(&self, target: &Vector3<f64>, settings: &SoftIk) -> Result<SoftIkReport> {
        self.check_ik_input(target)?;
        let (nb, na) = SEED_GRID;
        let mut nearest = [(f64::INFINITY, Vector2::zeros()); SEEDS_TRIED];
        for i in 0..nb {
            for k in 0..na {
                let x = Vector2::new(
                    self.max_bending * i as f64 / (nb - 1) as f64,
                    self.max_abduction * (2.0 * k as f64 / (na - 1) as f64 - 1.0),
                );
                let d = (target - self.tip(&self.joints(x.x, x.y))).norm();
                // Keep the SEEDS_TRIED nearest, sorted.
                if d < nearest[SEEDS_TRIED - 1].0 {
                    nearest[SEEDS_TRIED - 1] = (d, x);
                    nearest.sort_by(|a, b| a.0.total_cmp(&b.0));
                }
            }
        }
        let deadline = Deadline::after(DEFAULT_IK_TIME_BUDGET);
        let mut best = self.local_solve(target, nearest[0].1, settings, deadline)?;
        let mut iterations = best.iterations;
        for (_, start) in &nearest[1..] {
            if matches!(best.status, IkStatus::Converged | IkStatus::MaxTime) {
                break;
            }
            let report = self.local_solve(target, *start, settings, deadline)?;
            iterations += report.iterations;
            if report.status == IkStatus::Converged || report.position_error < best.position_error {
                best = report;
            }
        }
        best.iterations = iterations;
        Ok(best)
    }

    /// One damped solve from a given joint vector, for tracking a moving
    /// target from the previous solution. The start is reduced to the
    /// cable-constrained coordinates and clamped to the limits.
    ///
    /// # Errors
    ///
    /// As [`SoftFinger::solve_ik`], and [`Error::NonFinite`] for a NaN start.
    pub fn solve_ik_from(
        &self,
        target: &Vector3<f64>,
        start: &[f64; 4],
        settings: &SoftIk,
    ) -> Result<SoftIkReport> {
        check::all_finite("start", start)?;
        self.check_ik_input(target)?;
        let deadline = Deadline::after(DEFAULT_IK_TIME_BUDGET);
        self.local_solve(target, self.reduced(start), settings, deadline)
    }

    /// `[θ, q_d]` of a joint vector: the flexion summed, the abduction.
    fn reduced(&self, q: &[f64; 4]) -> Vector2<f64> {
        let bending = match self.flexion_joints {
            FlexionJoints::Three => q[0] + q[1] + q[2],
            FlexionJoints::Two => q[1] + q[2],
        };
        Vector2::new(bending, q[3])
    }

    fn check_ik_input(&self, target: &Vector3<f64>) -> Result<()> {
        crate::ik::check_target(target.as_slice())
    }

    /// Damped Gauss–Newton on `[θ, q_d]`, projected onto the limits.
    fn local_solve(
        &self,
        target: &Vector3<f64>,
        start: Vector2<f64>,
        settings: &SoftIk,
        deadline: Deadline,
    ) -> Result<SoftIkReport> {
        let share = 1.0 / self.flexion_joints.count() as f64;
        let q_of = |x: &Vector2<f64>| self.joints(x.x, x.y);
        let mut x = self.clamp_reduced(start);
        let mut q = q_of(&x);
        let mut tip = self.tip(&q);
        let mut error = (target - tip).norm();
        let mut lambda = settings.initial_damping;
        let mut status = IkStatus::MaxIterations;
        let mut iterations = 0;

        while iterations < settings.max_iterations {
            if error <= settings.tolerance {
                status = IkStatus::Converged;
                break;
            }
            if deadline.passed() {
                status = IkStatus::MaxTime;
                break;
            }
            iterations += 1;
            let jp = self.tip_and_jacobian(&q).1;
            // J = J_P S: θ spreads equally over the flexion joints.
            let j = Matrix3x2::from_columns(&[
                (jp.column(0) + jp.column(1) + jp.column(2)) * share,
                jp.column(3).into_owned(),
            ]);
            let residual = target - tip;
            let mut accepted = None;
            // Raise the damping until a step lowers the error: from at most
            // MAX_DAMPING by factors of 10, so the count bounds the loop
            // and the first raise always runs.
            lambda = lambda.min(MAX_DAMPING);
            for _ in 0..MAX_DAMPING_RAISES {
                let step = damped_least_squares(&j, &residual, lambda)?;
                let trial = self.clamp_reduced(x + step);
                let trial_q = q_of(&trial);
                let trial_tip = self.tip(&trial_q);
                let trial_error = (target - trial_tip).norm();
                if trial_error < error {
                    accepted = Some((trial, trial_q, trial_tip, trial_error));
                    lambda = (lambda * 0.1).max(1e-9);
                    break;
                }
                if lambda >= MAX_DAMPING {
                    break;
                }
                lambda = (lambda * 10.0).min(MAX_DAMPING);
            }
            // Stop when no step helps, or helps by less than a thousandth of
            // the tolerance: the closest point is found, and it is not the
            // target.
            let Some((trial, trial_q, trial_tip, trial_error)) = accepted else {
                status = IkStatus::Unreachable;
                break;
            };
            let gain = error - trial_error;
            (x, q, tip, error) = (trial, trial_q, trial_tip, trial_error);
            if gain <= 1e-3 * settings.tolerance {
                status = if error <= settings.tolerance {
                    IkStatus::Converged
                } else {
                    IkStatus::Unreachable
                };
                break;
            }
        }
        if error <= settings.tolerance {
            status = IkStatus::Converged;
        }
        Ok(SoftIkReport {
            status,
            q,
            motors: self.motors_of(&q),
            fingertip: tip,
            position_error: error,
            iterations,
        })
    }

    /// Clamps `[θ, q_d]` to the bending and abduction limits.
    fn clamp_reduced(&self, x: Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            x.x.clamp(0.0, self.max_bending),
            x.y.clamp(-self.max_abduction, self.max_abduction),
        )
    }
}

impl IkModel for SoftFinger {
    fn dof(&self) -> usize {
        4
    }

    /// Each flexion joint's share of the full bending, and ±the full
    /// abduction.
    fn joint_limits(&self) -> Vec<Option<Limits>> {
        let share = self.max_bending / self.flexion_joints.count() as f64;
        let first = match self.flexion_joints {
            FlexionJoints::Three => share,
            FlexionJoints::Two => 0.0,
        };
        [
            (0.0, first),
            (0.0, share),
            (0.0, share),
            (-self.max_abduction, self.max_abduction),
        ]
        .map(|(lo, hi)| Limits::same(lo, hi).ok())
        .to_vec()
    }
}

impl IkSolver for SoftIk {
    type Model = SoftFinger;
    type Target = Vector3<f64>;

    /// [`SoftFinger::solve_ik_from`] as an [`IkReport`].
    ///
    /// # Errors
    ///
    /// As [`SoftFinger::solve_ik_from`], and [`Error::LengthMismatch`] unless
    /// `start` has four values.
    fn solve_by(
        &self,
        finger: &SoftFinger,
        target: &Vector3<f64>,
        start: &[f64],
        deadline: Deadline,
    ) -> Result<IkReport> {
        let start: &[f64; 4] = start.try_into().map_err(|_| Error::LengthMismatch {
            what: "joint values",
            expected: 4,
            got: start.len(),
        })?;
        check::all_finite("start", start)?;
        finger.check_ik_input(target)?;
        let r = finger.local_solve(target, finger.reduced(start), self, deadline)?;
        Ok(r.into())
    }
}

/// The soft finger's outcome as the one IK report (the motors and the
/// fingertip left out): one attempt, no orientation.
impl From<SoftIkReport> for IkReport {
    fn from(r: SoftIkReport) -> Self {
        IkReport {
            status: r.status,
            q: r.q.to_vec(),
            position_error: r.position_error,
            orientation_error: 0.0,
            iterations: r.iterations,
            attempts: 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::soft_hand;
    use proptest::prelude::*;

    #[test]
    fn every_soft_joint_has_limits() {
        for f in [soft_hand::finger(), soft_hand::thumb()] {
            let limits = f.joint_limits();
            assert_eq!(limits.len(), 4);
            assert!(limits.iter().all(Option::is_some), "{limits:?}");
            let (lo, hi) = limits[3].unwrap().electrical();
            assert!(lo < 0.0 && hi > 0.0, "abduction spans both sides");
        }
    }

    #[test]
    fn unreachable_target_reports_closest_point() {
        let f = soft_hand::finger();
        // Far beyond the straight finger's reach.
        let target = Vector3::new(0.0, 0.0, 0.5);
        let r = f.solve_ik(&target, &SoftIk::default()).unwrap();
        assert_eq!(r.status, IkStatus::Unreachable);
        // The closest point is the straight finger, nudged a few microns
        // further out by the abduction offset of Eq. (4).
        let straight = 0.5 - 0.121;
        assert!(
            r.position_error <= straight && r.position_error > straight - 1e-4,
            "residual {}",
            r.position_error
        );
        assert!(r.q.iter().take(3).all(|&q| q.abs() < 1e-6));
    }

    #[test]
    fn rejects_bad_input() {
        let f = soft_hand::finger();
        let s = SoftIk::default();
        assert!(matches!(
            f.solve_ik(&Vector3::new(f64::NAN, 0.0, 0.1), &s),
            Err(Error::NonFinite { what: "target", .. })
        ));
        assert!(matches!(
            s.with_tolerance(0.0),
            Err(Error::InvalidParameter {
                name: "tolerance",
                ..
            })
        ));
        assert!(s.with_initial_damping(f64::NAN).is_err());
        assert!(matches!(
            s.with_tolerance(1e-200),
            Err(Error::InvalidParameter { value, .. }) if value == 1e-200
        ));
        assert!(s.with_tolerance(1e-12).is_ok());
    }

    proptest! {
        #[test]
        fn round_trip_on_reachable_targets(
            bend in 0.0..1.0f64, abd in -1.0..1.0f64, thumb in any::<bool>(),
        ) {
            let f = if thumb { soft_hand::thumb() } else { soft_hand::finger() };
            let q = f.constrained(bend * f.max_bending, abd * f.max_abduction).unwrap();
            let target = f.fingertip(&q).unwrap();
            let r = f.solve_ik(&target, &SoftIk::default()).unwrap();
            prop_assert_eq!(r.status, IkStatus::Converged);
            prop_assert!(r.position_error <= 1e-6);
            prop_assert!((f.fingertip(&r.q).unwrap() - target).norm() <= 1e-6);
            // Limits hold and the motors reproduce the joints.
            prop_assert!(r.q[3].abs() <= f.max_abduction + 1e-15);
            let back = f.joints_from_motors(&r.motors).unwrap();
            for (a, b) in back.iter().zip(&r.q) {
                prop_assert!((a - b).abs() < 1e-12);
            }
        }
    }
}
