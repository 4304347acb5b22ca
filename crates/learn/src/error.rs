//! The one error type of `phalanx-learn`.

/// Everything that can go wrong in `phalanx-learn`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A setting is outside the values it can take.
    #[error("{name} = {value} is invalid: {reason}")]
    InvalidParameter {
        /// Name of the setting.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What it should have been.
        reason: &'static str,
    },

    /// Data or weights held NaN or infinity.
    #[error("{what} holds a non-finite value at {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Position (row-major for matrices).
        index: usize,
    },

    /// Shapes that must agree do not.
    #[error("{what}: expected {expected}, got {got}")]
    ShapeMismatch {
        /// What had the wrong shape.
        what: &'static str,
        /// Size expected.
        expected: usize,
        /// Size given.
        got: usize,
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

pub(crate) fn check_finite(
    what: &'static str,
    values: impl IntoIterator<Item = f64>,
) -> Result<()> {
    match values.into_iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(Error::NonFinite { what, index }),
    }
}
