//! Serial chains of revolute and prismatic joints: forward kinematics,
//! geometric Jacobians and inverse kinematics.
//!
//! Every joint is a fixed `origin` transform from the previous joint's
//! frame, followed by a motion along or about its `axis`, as in URDF. A
//! Denavit–Hartenberg table converts to this form exactly
//! ([`SerialChain::from_dh`]): the constant part of each DH link moves into
//! the origin of the next joint, and the last one into the tool.

mod ik;
mod qp;
mod urdf;
mod workspace;

pub use ik::{
    ARM_ATTEMPT_ITERATIONS, ARM_ATTEMPTS, ARM_STALL_WINDOW, DlsIk, IkTarget, MAX_STALL_WINDOW,
};
pub use qp::QpIk;
pub(crate) use urdf::{moving_joint, parent_joints, pose};
pub use workspace::{ChainSample, MAX_WORKSPACE_SAMPLES};

use crate::error::{Error, Result};
use phalanx_math::check;
use phalanx_math::na::{
    Isometry3, Matrix3, Matrix3xX, Matrix6xX, Quaternion, Rotation3, Translation3, Unit,
    UnitQuaternion, Vector3,
};
use phalanx_math::{Convention, Coupling, DhLink, JointType, Limits};
use std::f64::consts::TAU;

/// One joint of a chain.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Joint {
    /// Joint name, unique in the chain.
    pub name: String,
    /// Rotation about, or translation along, the axis.
    pub kind: JointType,
    /// Pose of this joint's frame in the previous joint's frame (metres).
    pub origin: Isometry3<f64>,
    /// Axis of motion in this joint's frame.
    pub axis: Unit<Vector3<f64>>,
    /// Limits in the joint's unit (rad or m), if the joint has any.
    pub limits: Option<Limits>,
    /// Coupling to another joint (URDF `<mimic>`), if the joint is not
    /// independent.
    pub mimic: Option<Coupling>,
}

/// Where a joint's value comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    Variable(usize),
    Mimic {
        variable: usize,
        ratio: f64,
        offset: f64,
    },
}

/// A serial chain: base transform, joints, tool transform.
///
/// The joint vector `q` holds one value per independent joint (radians or
/// metres), in chain order; mimic joints are computed from their masters.
///
/// ```
/// use phalanx_kinematics::presets::extra_fingers;
/// let thumb = extra_fingers::robotic_thumb();
/// let tip = thumb.fk(&[0.0, 0.0, 0.0])?;
/// assert!((tip.translation.vector.x - 0.216).abs() < 1e-12); // 25 + 75 + 116 mm
/// let j = thumb.jacobian(&[0.1, 0.2, 0.3])?;
/// assert_eq!(j.shape(), (6, 3));
/// # Ok::<(), phalanx_kinematics::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "ChainData", into = "ChainData"))]
pub struct SerialChain {
    joints: Vec<Joint>,
    base: Isometry3<f64>,
    tool: Isometry3<f64>,
    sources: Vec<Source>,
    dof: usize,
    /// The same joints re-expressed to move along or about z
    /// ([`ZJoint`]), the base folded into the first: what FK and the
    /// Jacobian run on.
    z_joints: Vec<ZJoint>,
    /// The tool from the last joint's z-frame (the base's, with none).
    z_tool: (Matrix3<f64>, Vector3<f64>),
    /// [`SerialChain::variable_turns`], worked out once.
    turns: Vec<bool>,
}

/// A joint in a frame turned so that its axis is z. FK then turns two
/// columns of a rotation matrix per joint, where the joint's own frame
/// would need a rotation about an arbitrary axis; the turn is undone in
/// the next joint's offset, so that every pose comes out the same.
#[derive(Debug, Clone, PartialEq)]
struct ZJoint {
    /// From the previous z-frame to this one, before the motion: the
    /// rotation's columns, and the offset.
    rotation: [[f64; 3]; 3],
    translation: [f64; 3],
    prismatic: bool,
}

/// A rotation whose third column is `axis`: exact (entries 0 and ±1)
/// for the coordinate axes of most URDFs.
fn turn_to(axis: &Vector3<f64>) -> Matrix3<f64> {
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let a = (helper - axis * helper.dot(axis)).normalize();
    let b = axis.cross(&a);
    Matrix3::from_columns(&[a, b, *axis])
}

/// `t` as a rotation matrix and a translation.
fn parts(t: &Isometry3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    (
        t.rotation.to_rotation_matrix().into_inner(),
        t.translation.vector,
    )
}

/// A frame as FK computes it: the rotation's columns, and the origin.
pub(super) type Frame = ([[f64; 3]; 3], [f64; 3]);

/// A frame as a pose, if all of its numbers are finite.
fn finite_frame(what: &'static str, (columns, origin): &Frame) -> Result<Isometry3<f64>> {
    check::all_finite(what, columns.as_flattened().iter().chain(origin))?;
    let rotation = Matrix3::from_column_slice(columns.as_flattened());
    let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation));
    Ok(Isometry3::from_parts(Translation3::from(*origin), r))
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    SerialChain as ChainData {
        joints: Vec<Joint>,
        base: Isometry3<f64>,
        tool: Isometry3<f64>,
    }
    load(d) => SerialChain::new(d.joints, d.base, d.tool);
    save;
}

/// How far from 1 the norm of a loaded unit quaternion or axis may be.
/// Files written with six or more digits pass; anything else is not a
/// rotation and would scale the chain.
const UNIT_TOLERANCE: f64 = 1e-6;

/// Largest length a chain holds, metres: each coordinate of a joint
/// origin, of the base and of the tool, and each end of a prismatic
/// joint's travel (an unlimited prismatic joint travels this far in IK).
/// A kilometre is far beyond any hand or arm; with it, every pose,
/// Jacobian and IK residual of a chain stays finite.
pub const MAX_CHAIN_LENGTH: f64 = 1e3;

fn check_isometry(what: &'static str, t: &Isometry3<f64>) -> Result<()> {
    let values = [
        t.translation.x,
        t.translation.y,
        t.translation.z,
        t.rotation.w,
        t.rotation.i,
        t.rotation.j,
        t.rotation.k,
    ];
    check::all_finite(what, values)?;
    check_unit(what, t.rotation.as_ref().norm())
}

/// `t` checked as [`check_isometry`] does, with its offset inside
/// ±[`MAX_CHAIN_LENGTH`].
pub(crate) fn check_offset(what: &'static str, t: &Isometry3<f64>) -> Result<()> {
    check_isometry(what, t)?;
    for &x in t.translation.vector.iter() {
        check_length(what, x)?;
    }
    Ok(())
}

pub(crate) fn check_length(what: &'static str, x: f64) -> Result<()> {
    check::in_range(
        what,
        x,
        (-MAX_CHAIN_LENGTH, MAX_CHAIN_LENGTH),
        "must lie within MAX_CHAIN_LENGTH (1 km)",
    )?;
    Ok(())
}

/// The range IK moves a joint value in: its electrical limits, or without
/// limits unbounded for a revolute joint (only sines and cosines of it
/// are taken) and ±[`MAX_CHAIN_LENGTH`] for a prismatic one.
pub(crate) fn travel(joint: &Joint) -> (f64, f64) {
    match (joint.limits, joint.kind) {
        (Some(l), _) => l.electrical(),
        (None, JointType::Revolute) => (f64::NEG_INFINITY, f64::INFINITY),
        (None, JointType::Prismatic) => (-MAX_CHAIN_LENGTH, MAX_CHAIN_LENGTH),
    }
}

fn check_unit(what: &'static str, norm: f64) -> Result<()> {
    if (norm - 1.0).abs() <= UNIT_TOLERANCE {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: what,
            value: norm,
            reason: "rotation or axis is not of unit norm",
        })
    }
}

/// `pose` if all of it is finite: finite inputs can still overflow
/// (origins near f64::MAX, a mimic ratio of 1e308).
pub(crate) fn finite_pose(what: &'static str, pose: Isometry3<f64>) -> Result<Isometry3<f64>> {
    let t = pose.translation.vector;
    let r = pose.rotation.as_ref();
    check::all_finite(what, [t.x, t.y, t.z, r.w, r.i, r.j, r.k])?;
    Ok(pose)
}

impl SerialChain {
    /// A chain from its joints, base and tool transforms.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite transforms or axes,
    /// [`Error::InvalidParameter`] for rotations or axes not of unit norm,
    /// for offsets or prismatic travel beyond ±[`MAX_CHAIN_LENGTH`],
    /// [`Error::DuplicateJoint`] for a name used twice, and
    /// [`Error::InvalidMimic`] for a mimic whose master is missing, later
    /// in the chain, or itself a mimic. Limits and couplings were checked
    /// when they were made.
    pub fn new(joints: Vec<Joint>, base: Isometry3<f64>, tool: Isometry3<f64>) -> Result<Self> {
        check_offset("base", &base)?;
        check_offset("tool", &tool)?;
        let mut sources = Vec::with_capacity(joints.len());
        let mut index = std::collections::HashMap::with_capacity(joints.len());
        let mut dof = 0;
        for (i, joint) in joints.iter().enumerate() {
            check_offset("joint origin", &joint.origin)?;
            check::all_finite("joint axis", joint.axis.as_slice())?;
            check_unit("joint axis", joint.axis.norm())?;
            if index.insert(joint.name.as_str(), i).is_some() {
                return Err(Error::DuplicateJoint {
                    joint: joint.name.clone(),
                });
            }
            let source = match &joint.mimic {
                None => {
                    dof += 1;
                    if joint.kind == JointType::Prismatic {
                        let (lo, hi) = travel(joint);
                        check_length("prismatic joint limit", lo)?;
                        check_length("prismatic joint limit", hi)?;
                    }
                    Source::Variable(dof - 1)
                }
                Some(m) => {
                    let master = index.get(m.master()).copied().filter(|&k| k < i);
                    match master.map(|k| (k, sources[k])) {
                        Some((k, Source::Variable(variable))) => {
                            if joint.kind == JointType::Prismatic {
                                // A coupled slide travels the master's
                                // range scaled: that range must be bounded.
                                let (lo, hi) = travel(&joints[k]);
                                for end in [lo, hi] {
                                    let x = if m.ratio() == 0.0 {
                                        m.offset()
                                    } else {
                                        m.ratio() * end + m.offset()
                                    };
                                    check_length("prismatic mimic travel", x)?;
                                }
                            }
                            Source::Mimic {
                                variable,
                                ratio: m.ratio(),
                                offset: m.offset(),
                            }
                        }
                        _ => {
                            return Err(Error::InvalidMimic {
                                joint: joint.name.clone(),
                                master: m.master().to_string(),
                            });
                        }
                    }
                }
            };
            sources.push(source);
        }
        let mut chain = Self {
            joints,
            base,
            tool,
            sources,
            dof,
            z_joints: Vec::new(),
            z_tool: (Matrix3::identity(), Vector3::zeros()),
            turns: Vec::new(),
        };
        chain.turn_to_z();
        chain.turns = chain.find_turns();
        Ok(chain)
    }

    /// Works out [`SerialChain::z_joints`] and the tool after them.
    fn turn_to_z(&mut self) {
        self.z_joints.clear();
        let mut before = parts(&self.base);
        let mut unturn = Matrix3::identity();
        for joint in &self.joints {
            let (r, p) = parts(&joint.origin);
            let turn = turn_to(&joint.axis);
            let (rb, pb) = before;
            let (rotation, translation) = (rb * r * turn, pb + rb * p);
            self.z_joints.push(ZJoint {
                rotation: [0, 1, 2].map(|c| rotation.column(c).into()),
                translation: translation.into(),
                prismatic: joint.kind == JointType::Prismatic,
            });
            unturn = turn.transpose();
            before = (unturn, Vector3::zeros());
        }
        let (r, p) = parts(&self.tool);
        let (rb, pb) = if self.joints.is_empty() {
            parts(&self.base)
        } else {
            (unturn, Vector3::zeros())
        };
        self.z_tool = (rb * r, pb + rb * p);
    }

    /// Runs FK over the z-joints, calling `each(i, axis, position)` after
    /// joint `i`'s motion (its z-frame's third column and origin); returns
    /// the tool's rotation and position.
    #[inline]
    pub(super) fn walk(
        &self,
        q: &[f64],
        mut each: impl FnMut(usize, &[f64; 3], &[f64; 3]),
    ) -> Frame {
        // The rotation's columns, written out: nalgebra's general 3 × 3
        // product cost a quarter more instructions than these few dozen
        // multiply-adds.
        let mut r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut p = [0.0; 3];
        for (i, z) in self.z_joints.iter().enumerate() {
            let (m, t) = (&z.rotation, &z.translation);
            for k in 0..3 {
                p[k] += r[0][k] * t[0] + r[1][k] * t[1] + r[2][k] * t[2];
            }
            let before = r;
            for (column, mc) in r.iter_mut().zip(m) {
                for k in 0..3 {
                    column[k] = before[0][k] * mc[0] + before[1][k] * mc[1] + before[2][k] * mc[2];
                }
            }
            let v = self.value(i, q);
            if z.prismatic {
                for (p, axis) in p.iter_mut().zip(r[2]) {
                    *p += axis * v;
                }
            } else {
                let (s, c) = phalanx_math::sin_cos(v);
                let [xs, ys, _] = &mut r;
                for (x, y) in xs.iter_mut().zip(ys.iter_mut()) {
                    (*x, *y) = (*x * c + *y * s, *y * c - *x * s);
                }
            }
            each(i, &r[2], &p);
        }
        // The tool: r · rt, and p + r · pt.
        let (rt, pt) = &self.z_tool;
        let mut rotation = [[0.0; 3]; 3];
        for (column, c) in rotation.iter_mut().zip(rt.column_iter()) {
            for k in 0..3 {
                column[k] = r[0][k] * c[0] + r[1][k] * c[1] + r[2][k] * c[2];
            }
        }
        for k in 0..3 {
            p[k] += r[0][k] * pt[0] + r[1][k] * pt[1] + r[2][k] * pt[2];
        }
        (rotation, p)
    }

    /// A chain from a Denavit–Hartenberg table (Eq. (1) of
    /// the extra-fingers paper for the standard convention), one link per
    /// joint, with optional limits per joint.
    ///
    /// # Errors
    ///
    /// As [`SerialChain::new`], plus [`Error::Math`] for invalid links and
    /// [`Error::InvalidParameter`] if `limits` is not empty and not one per
    /// link.
    pub fn from_dh(names: &[&str], links: &[DhLink], limits: &[Limits]) -> Result<Self> {
        if names.len() != links.len() || !(limits.is_empty() || limits.len() == links.len()) {
            return Err(Error::InvalidParameter {
                name: "dh table",
                value: links.len() as f64,
                reason: "needs one name per link, and no limits or one per link",
            });
        }
        let mut joints = Vec::with_capacity(links.len());
        // Standard DH: T_i = M(q_i) C_i with C_i the link at q = 0, so C_i
        // becomes the origin of joint i + 1 and the last one the tool.
        // Modified DH: T_i = C_i M(q_i), so C_i is joint i's own origin.
        let mut carried = Isometry3::identity();
        for (i, link) in links.iter().enumerate() {
            link.validate()?;
            let fixed = link.transform(0.0)?;
            let origin = match link.convention {
                Convention::Standard => std::mem::replace(&mut carried, fixed),
                Convention::Modified => carried * fixed,
            };
            if link.convention == Convention::Modified {
                carried = Isometry3::identity();
            }
            joints.push(Joint {
                name: names[i].to_string(),
                kind: link.joint,
                origin,
                axis: Vector3::z_axis(),
                limits: limits.get(i).copied(),
                mimic: None,
            });
        }
        Self::new(joints, Isometry3::identity(), carried)
    }

    /// The same chain with another base transform.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite transform,
    /// [`Error::InvalidParameter`] for an offset beyond ±[`MAX_CHAIN_LENGTH`].
    pub fn with_base(mut self, base: Isometry3<f64>) -> Result<Self> {
        check_offset("base", &base)?;
        self.base = base;
        self.turn_to_z();
        Ok(self)
    }

    /// The same chain with another tool transform, applied after the last
    /// joint (replacing the one `from_dh` derived).
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite transform,
    /// [`Error::InvalidParameter`] for an offset beyond ±[`MAX_CHAIN_LENGTH`].
    pub fn with_tool(mut self, tool: Isometry3<f64>) -> Result<Self> {
        check_offset("tool", &tool)?;
        self.tool = tool;
        self.turn_to_z();
        Ok(self)
    }

    /// Number of independent joint values.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// The joints, mimic joints included.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Base transform.
    pub fn base(&self) -> &Isometry3<f64> {
        &self.base
    }

    /// Tool transform.
    pub fn tool(&self) -> &Isometry3<f64> {
        &self.tool
    }

    /// Names of the independent joints, in `q` order.
    pub fn variable_names(&self) -> impl Iterator<Item = &str> {
        self.joints
            .iter()
            .zip(&self.sources)
            .filter(|(_, s)| matches!(s, Source::Variable(_)))
            .map(|(j, _)| j.name.as_str())
    }

    /// The limits of the independent joints, in `q` order; `None` for an
    /// unlimited one.
    pub fn variable_joint_limits(&self) -> Vec<Option<Limits>> {
        self.joints
            .iter()
            .zip(&self.sources)
            .filter(|(_, s)| matches!(s, Source::Variable(_)))
            .map(|(j, _)| j.limits)
            .collect()
    }

    /// Electrical limits of the independent joints, `(lower, upper)`;
    /// unlimited revolute joints give infinite bounds, unlimited prismatic
    /// ones ±[`MAX_CHAIN_LENGTH`]: the box the chain solvers clamp to.
    pub fn variable_limits(&self) -> Vec<(f64, f64)> {
        self.joints
            .iter()
            .zip(&self.sources)
            .filter(|(_, s)| matches!(s, Source::Variable(_)))
            .map(|(j, _)| travel(j))
            .collect()
    }

    /// For each independent joint, whether it may move by whole turns
    /// without changing any pose or leaving its limits: a revolute joint,
    /// unlimited or limited to a turn or more, that no mimic joint follows
    /// (a follower with a ratio other than 1 would move). IK brings its
    /// answers on such joints near the start.
    pub(crate) fn variable_turns(&self) -> &[bool] {
        &self.turns
    }

    fn find_turns(&self) -> Vec<bool> {
        // One pass over the sources, whatever the chain's length.
        let mut is_followed = vec![false; self.dof];
        for s in &self.sources {
            if let Source::Mimic { variable, .. } = s {
                is_followed[*variable] = true;
            }
        }
        let followed = |v: usize| is_followed[v];
        self.joints
            .iter()
            .zip(&self.sources)
            .filter_map(|(j, s)| match s {
                Source::Variable(v) => Some((j, *v)),
                Source::Mimic { .. } => None,
            })
            .map(|(j, v)| {
                let (lo, hi) = travel(j);
                j.kind == JointType::Revolute && hi - lo >= TAU && !followed(v)
            })
            .collect()
    }

    fn check_q(&self, q: &[f64]) -> Result<()> {
        check::same_len("joint values", self.dof, q.len())?;
        Ok(check::all_finite("q", q)?)
    }

    #[inline]
    fn value(&self, joint: usize, q: &[f64]) -> f64 {
        match self.sources[joint] {
            Source::Variable(v) => q[v],
            Source::Mimic {
                variable,
                ratio,
                offset,
            } => ratio * q[variable] + offset,
        }
    }

    /// Transform of joint `i` at value `value`: origin, then motion.
    #[inline]
    pub(crate) fn joint_transform(joint: &Joint, value: f64) -> Isometry3<f64> {
        match joint.kind {
            JointType::Revolute => {
                let (s, c) = (0.5 * value).sin_cos();
                let a = joint.axis;
                let motion =
                    UnitQuaternion::new_unchecked(Quaternion::new(c, s * a.x, s * a.y, s * a.z));
                Isometry3::from_parts(joint.origin.translation, joint.origin.rotation * motion)
            }
            JointType::Prismatic => {
                joint.origin * Translation3::from(joint.axis.into_inner() * value)
            }
        }
    }

    /// Pose of the tool in the base frame's parent (metres), for joint
    /// values `q`.
    ///
    /// ```
    /// use phalanx_kinematics::presets::extra_fingers::robotic_finger;
    /// let finger = robotic_finger();
    /// let straight = finger.fk(&[0.0; 3])?;
    /// let bent = finger.fk(&[0.3, 0.3, 0.3])?;
    /// // Bending moves the tip but keeps its distance from the first joint
    /// // below the straight finger's.
    /// assert!(bent.translation.vector.norm() < straight.translation.vector.norm());
    /// assert!(finger.fk(&[f64::NAN, 0.0, 0.0]).is_err());
    /// # Ok::<(), phalanx_kinematics::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for a `q` of the wrong length,
    /// [`Error::NonFinite`] for NaN or infinite values, or a pose that
    /// overflows `f64` (`what` = "tool pose").
    #[inline]
    pub fn fk(&self, q: &[f64]) -> Result<Isometry3<f64>> {
        self.check_q(q)?;
        let tool = self.walk(q, |_, _, _| {});
        finite_frame("tool pose", &tool)
    }

    /// Frame of every joint after its motion (the child link frames of a
    /// URDF), written into `frames`; returns the tool pose. For a chain
    /// built from standard DH, frame `i` is DH frame `i − 1` turned by
    /// `q_i`.
    ///
    /// # Errors
    ///
    /// As [`SerialChain::fk`], and [`Error::LengthMismatch`] if `frames` does
    /// not have one entry per joint (mimic joints included).
    pub fn fk_frames_into(
        &self,
        q: &[f64],
        frames: &mut [Isometry3<f64>],
    ) -> Result<Isometry3<f64>> {
        self.check_q(q)?;
        check::same_len("frames (one per joint)", self.joints.len(), frames.len())?;
        // Frames are wanted as poses: composing them as quaternions, joint
        // by joint, is cheaper here than turning each z-frame's matrix back
        // into one.
        let mut t = self.base;
        for (i, (joint, frame)) in self.joints.iter().zip(frames.iter_mut()).enumerate() {
            t *= Self::joint_transform(joint, self.value(i, q));
            *frame = finite_pose("joint frame", t)?;
        }
        finite_pose("tool pose", t * self.tool)
    }

    /// Geometric Jacobian (6 × dof) of the tool at `q`: rows are the linear
    /// velocity of the tool point (m/s), then the angular velocity (rad/s),
    /// both in the base frame's parent, per unit joint velocity.
    ///
    /// # Errors
    ///
    /// As [`SerialChain::fk`].
    pub fn jacobian(&self, q: &[f64]) -> Result<Matrix6xX<f64>> {
        let mut j = Matrix6xX::zeros(self.dof);
        self.jacobian_into(q, &mut j)?;
        Ok(j)
    }

    /// [`SerialChain::jacobian`] into a caller's matrix, allocation-free;
    /// also returns the tool pose.
    ///
    /// # Errors
    ///
    /// As [`SerialChain::fk`], and [`Error::LengthMismatch`] if `j` does not
    /// have `dof` columns.
    pub fn jacobian_into(&self, q: &[f64], j: &mut Matrix6xX<f64>) -> Result<Isometry3<f64>> {
        self.check_q(q)?;
        check::same_len("Jacobian columns", self.dof, j.ncols())?;
        let (columns, _) = j.as_mut_slice().as_chunks_mut::<6>();
        let tool = self.jacobian_columns(q, columns);
        check::all_finite("Jacobian", j.as_slice())?;
        finite_frame("tool pose", &tool)
    }

    /// The Jacobian's columns (linear rows, then angular) and the tool's
    /// frame at `q`, which the caller has checked (`dof` finite values)
    /// and sized `columns` for: the inner step of the IK iterations.
    #[inline]
    pub(super) fn jacobian_columns(&self, q: &[f64], columns: &mut [[f64; 6]]) -> Frame {
        // One pass: column i gets (−a_i × p_i, a_i) for a revolute joint and
        // (a_i, 0) for a prismatic one; the tool point is added afterwards,
        // since a_i × (p_tip − p_i) = a_i × p_tip − a_i × p_i.
        columns.fill([0.0; 6]);
        let tool = self.walk(q, |i, a, p| {
            let (linear, angular) = if self.z_joints[i].prismatic {
                (*a, [0.0; 3])
            } else {
                // −a × p
                let cross = [
                    a[2] * p[1] - a[1] * p[2],
                    a[0] * p[2] - a[2] * p[0],
                    a[1] * p[0] - a[0] * p[1],
                ];
                (cross, *a)
            };
            let (column, scale) = match self.sources[i] {
                Source::Variable(v) => (v, 1.0),
                Source::Mimic {
                    variable, ratio, ..
                } => (variable, ratio),
            };
            let c = &mut columns[column];
            for k in 0..3 {
                c[k] += scale * linear[k];
                c[k + 3] += scale * angular[k];
            }
        });
        let p = &tool.1;
        for c in columns.iter_mut() {
            // w × p_tip
            c[0] += c[4] * p[2] - c[5] * p[1];
            c[1] += c[5] * p[0] - c[3] * p[2];
            c[2] += c[3] * p[1] - c[4] * p[0];
        }
        tool
    }

    /// Positional Jacobian (3 × dof): the first three rows of
    /// [`SerialChain::jacobian`].
    ///
    /// # Errors
    ///
    /// As [`SerialChain::fk`].
    pub fn position_jacobian(&self, q: &[f64]) -> Result<Matrix3xX<f64>> {
        Ok(self.jacobian(q)?.fixed_rows::<3>(0).into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slide(name: &str, origin: Isometry3<f64>, mimic: Option<Coupling>) -> Joint {
        Joint {
            name: name.to_string(),
            kind: JointType::Prismatic,
            origin,
            axis: Vector3::x_axis(),
            limits: None,
            mimic,
        }
    }

    #[test]
    fn lengths_beyond_a_kilometre_are_refused_when_the_chain_is_made() {
        let id = Isometry3::identity();
        let far = Isometry3::translation(1e308, 0.0, 0.0);
        // Two origins of 1e308 would sum to inf in fk.
        let r = SerialChain::new(vec![slide("a", far, None)], id, id);
        assert!(
            matches!(r, Err(Error::InvalidParameter { name: "joint origin", value, .. }) if value == 1e308)
        );
        assert!(SerialChain::new(vec![], far, id).is_err());
        assert!(SerialChain::new(vec![], id, far).is_err());
        let ok = Isometry3::translation(MAX_CHAIN_LENGTH, -MAX_CHAIN_LENGTH, 0.0);
        assert!(SerialChain::new(vec![slide("a", ok, None)], ok, ok).is_ok());
        // A slide coupled to another slide travels ratio × its range.
        let scaled = Coupling::new("a", 2.0, 0.0).unwrap();
        let r = SerialChain::new(
            vec![slide("a", id, None), slide("b", id, Some(scaled))],
            id,
            id,
        );
        assert!(matches!(
            r,
            Err(Error::InvalidParameter {
                name: "prismatic mimic travel",
                ..
            })
        ));
        // A slide coupled to an unlimited revolute joint has no bounded travel.
        let hinge = Joint {
            kind: JointType::Revolute,
            ..slide("h", id, None)
        };
        let coupled = Coupling::new("h", 0.01, 0.0).unwrap();
        assert!(SerialChain::new(vec![hinge, slide("b", id, Some(coupled))], id, id).is_err());
        let long = Joint {
            limits: Some(Limits::same(0.0, 2e3).unwrap()),
            ..slide("a", id, None)
        };
        assert!(SerialChain::new(vec![long], id, id).is_err());
        // The fuzz case: a DH link 4·10²⁵⁴ m long made IK report an
        // infinite error.
        let link = DhLink::revolute(4.4e254, 1.5, 0.0, 0.0).unwrap();
        let short = DhLink::revolute(0.025, 1.5, 0.0, 0.0).unwrap();
        assert!(SerialChain::from_dh(&["a", "b"], &[link, short], &[]).is_err());
    }

    #[test]
    fn an_unlimited_slide_moves_a_kilometre_at_most_in_ik() {
        let id = Isometry3::identity();
        let chain = SerialChain::new(vec![slide("a", id, None)], id, id).unwrap();
        assert_eq!(
            chain.variable_limits(),
            [(-MAX_CHAIN_LENGTH, MAX_CHAIN_LENGTH)]
        );
        let target = IkTarget::Position(Vector3::new(-1e6, 0.0, 0.0));
        // The start of 1e300 m is clamped to the kilometre, then moves
        // towards the target at most a step's length at a time.
        let r = crate::IkSolver::solve(&DlsIk::default(), &chain, &target, &[1e300]).unwrap();
        let most = MAX_CHAIN_LENGTH - 60.0 * ik::MAX_STEP - 1e-9;
        assert!(r.q[0] < MAX_CHAIN_LENGTH && r.q[0] > most, "{}", r.q[0]);
        assert_relative_eq!(r.position_error, 1e6 + r.q[0], max_relative = 1e-12);
    }

    #[test]
    fn overflowing_poses_are_errors_not_infinities() {
        let id = Isometry3::identity();
        let hinge = |name: &str, mimic| Joint {
            kind: JointType::Revolute,
            ..slide(name, id, mimic)
        };
        // A coupling ratio of 1e308 turns a finite angle into inf.
        let mimic = Coupling::new("a", 1e308, 0.0).unwrap();
        let chain =
            SerialChain::new(vec![hinge("a", None), hinge("b", Some(mimic))], id, id).unwrap();
        assert!(matches!(
            chain.fk(&[10.0]),
            Err(Error::NonFinite {
                what: "tool pose",
                ..
            })
        ));
        assert!(chain.jacobian(&[10.0]).is_err());
        assert!(chain.fk(&[1e-300]).is_ok());
    }

    #[test]
    fn chains_refuse_what_is_not_a_rigid_transform() {
        let mut joint = Joint {
            name: "j".to_string(),
            kind: JointType::Revolute,
            origin: Isometry3::identity(),
            axis: Unit::new_unchecked(Vector3::new(0.0, 0.0, 2.0)),
            limits: None,
            mimic: None,
        };
        let id = Isometry3::identity();
        assert!(SerialChain::new(vec![joint.clone()], id, id).is_err());
        joint.axis = Vector3::z_axis();
        let scaled = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::new_unchecked(Quaternion::new(2.0, 0.0, 0.0, 0.0)),
        );
        assert!(SerialChain::new(vec![joint.clone()], scaled, id).is_err());
        assert!(SerialChain::new(vec![joint.clone(), joint.clone()], id, id).is_err());
        let chain = SerialChain::new(vec![joint], id, id).unwrap();
        assert!(chain.clone().with_tool(scaled).is_err());
        // A 0-dof chain used to loop over 10⁹ empty grid slices.
        let fixed = SerialChain::new(vec![], id, id).unwrap();
        assert!(fixed.sample_workspace(1_000_000_000).is_err());
        assert!(matches!(
            chain.sample_workspace(usize::MAX),
            Err(Error::TooLarge { .. })
        ));
    }
    use crate::presets::extra_fingers;
    use approx::{assert_relative_eq, relative_eq};
    use phalanx_math::central_difference_jacobian;
    use proptest::prelude::*;
    use std::f64::consts::FRAC_PI_2;

    /// The DH product of Eq. (1) of the extra-fingers paper, link by link.
    fn dh_product(links: &[DhLink], q: &[f64]) -> Isometry3<f64> {
        links
            .iter()
            .zip(q)
            .fold(Isometry3::identity(), |t, (l, &qi)| {
                t * l.transform(qi).unwrap()
            })
    }

    #[test]
    fn from_dh_equals_the_dh_product() {
        let links = [
            DhLink::new(
                Convention::Standard,
                JointType::Revolute,
                0.1,
                0.5,
                0.02,
                0.1,
            )
            .unwrap(),
            DhLink::new(
                Convention::Standard,
                JointType::Prismatic,
                0.0,
                -1.0,
                0.05,
                0.3,
            )
            .unwrap(),
            DhLink::new(
                Convention::Standard,
                JointType::Revolute,
                0.2,
                0.0,
                0.0,
                -0.4,
            )
            .unwrap(),
        ];
        let chain = SerialChain::from_dh(&["a", "b", "c"], &links, &[]).unwrap();
        let q = [0.3, 0.04, -0.8];
        let fk = chain.fk(&q).unwrap();
        let reference = dh_product(&links, &q);
        assert_relative_eq!(
            fk.to_homogeneous(),
            reference.to_homogeneous(),
            epsilon = 1e-14
        );
    }

    #[test]
    fn modified_dh_equals_the_product() {
        let links = [
            DhLink::new(
                Convention::Modified,
                JointType::Revolute,
                0.0,
                0.0,
                0.1,
                0.0,
            )
            .unwrap(),
            DhLink::new(
                Convention::Modified,
                JointType::Revolute,
                0.3,
                FRAC_PI_2,
                0.0,
                0.2,
            )
            .unwrap(),
            DhLink::new(
                Convention::Modified,
                JointType::Prismatic,
                0.1,
                -0.4,
                0.2,
                0.0,
            )
            .unwrap(),
        ];
        let chain = SerialChain::from_dh(&["a", "b", "c"], &links, &[]).unwrap();
        let q = [0.7, -0.2, 0.05];
        assert_relative_eq!(
            chain.fk(&q).unwrap().to_homogeneous(),
            dh_product(&links, &q).to_homogeneous(),
            epsilon = 1e-14
        );
    }

    #[test]
    fn mimic_joint_follows_master() {
        let mut chain_joints = extra_fingers::robotic_finger().joints().to_vec();
        chain_joints[2].mimic =
            Some(Coupling::new(chain_joints[1].name.clone(), 0.7, 0.0).unwrap());
        let coupled = SerialChain::new(
            chain_joints,
            Isometry3::identity(),
            *extra_fingers::robotic_finger().tool(),
        )
        .unwrap();
        assert_eq!(coupled.dof(), 2);
        let free = extra_fingers::robotic_finger();
        let a = coupled.fk(&[0.2, 0.5]).unwrap();
        let b = free.fk(&[0.2, 0.5, 0.35]).unwrap();
        assert_relative_eq!(a.to_homogeneous(), b.to_homogeneous(), epsilon = 1e-14);
        // The master's column carries the mimic's motion too.
        let j = coupled.jacobian(&[0.2, 0.5]).unwrap();
        let jf = free.jacobian(&[0.2, 0.5, 0.35]).unwrap();
        assert_relative_eq!(
            j.column(1).into_owned(),
            jf.column(1) + jf.column(2) * 0.7,
            epsilon = 1e-14
        );
    }

    #[test]
    fn rejects_bad_input() {
        let chain = extra_fingers::robotic_thumb();
        assert!(matches!(
            chain.fk(&[0.0, 0.0]),
            Err(Error::LengthMismatch {
                expected: 3,
                got: 2,
                ..
            })
        ));
        assert!(matches!(
            chain.fk(&[0.0, f64::NAN, 0.0]),
            Err(Error::NonFinite { index: 1, .. })
        ));
        // Limits that leave their mechanical range cannot even be made.
        assert!(Limits::new((-1.0, 1.0), (-1.5, 0.5)).is_err());
        let mut joints = chain.joints().to_vec();
        joints[0].limits = None;
        joints[0].mimic = Some(Coupling::new("nowhere", 1.0, 0.0).unwrap());
        assert!(matches!(
            SerialChain::new(joints, Isometry3::identity(), Isometry3::identity()),
            Err(Error::InvalidMimic { .. })
        ));
        let mut j = Matrix6xX::zeros(2);
        assert!(matches!(
            chain.jacobian_into(&[0.0; 3], &mut j),
            Err(Error::LengthMismatch { .. })
        ));
    }

    #[test]
    fn base_and_tool_are_checked() {
        let chain = extra_fingers::robotic_thumb();
        let mut bad = Isometry3::identity();
        bad.translation.x = f64::NAN;
        assert!(matches!(
            chain.clone().with_base(bad),
            Err(Error::NonFinite { what: "base", .. })
        ));
        assert!(matches!(
            chain.clone().with_tool(bad),
            Err(Error::NonFinite { what: "tool", .. })
        ));
        let lifted = Isometry3::translation(0.0, 0.0, 0.1);
        let moved = chain.clone().with_base(lifted).unwrap();
        let (a, b) = (chain.fk(&[0.1; 3]).unwrap(), moved.fk(&[0.1; 3]).unwrap());
        assert_relative_eq!(b.translation.z - a.translation.z, 0.1, epsilon = 1e-12);
    }

    #[test]
    fn frames_end_at_the_tool() {
        let chain = extra_fingers::robotic_thumb();
        let mut frames = [Isometry3::identity(); 3];
        let q = [0.3, 0.2, 0.1];
        let tip = chain.fk_frames_into(&q, &mut frames).unwrap();
        assert_relative_eq!(
            (frames[2] * chain.tool()).to_homogeneous(),
            tip.to_homogeneous(),
            epsilon = 1e-15
        );
        assert_relative_eq!(
            tip.to_homogeneous(),
            chain.fk(&q).unwrap().to_homogeneous(),
            epsilon = 1e-15
        );
    }

    proptest! {
        #[test]
        fn jacobian_matches_finite_differences(q in proptest::collection::vec(-1.5..1.5f64, 6)) {
            let chain = crate::presets::arms::ur5();
            let j = chain.jacobian(&q).unwrap();
            let position = |x: &[f64], out: &mut [f64]| {
                let t = chain.fk(x).unwrap();
                out.copy_from_slice(t.translation.vector.as_slice());
            };
            let numeric = central_difference_jacobian(position, &q, 3).unwrap();
            for r in 0..3 {
                for c in 0..6 {
                    prop_assert!(relative_eq!(j[(r, c)], numeric[(r, c)], epsilon = 1e-8));
                }
            }
            // Angular rows: rotation of the tool per joint velocity.
            let t0 = chain.fk(&q).unwrap().rotation;
            for c in 0..6 {
                let mut qp = q.clone();
                let h = 1e-6;
                qp[c] += h;
                let dr = (chain.fk(&qp).unwrap().rotation * t0.inverse()).scaled_axis() / h;
                for r in 0..3 {
                    prop_assert!(relative_eq!(j[(r + 3, c)], dr[r], epsilon = 1e-5));
                }
            }
        }
    }
}
