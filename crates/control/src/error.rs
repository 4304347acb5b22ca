//! The one error type of `phalanx-control`.

/// Everything that can go wrong in `phalanx-control`.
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

    /// From phalanx-sensors (rate dividers).
    #[error(transparent)]
    Sensors(#[from] phalanx_sensors::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;

phalanx_math::impl_from_invalid!(Error);
