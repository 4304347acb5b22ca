//! The one error type of `phalanx-grasp`.

phalanx_math::error_enum! {
    /// Everything that can go wrong in `phalanx-grasp`.
    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    #[non_exhaustive]
    pub enum Error {
        /// A CSV row that cannot be read.
        #[error("row {row}, column {column}: {message}")]
        BadRow {
            /// Data row, counting from 1 after the header.
            row: u64,
            /// Column name (or index when there is no header for it).
            column: String,
            /// What is wrong.
            message: String,
        },

        /// CSV that cannot be read or written at all.
        #[error("CSV: {0}")]
        Csv(String),

        /// An object too wide for the hand's grasp space.
        #[error(
            "an object {diameter_mm} mm across is outside the grasp space: its contact points need at most {extent_mm} mm (section 2.3.3 of the InMoov thesis)"
        )]
        OutsideGraspSpace {
            /// The object's diameter or width, mm.
            diameter_mm: f64,
            /// The grasp space along the closing axis, mm.
            extent_mm: f64,
        },

        /// An object size outside the range a grasp mode can hold.
        #[error("{size_mm:?} mm is {side} the {mode} limit of {limit_mm:?} mm")]
        SizeOutOfRange {
            /// The size asked for.
            size_mm: f64,
            /// "below" or "above".
            side: &'static str,
            /// Grasp mode name.
            mode: &'static str,
            /// The limit crossed.
            limit_mm: f64,
        },

        /// A name that is not one of the 33 GRASP taxonomy grasps.
        #[error("{0:?} is not a grasp of the GRASP taxonomy")]
        UnknownGrasp(String),

        /// A knowledge base without records, or a query without neighbours.
        #[error("{0} is empty")]
        Empty(&'static str),
    }
    wraps {
        /// From phalanx-math (files).
        Math(phalanx_math::Error),
        /// From phalanx-learn (fitting and predicting).
        Learn(phalanx_learn::Error),
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;
