//! The finger of the TELESAR V hand, 001_7bacaab08d08830a.txt.

use crate::planar::CoupledPlanarFinger;

/// One TELESAR V finger: the coupled planar chain of Eq. (2)-(3), see
/// [`CoupledPlanarFinger::telesar`] for the lengths, coupling and limits.
///
/// ```
/// let f = phalanx_kinematics::presets::telesar::finger();
/// assert_eq!(f.coupling(), 0.7);
/// ```
pub fn finger() -> CoupledPlanarFinger {
    CoupledPlanarFinger::telesar()
}
