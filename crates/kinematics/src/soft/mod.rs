//! The cable-driven soft finger and hand:
//! adjusted pseudo-rigid kinematics (Eq. 1-4), Jacobians (Eq. 5-11),
//! Jacobian IK (Eq. 12-13), statics (Eq. 14-19) and manipulability
//! (Eq. 20).

mod finger;
mod ik;
mod statics;
mod workspace;

pub use finger::{
    AbductionOffset, FlexionJoints, FlexionOffset, Quadratic, Segments, SoftFinger,
    SoftFingerParams,
};
pub use ik::{MAX_INITIAL_DAMPING, SoftIk, SoftIkReport};
pub use statics::{FingertipForce, PinchContact, StaticsReport, StaticsStatus};
pub use workspace::{HandManipulabilityMap, ManipulabilityMap, PinchPosture, WorkspacePoint};

use phalanx_math::na::{Isometry3, Point3, Vector3};

/// A finger with its name and its pose on the palm.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MountedFinger {
    /// Finger name.
    pub name: String,
    /// The finger model.
    pub finger: SoftFinger,
    /// Pose of the finger frame in the hand frame (metres).
    pub mount: Isometry3<f64>,
}

/// Fingers placed on a palm, so that every fingertip is expressed in one
/// hand frame.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SoftHand {
    /// The fingers, in a fixed order.
    pub fingers: Vec<MountedFinger>,
}

impl SoftHand {
    /// Fingertip of finger `index` in the hand frame, metres.
    ///
    /// # Errors
    ///
    /// [`crate::Error::InvalidParameter`] for an index past the last
    /// finger; as [`SoftFinger::fingertip`].
    pub fn fingertip(&self, index: usize, q: &[f64; 4]) -> crate::Result<Vector3<f64>> {
        let m = self
            .fingers
            .get(index)
            .ok_or(crate::Error::InvalidParameter {
                name: "finger index",
                value: index as f64,
                reason: "no finger at this index",
            })?;
        let tip = (m.mount * Point3::from(m.finger.fingertip(q)?)).coords;
        Ok(phalanx_math::check::all_finite("fingertip", tip.as_slice()).map(|()| tip)?)
    }
}
