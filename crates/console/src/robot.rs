//! A URDF robot hand the page draws beside the commands: the commanded
//! hand, read through its mapping as a human hand (a skeleton curled by
//! each finger's output), retargeted onto the robot, whose link frames
//! from FK the page draws as the tree of links.

use phalanx_retarget::{GloveHand, Retargeter};
use serde::Serialize;

/// The robot hand as the page's hello describes it once.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotView {
    /// What to call it (the URDF file's name).
    pub name: String,
    /// Every link, in frame order (parents first).
    pub links: Vec<String>,
    /// Each link's parent, as an index into `links`; `null` for the root.
    pub parents: Vec<Option<usize>>,
}

/// The retargeter behind the robot view, and the skeleton its keypoints
/// come from.
#[derive(Debug, Clone)]
pub struct RobotHand {
    name: String,
    glove: GloveHand,
    retargeter: Retargeter,
    /// The link frames of the last answer, one per link.
    frames: Vec<phalanx_math::na::Isometry3<f64>>,
}

impl RobotHand {
    /// A robot driven by the mapping's outputs as `glove` reads them,
    /// through `retargeter` (a dex-retargeting config on its URDF); `name`
    /// titles it.
    pub fn new(name: &str, glove: GloveHand, retargeter: Retargeter) -> Self {
        let frames = vec![phalanx_math::na::Isometry3::identity(); retargeter.tree().link_count()];
        Self {
            name: name.to_string(),
            glove,
            retargeter,
            frames,
        }
    }

    /// What the hello says of it.
    pub fn view(&self) -> RobotView {
        let tree = self.retargeter.tree();
        RobotView {
            name: self.name.clone(),
            links: tree.link_names().map(str::to_string).collect(),
            parents: (0..tree.link_count()).map(|l| tree.parent(l)).collect(),
        }
    }

    /// Retargets the hand commanded `values` (one per output of the
    /// mapping, in its unit) and writes every link's position (m, the
    /// URDF root's frame) into `links`. A lost frame keeps the last
    /// answer, as the retargeter does.
    ///
    /// # Errors
    ///
    /// The retargeter's and the tree's (an FK that overflows, which a
    /// checked URDF and finite limits rule out).
    pub fn fill(&mut self, values: &[f64], links: &mut Vec<[f64; 3]>) -> crate::Result<()> {
        self.retargeter.retarget(&self.glove.keypoints(values))?;
        self.retargeter
            .tree()
            .fk_into(self.retargeter.variables(), &mut self.frames)?;
        links.clear();
        links.extend(self.frames.iter().map(|f| {
            let p = f.translation.vector;
            [p.x, p.y, p.z]
        }));
        Ok(())
    }
}
