//! Differential inverse kinematics as a quadratic program, in the manner of
//! mink and pink: each step picks the joint change that best moves the
//! tool towards its target, with posture regularisation, inside the joint
//! position and velocity limits, solved with clarabel.

use super::SerialChain;
use super::ik::IkTarget;
use crate::error::{Error, Result};
use crate::ik::{Deadline, IkReport, IkSolver, IkStatus};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use phalanx_math::check;
use phalanx_math::na::{Isometry3, Matrix6xX};

/// Settings of [`QpIk`].
///
/// | setting | default | unit | meaning |
/// | --- | --- | --- | --- |
/// | `dt` | 0.01 | s | step period: velocity limits allow `v_max · dt` per step |
/// | `max_velocity` | 2.0 | rad/s (m/s) | per-joint speed limit |
/// | `position_weight` | 1.0 | 1/m² | weight of the position task |
/// | `orientation_weight` | 0.1 | 1/rad² | weight of the orientation task (pose targets) |
/// | `posture_weight` | 1e-4 | 1/rad² | pull towards `posture` (or the current q) |
/// | `damping` | 1e-8 | 1/rad² | Levenberg–Marquardt term, keeps the QP strictly convex |
/// | `gain` | 1.0 | | fraction of the task error corrected per step |
/// | `max_steps` | 500 | | steps of one solve |
/// | `position_tolerance` | 1e-6 | m | a solve converges below this position error |
/// | `orientation_tolerance` | 1e-6 | rad | and below this rotation error (pose targets) |
///
/// Settings are checked when they are set; a posture is checked against
/// the chain's joint count at each solve.
#[derive(Debug, Clone, PartialEq)]
pub struct QpIk {
    dt: f64,
    max_velocity: f64,
    position_weight: f64,
    orientation_weight: f64,
    posture_weight: f64,
    posture: Option<Vec<f64>>,
    damping: f64,
    gain: f64,
    max_steps: usize,
    position_tolerance: f64,
    orientation_tolerance: f64,
}

impl Default for QpIk {
    fn default() -> Self {
        Self {
            dt: 0.01,
            max_velocity: 2.0,
            position_weight: 1.0,
            orientation_weight: 0.1,
            posture_weight: 1e-4,
            posture: None,
            damping: 1e-8,
            gain: 1.0,
            max_steps: 500,
            position_tolerance: 1e-6,
            orientation_tolerance: 1e-6,
        }
    }
}

impl QpIk {
    /// Step period `dt` (s) and joint speed limit (rad/s or m/s).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless both are positive and finite.
    pub fn with_step(mut self, dt: f64, max_velocity: f64) -> Result<Self> {
        self.dt = check::positive("dt", dt)?;
        self.max_velocity = check::positive("max_velocity", max_velocity)?;
        Ok(self)
    }

    /// Weights of the position, orientation and posture tasks.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless the position weight is positive
    /// and the others are not negative, all finite.
    pub fn with_weights(mut self, position: f64, orientation: f64, posture: f64) -> Result<Self> {
        self.position_weight = check::positive("position_weight", position)?;
        self.orientation_weight = check::non_negative("orientation_weight", orientation)?;
        self.posture_weight = check::non_negative("posture_weight", posture)?;
        Ok(self)
    }

    /// Preferred joint values; `None` keeps the current ones (pure
    /// damping).
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite value.
    pub fn with_posture(mut self, posture: Option<Vec<f64>>) -> Result<Self> {
        if let Some(p) = &posture {
            check::all_finite("posture", p)?;
        }
        self.posture = posture;
        Ok(self)
    }

    /// Damping of the step.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a negative or non-finite value.
    pub fn with_damping(mut self, damping: f64) -> Result<Self> {
        self.damping = check::non_negative("damping", damping)?;
        Ok(self)
    }

    /// Fraction of the task error corrected per step.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] outside (0, 1].
    pub fn with_gain(mut self, gain: f64) -> Result<Self> {
        self.gain = check::in_range(
            "gain",
            check::positive("gain", gain)?,
            (0.0, 1.0),
            "must be in (0, 1]",
        )?;
        Ok(self)
    }

    /// Steps of one solve.
    pub fn with_max_steps(mut self, max_steps: usize) -> Self {
        self.max_steps = max_steps;
        self
    }

    /// Converged below `position` (m) and, for pose targets, `orientation`
    /// (rad).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless both lie in
    /// [`TOLERANCE_RANGE`](crate::TOLERANCE_RANGE).
    pub fn with_tolerances(mut self, position: f64, orientation: f64) -> Result<Self> {
        self.position_tolerance = crate::ik::check_tolerance("position_tolerance", position)?;
        self.orientation_tolerance =
            crate::ik::check_tolerance("orientation_tolerance", orientation)?;
        Ok(self)
    }

    /// The posture must have one value per joint of the chain solved.
    fn check_posture(&self, dof: usize) -> Result<()> {
        match &self.posture {
            Some(p) => Ok(check::same_len("posture", dof, p.len())?),
            None => Ok(()),
        }
    }

    /// The joint change of one step from `q` towards `target`, inside the
    /// position limits and the velocity limit `max_velocity · dt`.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`], [`Error::NonFinite`] and
    /// [`Error::InvalidParameter`] for bad input, [`Error::Solver`] if
    /// clarabel fails.
    pub fn step(&self, chain: &SerialChain, q: &[f64], target: &IkTarget) -> Result<Vec<f64>> {
        self.check_posture(chain.dof())?;
        target.check()?;
        let mut j = Matrix6xX::zeros(chain.dof());
        let tip = chain.jacobian_into(q, &mut j)?;
        self.solve_step(chain, q, target, &j, &tip)
    }

    fn solve_step(
        &self,
        chain: &SerialChain,
        q: &[f64],
        target: &IkTarget,
        j: &Matrix6xX<f64>,
        tip: &Isometry3<f64>,
    ) -> Result<Vec<f64>> {
        let n = q.len();
        if n == 0 {
            // Nothing moves (a chain of fixed joints); the QP solver
            // cannot factor an empty system.
            return Ok(Vec::new());
        }
        // Task rows and weights: position, then orientation for poses.
        let (error, rows) = task_error(target, tip);
        let weight = |r: usize| {
            if r < 3 {
                self.position_weight
            } else {
                self.orientation_weight
            }
        };
        let mut p = vec![0.0; n * n];
        let mut lin = vec![0.0; n];
        for a in 0..n {
            for b in 0..n {
                p[a * n + b] = (0..rows).map(|r| weight(r) * j[(r, a)] * j[(r, b)]).sum();
            }
            lin[a] = -(0..rows)
                .map(|r| weight(r) * j[(r, a)] * self.gain * error[r])
                .sum::<f64>();
            p[a * n + a] += self.posture_weight + self.damping;
            if let Some(posture) = &self.posture {
                lin[a] -= self.posture_weight * (posture[a] - q[a]);
            }
        }
        // Bounds on Δq from the position limits and the velocity limit.
        let reach = self.max_velocity * self.dt;
        let mut a_rows: Vec<(usize, f64)> = Vec::new(); // (joint, sign): sign·Δq ≤ b
        let mut b = Vec::new();
        for (k, &(lo, hi)) in chain.variable_limits().iter().enumerate() {
            let upper = (hi - q[k]).min(reach).max(0.0);
            let lower = (lo - q[k]).max(-reach).min(0.0);
            a_rows.push((k, 1.0));
            b.push(upper);
            a_rows.push((k, -1.0));
            b.push(-lower);
        }
        let p_csc = upper_triangle_csc(&p, n);
        let a_csc = selection_csc(&a_rows, n);
        let cones = [NonnegativeConeT(b.len())];
        let settings = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p_csc, &lin, &a_csc, &b, &cones, settings)
            .map_err(|e| Error::Solver(format!("{e:?}")))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            other => return Err(Error::Solver(format!("{other:?}"))),
        }
        // Interior-point answers sit a hair inside the bounds; clamp onto them.
        Ok(solver
            .solution
            .x
            .iter()
            .enumerate()
            .map(|(k, &dq)| {
                let upper = b[2 * k];
                let lower = -b[2 * k + 1];
                dq.clamp(lower, upper)
            })
            .collect())
    }
}

impl IkSolver for QpIk {
    type Model = SerialChain;
    type Target = IkTarget;

    /// Steps from `start` until the tool is within the tolerances of the
    /// target or `max_steps` steps have run.
    ///
    /// ```
    /// use phalanx_kinematics::{presets::extra_fingers, IkSolver, IkStatus, IkTarget, QpIk};
    /// let finger = extra_fingers::robotic_thumb();
    /// let goal = finger.fk(&[0.3, -0.2, 0.5])?.translation.vector;
    /// let r = QpIk::default().solve(&finger, &IkTarget::Position(goal), &[0.1; 3])?;
    /// assert_eq!(r.status, IkStatus::Converged);
    /// # Ok::<(), phalanx_kinematics::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// As [`QpIk::step`].
    fn solve_by(
        &self,
        chain: &SerialChain,
        target: &IkTarget,
        start: &[f64],
        deadline: Deadline,
    ) -> Result<IkReport> {
        let (max_steps, position_tolerance, orientation_tolerance) = (
            self.max_steps,
            self.position_tolerance,
            self.orientation_tolerance,
        );
        self.check_posture(chain.dof())?;
        target.check()?;
        let mut q = chain.clamped_start(start, &chain.variable_limits())?;
        let mut j = Matrix6xX::zeros(chain.dof());
        let mut steps = 0;
        loop {
            let tip = chain.jacobian_into(&q, &mut j)?;
            let (position, orientation) = errors(target, &tip);
            if position <= position_tolerance && orientation <= orientation_tolerance {
                return report(IkStatus::Converged, q, position, orientation, steps);
            }
            if deadline.passed() {
                return report(IkStatus::MaxTime, q, position, orientation, steps);
            }
            if steps == max_steps {
                return report(IkStatus::MaxIterations, q, position, orientation, steps);
            }
            let dq = self.solve_step(chain, &q, target, &j, &tip)?;
            let moved = dq.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (qi, d) in q.iter_mut().zip(&dq) {
                *qi += d;
            }
            steps += 1;
            if moved < 1e-12 {
                // The QP no longer moves: a limit or the workspace boundary.
                let tip = chain.fk(&q)?;
                let (position, orientation) = errors(target, &tip);
                return report(IkStatus::Unreachable, q, position, orientation, steps);
            }
        }
    }
}

fn report(
    status: IkStatus,
    q: Vec<f64>,
    position: f64,
    orientation: f64,
    steps: usize,
) -> Result<IkReport> {
    IkReport {
        status,
        q,
        position_error: position,
        orientation_error: orientation,
        iterations: steps,
        attempts: 1,
    }
    .finite()
}

/// Task error (position, then rotation vector) and the number of rows.
fn task_error(target: &IkTarget, tip: &Isometry3<f64>) -> ([f64; 6], usize) {
    match target {
        IkTarget::Position(p) => {
            let d = p - tip.translation.vector;
            ([d.x, d.y, d.z, 0.0, 0.0, 0.0], 3)
        }
        IkTarget::Pose(t) => {
            let d = t.translation.vector - tip.translation.vector;
            let r = (t.rotation * tip.rotation.inverse()).scaled_axis();
            ([d.x, d.y, d.z, r.x, r.y, r.z], 6)
        }
    }
}

fn errors(target: &IkTarget, tip: &Isometry3<f64>) -> (f64, f64) {
    let (e, rows) = task_error(target, tip);
    let position = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
    let orientation = if rows == 6 {
        (e[3] * e[3] + e[4] * e[4] + e[5] * e[5]).sqrt()
    } else {
        0.0
    };
    (position, orientation)
}

/// The upper triangle of a dense row-major n × n matrix, as clarabel takes
/// the quadratic term.
fn upper_triangle_csc(m: &[f64], n: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for c in 0..n {
        for r in 0..=c {
            rowval.push(r);
            nzval.push(m[r * n + c]);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(n, n, colptr, rowval, nzval)
}

/// Rows `sign · e_joint`, one per bound.
fn selection_csc(rows: &[(usize, f64)], n: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for c in 0..n {
        for (r, &(joint, sign)) in rows.iter().enumerate() {
            if joint == c {
                rowval.push(r);
                nzval.push(sign);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows.len(), n, colptr, rowval, nzval)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::{arms, extra_fingers};
    use phalanx_math::na::Vector3;

    #[test]
    fn steps_respect_velocity_and_position_limits() {
        let finger = extra_fingers::robotic_thumb();
        let qp = QpIk::default();
        // Far away: every step is as long as the velocity limit allows.
        let far = IkTarget::Position(Vector3::new(0.0, 0.3, 0.0));
        let mut q = vec![1.5, 0.0, 0.0];
        for _ in 0..50 {
            let dq = qp.step(&finger, &q, &far).unwrap();
            for (qi, d) in q.iter_mut().zip(&dq) {
                assert!(d.abs() <= qp.max_velocity * qp.dt + 1e-12);
                *qi += d;
            }
            for (v, (lo, hi)) in q.iter().zip(finger.variable_limits()) {
                assert!(*v >= lo - 1e-12 && *v <= hi + 1e-12);
            }
        }
    }

    #[test]
    fn converges_on_a_full_pose() {
        let arm = arms::ur5();
        let goal = arm.fk(&[0.4, -1.0, 1.2, -0.6, 0.8, 0.3]).unwrap();
        let qp = QpIk::default()
            .with_weights(1.0, 1.0, 1e-4)
            .unwrap()
            .with_max_steps(2000);
        let r = qp
            .solve(
                &arm,
                &IkTarget::Pose(goal),
                &[0.3, -0.8, 1.0, -0.4, 0.6, 0.1],
            )
            .unwrap();
        assert_eq!(r.status, IkStatus::Converged, "{r:?}");
    }

    #[test]
    fn unreachable_target_stops_at_the_boundary() {
        let finger = extra_fingers::robotic_thumb();
        let qp = QpIk::default().with_max_steps(2000);
        let r = qp
            .solve(
                &finger,
                &IkTarget::Position(Vector3::new(1.0, 0.0, 0.0)),
                &[0.2, 0.2, 0.2],
            )
            .unwrap();
        assert_ne!(r.status, IkStatus::Converged);
        assert!(
            (r.position_error - 0.784).abs() < 1e-3,
            "{}",
            r.position_error
        );
    }

    #[test]
    fn a_chain_of_fixed_joints_reports_its_tool_error() {
        // No joint moves: the tool is where it is, reached or not.
        let tool = Isometry3::translation(0.1, 0.0, 0.0);
        let chain = SerialChain::new(vec![], Isometry3::identity(), tool).unwrap();
        let at = IkTarget::Position(Vector3::new(0.1, 0.0, 0.0));
        let off = IkTarget::Position(Vector3::new(0.1, 0.02, 0.0));
        assert_eq!(
            QpIk::default().step(&chain, &[], &at).unwrap(),
            Vec::<f64>::new()
        );
        for solver in [
            &QpIk::default() as &dyn IkSolver<Model = SerialChain, Target = IkTarget>,
            &crate::DlsIk::default(),
        ] {
            let reached = solver.solve(&chain, &at, &[]).unwrap();
            assert_eq!(reached.status, IkStatus::Converged);
            let missed = solver.solve(&chain, &off, &[]).unwrap();
            assert_ne!(missed.status, IkStatus::Converged);
            assert!((missed.position_error - 0.02).abs() < 1e-12, "{missed:?}");
        }
    }

    #[test]
    fn rejects_bad_settings() {
        let finger = extra_fingers::robotic_thumb();
        let t = IkTarget::Position(Vector3::new(0.1, 0.0, 0.0));
        assert!(matches!(
            QpIk::default().with_step(0.0, 2.0),
            Err(Error::InvalidParameter { name: "dt", .. })
        ));
        assert!(QpIk::default().with_gain(1.5).is_err());
        assert!(QpIk::default().with_gain(0.0).is_err());
        assert!(QpIk::default().with_weights(1.0, -0.1, 0.0).is_err());
        assert!(matches!(
            QpIk::default().with_tolerances(1e-200, 1e-6),
            Err(Error::InvalidParameter { value, .. }) if value == 1e-200
        ));
        assert!(
            QpIk::default()
                .with_posture(Some(vec![f64::NAN; 3]))
                .is_err()
        );
        let bad = QpIk::default().with_posture(Some(vec![0.0; 2])).unwrap();
        assert!(matches!(
            bad.step(&finger, &[0.0; 3], &t),
            Err(Error::LengthMismatch { .. })
        ));
    }
}
