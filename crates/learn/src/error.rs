//! The one error type of `phalanx-learn`.

/// Everything that can go wrong in `phalanx-learn`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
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

    /// A data set or subset without samples.
    #[error("{what} has no samples")]
    Empty {
        /// Which set.
        what: &'static str,
    },

    /// A CSV table that cannot be read: the line (from 1, the header
    /// included) and column of the first bad field.
    #[error("CSV line {line}, column {column:?}: {message}")]
    Csv {
        /// Line in the file, from 1; 0 when not known.
        line: u64,
        /// Column name.
        column: String,
        /// What is wrong.
        message: String,
    },

    /// Text (a C identifier) could not be parsed.
    #[error("could not parse: {0}")]
    Parse(String),

    /// An error from phalanx-math (scalers, metrics).
    #[error(transparent)]
    Math(#[from] phalanx_math::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;

phalanx_math::impl_from_invalid!(Error);
