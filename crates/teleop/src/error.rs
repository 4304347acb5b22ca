//! The one error type of `phalanx-teleop`.

/// Everything that can go wrong in `phalanx-teleop`.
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

    /// A message that does not decode: cut short, a length past its end,
    /// text that is not UTF-8.
    #[error("{what}: malformed at byte {at}: {reason}")]
    Malformed {
        /// The message type.
        what: &'static str,
        /// Offset of the problem in the message, bytes.
        at: usize,
        /// What was wrong.
        reason: &'static str,
    },

    /// A name that a ROS 2 topic, node or key expression cannot hold.
    #[error("{what} {name:?} is not allowed: {reason}")]
    BadName {
        /// What the name is for.
        what: &'static str,
        /// The name given.
        name: String,
        /// Why it is refused.
        reason: &'static str,
    },

    /// The network engine refused or failed an operation.
    #[error("link: {what} failed: {reason}")]
    Link {
        /// The operation.
        what: &'static str,
        /// Zenoh's message.
        reason: String,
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

    /// A shared-secret file that cannot be used: missing, open to other
    /// users, or without a `user:password` line. The secret itself is
    /// never part of the message.
    #[error("secret file {path}: {reason}")]
    Secret {
        /// The file's path.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
}

phalanx_math::impl_from_invalid!(Error);

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = core::result::Result<T, E>;
