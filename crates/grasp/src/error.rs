//! The one error type of `phalanx-grasp`.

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

    /// A setting is outside the values it can take.
    #[error("{name} = {value:?} is invalid: {reason}")]
    InvalidParameter {
        /// Name of the setting.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What it should have been.
        reason: &'static str,
    },

    /// A value was NaN or infinite.
    #[error("{what}[{index}] is not finite ({value:?})")]
    NonFinite {
        /// Which input held it.
        what: &'static str,
        /// Its position in that input (0 for a single value).
        index: usize,
        /// The value.
        value: f64,
    },

    /// An input of the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Length it should have had.
        expected: usize,
        /// Length it had.
        got: usize,
    },

    /// A size asked for more than its cap; refused before allocating.
    #[error("{what}: {requested} elements requested, more than the cap of {cap}")]
    TooLarge {
        /// What would have been allocated.
        what: &'static str,
        /// The size asked for (saturated at `u128::MAX` on overflow).
        requested: u128,
        /// The largest size accepted.
        cap: usize,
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

    /// From phalanx-math (files).
    #[error(transparent)]
    Math(#[from] phalanx_math::Error),

    /// From phalanx-learn (fitting and predicting).
    #[error(transparent)]
    Learn(#[from] phalanx_learn::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;

phalanx_math::impl_from_invalid!(Error);
