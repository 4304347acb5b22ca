//! Kinematic trees: every link frame of a branching robot, such as a hand
//! with its palm, fingers and fingertip frames, from one joint vector in
//! one pass.
//!
//! A tree holds one frame per URDF link. A link below a fixed joint is its
//! parent's frame times the fixed origin; a link below a moving joint
//! (revolute, continuous, prismatic) is its parent's frame times the
//! joint's origin and motion, exactly as a [`SerialChain`] composes its
//! joints. A serial chain is a path through a tree
//! ([`KinematicTree::chain`]): arms stay chains, hands become trees.
//!
//! The joint vector `q` holds one value per independent moving joint, in
//! the order of [`KinematicTree::variable_names`]: depth first from the
//! root, a link's children in the byte order of their joints' names. That
//! is Pinocchio's order for a URDF (urdfdom keeps joints sorted by name),
//! and so dex-retargeting's. Mimic joints follow their masters; a mimic of a
//! mimic is resolved to the independent joint at the end of the chain of
//! masters (`q_a = r₁·(r₂·q_c + o₂) + o₁`).

mod urdf;

use crate::chain::{Joint, SerialChain, check_offset, finite_pose};
use crate::error::{Error, Result};
use phalanx_math::check;
use phalanx_math::na::{Isometry3, Matrix3xX, Matrix6xX, Vector3};
use phalanx_math::{JointType, Limits};
use std::collections::HashMap;

/// Where a moving joint's value comes from: `ratio · q[variable] + offset`
/// (a ratio of 1 and offset of 0 for an independent joint).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Source {
    variable: usize,
    ratio: f64,
    offset: f64,
}

/// One link of the tree.
#[derive(Debug, Clone, PartialEq)]
struct Link {
    name: String,
    /// The parent link; `None` for the root only.
    parent: Option<usize>,
    /// The moving joint above this link, or `None` below a fixed joint
    /// (and for the root).
    joint: Option<usize>,
    /// Below a fixed joint, its origin in the parent's frame.
    fixed: Isometry3<f64>,
}

/// A robot's links and joints as a tree, from one root link.
///
/// ```
/// use phalanx_kinematics::KinematicTree;
/// // A palm with two one-joint fingers and a fixed tip on the first.
/// let urdf = r#"<robot name="v">
///   <link name="palm"/><link name="a"/><link name="a_tip"/><link name="b"/>
///   <joint name="ja" type="revolute"><parent link="palm"/><child link="a"/>
///     <origin xyz="0.01 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
///   <joint name="a_tip_joint" type="fixed"><parent link="a"/><child link="a_tip"/>
///     <origin xyz="0.05 0 0"/></joint>
///   <joint name="jb" type="revolute"><parent link="palm"/><child link="b"/>
///     <origin xyz="-0.01 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
/// </robot>"#;
/// let hand = KinematicTree::from_urdf_str(urdf)?;
/// assert_eq!(hand.variable_names().collect::<Vec<_>>(), ["ja", "jb"]);
/// let frames = hand.fk(&[std::f64::consts::FRAC_PI_2, 0.0])?;
/// let tip = frames[hand.link_index("a_tip").unwrap()].translation.vector;
/// assert!((tip.x - 0.01).abs() < 1e-12 && (tip.y - 0.05).abs() < 1e-12);
/// # Ok::<(), phalanx_kinematics::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct KinematicTree {
    /// Parents before children; the root first.
    links: Vec<Link>,
    /// The moving joints, in the order of their links.
    joints: Vec<Joint>,
    sources: Vec<Source>,
    /// The joint index of each variable.
    variables: Vec<usize>,
    link_index: HashMap<String, usize>,
    joint_index: HashMap<String, usize>,
}

/// A link of a tree under construction: its name, its parent's name and
/// the joint between them (`None` below a fixed joint, with the fixed
/// origin).
pub(crate) struct LinkSpec {
    pub(crate) name: String,
    pub(crate) parent: Option<String>,
    pub(crate) joint: Option<Joint>,
    pub(crate) fixed: Isometry3<f64>,
}

impl KinematicTree {
    /// A tree from links given parents before children, the root first.
    pub(crate) fn from_links(specs: Vec<LinkSpec>) -> Result<Self> {
        let mut links = Vec::with_capacity(specs.len());
        let mut joints = Vec::new();
        let mut link_index = HashMap::with_capacity(specs.len());
        let mut joint_index = HashMap::new();
        for spec in specs {
            let parent = match &spec.parent {
                None if links.is_empty() => None,
                None => return Err(Error::Urdf(format!("link {} has no parent", spec.name))),
                Some(p) => Some(*link_index.get(p.as_str()).ok_or_else(|| {
                    Error::Urdf(format!("link {} comes before its parent {p}", spec.name))
                })?),
            };
            check_offset("fixed joint origin", &spec.fixed)?;
            let joint = match spec.joint {
                None => None,
                Some(j) => {
                    check_offset("joint origin", &j.origin)?;
                    check::all_finite("joint axis", j.axis.as_slice())?;
                    if joint_index.insert(j.name.clone(), joints.len()).is_some() {
                        return Err(Error::DuplicateJoint { joint: j.name });
                    }
                    joints.push(j);
                    Some(joints.len() - 1)
                }
            };
            if link_index.insert(spec.name.clone(), links.len()).is_some() {
                return Err(Error::Urdf(format!("two links are named {}", spec.name)));
            }
            links.push(Link {
                name: spec.name,
                parent,
                joint,
                fixed: spec.fixed,
            });
        }
        if links.is_empty() {
            return Err(Error::Urdf("a tree needs a link".into()));
        }
        let (sources, variables) = resolve_mimics(&joints, &joint_index)?;
        Ok(Self {
            links,
            joints,
            sources,
            variables,
            link_index,
            joint_index,
        })
    }

    /// Number of independent joint values.
    pub fn dof(&self) -> usize {
        self.variables.len()
    }

    /// Number of links, and so of frames.
    pub fn link_count(&self) -> usize {
        self.links.len()
    }

    /// The root link's name.
    pub fn root(&self) -> &str {
        &self.links[0].name
    }

    /// Link names in frame order (parents before children).
    pub fn link_names(&self) -> impl Iterator<Item = &str> {
        self.links.iter().map(|l| l.name.as_str())
    }

    /// The frame index of link `name`.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.link_index.get(name).copied()
    }

    /// The parent of link `link`; `None` for the root or an index past the
    /// last link.
    pub fn parent(&self, link: usize) -> Option<usize> {
        self.links.get(link).and_then(|l| l.parent)
    }

    /// The independent joints that move link `link` (those of the moving
    /// joints between it and the root, mimic joints through their
    /// masters), ascending: the only columns of its Jacobian that can be
    /// non-zero. Empty for the root or an index past the last link.
    pub fn variables_moving(&self, link: usize) -> Vec<usize> {
        let mut variables = Vec::new();
        let mut at = self.links.get(link).map(|_| link);
        // Each step moves to a parent, which comes earlier.
        for _ in 0..self.links.len() {
            let Some(i) = at else { break };
            if let Some(k) = self.links[i].joint {
                variables.push(self.sources[k].variable);
            }
            at = self.links[i].parent;
        }
        variables.sort_unstable();
        variables.dedup();
        variables
    }

    /// Every moving joint, mimic joints included, in frame order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The index of moving joint `name` in [`KinematicTree::joints`].
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joint_index.get(name).copied()
    }

    /// Names of every moving joint (mimic joints included), in the order
    /// of [`KinematicTree::joint_positions_into`].
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    /// How moving joint `joint` follows `q`: `(variable, ratio, offset)`
    /// with its position `ratio · q[variable] + offset` (1 and 0 for an
    /// independent joint); `None` past the last joint.
    pub fn joint_source(&self, joint: usize) -> Option<(usize, f64, f64)> {
        self.sources
            .get(joint)
            .map(|s| (s.variable, s.ratio, s.offset))
    }

    /// Names of the independent joints, in the order of `q`.
    pub fn variable_names(&self) -> impl Iterator<Item = &str> {
        self.variables.iter().map(|&j| self.joints[j].name.as_str())
    }

    /// Limits of each independent joint, in the order of `q` (`None`:
    /// unlimited, a continuous joint).
    pub fn variable_limits(&self) -> Vec<Option<Limits>> {
        self.variables
            .iter()
            .map(|&j| self.joints[j].limits)
            .collect()
    }

    fn check_q(&self, q: &[f64]) -> Result<()> {
        check::same_len("joint values", self.dof(), q.len())?;
        Ok(check::all_finite("q", q)?)
    }

    #[inline]
    fn value(&self, joint: usize, q: &[f64]) -> f64 {
        let s = self.sources[joint];
        s.ratio * q[s.variable] + s.offset
    }

    /// The value of every moving joint (mimic joints from their masters),
    /// in the order of [`KinematicTree::joint_names`].
    ///
    /// # Errors
    ///
    /// As [`KinematicTree::fk_into`] for `q`;
    /// [`Error::LengthMismatch`] if `positions` does not hold one value per
    /// moving joint; [`Error::NonFinite`] if a mimic overflows.
    pub fn joint_positions_into(&self, q: &[f64], positions: &mut [f64]) -> Result<()> {
        self.check_q(q)?;
        check::same_len("joint positions", self.joints.len(), positions.len())?;
        for (k, p) in positions.iter_mut().enumerate() {
            *p = self.value(k, q);
        }
        Ok(check::all_finite(
            "joint positions",
            positions.iter().copied(),
        )?)
    }

    /// The frame of every link at `q`, in the root's frame, written into
    /// `frames` (one per link, in the order of
    /// [`KinematicTree::link_names`]).
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for a `q` or `frames` of the wrong length,
    /// [`Error::NonFinite`] for NaN or infinite values, or a frame that
    /// overflows `f64`.
    pub fn fk_into(&self, q: &[f64], frames: &mut [Isometry3<f64>]) -> Result<()> {
        self.check_q(q)?;
        check::same_len("frames (one per link)", self.links.len(), frames.len())?;
        frames[0] = Isometry3::identity();
        for (i, link) in self.links.iter().enumerate().skip(1) {
            // Parents come first, so the parent's frame is already there.
            let parent = frames[link.parent.unwrap_or(0)];
            let local = match link.joint {
                Some(j) => SerialChain::joint_transform(&self.joints[j], self.value(j, q)),
                None => link.fixed,
            };
            frames[i] = parent * local;
        }
        for f in frames.iter() {
            finite_pose("link frame", *f)?;
        }
        Ok(())
    }

    /// [`KinematicTree::fk_into`] into a new vector.
    ///
    /// # Errors
    ///
    /// As [`KinematicTree::fk_into`].
    pub fn fk(&self, q: &[f64]) -> Result<Vec<Isometry3<f64>>> {
        let mut frames = vec![Isometry3::identity(); self.links.len()];
        self.fk_into(q, &mut frames)?;
        Ok(frames)
    }

    /// Geometric Jacobian (6 × dof) of the origin of link `link`, from
    /// `frames` of [`KinematicTree::fk_into`]: rows are the linear
    /// velocity of the point (m/s), then the angular velocity (rad/s), in
    /// the root's frame, per unit velocity of each independent joint. A
    /// mimic joint adds its ratio times its column to its master's.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] if `frames` does not hold one frame per
    /// link or `j` does not have `dof` columns, [`Error::InvalidParameter`]
    /// for a link index past the last link, [`Error::NonFinite`] if the
    /// Jacobian overflows.
    pub fn jacobian_into(
        &self,
        frames: &[Isometry3<f64>],
        link: usize,
        j: &mut Matrix6xX<f64>,
    ) -> Result<()> {
        j.fill(0.0);
        self.accumulate_columns(frames, link, j.ncols(), |column, linear, angular| {
            let mut c = j.column_mut(column);
            for r in 0..3 {
                c[r] += linear[r];
                c[r + 3] += angular[r];
            }
        })?;
        Ok(check::all_finite("Jacobian", j.as_slice().iter().copied())?)
    }

    /// The position rows of [`KinematicTree::jacobian_into`] (3 × dof),
    /// the half a fingertip position objective needs.
    ///
    /// # Errors
    ///
    /// As [`KinematicTree::jacobian_into`].
    pub fn position_jacobian_into(
        &self,
        frames: &[Isometry3<f64>],
        link: usize,
        j: &mut Matrix3xX<f64>,
    ) -> Result<()> {
        j.fill(0.0);
        self.accumulate_columns(frames, link, j.ncols(), |column, linear, _| {
            let mut c = j.column_mut(column);
            c += linear;
        })?;
        Ok(check::all_finite("Jacobian", j.as_slice().iter().copied())?)
    }

    /// Walks from `link` up to the root and hands each moving joint's
    /// column (scaled by its mimic ratio) to `add`.
    fn accumulate_columns(
        &self,
        frames: &[Isometry3<f64>],
        link: usize,
        columns: usize,
        mut add: impl FnMut(usize, Vector3<f64>, Vector3<f64>),
    ) -> Result<()> {
        check::same_len("frames (one per link)", self.links.len(), frames.len())?;
        check::same_len("Jacobian columns", self.dof(), columns)?;
        if link >= self.links.len() {
            return Err(Error::InvalidParameter {
                name: "link",
                value: link as f64,
                reason: "must be the index of a link of the tree",
            });
        }
        let point = frames[link].translation.vector;
        let mut at = Some(link);
        // Each step moves to a parent, which comes earlier: at most one
        // step per link.
        for _ in 0..self.links.len() {
            let Some(i) = at else { break };
            let l = &self.links[i];
            if let Some(k) = l.joint {
                let joint = &self.joints[k];
                // The axis is fixed in the child link's frame.
                let frame = &frames[i];
                let axis = frame.rotation * joint.axis.into_inner();
                let source = self.sources[k];
                let (linear, angular) = match joint.kind {
                    JointType::Revolute => (axis.cross(&(point - frame.translation.vector)), axis),
                    JointType::Prismatic => (axis, Vector3::zeros()),
                };
                add(
                    source.variable,
                    linear * source.ratio,
                    angular * source.ratio,
                );
            }
            at = l.parent;
        }
        Ok(())
    }

    /// The serial chain from link `root` to link `tip` of this tree: its
    /// moving joints, fixed joints folded into the next joint's origin or
    /// the tool.
    ///
    /// # Errors
    ///
    /// [`Error::Urdf`] for links that do not exist or a tip not below the
    /// root; [`Error::InvalidMimic`] for a mimic joint whose master is not
    /// earlier on the path; the errors of [`SerialChain::new`].
    pub fn chain(&self, root: &str, tip: &str) -> Result<SerialChain> {
        let index = |name: &str| {
            self.link_index(name)
                .ok_or_else(|| Error::Urdf(format!("no link named {name}")))
        };
        let (root_i, tip_i) = (index(root)?, index(tip)?);
        let mut path = Vec::new();
        let mut at = tip_i;
        while at != root_i {
            path.push(at);
            at = self.links[at]
                .parent
                .ok_or_else(|| Error::Urdf(format!("link {tip} is not below link {root}")))?;
        }
        path.reverse();
        let mut joints = Vec::new();
        let mut carried = Isometry3::identity();
        for i in path {
            let link = &self.links[i];
            match link.joint {
                Some(k) => {
                    let mut joint = self.joints[k].clone();
                    joint.origin = carried * joint.origin;
                    carried = Isometry3::identity();
                    joints.push(joint);
                }
                None => carried *= link.fixed,
            }
        }
        SerialChain::new(joints, Isometry3::identity(), carried)
    }
}

/// Each moving joint's source, and the joint of each variable. A mimic's
/// master is followed until an independent joint; a cycle of masters, or
/// a master that is not a moving joint, is [`Error::InvalidMimic`].
fn resolve_mimics(
    joints: &[Joint],
    index: &HashMap<String, usize>,
) -> Result<(Vec<Source>, Vec<usize>)> {
    let mut variables = Vec::new();
    let mut variable_of = vec![None; joints.len()];
    for (k, joint) in joints.iter().enumerate() {
        if joint.mimic.is_none() {
            variable_of[k] = Some(variables.len());
            variables.push(k);
        }
    }
    let mut sources = Vec::with_capacity(joints.len());
    for (k, joint) in joints.iter().enumerate() {
        let invalid = || Error::InvalidMimic {
            joint: joint.name.clone(),
            master: joint
                .mimic
                .as_ref()
                .map_or_else(String::new, |m| m.master().to_string()),
        };
        let (mut ratio, mut offset, mut at) = (1.0, 0.0, k);
        // A chain of masters visits each joint at most once.
        for _ in 0..=joints.len() {
            let Some(m) = &joints[at].mimic else { break };
            // q_at = r·q_master + o, so the composed map picks r up on the
            // outside: ratio·(r·q + o) + offset.
            offset += ratio * m.offset();
            ratio *= m.ratio();
            at = *index.get(m.master()).ok_or_else(invalid)?;
            if at == k {
                return Err(invalid());
            }
        }
        let variable = variable_of[at].ok_or_else(invalid)?;
        check::all_finite("mimic ratio and offset", [ratio, offset])?;
        sources.push(Source {
            variable,
            ratio,
            offset,
        });
    }
    Ok((sources, variables))
}

#[cfg(test)]
mod tests;
