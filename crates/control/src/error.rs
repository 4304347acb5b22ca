//! The one error type of `phalanx-control`.

phalanx_math::error_enum! {
    /// Everything that can go wrong in `phalanx-control`.
    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    #[non_exhaustive]
    pub enum Error {
    }
    wraps {
        /// From phalanx-sensors (rate dividers).
        Sensors(phalanx_sensors::Error),
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;
