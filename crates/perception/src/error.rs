//! The one error type of `phalanx-perception`.

phalanx_math::error_enum! {
    /// Everything that can go wrong in `phalanx-perception`.
    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    #[non_exhaustive]
    pub enum Error {
        /// Not enough points (or point pairs) for the operation.
        #[error("{what}: needs at least {needed} points, got {got}")]
        TooFewPoints {
            /// The operation.
            what: &'static str,
            /// Points it needs.
            needed: usize,
            /// Points it got.
            got: usize,
        },

        /// The points do not span what the operation needs (all on a line for
        /// a plane, all equal for a box's axes).
        #[error("{what}: the points are degenerate ({reason})")]
        Degenerate {
            /// The operation.
            what: &'static str,
            /// How they are degenerate.
            reason: &'static str,
        },

        /// A file that cannot be read as the format it claims.
        #[error("{format} line {line}: {message}")]
        Parse {
            /// `PLY` or `XYZ`.
            format: &'static str,
            /// Line of the header or of the data (1-based; 0 for binary data).
            line: usize,
            /// What is wrong.
            message: String,
        },

        /// Two views were merged, and the result fails the merge's check
        /// ([`crate::MergeCheck`]): what came of it, with its figures, for a
        /// caller to look at, not to use.
        #[error(
            "the views did not merge: {:.0} % of the objects matched within the check's gate at {:.1} mm RMS",
            .0.object_fitness * 100.0,
            .0.object_rmse * 1e3
        )]
        MergeCheckFailed(Box<crate::MergeReport>),

        /// Reading or writing failed.
        #[error("{0}")]
        Io(String),
    }
    wraps {
        /// From phalanx-math (numerical differentiation).
        Math(phalanx_math::Error),
    }
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Io(e.to_string())
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;
