//! The one error type of `phalanx-kinematics`.

/// Everything that can go wrong in `phalanx-kinematics`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter of a model is outside the values it can take.
    #[error("{name} = {value:?} is invalid: {reason}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What it should have been.
        reason: &'static str,
    },

    /// An input (joint angle, target, force) was NaN or infinite.
    #[error("{what}[{index}] is not finite ({value:?})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Position in that input.
        index: usize,
        /// The value.
        value: f64,
    },

    /// An input (joint values, a buffer) had the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Length it should have had (the chain's degrees of freedom for
        /// joint values).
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

    /// A mimic joint refers to a joint that cannot be its master.
    #[error("joint {joint}: invalid mimic master {master}")]
    InvalidMimic {
        /// The dependent joint.
        joint: String,
        /// The named master.
        master: String,
    },

    /// Two joints of a chain share a name.
    #[error("joint name {joint} is used twice")]
    DuplicateJoint {
        /// The name.
        joint: String,
    },

    /// A URDF could not be read or does not describe the requested chain.
    #[error("URDF: {0}")]
    Urdf(String),

    /// The QP solver could not be set up or failed numerically.
    #[error("QP solver failed: {0}")]
    Solver(String),

    /// An error from phalanx-math.
    #[error(transparent)]
    Math(#[from] phalanx_math::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;

phalanx_math::impl_from_invalid!(Error);
