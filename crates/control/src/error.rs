//! The one error type of `phalanx-control`.

/// Everything that can go wrong in `phalanx-control`.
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

    /// From phalanx-sensors (rate dividers).
    #[error(transparent)]
    Sensors(#[from] phalanx_sensors::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;

/// `lo < hi`, both finite.
pub(crate) fn range(name: &'static str, (lo, hi): (f64, f64)) -> Result<(f64, f64)> {
    if lo.is_finite() && hi.is_finite() && lo <= hi {
        Ok((lo, hi))
    } else {
        Err(Error::InvalidParameter {
            name,
            value: if lo.is_finite() { hi } else { lo },
            reason: "need finite lower <= upper",
        })
    }
}

/// Finite and not negative.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter {
            name,
            value,
            reason: "must be finite and not negative",
        })
    }
}

/// Finite and positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter {
            name,
            value,
            reason: "must be positive and finite",
        })
    }
}
