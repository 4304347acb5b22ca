//! One interface for every inverse-kinematics solver: [`IkSolver`] with
//! its settings (tolerances included) inside the solver, one [`IkReport`]
//! and one [`IkStatus`], and [`Restarts`], which adds seeded random
//! restarts and a time budget to any solver.
//!
//! | solver | model | target | paper |
//! | --- | --- | --- | --- |
//! | [`crate::DlsIk`] | [`crate::SerialChain`] | [`crate::IkTarget`] | damped least squares |
//! | [`crate::QpIk`] | [`crate::SerialChain`] | [`crate::IkTarget`] | differential IK as a QP |
//! | [`crate::SoftIk`] | [`crate::SoftFinger`] | fingertip, m | Eq. (12)-(13) of the soft-hand paper |
//! | [`crate::planar::PlanarIk`] | [`crate::planar::CoupledPlanarFinger`] | tip `[x, y]`, m | Eq. (2)-(3) of the TELESAR V paper |

use crate::error::{Error, Result};
use phalanx_math::Limits;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::{Duration, Instant};

/// How an IK solve ended. Every status comes with the best joints found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum IkStatus {
    /// The tool is within the tolerances of the target.
    Converged,
    /// The iteration stopped at a point it cannot improve, farther than
    /// the tolerance: the target is off the reachable set (or outside the
    /// limits).
    Unreachable,
    /// The iteration budget ran out first.
    MaxIterations,
    /// The error was still falling, but too slowly to be worth more
    /// iterations (a solver's stall test): a start elsewhere is the better
    /// bet. Not a verdict on the target.
    Stalled,
    /// The time budget ran out first.
    MaxTime,
}

/// How long a single solve may run when the caller gives no deadline:
/// [`IkSolver::solve`] stops with [`IkStatus::MaxTime`] after it. Each
/// iteration of the phalanx solvers takes microseconds, so only a chain of
/// thousands of joints, or a budget of millions of iterations, meets it.
pub const DEFAULT_IK_TIME_BUDGET: Duration = Duration::from_secs(1);

/// Largest coordinate of a target any IK solver accepts, metres from the
/// model's base. Targets beyond are input errors, not unreachable points:
/// squared distances overflow `f64` from about 1e154 m, and the cap keeps
/// every residual far from that.
pub const MAX_TARGET_DISTANCE: f64 = 1e6;

/// Tolerances an IK solver accepts, metres or radians. Below 1e-12 no
/// step can be sure to meet one (the rounding of a hand's fingertip
/// position is about 1e-17 m, of a long chain's far larger), so a
/// reachable target would end "unreachable"; above 1e6 every target
/// converges at once.
pub const TOLERANCE_RANGE: (f64, f64) = (1e-12, 1e6);

/// `value` if it lies in [`TOLERANCE_RANGE`].
pub(crate) fn check_tolerance(name: &'static str, value: f64) -> Result<f64> {
    Ok(phalanx_math::check::in_range(
        name,
        value,
        TOLERANCE_RANGE,
        "must lie in TOLERANCE_RANGE (1e-12 to 1e6): below it no step can meet it",
    )?)
}

/// `point` (metres) if every coordinate is finite and within
/// ±[`MAX_TARGET_DISTANCE`].
pub(crate) fn check_target(point: &[f64]) -> Result<()> {
    phalanx_math::check::all_finite("target", point)?;
    for &x in point {
        phalanx_math::check::in_range(
            "target",
            x,
            (-MAX_TARGET_DISTANCE, MAX_TARGET_DISTANCE),
            "must lie within MAX_TARGET_DISTANCE (1e6 m)",
        )?;
    }
    Ok(())
}

/// The wall-clock time by which a solve must end; checked inside every
/// solver loop, down to each damping raise ([`crate::DlsIk`] reads the
/// clock once per 64 joint evaluations, a few microseconds on an arm).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Deadline(Option<Instant>);

impl Deadline {
    /// `budget` from now (no deadline if that is beyond what the clock
    /// can represent).
    pub fn after(budget: Duration) -> Self {
        Self(Instant::now().checked_add(budget))
    }

    /// No deadline: the solver's counts alone bound it.
    pub fn never() -> Self {
        Self(None)
    }

    /// The earlier of two deadlines.
    pub fn min(self, other: Self) -> Self {
        match (self.0, other.0) {
            (Some(a), Some(b)) => Self(Some(a.min(b))),
            (a, b) => Self(a.or(b)),
        }
    }

    /// Whether the deadline has passed.
    #[inline]
    pub fn passed(&self) -> bool {
        self.0.is_some_and(|d| Instant::now() >= d)
    }
}

/// A [`Deadline`] whose clock is read on one check in `stride`: a read
/// costs some 40 ns, a tenth of an arm's IK trial, and solvers check
/// before each trial.
pub(crate) struct SparseDeadline {
    deadline: Deadline,
    stride: usize,
    left: usize,
}

impl SparseDeadline {
    /// `deadline`, read on the first check and then every `stride` (at
    /// least 1).
    pub(crate) fn new(deadline: Deadline, stride: usize) -> Self {
        Self {
            deadline,
            stride: stride.max(1),
            left: 0,
        }
    }

    /// Whether the deadline had passed at the last read of the clock.
    #[inline]
    pub(crate) fn passed(&mut self) -> bool {
        if self.left > 0 {
            self.left -= 1;
            return false;
        }
        self.left = self.stride - 1;
        self.deadline.passed()
    }
}

/// The outcome of an IK solve.
#[derive(Debug, Clone, PartialEq)]
pub struct IkReport {
    /// How the solve ended.
    pub status: IkStatus,
    /// Joint values, within the limits.
    pub q: Vec<f64>,
    /// Position error at `q`, metres.
    pub position_error: f64,
    /// Orientation error at `q`, radians (0 for position targets).
    pub orientation_error: f64,
    /// Iterations over all attempts.
    pub iterations: usize,
    /// Attempts made (starts tried).
    pub attempts: usize,
}

impl IkReport {
    /// A closed form's outcome: one iteration, one attempt, no
    /// orientation.
    pub(crate) fn closed_form(status: IkStatus, q: &[f64], position_error: f64) -> Self {
        Self {
            status,
            q: q.to_vec(),
            position_error,
            orientation_error: 0.0,
            iterations: 1,
            attempts: 1,
        }
    }

    /// The report if all of its numbers are finite: the last step of the
    /// chain solvers, so that an `Ok` never carries NaN or infinity
    /// whatever the model's numbers.
    pub(crate) fn finite(self) -> Result<Self> {
        phalanx_math::check::all_finite("ik joints", &self.q)?;
        phalanx_math::check::all_finite("ik error", [self.position_error, self.orientation_error])?;
        Ok(self)
    }
}

/// What an IK solver moves: its joint count and the limits a random start
/// is drawn within.
pub trait IkModel {
    /// Number of independent joint values.
    fn dof(&self) -> usize;
    /// The limits of each joint value; `None` for an unlimited joint (a
    /// continuous revolute one), which a restart draws within ±π.
    fn joint_limits(&self) -> Vec<Option<Limits>>;

    /// Moves `q` by whole turns, on the joints where that changes no pose,
    /// to the equivalent nearest `near` within the limits; whether it
    /// moved anything. [`Restarts`] brings every answer near the caller's
    /// start this way. None by default.
    fn nearest_equivalent(&self, q: &mut [f64], near: &[f64]) -> bool {
        let _ = (q, near);
        false
    }
}

/// An inverse-kinematics solver: all its settings inside, one call.
pub trait IkSolver {
    /// What it solves for: a chain, a finger.
    type Model: IkModel + ?Sized;
    /// What the tool should reach.
    type Target;

    /// Solves from `start` (`model.dof()` joint values) within
    /// [`DEFAULT_IK_TIME_BUDGET`]. A solve that ran is `Ok` whatever its
    /// [`IkStatus`].
    ///
    /// # Errors
    ///
    /// Bad input only: a start of the wrong length, NaN targets or starts,
    /// invalid settings.
    fn solve(&self, model: &Self::Model, target: &Self::Target, start: &[f64]) -> Result<IkReport> {
        self.solve_by(
            model,
            target,
            start,
            Deadline::after(DEFAULT_IK_TIME_BUDGET),
        )
    }

    /// [`IkSolver::solve`] that ends by `deadline` with
    /// [`IkStatus::MaxTime`] and the best joints so far.
    ///
    /// # Errors
    ///
    /// As [`IkSolver::solve`].
    fn solve_by(
        &self,
        model: &Self::Model,
        target: &Self::Target,
        start: &[f64],
        deadline: Deadline,
    ) -> Result<IkReport>;

    /// How far a report is from done, to keep the best of several
    /// attempts: the squared errors, added.
    fn cost(&self, report: &IkReport) -> f64 {
        report.position_error.powi(2) + report.orientation_error.powi(2)
    }

    /// Yoshikawa's manipulability of `model` at `q` for this kind of
    /// target (the rows the target constrains), for
    /// [`Prefer::Manipulability`]; `None` where the solver has no Jacobian
    /// to offer.
    fn manipulability(&self, model: &Self::Model, target: &Self::Target, q: &[f64]) -> Option<f64> {
        let _ = (model, target, q);
        None
    }
}

/// Which solution [`Restarts`] returns when more than one start converges
/// (TRAC-IK's solve types).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Prefer {
    /// The first that converges: the fastest answer.
    #[default]
    First,
    /// Of all found within the budget, the nearest the start (the sum of
    /// squared joint differences): TRAC-IK's Distance.
    Closest,
    /// Of all found within the budget, the best conditioned (the largest
    /// manipulability, [`IkSolver::manipulability`]): TRAC-IK's Manip. A
    /// solver without one returns its first.
    Manipulability,
}

/// Any solver, tried again from seeded random starts until one converges,
/// the restarts are used up or the time budget runs out.
///
/// | setting | default | unit | meaning |
/// | --- | --- | --- | --- |
/// | `restarts` | 50 | | attempts from random starts after the first |
/// | `seed` | 0 | | seed of the random starts (reproducible) |
/// | `time_budget` | 5 | s | for the whole solve, every attempt included; ends with [`IkStatus::MaxTime`] |
/// | `prefer` | [`Prefer::First`] | | which converged solution to return |
///
/// Random starts are uniform within each joint's limits, cut to ±π. A
/// converged answer is moved by whole turns to the equivalent nearest the
/// caller's start where the model allows ([`IkModel::nearest_equivalent`]:
/// a continuous joint, or one limited to ±2π, comes back within half a
/// turn of it), and evaluated again there.
///
/// ```
/// use phalanx_kinematics::{presets::extra_fingers, DlsIk, IkSolver, IkStatus, IkTarget, Restarts};
/// let thumb = extra_fingers::robotic_thumb();
/// let goal = thumb.fk(&[0.4, -0.3, 0.8])?.translation.vector;
/// let r = Restarts::new(DlsIk::default()).solve(&thumb, &IkTarget::Position(goal), &[0.0; 3])?;
/// assert_eq!(r.status, IkStatus::Converged);
/// # Ok::<(), phalanx_kinematics::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Restarts<S> {
    solver: S,
    restarts: usize,
    seed: u64,
    time_budget: Duration,
    prefer: Prefer,
}

impl<S> Restarts<S> {
    /// `solver` with 50 restarts from seed 0 and a time budget of 5 s.
    pub fn new(solver: S) -> Self {
        Self {
            solver,
            restarts: 50,
            seed: 0,
            time_budget: Duration::from_secs(5),
            prefer: Prefer::First,
        }
    }

    /// The same returning the solution `prefer` picks. With
    /// [`Prefer::Closest`] and [`Prefer::Manipulability`] the restarts go
    /// on after the first converges, until they or the budget are spent.
    pub fn with_prefer(mut self, prefer: Prefer) -> Self {
        self.prefer = prefer;
        self
    }

    /// The same with `restarts` attempts after the first.
    pub fn with_restarts(mut self, restarts: usize) -> Self {
        self.restarts = restarts;
        self
    }

    /// The same with another seed for the random starts.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// The same with a wall-clock budget for the whole solve.
    pub fn with_time_budget(mut self, budget: Duration) -> Self {
        self.time_budget = budget;
        self
    }

    /// The wrapped solver.
    pub fn solver(&self) -> &S {
        &self.solver
    }
}

impl<S: IkSolver> IkSolver for Restarts<S> {
    type Model = S::Model;
    type Target = S::Target;

    /// Solves within the restarts' own time budget.
    fn solve(&self, model: &S::Model, target: &S::Target, start: &[f64]) -> Result<IkReport> {
        self.solve_by(model, target, start, Deadline::never())
    }

    fn solve_by(
        &self,
        model: &S::Model,
        target: &S::Target,
        start: &[f64],
        deadline: Deadline,
    ) -> Result<IkReport> {
        let deadline = deadline.min(Deadline::after(self.time_budget));
        let limits = model.joint_limits();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut q = start.to_vec();
        let mut best: Option<IkReport> = None;
        let (mut iterations, mut attempts) = (0, 0);
        let mut out_of_time = false;
        for attempt in 0..=self.restarts {
            if attempt > 0 {
                if deadline.passed() {
                    out_of_time = true;
                    break;
                }
                for (qi, limits) in q.iter_mut().zip(&limits) {
                    let pi = core::f64::consts::PI;
                    let (lo, hi) = limits.map_or((-pi, pi), |l| {
                        let (lo, hi) = l.electrical();
                        (lo.max(-pi), hi.min(pi))
                    });
                    *qi = if lo < hi {
                        rng.random_range(lo..hi)
                    } else {
                        lo
                    };
                }
            }
            let mut report = self.solver.solve_by(model, target, &q, deadline)?;
            if attempt > 0 && report.status == IkStatus::Converged {
                // Whole turns away from the caller's start, the same pose:
                // the solver evaluates it again from there, so that the
                // errors reported are those of the joints returned.
                let mut near = report.q.clone();
                if model.nearest_equivalent(&mut near, start) {
                    let again = self.solver.solve_by(model, target, &near, deadline)?;
                    if again.status == IkStatus::Converged {
                        report = IkReport {
                            iterations: report.iterations + again.iterations,
                            ..again
                        };
                    }
                }
            }
            out_of_time |= report.status == IkStatus::MaxTime;
            iterations += report.iterations;
            attempts += report.attempts;
            let converged = report.status == IkStatus::Converged;
            let better = match &best {
                None => true,
                Some(b) if b.status != IkStatus::Converged => {
                    converged || self.solver.cost(&report) < self.solver.cost(b)
                }
                Some(b) => {
                    converged
                        && self.score(model, target, start, &report)
                            > self.score(model, target, start, b)
                }
            };
            if better {
                best = Some(report);
            }
            if converged && self.prefer == Prefer::First {
                break;
            }
        }
        let mut best = best.ok_or(Error::InvalidParameter {
            name: "restarts",
            value: 0.0,
            reason: "no attempt ran",
        })?;
        if out_of_time && best.status != IkStatus::Converged {
            best.status = IkStatus::MaxTime;
        }
        best.iterations = iterations;
        best.attempts = attempts;
        Ok(best)
    }

    fn cost(&self, report: &IkReport) -> f64 {
        self.solver.cost(report)
    }

    fn manipulability(&self, model: &S::Model, target: &S::Target, q: &[f64]) -> Option<f64> {
        self.solver.manipulability(model, target, q)
    }
}

impl<S: IkSolver> Restarts<S> {
    /// How much `prefer` likes a converged report: higher is better.
    fn score(&self, model: &S::Model, target: &S::Target, start: &[f64], r: &IkReport) -> f64 {
        match self.prefer {
            Prefer::First => 0.0,
            Prefer::Closest => {
                -r.q.iter()
                    .zip(start)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
            }
            Prefer::Manipulability => self
                .solver
                .manipulability(model, target, &r.q)
                .unwrap_or(0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planar::PlanarIk;
    use crate::presets::{extra_fingers, soft_hand};
    use crate::{DlsIk, IkTarget, QpIk, SoftIk};

    /// Any solver, through the trait alone: from a start, to a target its
    /// own forward map made.
    fn round_trip<S: IkSolver>(
        solver: &S,
        model: &S::Model,
        target: &S::Target,
        start: &[f64],
    ) -> IkReport {
        let r = solver.solve(model, target, start).unwrap();
        assert_eq!(r.status, IkStatus::Converged, "{r:?}");
        assert_eq!(r.q.len(), model.dof());
        for (q, limits) in r.q.iter().zip(model.joint_limits()) {
            let (lo, hi) = limits.map_or((f64::NEG_INFINITY, f64::INFINITY), |l| l.electrical());
            assert!(*q >= lo - 1e-12 && *q <= hi + 1e-12);
        }
        r
    }

    #[test]
    fn every_solver_stops_at_its_deadline() {
        // An unreachable target and a huge iteration budget: only the clock
        // can stop these, and it must.
        let thumb = extra_fingers::robotic_thumb();
        let far = IkTarget::Position(phalanx_math::na::Vector3::new(5.0, 5.0, 5.0));
        let past = Deadline::after(Duration::ZERO);
        let dls = DlsIk::default().with_max_iterations(usize::MAX);
        let r = dls.solve_by(&thumb, &far, &[0.0; 3], past).unwrap();
        assert_eq!(r.status, IkStatus::MaxTime);
        let qp = QpIk::default().with_max_steps(usize::MAX);
        assert_eq!(
            qp.solve_by(&thumb, &far, &[0.0; 3], past).unwrap().status,
            IkStatus::MaxTime
        );
        let finger = soft_hand::finger();
        let soft = SoftIk::default().with_max_iterations(usize::MAX);
        let r = soft
            .solve_by(
                &finger,
                &phalanx_math::na::Vector3::new(0.0, 0.0, 0.5),
                &[0.0; 4],
                past,
            )
            .unwrap();
        assert_eq!(r.status, IkStatus::MaxTime);
        // Unbounded restarts end by the restarts' own budget.
        let began = Instant::now();
        let r = Restarts::new(DlsIk::default())
            .with_restarts(usize::MAX)
            .with_time_budget(Duration::from_millis(50))
            .solve(&thumb, &far, &[0.0; 3])
            .unwrap();
        assert_eq!(r.status, IkStatus::MaxTime);
        assert!(began.elapsed() < Duration::from_secs(5));
    }

    #[test]
    fn soft_ik_with_damping_above_its_cap_still_iterates() {
        // Before, an initial damping of 1e4 skipped the damping loop, so the
        // solver reported Unreachable without taking a step. Such a damping
        // is now refused, and the largest accepted one still converges.
        assert!(SoftIk::default().with_initial_damping(1e4).is_err());
        let f = soft_hand::finger();
        let target = f.fingertip(&f.constrained(1.0, 0.1).unwrap()).unwrap();
        let settings = SoftIk::default()
            .with_initial_damping(crate::soft::MAX_INITIAL_DAMPING)
            .unwrap();
        let r = f.solve_ik(&target, &settings).unwrap();
        assert_eq!(r.status, IkStatus::Converged);
        assert!(r.iterations > 0);
    }

    #[test]
    fn every_solver_answers_through_one_signature() {
        let thumb = extra_fingers::robotic_thumb();
        let goal = IkTarget::Position(thumb.fk(&[0.4, -0.3, 0.8]).unwrap().translation.vector);
        round_trip(&DlsIk::default(), &thumb, &goal, &[0.3, -0.2, 0.6]);
        round_trip(&QpIk::default(), &thumb, &goal, &[0.3, -0.2, 0.6]);
        round_trip(&Restarts::new(DlsIk::default()), &thumb, &goal, &[0.0; 3]);

        let finger = soft_hand::finger();
        let q = finger.constrained(1.0, 0.1).unwrap();
        let tip = finger.fingertip(&q).unwrap();
        let r = round_trip(
            &SoftIk::default(),
            &finger,
            &tip,
            &finger.constrained(0.8, 0.0).unwrap(),
        );
        assert!((finger.fingertip(&[r.q[0], r.q[1], r.q[2], r.q[3]]).unwrap() - tip).norm() < 1e-6);
        round_trip(&Restarts::new(SoftIk::default()), &finger, &tip, &[0.0; 4]);
        assert!(SoftIk::default().solve(&finger, &tip, &[0.0; 3]).is_err());

        let telesar = crate::presets::telesar::finger();
        let target = telesar.fingertip([0.4, 0.9]).unwrap();
        let r = round_trip(&PlanarIk, &telesar, &target, &[]);
        assert!((r.q[0] - 0.4).abs() < 1e-9 && (r.q[1] - 0.9).abs() < 1e-9);
    }

    #[test]
    fn restarts_are_seeded_and_reproducible() {
        let thumb = extra_fingers::robotic_thumb();
        let far = IkTarget::Position(phalanx_math::na::Vector3::new(0.0, 0.5, 0.0));
        let a = Restarts::new(DlsIk::default())
            .with_restarts(5)
            .with_seed(9);
        let (r1, r2) = (
            a.solve(&thumb, &far, &[0.0; 3]).unwrap(),
            a.solve(&thumb, &far, &[0.0; 3]).unwrap(),
        );
        assert_eq!(r1, r2);
        assert_eq!(r1.attempts, 6);
        assert_ne!(r1.status, IkStatus::Converged);
    }
}
