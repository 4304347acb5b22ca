//! The adjusted pseudo-rigid link model of a cable-driven soft finger,
//! section III-A of the soft-hand paper, Eq. (1)-(13).

use crate::error::{Error, Result};
use phalanx_math::check;
use phalanx_math::na::{Matrix2, Matrix2x4, Matrix3x2, Matrix3x4, Vector2, Vector3};

/// A rotation-centre offset component that is a second-order polynomial of
/// its joint angle, Eq. (3)-(4): `o(q) = linear · q + quadratic · q²`.
///
/// Units: `linear` in m/rad, `quadratic` in m/rad² (q in radians). Table II
/// of the soft-hand paper prints the coefficients without units; read as mm/rad and mm/rad²
/// they give offsets of a few millimetres over the bending range and an
/// adjusted fingertip that differs from the plain model by millimetres,
/// which is what the paper's RMSE (0.86 mm adjusted against 6.23 mm plain)
/// requires. Read with q in degrees they would give metres of offset.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Quadratic {
    /// First-order coefficient, m/rad.
    pub linear: f64,
    /// Second-order coefficient, m/rad².
    pub quadratic: f64,
}

impl Quadratic {
    /// `o(q)`.
    #[inline]
    pub fn at(&self, q: f64) -> f64 {
        q * (self.linear + self.quadratic * q)
    }

    /// `do/dq`.
    #[inline]
    pub fn slope(&self, q: f64) -> f64 {
        self.linear + 2.0 * self.quadratic * q
    }
}

/// Offset of a flexion (F/E) joint's rotation centre in its local frame:
/// `x` across the finger in the bending direction, `z` along it
/// (α, β of Eq. (3)).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FlexionOffset {
    /// `o_x(q) = α_x q + β_x q²`.
    pub x: Quadratic,
    /// `o_z(q) = α_z q + β_z q²`.
    pub z: Quadratic,
}

/// Offset of the abduction (AD/AB) joint's rotation centre (γ, δ of
/// Eq. (4)).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AbductionOffset {
    /// `o_dy(q_d) = γ_y q_d + δ_y q_d²`.
    pub y: Quadratic,
    /// `o_dz(q_d) = γ_z q_d + δ_z q_d²`.
    pub z: Quadratic,
}

/// How many flexion joints a finger has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum FlexionJoints {
    /// DIP, PIP and MCP: joints a, b, c (the four fingers).
    Three,
    /// PIP and MCP only: joints b, c (the thumb); `q_a` has no effect and
    /// `l_a` must be zero.
    Two,
}

impl FlexionJoints {
    /// Number of flexion joints.
    pub fn count(self) -> usize {
        match self {
            Self::Three => 3,
            Self::Two => 2,
        }
    }
}

/// Segment lengths of Fig. 4 and Table I of the soft-hand paper, metres.
///
/// From the palm outward: `l_e` (base extension), `l_d` (extension at the
/// abduction joint), then the phalanges `l_c` (proximal, after joint c),
/// `l_b` (after joint b) and `l_a` (distal, after joint a).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[allow(missing_docs)]
pub struct Segments {
    pub l_a: f64,
    pub l_b: f64,
    pub l_c: f64,
    pub l_d: f64,
    pub l_e: f64,
}

/// A cable-driven soft finger: three (or two) flexion joints driven by one
/// cable, one abduction joint driven by an antagonistic cable pair, each
/// cable wound on a motor spool.
///
/// Joint vector `q = [q_a, q_b, q_c, q_d]` in radians: `q_a` distal, `q_c`
/// proximal flexion, `q_d` abduction. The straight finger (`q = 0`) is the
/// rest pose of the elastic joints. Positions are in metres in the finger
/// frame: `z` along the straight finger from its base, `x` the bending
/// direction, `y` the abduction direction.
///
/// ```
/// use phalanx_kinematics::presets::soft_hand;
/// let finger = soft_hand::finger();
/// let tip = finger.fingertip(&[0.0; 4])?;
/// assert!((tip.z - 0.121).abs() < 1e-12); // 31 + 29 + 31 + 15 + 15 mm
/// let q = 30f64.to_radians();
/// let bent = finger.fingertip(&[q, q, q, 0.0])?;
/// assert!(bent.x > 0.05 && bent.z < tip.z);
/// # Ok::<(), phalanx_kinematics::Error>(())
/// ```
///
/// A finger is built from its [`SoftFingerParams`] by [`SoftFinger::new`],
/// which checks them once (and so does loading one); it then reads them
/// through `Deref` (`finger.max_bending`) and cannot be changed into an
/// invalid one.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "SoftFingerParams", into = "SoftFingerParams")
)]
pub struct SoftFinger {
    params: SoftFingerParams,
}

impl TryFrom<SoftFingerParams> for SoftFinger {
    type Error = Error;
    fn try_from(params: SoftFingerParams) -> Result<Self> {
        Self::new(params)
    }
}

impl From<SoftFinger> for SoftFingerParams {
    fn from(finger: SoftFinger) -> Self {
        finger.params
    }
}

impl core::ops::Deref for SoftFinger {
    type Target = SoftFingerParams;
    fn deref(&self) -> &SoftFingerParams {
        &self.params
    }
}

/// The parameters of a [`SoftFinger`], as plain data (Tables I-III of
/// the soft-hand paper for the presets); [`SoftFinger::new`] checks them.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SoftFingerParams {
    /// Three flexion joints (fingers) or two (thumb).
    pub flexion_joints: FlexionJoints,
    /// Segment lengths, metres.
    pub segments: Segments,
    /// Rotation-centre offset of every flexion joint (Eq. (3)).
    pub flexion_offset: FlexionOffset,
    /// Rotation-centre offset of the abduction joint (Eq. (4)).
    pub abduction_offset: AbductionOffset,
    /// Radius `r = r_a = r_b = r_c` at which the bending cable passes the
    /// flexion joints, metres (Eq. (7)).
    pub flexion_radius: f64,
    /// Radius `r_d` of the abduction cables, metres.
    pub abduction_radius: f64,
    /// Spool radius of the bending motor `r_mb`, metres (Eq. (9)).
    pub bend_spool_radius: f64,
    /// Spool radius of the lateral motor `r_ml`, metres.
    pub lateral_spool_radius: f64,
    /// Elastic coefficient `e_a = e_b = e_c` of each flexion joint, N·m/rad
    /// (Eq. (16)).
    pub flexion_stiffness: f64,
    /// Elastic coefficient `e_d` of the abduction joint, N·m/rad.
    pub abduction_stiffness: f64,
    /// Largest fingertip bending angle (sum of the flexion joints), rad.
    pub max_bending: f64,
    /// Largest abduction angle either way, rad.
    pub max_abduction: f64,
}

/// The planar chain of the flexion joints: the in-plane point
/// `v = [a1, b1]` of Eq. (2) and its partial derivatives.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Planar {
    pub(crate) v: Vector2<f64>,
    /// `∂v/∂q_a, ∂v/∂q_b, ∂v/∂q_c`.
    pub(crate) dv: [Vector2<f64>; 3],
    /// Direction of flexion of the last segment, `[cos θ, −sin θ]` with θ
    /// the sum of the flexion angles.
    pub(crate) normal: Vector2<f64>,
}

/// The chain of [`SoftFinger::planar`] before differentiation.
struct Links {
    n: usize,
    angles: [f64; 3],
    segment: [Vector2<f64>; 3],
    frame: [Matrix2<f64>; 3],
    point: Vector2<f64>,
}

/// `[[cos t, sin t], [−sin t, cos t]]`, the rotation of Eq. (2).
#[inline]
fn rot(t: f64) -> Matrix2<f64> {
    let (s, c) = t.sin_cos();
    Matrix2::new(c, s, -s, c)
}

/// `K v` with `K = [[0, 1], [−1, 0]]`, so that `d/dt rot(t) = rot(t) K`.
#[inline]
fn k(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(v.y, -v.x)
}

impl SoftFinger {
    /// A finger of checked `params`.
    ///
    /// # Errors
    ///
    /// As [`SoftFingerParams::validate`].
    pub fn new(params: SoftFingerParams) -> Result<Self> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The parameters.
    pub fn params(&self) -> &SoftFingerParams {
        &self.params
    }
}

impl SoftFingerParams {
    /// Checks that every parameter is finite, lengths and radii are
    /// non-negative (radii and stiffnesses positive), `l_a` is zero for a
    /// two-joint finger, and the limits are positive.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] naming the first bad parameter.
    pub fn validate(&self) -> Result<()> {
        let s = &self.segments;
        let o = &self.flexion_offset;
        let d = &self.abduction_offset;
        let finite = [
            (
                "flexion_offset",
                [o.x.linear, o.x.quadratic, o.z.linear, o.z.quadratic],
            ),
            (
                "abduction_offset",
                [d.y.linear, d.y.quadratic, d.z.linear, d.z.quadratic],
            ),
        ];
        for (name, values) in finite {
            if let Some(&value) = values.iter().find(|v| !v.is_finite()) {
                return Err(Error::InvalidParameter {
                    name,
                    value,
                    reason: "must be finite",
                });
            }
        }
        for (name, value) in [
            ("l_a", s.l_a),
            ("l_b", s.l_b),
            ("l_c", s.l_c),
            ("l_d", s.l_d),
            ("l_e", s.l_e),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::InvalidParameter {
                    name,
                    value,
                    reason: "segment lengths must be finite and non-negative",
                });
            }
        }
        if self.flexion_joints == FlexionJoints::Two && s.l_a != 0.0 {
            return Err(Error::InvalidParameter {
                name: "l_a",
                value: s.l_a,
                reason: "a two-joint finger has no distal segment l_a",
            });
        }
        for (name, value) in [
            ("flexion_radius", self.flexion_radius),
            ("abduction_radius", self.abduction_radius),
            ("bend_spool_radius", self.bend_spool_radius),
            ("lateral_spool_radius", self.lateral_spool_radius),
            ("flexion_stiffness", self.flexion_stiffness),
            ("abduction_stiffness", self.abduction_stiffness),
            ("max_bending", self.max_bending),
            ("max_abduction", self.max_abduction),
        ] {
            check::positive(name, value)?;
        }
        Ok(())
    }
}

impl SoftFinger {
    /// The same finger with all rotation-centre offsets zero: the plain
    /// pseudo-rigid link model of Fig. 4(b) and (d).
    pub fn without_offsets(&self) -> Self {
        // Zero offsets keep the parameters valid.
        Self {
            params: SoftFingerParams {
                flexion_offset: FlexionOffset::default(),
                abduction_offset: AbductionOffset::default(),
                ..self.params.clone()
            },
        }
    }

    /// The segments and frames of the planar flexion chain up to a point at
    /// `distal` metres along the last segment.
    fn links(&self, q: &[f64; 4], distal: f64) -> Links {
        // A constant joint count lets the compiler unroll the chain.
        match self.flexion_joints {
            FlexionJoints::Three => self.links_n::<3>(q, distal),
            FlexionJoints::Two => self.links_n::<2>(q, distal),
        }
    }

    #[inline(always)]
    fn links_n<const N: usize>(&self, q: &[f64; 4], distal: f64) -> Links {
        let s = &self.segments;
        let o = &self.flexion_offset;
        let offset = |qj: f64| Vector2::new(o.x.at(qj), o.z.at(qj));
        // Joints from the palm outward (c, b, a), with the length of the
        // segment that follows each joint; the thumb stops after b.
        let angles = [q[2], q[1], q[0]];
        let lengths = [s.l_c, s.l_b, s.l_a];
        // Each segment vector carries the rotation-centre offset of the next
        // joint; the last one ends at the requested point.
        let mut segment = [Vector2::zeros(); 3];
        let mut frame = [Matrix2::identity(); 3];
        let mut cumulative = 0.0;
        let mut point = Vector2::new(0.0, s.l_d) + offset(angles[0]);
        for j in 0..N {
            segment[j] = if j + 1 < N {
                Vector2::new(0.0, lengths[j]) + offset(angles[j + 1])
            } else {
                Vector2::new(0.0, distal)
            };
            cumulative += angles[j];
            frame[j] = rot(cumulative);
            point += frame[j] * segment[j];
        }
        Links {
            n: N,
            angles,
            segment,
            frame,
            point,
        }
    }

    /// The planar point `[a1, b1]` of Eq. (2) and its partial derivatives.
    pub(crate) fn planar(&self, q: &[f64; 4], distal: f64) -> Planar {
        let Links {
            n,
            angles,
            segment,
            frame,
            point,
        } = self.links(q, distal);
        let o = &self.flexion_offset;
        let slope = |qj: f64| Vector2::new(o.x.slope(qj), o.z.slope(qj));
        // ∂v/∂q_j: the joint's own offset slope, in the frame before it, plus
        // every segment from j outward turning with it.
        let mut tail = Vector2::zeros();
        let mut partial = [Vector2::zeros(); 3];
        for j in (0..n).rev() {
            tail += frame[j] * k(segment[j]);
            let own = if j == 0 {
                slope(angles[0])
            } else {
                frame[j - 1] * slope(angles[j])
            };
            partial[j] = tail + own;
        }
        // Back to the order [q_a, q_b, q_c]; q_a has no effect on a thumb.
        let dv = match self.flexion_joints {
            FlexionJoints::Three => [partial[2], partial[1], partial[0]],
            FlexionJoints::Two => [Vector2::zeros(), partial[1], partial[0]],
        };
        let last = frame[n - 1];
        Planar {
            v: point,
            dv,
            normal: Vector2::new(last[(0, 0)], last[(1, 0)]),
        }
    }

    /// Fingertip position `P = [x, y, z]`, Eq. (1)-(4) of
    /// the soft-hand paper, in metres in the finger frame.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite joint angle, or a
    /// position that overflows `f64`.
    #[inline]
    pub fn fingertip(&self, q: &[f64; 4]) -> Result<Vector3<f64>> {
        check::all_finite("q", q)?;
        let tip = self.tip(q);
        check::all_finite("fingertip", tip.as_slice())?;
        Ok(tip)
    }

    /// [`SoftFinger::fingertip`] for joints the caller has checked.
    #[inline]
    pub(crate) fn tip(&self, q: &[f64; 4]) -> Vector3<f64> {
        let links = self.links(q, self.segments.l_a_or_last(self.flexion_joints));
        self.lift(links.point, q[3])
    }

    /// Eq. (1): the in-plane point `[a1, b1]` turned by the abduction joint.
    #[inline]
    fn lift(&self, v: Vector2<f64>, qd: f64) -> Vector3<f64> {
        let (sd, cd) = qd.sin_cos();
        let d = &self.abduction_offset;
        Vector3::new(
            v.x,
            d.y.at(qd) + v.y * sd,
            self.segments.l_e + d.z.at(qd) + v.y * cd,
        )
    }

    /// The Jacobian `J_P = ∂P/∂q` (3×4) of Eq. (5), analytic, including the
    /// derivatives of the angle-dependent offsets.
    ///
    /// # Errors
    ///
    /// As [`SoftFinger::fingertip`].
    #[inline]
    pub fn jacobian(&self, q: &[f64; 4]) -> Result<Matrix3x4<f64>> {
        Ok(self.fingertip_and_jacobian(q)?.1)
    }

    /// Fingertip position and `J_P` together, sharing the work.
    ///
    /// # Errors
    ///
    /// As [`SoftFinger::fingertip`].
    #[inline]
    pub fn fingertip_and_jacobian(&self, q: &[f64; 4]) -> Result<(Vector3<f64>, Matrix3x4<f64>)> {
        check::all_finite("q", q)?;
        let (tip, j) = self.tip_and_jacobian(q);
        check::all_finite("fingertip", tip.iter().chain(j.iter()).copied())?;
        Ok((tip, j))
    }

    /// [`SoftFinger::fingertip_and_jacobian`] for joints the caller has
    /// checked.
    #[inline]
    pub(crate) fn tip_and_jacobian(&self, q: &[f64; 4]) -> (Vector3<f64>, Matrix3x4<f64>) {
        let p = self.planar(q, self.segments.l_a_or_last(self.flexion_joints));
        let (sd, cd) = q[3].sin_cos();
        let d = &self.abduction_offset;
        let mut j = Matrix3x4::zeros();
        for (col, dv) in p.dv.iter().enumerate() {
            j[(0, col)] = dv.x;
            j[(1, col)] = dv.y * sd;
            j[(2, col)] = dv.y * cd;
        }
        j[(1, 3)] = d.y.slope(q[3]) + p.v.y * cd;
        j[(2, 3)] = d.z.slope(q[3]) - p.v.y * sd;
        (self.lift(p.v, q[3]), j)
    }

    /// `J_r` of Eq. (7) (2×4): joint angles to cable displacements
    /// `[d_b, d_l]`. A thumb's cable does not pass a joint a.
    pub fn cable_jacobian(&self) -> Matrix2x4<f64> {
        let r = self.flexion_radius;
        let ra = if self.flexion_joints == FlexionJoints::Three {
            r
        } else {
            0.0
        };
        Matrix2x4::new(ra, r, r, 0.0, 0.0, 0.0, 0.0, self.abduction_radius)
    }

    /// `J_m` of Eq. (9) (2×2): motor angles to cable displacements.
    pub fn motor_jacobian(&self) -> Matrix2<f64> {
        Matrix2::new(self.bend_spool_radius, 0.0, 0.0, self.lateral_spool_radius)
    }

    /// `J_P J_r⁺ J_m` of Eq. (11) (3×2): fingertip motion per motor
    /// rotation. `J_r⁺` spreads a cable displacement equally over the
    /// joints it passes, which is the cable constraint `q_a = q_b = q_c`.
    ///
    /// # Errors
    ///
    /// As [`SoftFinger::fingertip`], also when the product overflows.
    pub fn motor_to_fingertip_jacobian(&self, q: &[f64; 4]) -> Result<Matrix3x2<f64>> {
        let j = self.jacobian(q)? * self.constraint_map() * self.motor_jacobian();
        check::all_finite("motor-to-fingertip Jacobian", j.iter().copied())?;
        Ok(j)
    }

    /// `J_r⁺` (4×2): cable displacements to joint angles under the cable
    /// constraint. The rows of `J_r` are orthogonal, so
    /// `J_r⁺ = J_rᵀ (J_r J_rᵀ)⁻¹` is diagonal scaling of `J_rᵀ`.
    fn constraint_map(&self) -> phalanx_math::na::Matrix4x2<f64> {
        let jr = self.cable_jacobian();
        let mut map = jr.transpose();
        let bend = jr.row(0).norm_squared();
        let lateral = jr.row(1).norm_squared();
        map.column_mut(0).unscale_mut(bend);
        map.column_mut(1).unscale_mut(lateral);
        map
    }

    /// The joint angles that motor angles `[q_mb, q_ml]` (rad) produce under
    /// the cable constraint: `Q = J_r⁺ J_m Q_m`, Eq. (10).
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite motor angle, or joint
    /// angles that overflow `f64`.
    pub fn joints_from_motors(&self, motors: &[f64; 2]) -> Result<[f64; 4]> {
        check::all_finite("motor angles", motors)?;
        let q =
            self.constraint_map() * (self.motor_jacobian() * Vector2::new(motors[0], motors[1]));
        let q = [q[0], q[1], q[2], q[3]];
        check::all_finite("joint angles", q)?;
        Ok(q)
    }

    /// Motor angles `[q_mb, q_ml]` (rad) for joint angles `q`:
    /// `Q_m = J_m⁻¹ J_r Q`, Eq. (10) and (13).
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite joint angle;
    /// [`Error::InvalidParameter`] for joints whose motor angles lie
    /// outside [`SoftFinger::motor_limits`] (beyond the finger's bending or
    /// abduction), which no motor could reach.
    pub fn motors_from_joints(&self, q: &[f64; 4]) -> Result<[f64; 2]> {
        check::all_finite("q", q)?;
        let motors = self.motors_of(q);
        for (name, m, (lo, hi)) in [
            ("bend motor angle", motors[0], self.motor_limits()[0]),
            ("lateral motor angle", motors[1], self.motor_limits()[1]),
        ] {
            // Round-off of joints at their limits must still pass.
            let slack = 1e-9 * (1.0 + hi.abs().max(lo.abs()));
            check::in_range(
                name,
                m,
                (lo - slack, hi + slack),
                "outside the motor's range",
            )?;
        }
        Ok(motors)
    }

    /// [`SoftFinger::motors_from_joints`] for joints the caller has checked.
    pub(crate) fn motors_of(&self, q: &[f64; 4]) -> [f64; 2] {
        let d = self.cable_jacobian() * phalanx_math::na::Vector4::new(q[0], q[1], q[2], q[3]);
        [
            d[0] / self.bend_spool_radius,
            d[1] / self.lateral_spool_radius,
        ]
    }

    /// The range of each motor, `[(0, bend), (−lateral, lateral)]` (rad):
    /// the bend motor's angle at full bending and the lateral motor's at
    /// full abduction, through Eq. (10). Controllers clamp motor commands
    /// to these.
    pub fn motor_limits(&self) -> [(f64, f64); 2] {
        let bend = self.motors_of(&self.joints(self.max_bending, 0.0))[0];
        let lateral = self.motors_of(&self.joints(0.0, self.max_abduction))[1].abs();
        [(0.0, bend), (-lateral, lateral)]
    }

    /// The joint vector of a fingertip bending angle (the sum of the
    /// flexion angles) and an abduction angle, under the cable constraint.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite angle.
    pub fn constrained(&self, bending: f64, abduction: f64) -> Result<[f64; 4]> {
        check::all_finite("bending and abduction", [bending, abduction])?;
        Ok(self.joints(bending, abduction))
    }

    /// [`SoftFinger::constrained`] for angles the caller has checked.
    pub(crate) fn joints(&self, bending: f64, abduction: f64) -> [f64; 4] {
        let q = bending / self.flexion_joints.count() as f64;
        match self.flexion_joints {
            FlexionJoints::Three => [q, q, q, abduction],
            FlexionJoints::Two => [0.0, q, q, abduction],
        }
    }
}

impl Segments {
    /// Length of the last phalanx: `l_a` for three flexion joints, `l_b`
    /// for two.
    pub(crate) fn l_a_or_last(&self, joints: FlexionJoints) -> f64 {
        match joints {
            FlexionJoints::Three => self.l_a,
            FlexionJoints::Two => self.l_b,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::soft_hand;
    use approx::{assert_relative_eq, relative_eq};
    use phalanx_math::central_difference_jacobian;
    use proptest::prelude::*;

    /// Eq. (1)-(4) transcribed literally for the four-joint finger, as the
    /// reference for the general implementation.
    fn eq1_literal(f: &SoftFinger, q: &[f64; 4]) -> Vector3<f64> {
        let s = &f.segments;
        let o = &f.flexion_offset;
        let off = |qj: f64| Vector2::new(o.x.at(qj), o.z.at(qj));
        let (oa, ob, oc) = (off(q[0]), off(q[1]), off(q[2]));
        let v = Vector2::new(oc.x, s.l_d + oc.y)
            + rot(q[2]) * Vector2::new(ob.x, s.l_c + ob.y)
            + rot(q[1] + q[2]) * Vector2::new(oa.x, s.l_b + oa.y)
            + rot(q[0] + q[1] + q[2]) * Vector2::new(0.0, s.l_a);
        let d = &f.abduction_offset;
        Vector3::new(
            v.x,
            d.y.at(q[3]) + v.y * q[3].sin(),
            s.l_e + d.z.at(q[3]) + v.y * q[3].cos(),
        )
    }

    #[test]
    fn matches_eq1_literally() {
        let f = soft_hand::finger();
        for q in [
            [0.1, 0.2, 0.3, 0.1],
            [0.8, 0.5, 0.2, -0.4],
            [0.0, 0.0, 0.0, 0.5],
        ] {
            assert_relative_eq!(
                f.fingertip(&q).unwrap(),
                eq1_literal(&f, &q),
                epsilon = 1e-15
            );
        }
    }

    #[test]
    fn zero_offsets_give_the_plain_model() {
        // Plain pseudo-rigid: rigid links on fixed revolute joints.
        let f = soft_hand::finger().without_offsets();
        let s = f.segments;
        let [qa, qb, qc, qd]: [f64; 4] = [0.3, 0.4, 0.5, 0.2];
        let a1 = s.l_c * qc.sin() + s.l_b * (qb + qc).sin() + s.l_a * (qa + qb + qc).sin();
        let b1 = s.l_d + s.l_c * qc.cos() + s.l_b * (qb + qc).cos() + s.l_a * (qa + qb + qc).cos();
        let expected = Vector3::new(a1, b1 * qd.sin(), s.l_e + b1 * qd.cos());
        assert_relative_eq!(
            f.fingertip(&[qa, qb, qc, qd]).unwrap(),
            expected,
            epsilon = 1e-15
        );
    }

    #[test]
    fn offsets_are_millimetres() {
        // Over the bending range the adjusted model moves the tip by
        // millimetres, not metres or microns (Table II read as mm/rad).
        let f = soft_hand::finger();
        let plain = f.without_offsets();
        let q = f.constrained(145f64.to_radians(), 0.0).unwrap();
        let shift = (f.fingertip(&q).unwrap() - plain.fingertip(&q).unwrap()).norm();
        assert!(shift > 2e-3 && shift < 2e-2, "shift {shift} m");
    }

    #[test]
    fn thumb_ignores_q_a() {
        let t = soft_hand::thumb();
        let a = t.fingertip(&[0.0, 0.3, 0.4, 0.1]).unwrap();
        let b = t.fingertip(&[0.9, 0.3, 0.4, 0.1]).unwrap();
        assert_relative_eq!(a, b, epsilon = 1e-15);
        assert_eq!(
            t.jacobian(&[0.5, 0.3, 0.4, 0.1]).unwrap().column(0).norm(),
            0.0
        );
        assert_relative_eq!(
            t.fingertip(&[0.0; 4]).unwrap().z,
            0.032 + 0.033 + 0.018 + 0.018,
            epsilon = 1e-15
        );
    }

    #[test]
    fn motors_and_joints_round_trip() {
        let f = soft_hand::finger();
        let q = f.constrained(1.2, -0.3).unwrap();
        let m = f.motors_from_joints(&q).unwrap();
        // d_b = 3 r q; q_mb = d_b / r_mb.
        assert_relative_eq!(
            m[0],
            3.0 * f.flexion_radius * 0.4 / f.bend_spool_radius,
            epsilon = 1e-15
        );
        let back = f.joints_from_motors(&m).unwrap();
        for (a, b) in back.iter().zip(&q) {
            assert_relative_eq!(a, b, epsilon = 1e-14);
        }
    }

    #[test]
    fn new_rejects_bad_parameters() {
        let mut f = soft_hand::finger().params().clone();
        f.flexion_radius = 0.0;
        assert!(matches!(
            SoftFinger::new(f),
            Err(Error::InvalidParameter {
                name: "flexion_radius",
                ..
            })
        ));
        let mut t = soft_hand::thumb().params().clone();
        t.segments.l_a = 0.01;
        assert!(matches!(
            SoftFinger::new(t),
            Err(Error::InvalidParameter { name: "l_a", .. })
        ));
        let mut f = soft_hand::finger().params().clone();
        f.flexion_offset.x.linear = f64::NAN;
        assert!(SoftFinger::new(f).is_err());
        let good = soft_hand::finger();
        assert_eq!(SoftFinger::new(good.params().clone()).unwrap(), good);
    }

    #[cfg(feature = "serde")]
    #[test]
    fn a_loaded_finger_is_checked() {
        let f = soft_hand::finger();
        let json = serde_json::to_string(&f).unwrap();
        assert_eq!(serde_json::from_str::<SoftFinger>(&json).unwrap(), f);
        let bad = json.replace("\"flexion_radius\":0.00435", "\"flexion_radius\":-1.0");
        assert_ne!(bad, json);
        assert!(serde_json::from_str::<SoftFinger>(&bad).is_err());
    }

    #[test]
    fn eq11_matches_finite_differences_of_motor_angles() {
        let f = soft_hand::finger();
        let m0 = [1.1, -0.4];
        let tip = |m: &[f64], out: &mut [f64]| {
            let p = f
                .fingertip(&f.joints_from_motors(&[m[0], m[1]]).unwrap())
                .unwrap();
            out.copy_from_slice(p.as_slice());
        };
        let numeric = central_difference_jacobian(tip, &m0, 3).unwrap();
        let analytic = f
            .motor_to_fingertip_jacobian(&f.joints_from_motors(&m0).unwrap())
            .unwrap();
        for r in 0..3 {
            for c in 0..2 {
                assert_relative_eq!(analytic[(r, c)], numeric[(r, c)], epsilon = 1e-9);
            }
        }
    }

    #[test]
    fn huge_joints_are_errors_not_infinities() {
        // Found by the hostile-joints property: a finite J_P of joints near
        // 1e154 rad overflowed in the product with the cable maps.
        let f = soft_hand::finger();
        let q = [5.2888081143323324e154, 1e154, 1e154, 1e154];
        assert!(f.motor_to_fingertip_jacobian(&q).is_err());
    }

    #[test]
    fn motor_angles_beyond_the_motors_range_are_refused() {
        // Before, joints far past the bending limit gave a bend motor angle
        // of 23.7 rad, which went to the motor.
        let f = soft_hand::finger();
        assert!(matches!(
            f.motors_from_joints(&[3.0, 3.0, 3.0, 0.0]),
            Err(Error::InvalidParameter {
                name: "bend motor angle",
                ..
            })
        ));
        let full = f.constrained(f.max_bending, f.max_abduction).unwrap();
        let [bend, lateral] = f.motors_from_joints(&full).unwrap();
        let [(_, b), (_, l)] = f.motor_limits();
        assert!((bend - b).abs() < 1e-12 && (lateral - l).abs() < 1e-12);
    }

    proptest! {
        /// Any joints, motors and angles: every map of the finger returns
        /// finite values or an error.
        #[test]
        fn hostile_joints_give_finite_values_or_errors(q in phalanx_testkit::hostile_vec(4), m in phalanx_testkit::hostile_vec(2)) {
            let f = soft_hand::finger();
            let q = [q[0], q[1], q[2], q[3]];
            let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
            if let Ok(p) = f.fingertip(&q) { prop_assert!(finite(p.as_slice())); }
            if let Ok((p, j)) = f.fingertip_and_jacobian(&q) { prop_assert!(finite(p.as_slice()) && finite(j.as_slice())); }
            if let Ok(j) = f.motor_to_fingertip_jacobian(&q) { prop_assert!(finite(j.as_slice())); }
            if let Ok(w) = f.manipulability(&q) { prop_assert!(w.is_finite()); }
            if let Ok(motors) = f.motors_from_joints(&q) { prop_assert!(finite(&motors)); }
            if let Ok(joints) = f.joints_from_motors(&[m[0], m[1]]) { prop_assert!(finite(&joints)); }
            if let Ok(joints) = f.constrained(m[0], m[1]) { prop_assert!(finite(&joints)); }
            let contact = crate::PinchContact::fingertip(&f);
            if let Ok(t) = f.required_joint_torques(&q, &[m[0], m[1]], &contact) { prop_assert!(finite(t.as_slice())); }
        }
    }

    proptest! {
        #[test]
        fn jacobian_matches_finite_differences(
            qa in 0.0..1.0f64, qb in 0.0..1.0f64, qc in 0.0..1.0f64, qd in -0.6..0.6f64,
            thumb in any::<bool>(),
        ) {
            let f = if thumb { soft_hand::thumb() } else { soft_hand::finger() };
            let q = [qa, qb, qc, qd];
            let numeric = central_difference_jacobian(
                |x: &[f64], out: &mut [f64]| {
                    let p = f.fingertip(&[x[0], x[1], x[2], x[3]]).unwrap();
                    out.copy_from_slice(p.as_slice());
                },
                &q,
                3,
            ).unwrap();
            let analytic = f.jacobian(&q).unwrap();
            for r in 0..3 {
                for c in 0..4 {
                    prop_assert!(relative_eq!(analytic[(r, c)], numeric[(r, c)], epsilon = 1e-9));
                }
            }
        }
    }
}
