//! The papers' grasp knowledge, as values the caller can change.
//!
//! | module | what |
//! | --- | --- |
//! | [`inmoov`] | the knowledge base of Appendix C, the grasp space and the tolerances of section 4.2.2 of the InMoov thesis |
//! | [`soft_hand`] | the size bins of Fig. 7 of the soft-hand paper |

/// The InMoov hand.
pub mod inmoov {
    use crate::{CSV_ORDER, GraspSpace, KnowledgeBase};
    use phalanx_math::{Deg, Hand};

    /// The 28 records of Appendix C (also `crates/grasp/data/knowledge_data.csv` of
    /// this repository), as recorded, with the InMoov servo limits
    /// (`phalanx_sensors::presets::inmoov::servo_limits`, Table 3.1); row
    /// C5-M keeps the 44.4 mm its appendix gives where Table 4.1 says
    /// 49.4 mm.
    // The embedded table is fixed and tested, so it always parses.
    #[allow(clippy::expect_used)]
    pub fn knowledge_base() -> KnowledgeBase {
        KnowledgeBase::from_csv(include_str!("../data/knowledge_data.csv"))
            .and_then(|kb| kb.with_servo_limits(phalanx_sensors::presets::inmoov::servo_limits()))
            .expect("Appendix C parses")
    }

    /// The space the hand grasps in: 80 × 65 × 45 mm, 5 mm from the thumb
    /// tip.
    pub fn grasp_space() -> GraspSpace {
        GraspSpace {
            extent_mm: [80.0, 65.0, 45.0],
            thumb_offset_mm: 5.0,
        }
    }

    /// Acceptable angle error per finger (section 4.2.2): ±10° index, ±15°
    /// middle, ±10° ring, ±5° pinky, ±5° thumb.
    pub fn tolerances() -> Hand<Deg> {
        Hand::from_order(CSV_ORDER, [10.0, 15.0, 10.0, 5.0, 5.0]).map(Deg)
    }
}

/// The cable-driven soft hand.
pub mod soft_hand {
    use crate::{GraspMode, Result, SizeBins};

    /// The hand's size limits for `mode` (power 25–92 mm, pinch 15–92 mm,
    /// Fig. 7) with one motor input per bin.
    ///
    /// # Errors
    ///
    /// None for the paper's limits; the signature matches
    /// [`SizeBins::new`].
    pub fn size_bins<T: Clone>(mode: GraspMode, inputs: [T; 5]) -> Result<SizeBins<T>> {
        let min = match mode {
            GraspMode::Power => 25.0,
            GraspMode::Pinch => 15.0,
        };
        SizeBins::new(mode, min, 92.0, inputs)
    }
}
