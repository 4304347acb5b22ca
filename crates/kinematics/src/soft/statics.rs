//! Statics of the soft finger in a pinch, Eq. (14)-(19) of
//! the soft-hand paper.
//!
//! Balance at a pose `Q` (the straight finger is the elastic rest pose, so
//! `ΔQ = Q`): `J_eᵀ F_e = τ − E Q` (Eq. 14), with joint torques from cable
//! tensions `τ = J_rᵀ F_t` (Eq. 15) and motor torques `τ_m = J_mᵀ F_t`
//! (Eq. 18).
//!
//! Three cables drive the finger: the bending cable (tension `t_b`) and
//! two antagonistic abduction cables (`t₊`, `t₋`) on one spool, so
//! `F_t = [t_b, t₊ − t₋]`. A cable can only pull: every tension is ≥ 0. One
//! bending tension cannot balance three flexion joints exactly unless their
//! required torques happen to agree, so the tensions minimise the torque
//! mismatch `‖J_rᵀ F_t − (E Q + J_eᵀ F_e)‖²` (plus a tiny tension penalty
//! that picks the least-tension solution), a quadratic program solved with
//! clarabel. The mismatch left over is reported, and a load that only a
//! pushing cable could balance is reported as
//! [`StaticsStatus::CableWouldPush`].
//!
//! `J_eᵀ` of Eq. (17) is the pinch-force Jacobian. Here it is derived from
//! the same kinematics as the fingertip (the contact point's velocity along
//! each force direction), so it includes the angle-dependent offsets
//! consistently; with zero offsets it equals Eq. (17). The paper's Eq. (17)
//! writes `l_c − o_bz` and `l_b − o_az` where its Eq. (2) adds the offsets;
//! the kinematics are followed here.

use super::SoftFinger;
use super::finger::FlexionJoints;
use crate::error::{Error, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use phalanx_math::check;
use phalanx_math::na::{Matrix4x2, Vector2, Vector4};

/// Where the pinch forces act: distances along the last phalanx from its
/// joint, metres (`l_fb` and `l_fl` of Eq. (17)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PinchContact {
    /// Distance of the bending force `f_eb` from the last flexion joint.
    pub bending_lever: f64,
    /// Distance of the lateral force `f_el` from the last flexion joint.
    pub lateral_lever: f64,
}

impl PinchContact {
    /// Both forces at the fingertip.
    pub fn fingertip(finger: &SoftFinger) -> Self {
        let l = finger.segments.l_a_or_last(finger.flexion_joints);
        Self {
            bending_lever: l,
            lateral_lever: l,
        }
    }
}

/// Whether a load can be held by pulling cables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum StaticsStatus {
    /// The tensions are the best balance; [`StaticsReport::residual`] says
    /// how well it balances.
    Balanced,
    /// The best balance needs a negative (pushing) bending tension; the
    /// report holds the best pulling-only tensions.
    CableWouldPush,
}

/// Cable tensions and motor torques for a pose and a pinch load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticsReport {
    /// Whether the load can be held.
    pub status: StaticsStatus,
    /// Tensions `[t_b, t₊, t₋]`, newtons, all ≥ 0.
    pub tensions: [f64; 3],
    /// Motor torques `[τ_mb, τ_ml]`, N·m (Eq. 18).
    pub motor_torques: [f64; 2],
    /// Joint torques the cables apply, `J_rᵀ F_t`, N·m.
    pub joint_torques: [f64; 4],
    /// Joint torques balance requires, `E Q + J_eᵀ F_e`, N·m.
    pub required_torques: [f64; 4],
    /// `‖J_rᵀ F_t − (E Q + J_eᵀ F_e)‖`, N·m.
    pub residual: f64,
}

/// A pinch force recovered from motor torques.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingertipForce {
    /// `[f_eb, f_el]`, newtons.
    pub force: [f64; 2],
    /// Torque mismatch of the least-squares fit, N·m.
    pub residual: f64,
}

impl SoftFinger {
    /// `J_eᵀ` (4×2) of Eq. (17) at pose `q` for contact `contact`:
    /// column 0 holds the moment arms of the bending force `f_eb` about the
    /// flexion joints, column 1 that of the lateral force `f_el` about the
    /// abduction joint. `f_eb > 0` pushes against flexion, `f_el > 0`
    /// against positive abduction.
    ///
    /// # Errors
    ///
    /// [`crate::Error::NonFinite`] for non-finite joints or levers, or
    /// moment arms that overflow `f64`.
    pub fn pinch_jacobian_transpose(
        &self,
        q: &[f64; 4],
        contact: &PinchContact,
    ) -> Result<Matrix4x2<f64>> {
        check::all_finite("q", q)?;
        check::all_finite(
            "contact levers",
            [contact.bending_lever, contact.lateral_lever],
        )?;
        let jt = self.arms(q, contact);
        check::all_finite("pinch Jacobian", jt.iter().copied())?;
        Ok(jt)
    }

    fn arms(&self, q: &[f64; 4], contact: &PinchContact) -> Matrix4x2<f64> {
        let bend = self.planar(q, contact.bending_lever);
        let lateral = self.planar(q, contact.lateral_lever);
        let (sd, cd) = q[3].sin_cos();
        let d = &self.abduction_offset;
        let mut jt = Matrix4x2::zeros();
        for (row, dv) in bend.dv.iter().enumerate() {
            jt[(row, 0)] = bend.normal.dot(dv);
        }
        if self.flexion_joints == FlexionJoints::Two {
            jt[(0, 0)] = 0.0;
        }
        jt[(3, 1)] = lateral.v.y + d.y.slope(q[3]) * cd - d.z.slope(q[3]) * sd;
        jt
    }

    /// `E Q + J_eᵀ F_e`: the joint torques that hold pose `q` against the
    /// pinch force `force = [f_eb, f_el]` (N), Eq. (14).
    ///
    /// # Errors
    ///
    /// [`crate::Error::NonFinite`] for non-finite inputs, or torques that
    /// overflow `f64`.
    pub fn required_joint_torques(
        &self,
        q: &[f64; 4],
        force: &[f64; 2],
        contact: &PinchContact,
    ) -> Result<Vector4<f64>> {
        check::all_finite("force", force)?;
        self.pinch_jacobian_transpose(q, contact)?;
        let torques = self.torques(q, force, contact);
        check::all_finite("joint torques", torques.iter().copied())?;
        Ok(torques)
    }

    fn torques(&self, q: &[f64; 4], force: &[f64; 2], contact: &PinchContact) -> Vector4<f64> {
        let e = self.flexion_stiffness;
        let elastic = Vector4::new(
            e * q[0],
            e * q[1],
            e * q[2],
            self.abduction_stiffness * q[3],
        );
        let elastic = if self.flexion_joints == FlexionJoints::Two {
            Vector4::new(0.0, elastic[1], elastic[2], elastic[3])
        } else {
            elastic
        };
        elastic + self.arms(q, contact) * Vector2::new(force[0], force[1])
    }

    /// Cable tensions and motor torques that hold pose `q` (rad) against
    /// the pinch force `force = [f_eb, f_el]` (N), Eq. (14)-(19).
    ///
    /// ```
    /// use phalanx_kinematics::{presets::soft_hand, PinchContact, StaticsStatus};
    /// let f = soft_hand::finger();
    /// let q = f.constrained(1.0, 0.0)?;
    /// let r = f.motor_torques(&q, &[1.0, 0.0], &PinchContact::fingertip(&f))?;
    /// assert_eq!(r.status, StaticsStatus::Balanced);
    /// assert!(r.motor_torques[0] > 0.0 && r.tensions.iter().all(|&t| t >= 0.0));
    /// # Ok::<(), phalanx_kinematics::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite input,
    /// [`Error::InvalidParameter`] for an invalid contact,
    /// [`Error::Solver`] if clarabel fails.
    pub fn motor_torques(
        &self,
        q: &[f64; 4],
        force: &[f64; 2],
        contact: &PinchContact,
    ) -> Result<StaticsReport> {
        check::all_finite("q", q)?;
        check::all_finite("force", force)?;
        for (name, value) in [
            ("bending_lever", contact.bending_lever),
            ("lateral_lever", contact.lateral_lever),
        ] {
            check::non_negative(name, value)?;
        }
        let required = self.required_joint_torques(q, force, contact)?;
        let jr = self.cable_jacobian();
        let net = solve_tension_qp(&jr.transpose(), &required)?;
        let applied = jr.transpose() * net;
        let residual = (applied - required).norm();

        // The unconstrained least-squares bending tension; the rows of J_r
        // are orthogonal, so it is a projection.
        let bend_row = jr.row(0);
        let ideal_bending = bend_row.dot(&required.transpose()) / bend_row.norm_squared();
        let status = if ideal_bending < 0.0 && residual > 1e-9 * (1.0 + required.norm()) {
            StaticsStatus::CableWouldPush
        } else {
            StaticsStatus::Balanced
        };
        // The antagonistic pair holds the net lateral tension with one cable
        // slack, the least tension that does it.
        let tensions = [net[0], net[1].max(0.0), (-net[1]).max(0.0)];
        let tm = self.motor_jacobian().transpose() * net;
        Ok(StaticsReport {
            status,
            tensions,
            motor_torques: [tm[0], tm[1]],
            joint_torques: [applied[0], applied[1], applied[2], applied[3]],
            required_torques: [required[0], required[1], required[2], required[3]],
            residual,
        })
    }

    /// The pinch force that motor torques `[τ_mb, τ_ml]` (N·m) hold at pose
    /// `q`: `F_t = J_m⁻ᵀ τ_m`, then the least-squares `F_e` of Eq. (19).
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite input.
    pub fn fingertip_force(
        &self,
        q: &[f64; 4],
        motor_torques: &[f64; 2],
        contact: &PinchContact,
    ) -> Result<FingertipForce> {
        check::all_finite("q", q)?;
        check::all_finite("motor_torques", motor_torques)?;
        let net = Vector2::new(
            motor_torques[0] / self.bend_spool_radius,
            motor_torques[1] / self.lateral_spool_radius,
        );
        let applied = self.cable_jacobian().transpose() * net;
        let zero_load = self.required_joint_torques(q, &[0.0, 0.0], contact)?;
        let surplus = applied - zero_load;
        let jt = self.pinch_jacobian_transpose(q, contact)?;
        // J_eᵀ is block diagonal: each force fits its own joints.
        let fit = |col: usize| {
            let c = jt.column(col);
            let n = c.norm_squared();
            if n > 0.0 { c.dot(&surplus) / n } else { 0.0 }
        };
        let force = [fit(0), fit(1)];
        let residual = (jt * Vector2::new(force[0], force[1]) - surplus).norm();
        Ok(FingertipForce { force, residual })
    }
}

/// `min ½‖A F − τ‖²` over `F = [t_b, f_l]` subject to `t_b ≥ 0` (the
/// bending cable only pulls; the antagonistic pair gives `f_l` either
/// sign), by clarabel. `A = J_rᵀ` has full column rank, so the problem is
/// strictly convex. Torques are divided by the largest radius first so that
/// the solver sees numbers of order one.
fn solve_tension_qp(a: &Matrix4x2<f64>, required: &Vector4<f64>) -> Result<Vector2<f64>> {
    let scale = a.amax();
    let a = a / scale;
    let tau = required / scale;
    let gram = a.tr_mul(&a);
    let p = CscMatrix::from(&[[gram[(0, 0)], gram[(0, 1)]], [gram[(1, 0)], gram[(1, 1)]]]);
    let linear = -(a.tr_mul(&tau));
    // −t_b + s = 0 with s ≥ 0.
    let constraint = CscMatrix::from(&[[-1.0, 0.0]]);
    let cones = [NonnegativeConeT(1)];
    // Tolerances tighter than clarabel's defaults (1e-8): with a lateral
    // tension of order 10 N those leave a slack bending cable at ~1e-4 N.
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        ..DefaultSettings::default()
    };
    let mut solver =
        DefaultSolver::new(&p, linear.as_slice(), &constraint, &[0.0], &cones, settings)
            .map_err(|e| Error::Solver(format!("{e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        other => return Err(Error::Solver(format!("{other:?}"))),
    }
    let x = &solver.solution.x;
    // Interior-point iterates sit a hair inside the cone; snap to it.
    Ok(Vector2::new(x[0].max(0.0), x[1]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::soft_hand;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn zero_offset_jacobian_matches_eq17() {
        let f = soft_hand::finger().without_offsets();
        let s = f.segments;
        let [qa, qb, qc, qd]: [f64; 4] = [0.3, 0.4, 0.5, 0.2];
        let contact = PinchContact {
            bending_lever: 0.02,
            lateral_lever: 0.015,
        };
        let jt = f
            .pinch_jacobian_transpose(&[qa, qb, qc, qd], &contact)
            .unwrap();
        let c1 = contact.bending_lever + s.l_b * qa.cos();
        assert_relative_eq!(jt[(0, 0)], contact.bending_lever, epsilon = 1e-15);
        assert_relative_eq!(jt[(1, 0)], c1, epsilon = 1e-15);
        assert_relative_eq!(jt[(2, 0)], c1 + s.l_c * (qa + qb).cos(), epsilon = 1e-15);
        let b1 = s.l_d + s.l_c * qc.cos() + s.l_b * (qb + qc).cos() + s.l_a * (qa + qb + qc).cos();
        assert_relative_eq!(
            jt[(3, 1)],
            b1 - (s.l_a - contact.lateral_lever) * (qa + qb + qc).cos(),
            epsilon = 1e-15
        );
        assert_eq!(jt[(3, 0)], 0.0);
        assert_eq!(jt[(0, 1)], 0.0);
    }

    #[test]
    fn unloaded_pose_balances_exactly() {
        // No load: E Q has equal flexion torques, which one cable provides.
        let f = soft_hand::finger();
        let q = f.constrained(1.2, 0.3).unwrap();
        let r = f
            .motor_torques(&q, &[0.0, 0.0], &PinchContact::fingertip(&f))
            .unwrap();
        assert_eq!(r.status, StaticsStatus::Balanced);
        assert!(r.residual < 1e-7, "residual {}", r.residual);
        // t_b = e q / r, and τ_mb = r_mb t_b (Eq. 18).
        let tb = f.flexion_stiffness * 0.4 / f.flexion_radius;
        assert_relative_eq!(r.tensions[0], tb, max_relative = 1e-6);
        assert_relative_eq!(
            r.motor_torques[0],
            f.bend_spool_radius * tb,
            max_relative = 1e-6
        );
        let tl = f.abduction_stiffness * 0.3 / f.abduction_radius;
        assert_relative_eq!(
            r.motor_torques[1],
            f.lateral_spool_radius * tl,
            max_relative = 1e-6
        );
        // Only one antagonistic cable pulls.
        assert!(r.tensions[2] < 1e-6 * tl);
    }

    #[test]
    fn pulling_load_needs_a_pushing_cable() {
        // A straight finger pulled into flexion by a large force.
        let f = soft_hand::finger();
        let r = f
            .motor_torques(&[0.0; 4], &[-5.0, 0.0], &PinchContact::fingertip(&f))
            .unwrap();
        assert_eq!(r.status, StaticsStatus::CableWouldPush);
        assert!(r.tensions[0].abs() < 1e-6);
    }

    #[test]
    fn force_round_trip_when_balanced() {
        let f = soft_hand::finger();
        let q = f.constrained(0.9, 0.0).unwrap();
        let contact = PinchContact::fingertip(&f);
        let load = [0.0, 0.4];
        let r = f.motor_torques(&q, &load, &contact).unwrap();
        let back = f.fingertip_force(&q, &r.motor_torques, &contact).unwrap();
        assert_relative_eq!(back.force[1], 0.4, max_relative = 1e-6);
        assert!(back.force[0].abs() < 1e-6);
    }

    #[test]
    fn rejects_bad_input() {
        let f = soft_hand::finger();
        let c = PinchContact::fingertip(&f);
        assert!(matches!(
            f.motor_torques(&[f64::NAN, 0.0, 0.0, 0.0], &[0.0, 0.0], &c),
            Err(Error::NonFinite { .. })
        ));
        assert!(matches!(
            f.motor_torques(&[0.0; 4], &[f64::INFINITY, 0.0], &c),
            Err(Error::NonFinite { .. })
        ));
        let bad = PinchContact {
            bending_lever: -1.0,
            lateral_lever: 0.0,
        };
        assert!(matches!(
            f.motor_torques(&[0.0; 4], &[0.0, 0.0], &bad),
            Err(Error::InvalidParameter { .. })
        ));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]
        #[test]
        fn tensions_never_negative_and_least_squares_optimal(
            bend in 0.0..1.0f64, abd in -1.0..1.0f64, feb in -3.0..3.0f64, fel in -3.0..3.0f64,
        ) {
            let f = soft_hand::finger();
            let q = f.constrained(bend * f.max_bending, abd * f.max_abduction).unwrap();
            let r = f.motor_torques(&q, &[feb, fel], &PinchContact::fingertip(&f)).unwrap();
            prop_assert!(r.tensions.iter().all(|&t| t >= 0.0));
            // Balance in the least-squares sense: when the bending cable
            // pulls, the mismatch has no component along its torques; when
            // it would have to push, it is slack.
            let mismatch = Vector4::from(r.joint_torques) - Vector4::from(r.required_torques);
            let jr = f.cable_jacobian();
            if r.status == StaticsStatus::Balanced {
                prop_assert!(jr.row(0).dot(&mismatch.transpose()).abs() <= 1e-6 * (1.0 + Vector4::from(r.required_torques).norm()));
            }
            if r.status == StaticsStatus::CableWouldPush {
                prop_assert!(r.tensions[0] < 1e-4);
            }
            // The lateral torque is always matched exactly.
            prop_assert!(mismatch[3].abs() <= 1e-6 * (1.0 + r.required_torques[3].abs()));
        }
    }
}
