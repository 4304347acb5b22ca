//! A tree from URDF, with the checks of the chain loader.

use super::{KinematicTree, LinkSpec};
use crate::chain::{moving_joint, parent_joints, pose};
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::path::Path;

impl KinematicTree {
    /// Every link of a URDF document below its one root link.
    ///
    /// Revolute, continuous and prismatic joints move; fixed joints give
    /// their child link a frame at their origin. Limits and mimics are
    /// read as [`crate::SerialChain::from_urdf_str`] reads them.
    ///
    /// # Errors
    ///
    /// [`Error::Urdf`] for a document that does not parse, a joint naming
    /// a missing link, a link with two parent joints, two links of one
    /// name, no root or more than one (links above which nothing is, or
    /// joints forming a cycle), floating or planar joints, zero axes;
    /// [`Error::DuplicateJoint`], [`Error::InvalidMimic`] for a mimic of a
    /// missing or fixed joint or a cycle of mimics; [`Error::NonFinite`]
    /// and [`Error::InvalidParameter`] for origins that are not finite or
    /// lie beyond [`crate::MAX_CHAIN_LENGTH`].
    pub fn from_urdf_str(urdf: &str) -> Result<Self> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| Error::Urdf(e.to_string()))?;
        Self::from_urdf_robot(&robot)
    }

    /// [`KinematicTree::from_urdf_str`] from a file.
    ///
    /// # Errors
    ///
    /// As [`KinematicTree::from_urdf_str`], and [`Error::Urdf`] naming the
    /// path if the file cannot be read or parsed.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let robot = urdf_rs::read_file(path)
            .map_err(|e| Error::Urdf(format!("{}: {e}", path.display())))?;
        Self::from_urdf_robot(&robot)
    }

    fn from_urdf_robot(robot: &urdf_rs::Robot) -> Result<Self> {
        let mut seen = std::collections::HashSet::new();
        if let Some(l) = robot.links.iter().find(|l| !seen.insert(l.name.as_str())) {
            return Err(Error::Urdf(format!("two links are named {}", l.name)));
        }
        let parent_joint = parent_joints(robot)?;
        let roots: Vec<&str> = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !parent_joint.contains_key(l))
            .collect();
        let root = match roots.as_slice() {
            [root] => *root,
            [] => return Err(Error::Urdf("no root link: the joints form a cycle".into())),
            many => {
                return Err(Error::Urdf(format!(
                    "{} root links ({}): a tree has one",
                    many.len(),
                    many.join(", ")
                )));
            }
        };
        // Children of each link in the byte order of their joints' names:
        // urdfdom keeps joints in a sorted map, so Pinocchio (and with it
        // dex-retargeting) orders them so.
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for j in &robot.joints {
            children.entry(j.parent.link.as_str()).or_default().push(j);
        }
        for c in children.values_mut() {
            c.sort_by(|a, b| a.name.cmp(&b.name));
        }
        // Depth first from the root, as Pinocchio orders joints; a stack
        // holds the children still to visit, last first.
        let mut specs = vec![LinkSpec {
            name: root.to_string(),
            parent: None,
            joint: None,
            fixed: phalanx_math::na::Isometry3::identity(),
        }];
        let mut stack: Vec<&urdf_rs::Joint> = children
            .get(root)
            .map(|c| c.iter().rev().copied().collect())
            .unwrap_or_default();
        // Each joint is pushed once (every link has one parent), so the
        // walk ends within one step per joint.
        for _ in 0..robot.joints.len() {
            let Some(j) = stack.pop() else { break };
            let origin = pose(&j.origin);
            let joint = moving_joint(j, origin)?;
            specs.push(LinkSpec {
                name: j.child.link.clone(),
                parent: Some(j.parent.link.clone()),
                fixed: origin,
                joint,
            });
            if let Some(c) = children.get(j.child.link.as_str()) {
                stack.extend(c.iter().rev());
            }
        }
        if specs.len() != robot.links.len() {
            // Links that are not below the root hang on a cycle.
            return Err(Error::Urdf(format!(
                "{} links are not below the root {root}: their joints form a cycle",
                robot.links.len() - specs.len()
            )));
        }
        Self::from_links(specs)
    }
}
