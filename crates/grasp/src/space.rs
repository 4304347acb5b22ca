//! The InMoov hand's grasp space, section 2.3.3 of the InMoov thesis:
//! "The grasp space (80×65×45 mm) is created considering rotation path and
//! geometrical properties of fingers and thumb. The reference frame of
//! grasp space is 5mm offset from thumb tip", and "the object's contact
//! points must exist inside the grasping space".
//!
//! Figure 2.14, which shows the axes, is not in the text. What is used
//! here: the thumb and the fingers close on the object from opposite sides
//! along the space's 80 mm axis (the text's "X-axis distance" between
//! contact points), so the two contact points of a round object lie a
//! diameter apart on that axis and fit when the diameter is at most 80 mm.
//! The other two extents bound where those points may lie, not the object:
//! a tall bottle is held by a 45 mm band of its height. Every object of
//! Appendix C passes (the widest, C3, is 79.1 mm), which the tests check.
//! The 5 mm offset places the frame, not its size, and is carried as data.

use crate::error::{Error, Result};
use crate::kb::ObjectFeatures;

/// A grasp space: its extents (mm, the first the one the thumb and the
/// fingers close along) and the offset of its frame from the thumb tip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspSpace {
    /// Extents `[x, y, z]`, mm.
    pub extent_mm: [f64; 3],
    /// Offset of the space's frame from the thumb tip, mm.
    pub thumb_offset_mm: f64,
}

impl GraspSpace {
    /// Whether the contact points of `object` fit: `Ok` with the margin
    /// (mm) left along the closing axis.
    ///
    /// ```
    /// use phalanx_grasp::{GraspSpace, ObjectFeatures};
    /// let space = phalanx_grasp::presets::inmoov::grasp_space();
    /// let c3 = ObjectFeatures { diameter_mm: 79.1, height_mm: 102.3, location_in: 5.5 };
    /// assert!((space.admit(&c3)? - 0.9).abs() < 1e-9);
    /// let ball = ObjectFeatures { diameter_mm: 95.0, ..c3 };
    /// assert!(space.admit(&ball).is_err());
    /// # Ok::<(), phalanx_grasp::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::OutsideGraspSpace`] for an object wider than the closing
    /// axis, [`Error::InvalidParameter`] for a diameter that is not
    /// positive and finite.
    pub fn admit(&self, object: &ObjectFeatures) -> Result<f64> {
        let d = object.diameter_mm;
        if !(d.is_finite() && d > 0.0) {
            return Err(Error::InvalidParameter {
                name: "diameter_mm",
                value: d,
                reason: "must be positive and finite",
            });
        }
        let across = self.extent_mm[0];
        if d > across {
            return Err(Error::OutsideGraspSpace {
                diameter_mm: d,
                extent_mm: across,
            });
        }
        Ok(across - d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_appendix_c_object_is_inside() {
        let kb = crate::presets::inmoov::knowledge_base();
        let space = crate::presets::inmoov::grasp_space();
        let margins: Vec<f64> = kb
            .records()
            .iter()
            .map(|r| space.admit(&r.object).unwrap())
            .collect();
        assert!(!margins.is_empty());
        let least = margins.iter().copied().fold(f64::INFINITY, f64::min);
        assert!((least - (80.0 - 79.1)).abs() < 1e-9, "{least}");
    }

    #[test]
    fn wide_and_bad_objects_are_refused() {
        let space = crate::presets::inmoov::grasp_space();
        let o = |d| ObjectFeatures {
            diameter_mm: d,
            height_mm: 50.0,
            location_in: 8.0,
        };
        assert!(matches!(
            space.admit(&o(80.5)),
            Err(Error::OutsideGraspSpace { .. })
        ));
        assert_eq!(space.admit(&o(80.0)).unwrap(), 0.0);
        for bad in [f64::NAN, f64::INFINITY, 0.0, -3.0] {
            assert!(matches!(
                space.admit(&o(bad)),
                Err(Error::InvalidParameter { .. })
            ));
        }
    }
}
