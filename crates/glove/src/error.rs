//! The one error type of `phalanx-glove`.

phalanx_math::error_enum! {
    /// Everything that can go wrong in `phalanx-glove`.
    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    #[non_exhaustive]
    pub enum Error {
        /// A normalised bend outside [0, 1] under the error policy.
        #[error("normalised bend {value:?} is outside [0, 1]")]
        OutOfRange {
            /// The value.
            value: f64,
        },

        /// Calibration poses that cannot determine the model.
        #[error("degenerate calibration: {0}")]
        Degenerate(&'static str),

        /// A mapping whose outputs refer to each other wrongly.
        #[error("output {output}: {reason}")]
        InvalidMapping {
            /// Name of the output.
            output: String,
            /// What is wrong.
            reason: &'static str,
        },
    }
    wraps {
        /// From phalanx-math (tables, files).
        Math(phalanx_math::Error),
        /// From phalanx-sensors (calibration).
        Sensors(phalanx_sensors::Error),
        /// From phalanx-learn (learned mappers).
        Learn(phalanx_learn::Error),
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;
