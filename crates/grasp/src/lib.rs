//! Grasp knowledge for phalanx: what pattern to close on an object.
//!
//! | item | what | paper |
//! | --- | --- | --- |
//! | [`KnowledgeBase`] | grasp records with CSV load/save; [`crate::presets::inmoov::knowledge_base`] embeds Appendix C | The InMoov thesis |
//! | [`NetworkGrasp`], [`KnnGrasp`], [`GraspPredictor`] | learned and nearest-neighbour patterns, clamped to servo limits, flagged outside the known ranges | section 4.2 of the InMoov thesis |
//! | [`GraspSpace`] | the 80 × 65 × 45 mm grasp space 5 mm from the thumb tip; objects whose contact points cannot fit are refused | section 2.3.3 of the InMoov thesis |
//! | [`leave_one_out`] | per-finger errors against the thesis tolerances | section 4.2.2 of the InMoov thesis |
//! | [`Grasp`] | the 33 grasps of the GRASP taxonomy with their properties | Fig. 9 of the soft-hand paper |
//! | [`SizeBins`] | five size bins per grasp mode → motor input | section IV-C of the soft-hand paper |
//! | `plan_grasp` (feature `perception`, on by default) | a bounding box → approach, hand orientation, pinch or power, size bin and motor input; objects outside the hand refused | section IV-C of the soft-hand paper |
//! | [`GraspSequence`] | thumb first, then the fingers, each at its speed | section 4.2.2 of the InMoov thesis |
//!
//! Units: millimetres and inches as the knowledge base records them,
//! named in every field (`diameter_mm`, `location_in`); servo angles are
//! [`Deg`](phalanx_math::Deg), one per finger in a
//! [`Hand`](phalanx_math::Hand), so a pattern cannot be read in the wrong
//! finger order.
//!
//! # Example
//!
//! ```
//! use phalanx_grasp::{GraspPredictor, KnnGrasp, KnowledgeBase, ObjectFeatures, GraspSequence};
//! use phalanx_math::{Deg, Hand};
//!
//! let kb = phalanx_grasp::presets::inmoov::knowledge_base();
//! let knn = KnnGrasp::new(&kb, 3)?;
//! // The thesis's "unknown object".
//! let unknown = ObjectFeatures { diameter_mm: 61.0, height_mm: 147.0, location_in: 6.5 };
//! let p = knn.predict(&unknown)?;
//! assert!(!p.extrapolated);
//! // Close on it, thumb first, at 45 °/s.
//! let closing = GraspSequence::new(Hand::splat(Deg(0.0)), p.angles, Hand::splat(45.0), kb.servo_limits())?;
//! assert_eq!(closing.at(closing.duration_s()), p.angles);
//! # Ok::<(), phalanx_grasp::Error>(())
//! ```

#![deny(missing_docs)]

mod bins;
mod error;
mod kb;
#[cfg(feature = "perception")]
mod plan;
mod predict;
pub mod presets;
mod sequence;
mod space;
mod taxonomy;

pub use bins::{GraspMode, SizeBins};
pub use error::{Error, Result};
pub use kb::{CSV_ORDER, GraspRecord, KnowledgeBase, ObjectFeatures, PatternSource, ShapeClass};
#[cfg(feature = "perception")]
pub use plan::{GraspPlan, plan_grasp};
pub use predict::{GraspPredictor, KnnGrasp, LooReport, NetworkGrasp, Prediction, leave_one_out};
pub use sequence::GraspSequence;
pub use space::GraspSpace;
pub use taxonomy::{Grasp, GraspType, Opposition, Thumb};
