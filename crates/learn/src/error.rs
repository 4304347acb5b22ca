//! The one error type of `phalanx-learn`.

phalanx_math::error_enum! {
    /// Everything that can go wrong in `phalanx-learn`.
    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    #[non_exhaustive]
    pub enum Error {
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
    }
    wraps {
        /// An error from phalanx-math (scalers, metrics).
        Math(phalanx_math::Error),
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;
