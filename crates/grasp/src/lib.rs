//! Grasp knowledge for phalanx: what pattern to close on an object.
//!
//! | item | what | paper |
//! | --- | --- | --- |
//! | [`KnowledgeBase`] | grasp records with CSV load/save; [`KnowledgeBase::inmoov`] embeds Appendix C | 002_e7a614811c84d710.txt |
//! | [`NetworkGrasp`], [`KnnGrasp`], [`GraspPredictor`] | learned and nearest-neighbour patterns, clamped to servo limits, flagged outside the known ranges | sections 4.2-4.3 of 002 |
//! | [`leave_one_out`] | per-finger errors against the thesis tolerances | section 4.3 of 002 |
//! | [`Grasp`] | the 33 grasps of the GRASP taxonomy with their properties | Fig. 9 of 003_ec059cf30876ebd3.txt |
//! | [`SizeBins`] | five size bins per grasp mode → motor input | section IV-C of 003 |
//! | [`GraspSequence`] | thumb first, then the fingers, each at its speed | section 4.3 of 002 |
//!
//! Units: millimetres, inches and degrees as the knowledge base records
//! them, named in every field (`diameter_mm`, `location_in`, `index_deg`).
//!
//! # Example
//!
//! ```
//! use phalanx_grasp::{GraspPredictor, KnnGrasp, KnowledgeBase, ObjectFeatures, GraspSequence};
//!
//! let kb = KnowledgeBase::inmoov();
//! let knn = KnnGrasp::new(&kb, 3)?;
//! // The thesis's "unknown object".
//! let unknown = ObjectFeatures { diameter_mm: 61.0, height_mm: 147.0, location_in: 6.5 };
//! let p = knn.predict(&unknown)?;
//! assert!(!p.extrapolated);
//! // Close on it, thumb first, at 45 °/s.
//! let closing = GraspSequence::new([0.0; 5], p.angles_deg, [45.0; 5])?;
//! assert_eq!(closing.at(closing.duration_s()), p.angles_deg);
//! # Ok::<(), phalanx_grasp::Error>(())
//! ```

#![deny(missing_docs)]

mod bins;
mod error;
mod kb;
mod predict;
mod sequence;
mod taxonomy;

pub use bins::{GraspMode, SizeBins};
pub use error::{Error, Result};
pub use kb::{
    FINGERS, GraspRecord, INMOOV_SERVO_LIMITS_DEG, INMOOV_TOLERANCES_DEG, KnowledgeBase,
    ObjectFeatures, Shape, Source,
};
pub use predict::{GraspPredictor, KnnGrasp, LooReport, NetworkGrasp, Prediction, leave_one_out};
pub use sequence::GraspSequence;
pub use taxonomy::{Grasp, GraspType, Opposition, Thumb};
