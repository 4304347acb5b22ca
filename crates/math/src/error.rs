//! The one error type of `phalanx-math`.

crate::error_enum! {
    /// Everything that can go wrong in `phalanx-math`.
    ///
    /// Each variant carries the values that explain the failure, so that a
    /// message such as "`x` must be strictly increasing: `x[3] = 0.2` after 0.5"
    /// can be printed without a debugger.
    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    #[non_exhaustive]
    pub enum Error {
        /// An input that needs at least one element was empty.
        #[error("{what} is empty")]
        Empty {
            /// Which input was empty.
            what: &'static str,
        },

        /// A matrix had a shape that the operation cannot take.
        #[error("{what}: expected a {expected_rows}x{expected_cols} matrix, got {rows}x{cols}")]
        ShapeMismatch {
            /// Which matrix had the wrong shape.
            what: &'static str,
            /// Rows it should have had.
            expected_rows: usize,
            /// Columns it should have had.
            expected_cols: usize,
            /// Rows it had.
            rows: usize,
            /// Columns it had.
            cols: usize,
        },

        /// A sequence that must strictly increase did not.
        #[error("{what} must be strictly increasing: {what}[{index}] = {value:?} after {previous:?}")]
        NotIncreasing {
            /// Which sequence.
            what: &'static str,
            /// Position of the first value that does not increase.
            index: usize,
            /// The value before it.
            previous: f64,
            /// The value that does not increase.
            value: f64,
        },

        /// A range whose ends must differ (and be ordered) does not.
        #[error("degenerate range: min {min:?} must be less than max {max:?}")]
        DegenerateRange {
            /// Lower end.
            min: f64,
            /// Upper end.
            max: f64,
        },

        /// Too few data points for the requested fit.
        #[error("{what}: need at least {needed} points, got {got}")]
        TooFewPoints {
            /// What was being fitted.
            what: &'static str,
            /// Points required.
            needed: usize,
            /// Points given.
            got: usize,
        },

        /// A least-squares problem was too badly conditioned to trust.
        #[error("ill-conditioned fit: condition number {condition:.3e} exceeds {limit:.3e}")]
        IllConditioned {
            /// Condition number of the design matrix (largest over smallest
            /// singular value; infinite when rank deficient).
            condition: f64,
            /// The largest condition number accepted.
            limit: f64,
        },

        /// A query fell outside the domain of a table whose policy is to refuse.
        #[error("{value:?} is outside the table range [{min:?}, {max:?}]")]
        OutOfRange {
            /// The query.
            value: f64,
            /// Smallest value covered.
            min: f64,
            /// Largest value covered.
            max: f64,
        },

        /// An inverse was requested for a table or polynomial that is not
        /// strictly monotone.
        #[error("{what} is not strictly monotone, so it has no inverse")]
        NotMonotone {
            /// What was to be inverted.
            what: &'static str,
        },

        /// A statistic is undefined because a series does not vary.
        #[error("{what} is undefined: the series has zero variance")]
        ZeroVariance {
            /// The statistic that could not be computed.
            what: &'static str,
        },

        /// A linear system has no unique solution.
        #[error("{what} is singular")]
        Singular {
            /// The matrix that could not be factorised.
            what: &'static str,
        },

        /// Limits that are not finite, not ordered, or whose electrical range
        /// leaves the mechanical one.
        #[error("invalid limits (mechanical {mechanical:?}, electrical {electrical:?}): {reason}")]
        InvalidLimits {
            /// Mechanical `(lower, upper)` given.
            mechanical: (f64, f64),
            /// Electrical `(lower, upper)` given.
            electrical: (f64, f64),
            /// What is wrong.
            reason: &'static str,
        },

        /// A file or stream could not be read or written.
        #[error("{0}")]
        Io(String),

        /// Saved data that does not parse.
        #[error("could not parse: {0}")]
        Parse(String),

        /// A file that holds another type than the one asked for.
        #[error("the file holds {found:?}, not {expected:?}")]
        FileFormat {
            /// The format asked for.
            expected: &'static str,
            /// The format the file names.
            found: String,
        },

        /// Saved data of an unknown format version.
        #[error("{format} format version {found} is not supported (expected {expected})")]
        FormatVersion {
            /// The format.
            format: &'static str,
            /// Version in the data.
            found: u32,
            /// Version this build reads.
            expected: u32,
        },

        /// A name that does not denote anything of its kind.
        #[error("{name:?} is not a known {what}")]
        UnknownName {
            /// The kind of thing named (a finger, a column).
            what: &'static str,
            /// The name given.
            name: String,
        },

        /// A matrix decomposition did not converge.
        #[error("{what} did not converge")]
        NoConvergence {
            /// The decomposition.
            what: &'static str,
        },
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;
