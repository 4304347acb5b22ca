//! The one error type of `phalanx-glove`.

/// Everything that can go wrong in `phalanx-glove`.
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

    /// A reading or parameter was NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NonFinite {
        /// Which value.
        what: &'static str,
        /// The value.
        value: f64,
    },

    /// A normalised bend outside [0, 1] under the error policy.
    #[error("normalised bend {value} is outside [0, 1]")]
    OutOfRange {
        /// The value.
        value: f64,
    },

    /// Calibration poses that cannot determine the model.
    #[error("degenerate calibration: {0}")]
    Degenerate(&'static str),

    /// Shapes or references that must agree do not.
    #[error("{what}: expected {expected}, got {got}")]
    ShapeMismatch {
        /// What had the wrong shape.
        what: &'static str,
        /// Size or index expected.
        expected: usize,
        /// Size or index given.
        got: usize,
    },

    /// A mapping whose outputs refer to each other wrongly.
    #[error("output {output}: {reason}")]
    InvalidMapping {
        /// Name of the output.
        output: String,
        /// What is wrong.
        reason: &'static str,
    },

    /// From phalanx-math (tables, files).
    #[error(transparent)]
    Math(#[from] phalanx_math::Error),

    /// From phalanx-sensors (calibration).
    #[error(transparent)]
    Sensors(#[from] phalanx_sensors::Error),

    /// From phalanx-learn (learned mappers).
    #[error(transparent)]
    Learn(#[from] phalanx_learn::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;

pub(crate) fn finite(what: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NonFinite { what, value })
    }
}
