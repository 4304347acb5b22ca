//! Damped least-squares (Levenberg–Marquardt) inverse kinematics of serial
//! chains, on the full pose or on position only, inside the electrical
//! joint limits; [`crate::Restarts`] adds random restarts.

use super::{Frame, SerialChain};
use crate::error::Result;
use crate::ik::{Deadline, IkModel, IkReport, IkSolver, IkStatus, Restarts, SparseDeadline};
use phalanx_math::Limits;
use phalanx_math::na::{Isometry3, Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::f64::consts::TAU;

/// Largest change of one joint in one step, rad or m.
pub(super) const MAX_STEP: f64 = 1.0;

/// Joint evaluations between two reads of the clock in [`DlsIk`].
const CLOCK_JOINTS: usize = 64;

/// Damping raises tried in one iteration.
const MAX_DAMPING_RAISES: usize = 64;

/// What the tool should reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkTarget {
    /// Position and orientation, metres.
    Pose(Isometry3<f64>),
    /// Position only, metres (3-DOF fingers).
    Position(Vector3<f64>),
}

impl IkTarget {
    /// Whether every number of the target is finite.
    pub(super) fn check(&self) -> Result<()> {
        match self {
            IkTarget::Position(p) => crate::ik::check_target(p.as_slice()),
            IkTarget::Pose(t) => {
                super::check_isometry("target", t)?;
                crate::ik::check_target(t.translation.vector.as_slice())
            }
        }
    }
}

impl SerialChain {
    /// `start` checked and clamped into `limits` (the chain's
    /// [`SerialChain::variable_limits`]): where every chain solver begins.
    pub(super) fn clamped_start(&self, start: &[f64], limits: &[(f64, f64)]) -> Result<Vec<f64>> {
        self.check_q(start)?;
        Ok(start
            .iter()
            .zip(limits)
            .map(|(v, l)| v.clamp(l.0, l.1))
            .collect())
    }
}

/// Levenberg–Marquardt IK with adaptive damping, one attempt from the
/// start; wrap it in [`crate::Restarts`] for random restarts and a time
/// budget.
///
/// | setting | default | unit | meaning |
/// | --- | --- | --- | --- |
/// | `position_tolerance` | 1e-6 | m | converged below this position error |
/// | `orientation_tolerance` | 1e-6 | rad | and below this rotation error (pose targets) |
/// | `max_iterations` | 60 | | iteration budget |
/// | `stall_window` | 0 (off) | iterations | give up ([`IkStatus::Stalled`]) when the squared error fell by less than half over this many iterations, far from the target |
///
/// Each step solves `(JᵀJ + μ I) Δq = Jᵀ e` with orientation rows weighted
/// by `position_tolerance / orientation_tolerance`, so that both
/// tolerances weigh the same; `μ` starts at a tenth of the largest
/// diagonal entry of `JᵀJ`, falls after a step that lowers the error and
/// rises until one does. Steps are clamped to the electrical limits.
/// Settings are checked when they are set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DlsIk {
    position_tolerance: f64,
    orientation_tolerance: f64,
    max_iterations: usize,
    stall_window: usize,
}

impl Default for DlsIk {
    fn default() -> Self {
        Self {
            position_tolerance: 1e-6,
            orientation_tolerance: 1e-6,
            max_iterations: 60,
            stall_window: 0,
        }
    }
}

/// Longest stall window [`DlsIk::with_stall_window`] accepts.
pub const MAX_STALL_WINDOW: usize = 16;

/// How far from the target, in tolerances, the stall test still applies:
/// nearer, the iteration converges fast and is left to finish.
const STALL_FAR: f64 = 100.0;

/// Errors of one evaluation: weighted residual and its parts.
struct Residual {
    e: [f64; 6],
    position: f64,
    orientation: f64,
}

impl Residual {
    fn cost(&self) -> f64 {
        self.e.iter().map(|v| v * v).sum()
    }
}

/// A target as the iteration compares with FK's frames: the position,
/// and for a pose the rotation's columns.
struct Goal {
    position: [f64; 3],
    rotation: Option<[[f64; 3]; 3]>,
}

impl Goal {
    fn of(target: &IkTarget) -> Self {
        match target {
            IkTarget::Position(p) => Self {
                position: (*p).into(),
                rotation: None,
            },
            IkTarget::Pose(t) => {
                let m = t.rotation.to_rotation_matrix().into_inner();
                Self {
                    position: t.translation.vector.into(),
                    rotation: Some([0, 1, 2].map(|c| m.column(c).into())),
                }
            }
        }
    }
}

/// The rotation vector (axis times angle, rad) that turns the frame with
/// columns `r` onto the one with columns `g`, both in the base frame:
/// the log of `E = G Rᵀ`. Its skew part is `Σ r_c × g_c` and its trace
/// `Σ g_c · r_c`, so it needs neither E nor a quaternion.
fn rotation_vector(g: &[[f64; 3]; 3], r: &[[f64; 3]; 3]) -> [f64; 3] {
    let mut s = [0.0; 3];
    let mut trace = 0.0;
    for (g, r) in g.iter().zip(r) {
        s[0] += r[1] * g[2] - r[2] * g[1];
        s[1] += r[2] * g[0] - r[0] * g[2];
        s[2] += r[0] * g[1] - r[1] * g[0];
        trace += g[0] * r[0] + g[1] * r[1] + g[2] * r[2];
    }
    // s = 2 sin θ · axis, trace = 1 + 2 cos θ.
    let sine2 = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    let cosine2 = trace - 1.0;
    if cosine2 > -1.9 {
        // Below about 160°, the skew part gives the axis to full precision.
        let angle = sine2.atan2(cosine2);
        let k = if sine2 > 0.0 { angle / sine2 } else { 0.5 };
        return s.map(|v| k * v);
    }
    // Near a half turn the skew part vanishes: take the axis from the
    // whole matrix.
    let mut e = Matrix3::zeros();
    for (g, r) in g.iter().zip(r) {
        e += Vector3::from(*g) * Vector3::from(*r).transpose();
    }
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(e))
        .scaled_axis()
        .into()
}

impl DlsIk {
    /// Converged below `position` (m) and, for pose targets, `orientation`
    /// (rad).
    ///
    /// # Errors
    ///
    /// [`crate::Error::InvalidParameter`] unless both lie in
    /// [`TOLERANCE_RANGE`](crate::TOLERANCE_RANGE).
    pub fn with_tolerances(mut self, position: f64, orientation: f64) -> Result<Self> {
        self.position_tolerance = crate::ik::check_tolerance("position_tolerance", position)?;
        self.orientation_tolerance =
            crate::ik::check_tolerance("orientation_tolerance", orientation)?;
        Ok(self)
    }

    /// Iteration budget.
    pub fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// Gives up on an attempt ([`IkStatus::Stalled`]) when its squared
    /// error fell by less than half over the last `window` iterations
    /// (from iteration `2 · window` on) while still more than a hundred
    /// tolerances from the target; 0 turns
    /// the test off. Under [`crate::Restarts`], a stalled attempt makes way
    /// for a fresh start instead of spending its iterations stuck (most
    /// often at joint limits).
    ///
    /// # Errors
    ///
    /// [`crate::Error::InvalidParameter`] for a window over
    /// [`MAX_STALL_WINDOW`].
    pub fn with_stall_window(mut self, window: usize) -> Result<Self> {
        if window > MAX_STALL_WINDOW {
            return Err(crate::Error::InvalidParameter {
                name: "stall_window",
                value: window as f64,
                reason: "must be at most MAX_STALL_WINDOW (16) iterations",
            });
        }
        self.stall_window = window;
        Ok(self)
    }

    /// Whether the attempt has stalled by [`DlsIk::with_stall_window`] at
    /// `iteration`, given the costs of the iterations before in `recent`
    /// (a ring, which it updates).
    fn stalled(
        &self,
        r: &Residual,
        iteration: usize,
        recent: &mut [f64; MAX_STALL_WINDOW],
    ) -> bool {
        let window = self.stall_window;
        if window == 0 {
            return false;
        }
        let slot = &mut recent[iteration % window];
        // The cost `window` iterations ago, replaced by the current one;
        // the test starts after a first window to get going.
        let before = std::mem::replace(slot, r.cost());
        let far = r.position > STALL_FAR * self.position_tolerance
            || r.orientation > STALL_FAR * self.orientation_tolerance;
        far && iteration >= 2 * window && r.cost() > 0.5 * before
    }

    /// `(position, orientation)` tolerances, m and rad.
    pub fn tolerances(&self) -> (f64, f64) {
        (self.position_tolerance, self.orientation_tolerance)
    }

    /// Iteration budget.
    pub fn max_iterations(&self) -> usize {
        self.max_iterations
    }

    fn residual(&self, goal: &Goal, (r, p): &Frame) -> Residual {
        let d = [0, 1, 2].map(|k| goal.position[k] - p[k]);
        let position = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        match &goal.rotation {
            None => Residual {
                e: [d[0], d[1], d[2], 0.0, 0.0, 0.0],
                position,
                orientation: 0.0,
            },
            Some(g) => {
                let v = rotation_vector(g, r);
                let w = self.weight();
                Residual {
                    e: [d[0], d[1], d[2], w * v[0], w * v[1], w * v[2]],
                    position,
                    orientation: (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
                }
            }
        }
    }

    fn converged(&self, r: &Residual) -> bool {
        r.position <= self.position_tolerance && r.orientation <= self.orientation_tolerance
    }

    /// The orientation rows' weight: both tolerances weigh the same.
    fn weight(&self) -> f64 {
        self.position_tolerance / self.orientation_tolerance
    }

    /// One damped attempt from `q` (checked, within `limits`), which it
    /// updates in place; returns the residual there, the iterations used,
    /// and how it ended.
    fn attempt(
        &self,
        chain: &SerialChain,
        target: &IkTarget,
        q: &mut [f64],
        limits: &[(f64, f64)],
        deadline: Deadline,
    ) -> (Residual, usize, IkStatus) {
        let goal = Goal::of(target);
        match goal.rotation {
            Some(_) => self.descend::<6>(chain, &goal, q, limits, deadline),
            None => self.descend::<3>(chain, &goal, q, limits, deadline),
        }
    }

    /// [`DlsIk::attempt`] on the first `R` rows of the residual (6 for a
    /// pose, 3 for a position).
    ///
    /// Each step solves the damped system in its dual form,
    /// `Δq = Jᵀ (J Jᵀ + μ I)⁻¹ e`, which equals `(JᵀJ + μ I)⁻¹ Jᵀ e`
    /// but is `R × R` for any number of joints.
    fn descend<const R: usize>(
        &self,
        chain: &SerialChain,
        goal: &Goal,
        q: &mut [f64],
        limits: &[(f64, f64)],
        deadline: Deadline,
    ) -> (Residual, usize, IkStatus) {
        let mut work = Scratch::new(q.len());
        let work = &mut work;
        // The Jacobian's rows weighted as the residual's.
        let w = self.weight();
        let row_weight = [1.0, 1.0, 1.0, w, w, w];
        let mut residual = self.residual(goal, &chain.jacobian_columns(q, &mut work.jacobian));
        // The clock is read about once per CLOCK_JOINTS joints evaluated
        // (a few µs): every trial on a long chain, every ninth on an arm.
        let mut deadline = SparseDeadline::new(deadline, CLOCK_JOINTS / q.len().max(1));
        let mut mu = 0.0;
        // The costs of the last `stall_window` iterations, oldest next.
        let mut recent = [f64::INFINITY; MAX_STALL_WINDOW];
        for iteration in 0..self.max_iterations {
            if self.converged(&residual) {
                return (residual, iteration, IkStatus::Converged);
            }
            if self.stalled(&residual, iteration, &mut recent) {
                return (residual, iteration, IkStatus::Stalled);
            }
            if deadline.passed() {
                return (residual, iteration, IkStatus::MaxTime);
            }
            let e = &residual.e;
            // The weighted columns, the gradient Jᵀe and the largest
            // diagonal entry of JᵀJ.
            let mut scale = 1e-12f64;
            for a in 0..q.len() {
                let c = &work.jacobian[a];
                let c: [f64; R] = std::array::from_fn(|k| row_weight[k] * c[k]);
                let g: f64 = (0..R).map(|k| c[k] * e[k]).sum();
                scale = scale.max((0..R).map(|k| c[k] * c[k]).sum());
                // Joints at a limit that the descent direction pushes
                // further out are held for this step, so the others can
                // still move (clamping their step instead stalls the
                // iteration at the bound). A held joint's column is left
                // out of J Jᵀ and its step is zero.
                work.held[a] = (q[a] >= limits[a].1 && g > 0.0) || (q[a] <= limits[a].0 && g < 0.0);
                work.columns[a][..R].copy_from_slice(&c);
            }
            let mut normal = [[0.0; R]; R];
            for (c, _) in work.columns.iter().zip(&work.held).filter(|(_, h)| !**h) {
                for (r, row) in normal.iter_mut().enumerate() {
                    for (k, v) in row[..=r].iter_mut().enumerate() {
                        *v += c[r] * c[k];
                    }
                }
            }
            // Damping is kept relative to the scale of JᵀJ, so that a run of
            // good steps cannot leave it too small to recover from.
            // A tenth at first: from a thousandth, TRAC-IK's protocol took
            // a fifth more instructions (more steps rejected).
            mu = if mu == 0.0 {
                0.1 * scale
            } else {
                mu.max(1e-12 * scale)
            };
            let mut accepted = false;
            // At most a few dozen raises for finite values; the count
            // bounds the loop when the scale is not.
            for _ in 0..MAX_DAMPING_RAISES {
                let ceiling = 1e8 * scale;
                if mu.is_nan() || ceiling.is_nan() || mu > ceiling {
                    break;
                }
                if deadline.passed() {
                    return (residual, iteration + 1, IkStatus::MaxTime);
                }
                let mut factor = normal;
                for (r, row) in factor.iter_mut().enumerate() {
                    row[r] += mu;
                }
                let mut y: [f64; R] = std::array::from_fn(|k| e[k]);
                // The lower triangle is all it reads.
                if phalanx_math::cholesky_solve_fixed(&mut factor, &mut y).is_err() {
                    mu = (mu * 4.0).max(1e-9 * scale);
                    continue;
                }
                for ((step, c), held) in work.step.iter_mut().zip(&work.columns).zip(&work.held) {
                    *step = if *held {
                        0.0
                    } else {
                        (0..R).map(|k| c[k] * y[k]).sum()
                    };
                }
                // A trust region: steps of more than MAX_STEP rad (or m) in
                // any joint are shortened, so that the linear model is not
                // trusted far from where it was made.
                let largest = work.step.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let shrink = if largest > MAX_STEP {
                    MAX_STEP / largest
                } else {
                    1.0
                };
                for (a, trial) in work.trial.iter_mut().enumerate() {
                    *trial = (q[a] + shrink * work.step[a]).clamp(limits[a].0, limits[a].1);
                }
                let frame = chain.jacobian_columns(&work.trial, &mut work.jacobian);
                let trial = self.residual(goal, &frame);
                if trial.cost() < residual.cost() {
                    q.copy_from_slice(&work.trial);
                    residual = trial;
                    mu /= 3.0;
                    accepted = true;
                    break;
                }
                mu = (mu * 4.0).max(1e-9 * scale);
            }
            if !accepted {
                return (residual, iteration + 1, IkStatus::Unreachable);
            }
        }
        let status = if self.converged(&residual) {
            IkStatus::Converged
        } else {
            IkStatus::MaxIterations
        };
        (residual, self.max_iterations, status)
    }
}

impl IkModel for SerialChain {
    fn dof(&self) -> usize {
        SerialChain::dof(self)
    }

    fn joint_limits(&self) -> Vec<Option<Limits>> {
        self.variable_joint_limits()
    }

    /// The revolute joints that turn freely (unlimited, or limited to a
    /// turn or more, and followed by no mimic joint), each to within half
    /// a turn of `near` where the limits allow, else to the nearest
    /// equivalent inside them.
    fn nearest_equivalent(&self, q: &mut [f64], near: &[f64]) -> bool {
        self.turns_freely() && self.bring_near(q, near, &self.variable_limits())
    }
}

impl SerialChain {
    /// Whether any joint turns freely ([`SerialChain::variable_turns`]).
    fn turns_freely(&self) -> bool {
        self.variable_turns().contains(&true)
    }

    /// [`IkModel::nearest_equivalent`] within `limits`, the chain's
    /// [`SerialChain::variable_limits`].
    fn bring_near(&self, q: &mut [f64], near: &[f64], limits: &[(f64, f64)]) -> bool {
        let mut moved = false;
        for (((v, s), &(lo, hi)), _) in q
            .iter_mut()
            .zip(near)
            .zip(limits)
            .zip(self.variable_turns())
            .filter(|(_, t)| **t)
        {
            let before = *v;
            let mut w = *v - TAU * ((*v - s) / TAU).round();
            // A range of a turn or more holds an equivalent of every angle.
            if w > hi {
                w -= TAU * ((w - hi) / TAU).ceil();
            }
            if w < lo {
                w += TAU * ((lo - w) / TAU).ceil();
            }
            *v = w.clamp(lo, hi);
            moved |= *v != before;
        }
        moved
    }
}

/// Iterations of one attempt at most in [`Restarts::arm`]. With
/// [`ARM_STALL_WINDOW`] ending the attempts that are stuck, the cap
/// matters little: on 10 000 targets an arm, 40 against 20 took the 99th
/// percentile from 116 to 112 µs (Panda), 73 to 72 µs (UR5) and 59 to
/// 56 µs (xArm7).
pub const ARM_ATTEMPT_ITERATIONS: usize = 40;

/// The stall window of [`Restarts::arm`]'s attempts: one whose squared
/// error fell by less than half over three iterations, far from the
/// target, is most often held at joint limits. Giving it up took the 99th
/// percentile of solve times on TRAC-IK's protocol (2 000 targets an
/// arm, one sitting) from 175 to 108 µs (Panda), 120 to 72 µs (UR5) and
/// 69 to 50 µs (xArm7), at the same success.
pub const ARM_STALL_WINDOW: usize = 3;

/// Attempts at most in [`Restarts::arm`], so that the loop ends by a
/// count as well as by the budget.
pub const ARM_ATTEMPTS: usize = 10_000;

impl Restarts<DlsIk> {
    /// IK for arms on TRAC-IK's terms: the tool within `tolerance` of the
    /// target in metres and in radians, damped least-squares attempts of
    /// [`ARM_ATTEMPT_ITERATIONS`] each that give up when they stall
    /// ([`ARM_STALL_WINDOW`]), restarted from seeded random starts until
    /// one converges, [`ARM_ATTEMPTS`] have run or `budget` is spent
    /// ([`crate::IkStatus::MaxTime`]).
    ///
    /// ```
    /// use phalanx_kinematics::{presets::arms, IkSolver, IkStatus, IkTarget, Restarts};
    /// use std::time::Duration;
    /// let ur5 = arms::ur5();
    /// let goal = ur5.fk(&[0.4, -1.0, 1.2, -0.5, 1.1, 0.3])?;
    /// let ik = Restarts::arm(1e-5, Duration::from_millis(5))?;
    /// let r = ik.solve(&ur5, &IkTarget::Pose(goal), &[0.0; 6])?;
    /// assert_eq!(r.status, IkStatus::Converged);
    /// assert!(r.position_error <= 1e-5 && r.orientation_error <= 1e-5);
    /// # Ok::<(), phalanx_kinematics::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`crate::Error::InvalidParameter`] for a tolerance outside
    /// [`TOLERANCE_RANGE`](crate::TOLERANCE_RANGE).
    pub fn arm(tolerance: f64, budget: std::time::Duration) -> Result<Self> {
        let attempt = DlsIk::default()
            .with_tolerances(tolerance, tolerance)?
            .with_max_iterations(ARM_ATTEMPT_ITERATIONS)
            .with_stall_window(ARM_STALL_WINDOW)?;
        Ok(Restarts::new(attempt)
            .with_restarts(ARM_ATTEMPTS - 1)
            .with_time_budget(budget))
    }
}

impl IkSolver for DlsIk {
    type Model = SerialChain;
    type Target = IkTarget;

    /// One attempt from `start` (clamped to the limits).
    ///
    /// ```
    /// use phalanx_kinematics::{presets::extra_fingers, DlsIk, IkSolver, IkStatus, IkTarget};
    /// let finger = extra_fingers::robotic_thumb();
    /// let goal = finger.fk(&[0.4, -0.3, 0.8])?.translation.vector;
    /// let r = DlsIk::default().solve(&finger, &IkTarget::Position(goal), &[0.3, -0.2, 0.6])?;
    /// assert_eq!(r.status, IkStatus::Converged);
    /// assert!(r.position_error <= 1e-6);
    /// # Ok::<(), phalanx_kinematics::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`crate::Error::LengthMismatch`] for a start of the wrong length,
    /// [`crate::Error::NonFinite`] for a NaN target or start.
    fn solve_by(
        &self,
        chain: &SerialChain,
        target: &IkTarget,
        start: &[f64],
        deadline: Deadline,
    ) -> Result<IkReport> {
        let limits = chain.variable_limits();
        let mut q = chain.clamped_start(start, &limits)?;
        target.check()?;
        // The start, to bring the answer near, when a joint turns freely.
        let seed = chain.turns_freely().then(|| q.clone());
        let (mut r, iterations, mut status) =
            self.attempt(chain, target, &mut q, &limits, deadline);
        if let Some(seed) = &seed
            && chain.bring_near(&mut q, seed, &limits)
        {
            // The same pose but for rounding: its errors, measured again.
            r = self.residual(&Goal::of(target), &chain.walk(&q, |_, _, _| {}));
            if status == IkStatus::Converged && !self.converged(&r) {
                status = IkStatus::MaxIterations;
            }
        }
        IkReport {
            status,
            q,
            position_error: r.position,
            orientation_error: r.orientation,
            iterations,
            attempts: 1,
        }
        .finite()
    }

    /// The weighted squared residual the iteration minimises.
    fn cost(&self, report: &IkReport) -> f64 {
        let w = self.weight();
        report.position_error.powi(2) + (w * report.orientation_error).powi(2)
    }

    /// Of the position Jacobian for a position target, of the whole
    /// Jacobian for a pose.
    fn manipulability(&self, chain: &SerialChain, target: &IkTarget, q: &[f64]) -> Option<f64> {
        let w = match target {
            IkTarget::Position(_) => {
                phalanx_math::manipulability(&chain.position_jacobian(q).ok()?)
            }
            IkTarget::Pose(_) => phalanx_math::manipulability(&chain.jacobian(q).ok()?),
        };
        w.ok()
    }
}

/// Buffers of one attempt, so that iterations allocate nothing.
struct Scratch {
    /// J's columns at the last point evaluated.
    jacobian: Vec<[f64; 6]>,
    /// The same, weighted as the residual's rows.
    columns: Vec<[f64; 6]>,
    step: Vec<f64>,
    trial: Vec<f64>,
    held: Vec<bool>,
}

impl Scratch {
    fn new(n: usize) -> Self {
        Self {
            jacobian: vec![[0.0; 6]; n],
            columns: vec![[0.0; 6]; n],
            step: vec![0.0; n],
            trial: vec![0.0; n],
            held: vec![false; n],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::{arms, extra_fingers};
    use crate::{Error, Restarts};
    use proptest::prelude::*;
    use std::time::Duration;

    #[test]
    fn unreachable_target_reports_best_residual() {
        let finger = extra_fingers::robotic_thumb();
        let far = IkTarget::Position(Vector3::new(1.0, 0.0, 0.0));
        let ik = Restarts::new(DlsIk::default()).with_restarts(3);
        let r = ik.solve(&finger, &far, &[0.0; 3]).unwrap();
        assert_eq!(r.status, IkStatus::Unreachable);
        // Straight out is 0.216 m from the base: the best residual is ~0.784 m.
        assert!(
            (r.position_error - 0.784).abs() < 1e-3,
            "{}",
            r.position_error
        );
        assert_eq!(r.attempts, 4);
        // The iterations of every attempt add up: each ran at least one.
        assert!(r.iterations >= r.attempts, "{r:?}");
        // No time left after the first attempt: a timeout, not a verdict.
        let hurried = ik.with_time_budget(Duration::ZERO);
        let r = hurried.solve(&finger, &far, &[0.0; 3]).unwrap();
        assert_eq!((r.status, r.attempts), (IkStatus::MaxTime, 1));
        // Too few iterations to get there: the budget, not the target.
        let near = IkTarget::Position(finger.fk(&[0.4, -0.3, 0.8]).unwrap().translation.vector);
        let short = DlsIk::default().with_max_iterations(1);
        let r = short.solve(&finger, &near, &[0.0; 3]).unwrap();
        assert_eq!(r.status, IkStatus::MaxIterations);
    }

    /// Joints held at a limit only when the step would push them out: from
    /// starts with joints on their limits, a single attempt still reaches
    /// targets that need those joints to come back in.
    #[test]
    fn joints_on_a_limit_leave_it_when_the_target_needs_it() {
        let finger = extra_fingers::robotic_finger();
        let h = std::f64::consts::FRAC_PI_2;
        let cases = [
            ([0.0, h, 0.0], [0.2, 0.9, 0.4]),
            ([-h, -h, h], [0.3, -0.5, 0.8]),
            ([h, h, -h], [-0.4, 1.2, -0.9]),
        ];
        for (start, truth) in cases {
            let goal = finger.fk(&truth).unwrap().translation.vector;
            let r = DlsIk::default()
                .solve(&finger, &IkTarget::Position(goal), &start)
                .unwrap();
            assert_eq!(r.status, IkStatus::Converged, "{start:?}: {r:?}");
        }
    }

    /// A target only reachable past two stops: holding those joints there
    /// lets the third find the best point within the limits (0.0608 m
    /// off), and the attempt ends there. Clamping their steps instead
    /// crept for all 200 iterations and stopped 0.112 m off.
    #[test]
    fn joints_pushed_onto_their_stops_are_held_there() {
        let finger = extra_fingers::robotic_finger();
        // The upper stops, then the mirror image onto the lower ones.
        for sign in [1.0, -1.0] {
            let goal = finger.fk(&[-0.3 * sign, sign, 2.4 * sign]).unwrap();
            let start = [0.2 * sign, 0.3 * sign, 0.3 * sign];
            let r = DlsIk::default()
                .with_max_iterations(200)
                .solve(
                    &finger,
                    &IkTarget::Position(goal.translation.vector),
                    &start,
                )
                .unwrap();
            assert_eq!(r.status, IkStatus::Unreachable, "{r:?}");
            assert!(r.iterations < 60, "{r:?}");
            assert!(r.position_error < 0.061, "{r:?}");
            let h = sign * std::f64::consts::FRAC_PI_2;
            assert_eq!((r.q[1], r.q[2]), (h, h));
        }
    }

    /// The UR5 of the test data's URDF, base to tool.
    fn real_ur5() -> SerialChain {
        let urdf = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/arms/ur5/ur5_robot.urdf"
        );
        SerialChain::from_urdf_file(urdf, "base_link", "tool0").unwrap()
    }

    /// The real UR5 at its mid-limit pose is stretched out, where `J Jᵀ`
    /// is singular: only the damping makes the first step solvable, and
    /// one attempt still reaches a pose across the workspace.
    #[test]
    fn one_attempt_leaves_a_singular_start() {
        let ur5 = real_ur5();
        let start = [0.0; 6];
        let j = ur5.jacobian(&start).unwrap();
        let jjt = &j * j.transpose();
        assert!(jjt.determinant().abs() < 1e-12, "{}", jjt.determinant());
        let goal = IkTarget::Pose(ur5.fk(&[0.7, -1.1, 1.3, -0.6, 0.9, 0.4]).unwrap());
        let r = DlsIk::default().solve(&ur5, &goal, &start).unwrap();
        assert_eq!(r.status, IkStatus::Converged, "{r:?}");
    }

    /// The real UR5's joints turn ±2π (the elbow ±π): every one may move
    /// by whole turns, and answers come back within half a turn of the
    /// start, at the same pose. A continuous joint that a mimic follows
    /// stays where it is, since its follower would move.
    #[test]
    fn answers_on_joints_that_turn_freely_come_back_near_the_start() {
        let ur5 = real_ur5();
        assert_eq!(ur5.variable_turns(), &[true; 6]);
        let start = [-1.0, 0.5, 3.0, -2.0, 0.0, 3.0];
        let mut q = [5.0, 0.3, -3.0, 4.0, -6.2, -0.2];
        let pose = ur5.fk(&q).unwrap();
        assert!(ur5.nearest_equivalent(&mut q, &start));
        let tau = std::f64::consts::TAU;
        // The elbow's −3.0 + 2π = 3.28 is past its π: it stays at −3.0.
        let want = [5.0 - tau, 0.3, -3.0, 4.0 - tau, -6.2 + tau, -0.2 + tau];
        for (got, want) in q.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{q:?}");
        }
        let moved = ur5.fk(&q).unwrap();
        assert!((moved.translation.vector - pose.translation.vector).norm() < 1e-12);
        assert!((moved.rotation.inverse() * pose.rotation).angle() < 1e-12);
        // Restarts from random starts end near the caller's start.
        let ik = Restarts::arm(1e-6, Duration::from_secs(1)).unwrap();
        let mut rng = phalanx_math::SplitMix64::new(4);
        for _ in 0..20 {
            let truth: Vec<f64> = (0..6).map(|_| 12.0 * rng.uniform() - 6.0).collect();
            let goal = IkTarget::Pose(ur5.fk(&truth).unwrap());
            let r = ik.solve(&ur5, &goal, &start).unwrap();
            assert_eq!(r.status, IkStatus::Converged, "{r:?}");
            for (i, (v, s)) in r.q.iter().zip(&start).enumerate() {
                let room = if i == 2 {
                    2.0 * tau
                } else {
                    std::f64::consts::PI + 1e-9
                };
                assert!((v - s).abs() <= room, "{:?}", r.q);
            }
        }
        let coupled = SerialChain::from_urdf_str(
            r#"<robot name="c"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
            <joint name="lead" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>
            <joint name="follow" type="continuous"><parent link="b"/><child link="c"/><origin xyz="0.1 0 0"/>
              <axis xyz="0 0 1"/><mimic joint="lead" multiplier="0.7"/></joint>
            <joint name="free" type="continuous"><parent link="c"/><child link="d"/><origin xyz="0.1 0 0"/>
              <axis xyz="0 0 1"/></joint></robot>"#,
            "a",
            "d",
        )
        .unwrap();
        assert_eq!(coupled.variable_turns(), &[false, true]);
        let mut q = [7.0, 7.0];
        assert!(coupled.nearest_equivalent(&mut q, &[0.0, 0.0]));
        assert_eq!(q[0], 7.0);
        assert!((q[1] - (7.0 - tau)).abs() < 1e-12);
    }

    /// The rotation vector from the columns is nalgebra's log of G Rᵀ, at
    /// small angles, middling ones and within a degree of a half turn.
    #[test]
    fn rotation_vectors_from_columns_match_the_quaternion_log() {
        let mut rng = phalanx_math::SplitMix64::new(11);
        let columns = |r: &UnitQuaternion<f64>| {
            let m = r.to_rotation_matrix().into_inner();
            [0, 1, 2].map(|c| m.column(c).into())
        };
        for angle in [
            0.0,
            1e-9,
            1e-3,
            0.7,
            2.0,
            2.9,
            3.0,
            3.13,
            std::f64::consts::PI,
        ] {
            for _ in 0..10 {
                let axis = Vector3::new(rng.uniform(), rng.uniform(), rng.uniform())
                    - Vector3::repeat(0.5);
                let turn = UnitQuaternion::from_scaled_axis(axis.normalize() * angle);
                let r = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -1.2, 2.0));
                let g = turn * r;
                let got = Vector3::from(rotation_vector(&columns(&g), &columns(&r)));
                let want = (g * r.inverse()).scaled_axis();
                assert!((got.norm() - angle).abs() <= 1e-12, "{angle}: {got}");
                // At a half turn, +axis and −axis are the same rotation.
                let off = (got - want).norm().min((got + want).norm());
                assert!(off <= 1e-9, "{angle}: {got} against {want}");
            }
        }
    }

    /// An unreachable target, 0.2915 m from the thumb's base where its
    /// reach is 0.216 m: without a stall window the iteration creeps on
    /// until no step lowers the error; with one it stops after its first
    /// two windows, says it stalled, and is already within 1e-5 m of the
    /// best reachable residual.
    #[test]
    fn a_stalled_attempt_gives_up_and_says_so() {
        let finger = extra_fingers::robotic_thumb();
        let far = IkTarget::Position(Vector3::new(0.25, 0.15, 0.0));
        let best = (0.25f64.powi(2) + 0.15f64.powi(2)).sqrt() - 0.216;
        let creeping = DlsIk::default().with_max_iterations(60);
        let long = creeping.solve(&finger, &far, &[0.0; 3]).unwrap();
        assert_eq!(long.status, IkStatus::Unreachable, "{long:?}");
        let quick = creeping.with_stall_window(3).unwrap();
        let short = quick.solve(&finger, &far, &[0.0; 3]).unwrap();
        assert_eq!(short.status, IkStatus::Stalled, "{short:?}");
        assert!(short.iterations >= 6 && short.iterations < 9, "{short:?}");
        assert!(short.iterations < long.iterations, "{short:?} {long:?}");
        assert!((short.position_error - best).abs() < 1e-5, "{short:?}");
        // Near a reachable target the window never cuts: the same answer
        // as without it.
        let near = IkTarget::Position(finger.fk(&[0.4, -0.3, 0.8]).unwrap().translation.vector);
        let a = creeping.solve(&finger, &near, &[0.0; 3]).unwrap();
        let b = quick.solve(&finger, &near, &[0.0; 3]).unwrap();
        assert_eq!((a.status, &a.q), (IkStatus::Converged, &b.q));
        assert!(matches!(
            creeping.with_stall_window(MAX_STALL_WINDOW + 1),
            Err(Error::InvalidParameter {
                name: "stall_window",
                ..
            })
        ));
    }

    #[test]
    fn rejects_bad_input() {
        let finger = extra_fingers::robotic_thumb();
        let ik = DlsIk::default();
        let t = IkTarget::Position(Vector3::new(0.1, 0.0, 0.0));
        assert!(matches!(
            ik.solve(&finger, &t, &[0.0; 2]),
            Err(Error::LengthMismatch { .. })
        ));
        let nan = IkTarget::Position(Vector3::new(f64::NAN, 0.0, 0.0));
        assert!(matches!(
            ik.solve(&finger, &nan, &[0.0; 3]),
            Err(Error::NonFinite { .. })
        ));
        assert!(matches!(
            ik.with_tolerances(-1.0, 1e-6),
            Err(Error::InvalidParameter {
                name: "position_tolerance",
                ..
            })
        ));
        assert!(ik.with_tolerances(1e-6, f64::NAN).is_err());
        // No step can meet 1e-200 m: a reachable pose would end
        // "unreachable", so the tolerance is refused where it is set.
        assert!(matches!(
            ik.with_tolerances(1e-200, 1e-6),
            Err(Error::InvalidParameter { value, .. }) if value == 1e-200
        ));
        assert!(ik.with_tolerances(1e-6, 1e-13).is_err());
    }

    #[test]
    fn the_finest_tolerance_accepted_is_met_on_a_reachable_pose() {
        let finger = extra_fingers::robotic_thumb();
        let (fine, _) = crate::TOLERANCE_RANGE;
        let ik = DlsIk::default()
            .with_tolerances(fine, fine)
            .unwrap()
            .with_max_iterations(200);
        let tip = finger.fk(&[0.3, 0.5, 0.4]).unwrap().translation.vector;
        let report = ik
            .solve(&finger, &IkTarget::Position(tip), &[0.1, 0.2, 0.2])
            .unwrap();
        assert_eq!(report.status, IkStatus::Converged, "{report:?}");
        assert!(report.position_error <= fine);
    }

    /// A solver with no manipulability to offer (TELESAR V's closed-form
    /// finger) keeps its first answer when asked for the best conditioned.
    #[test]
    fn without_a_manipulability_the_first_answer_stands() {
        use crate::planar::PlanarIk;
        use crate::{Prefer, presets::telesar};
        use phalanx_math::na::Vector2;
        let finger = telesar::finger();
        let tip = Vector2::new(0.06, 0.04);
        let first = Restarts::new(PlanarIk).with_restarts(5);
        let a = first.solve(&finger, &tip, &[0.2, 0.2]).unwrap();
        let b = first
            .clone()
            .with_prefer(Prefer::Manipulability)
            .solve(&finger, &tip, &[0.2, 0.2])
            .unwrap();
        assert_eq!(
            IkSolver::manipulability(&PlanarIk, &finger, &tip, &a.q),
            None
        );
        assert_eq!(a.q, b.q);
        // It still searched the whole budget of restarts.
        assert_eq!((a.attempts, b.attempts), (1, 6));
    }

    /// Issue 18's UR5 pose (proptest drew it at ±3 rad): its only
    /// solution inside the ±π limits lies near them (the base at −2.77 rad,
    /// the fifth joint at −2.54). The restarts of the time all missed its
    /// basin; later solvers find it, and this keeps it found.
    #[test]
    fn the_ur5_pose_near_its_limits_is_solved() {
        let arm = arms::ur5();
        let u = [
            -0.5442217046983416,
            0.8884387295569186,
            -0.15431146997627646,
            -0.5933633170296309,
            -0.6357124923894203,
            -0.5204749898978374,
        ];
        let goal = arm.fk(&u.map(|u| 3.0 * u)).unwrap();
        let ik = Restarts::arm(1e-6, Duration::from_secs(1)).unwrap();
        let r = ik.solve(&arm, &IkTarget::Pose(goal), &[0.0; 6]).unwrap();
        assert_eq!(r.status, IkStatus::Converged, "{r:?}");
        let got = arm.fk(&r.q).unwrap();
        assert!((got.translation.vector - goal.translation.vector).norm() <= 1e-6);
        assert!((got.rotation * goal.rotation.inverse()).angle() <= 1e-6);
        let pi = std::f64::consts::PI;
        assert!(r.q.iter().all(|v| v.abs() <= pi), "{:?}", r.q);
    }

    /// With the restarts' attempts the same (one seed, no deadline in
    /// reach), `Closest` and `Manipulability` choose among solutions
    /// `First` stops short of: never worse than its answer by their own
    /// measure, and better on most targets.
    #[test]
    fn preferences_pick_the_nearest_and_the_best_conditioned_solution() {
        use crate::Prefer;
        let arm = arms::ur5();
        let mut rng = phalanx_math::SplitMix64::new(5);
        let base = Restarts::new(DlsIk::default())
            .with_restarts(40)
            .with_time_budget(Duration::from_secs(600));
        // Away from zero, so that a distance from the origin is not one
        // from the start.
        let start = [0.3, -0.2, 0.1, 0.4, -0.3, 0.2];
        let distance = |q: &[f64]| {
            q.iter()
                .zip(&start)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
        };
        let w = |q: &[f64]| phalanx_math::manipulability(&arm.jacobian(q).unwrap()).unwrap();
        let (mut closer, mut better) = (0, 0);
        for _ in 0..8 {
            let q: Vec<f64> = (0..6).map(|_| 5.0 * rng.uniform() - 2.5).collect();
            let goal = IkTarget::Pose(arm.fk(&q).unwrap());
            let solve = |prefer| {
                base.clone()
                    .with_prefer(prefer)
                    .solve(&arm, &goal, &start)
                    .unwrap()
            };
            let (first, closest, manip) = (
                solve(Prefer::First),
                solve(Prefer::Closest),
                solve(Prefer::Manipulability),
            );
            for r in [&first, &closest, &manip] {
                assert_eq!(r.status, IkStatus::Converged, "{r:?}");
            }
            assert!(distance(&closest.q) <= distance(&first.q) + 1e-12);
            assert!(w(&manip.q) >= w(&first.q) - 1e-12);
            closer += usize::from(distance(&closest.q) < distance(&first.q) - 1e-6);
            better += usize::from(w(&manip.q) > w(&first.q) + 1e-6);
            // Searching on costs attempts; the first stops at its first.
            assert!(
                closest.attempts == 41 && first.attempts < 41,
                "{} {}",
                closest.attempts,
                first.attempts
            );
        }
        assert!(
            closer >= 5 && better >= 5,
            "closer on {closer}, better on {better} of 8"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn round_trip_within_limits_finger(u in proptest::collection::vec(0.0..1.0f64, 3)) {
            let finger = extra_fingers::robotic_thumb();
            let limits = finger.variable_limits();
            let q: Vec<f64> = u.iter().zip(&limits).map(|(u, l)| l.0 + u * (l.1 - l.0)).collect();
            let goal = finger.fk(&q).unwrap().translation.vector;
            let r = Restarts::new(DlsIk::default()).solve(&finger, &IkTarget::Position(goal), &[0.0; 3]).unwrap();
            prop_assert_eq!(r.status, IkStatus::Converged);
            prop_assert!((finger.fk(&r.q).unwrap().translation.vector - goal).norm() <= 1e-6);
            for (v, l) in r.q.iter().zip(&limits) {
                prop_assert!(*v >= l.0 && *v <= l.1);
            }
        }

        #[test]
        fn round_trip_full_pose_ur5(u in proptest::collection::vec(-1.0..1.0f64, 6)) {
            // Joints within ±2 rad of the ±π limits' middle. A pose whose
            // only in-limit solution lies near a limit (q = −2.77 rad on the
            // base, −2.54 on the fifth joint) has a basin that 51 random
            // starts can all miss: found by this test when it drew ±3 rad.
            let arm = arms::ur5();
            let q: Vec<f64> = u.iter().map(|u| u * 2.0).collect();
            let goal = arm.fk(&q).unwrap();
            let r = Restarts::new(DlsIk::default()).solve(&arm, &IkTarget::Pose(goal), &[0.0; 6]).unwrap();
            prop_assert_eq!(r.status, IkStatus::Converged);
            let got = arm.fk(&r.q).unwrap();
            prop_assert!((got.translation.vector - goal.translation.vector).norm() <= 1e-6);
            prop_assert!((got.rotation * goal.rotation.inverse()).angle() <= 1e-6);
        }
    }
}
