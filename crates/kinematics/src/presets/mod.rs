//! Models of the papers' hardware, and a reference arm, as values the
//! caller can change.

pub mod arms;
pub mod extra_fingers;
pub mod soft_hand;
pub mod telesar;

use crate::SerialChain;

/// A preset's constructor.
pub type MakeChain = fn() -> SerialChain;

/// The serial chains by the names a command line or a profile gives them:
/// the robotic thumb and finger of Table 1 of the extra-fingers paper, and
/// the reference UR5 arm.
pub const CHAINS: [(&str, MakeChain); 3] = [
    ("robotic-thumb", extra_fingers::robotic_thumb),
    ("robotic-finger", extra_fingers::robotic_finger),
    ("ur5", arms::ur5),
];

/// The chain of [`CHAINS`] called `name`, if any.
///
/// ```
/// let thumb = phalanx_kinematics::presets::chain("robotic-thumb").unwrap();
/// assert_eq!(thumb.dof(), 3);
/// assert!(phalanx_kinematics::presets::chain("robotic thumb").is_none());
/// ```
pub fn chain(name: &str) -> Option<SerialChain> {
    CHAINS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, make)| make())
}
