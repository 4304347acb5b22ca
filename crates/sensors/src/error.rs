//! The one error type of `phalanx-sensors`.

/// Everything that can go wrong in `phalanx-sensors`.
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

    /// A calibration range is empty or reversed.
    #[error("channel {channel}: degenerate calibration, min {min:?} is not below max {max:?}")]
    DegenerateCalibration {
        /// The channel.
        channel: String,
        /// Calibrated minimum.
        min: f64,
        /// Calibrated maximum.
        max: f64,
    },

    /// A sensor's recorded range is below the configured threshold: it never
    /// moved during calibration, or is disconnected.
    #[error(
        "channel {channel} never moved during calibration: range {range:?} below {threshold:?}"
    )]
    NeverMoved {
        /// The channel.
        channel: String,
        /// Recorded range, max − min, in raw units.
        range: f64,
        /// Smallest range accepted.
        threshold: f64,
    },

    /// A channel calibration does not belong to the channel spec at its
    /// position (name, full scale or direction differ).
    #[error("calibration of channel {channel} does not match its spec")]
    LayoutMismatch {
        /// The channel spec's name.
        channel: String,
    },

    /// A calibration was confirmed before any sample was recorded.
    #[error("calibration confirmed without samples")]
    NoSamples,

    /// A reading lies outside the calibrated range and the policy is to
    /// refuse.
    #[error("{value:?} is outside the calibrated range [{min:?}, {max:?}]")]
    OutOfCalibratedRange {
        /// The reading.
        value: f64,
        /// Smallest calibrated value.
        min: f64,
        /// Largest calibrated value.
        max: f64,
    },

    /// A force sensor curve does not rise over its fitted range.
    #[error("FSR curve is not increasing over {min_counts:?}..{max_counts:?} counts")]
    NotMonotone {
        /// Lower end of the fitted range, counts.
        min_counts: f64,
        /// Upper end of the fitted range, counts.
        max_counts: f64,
    },

    /// A divider output at or beyond a rail has no finite sensor resistance.
    #[error("{volts:?} V is outside the open range (0, {supply_volts:?}) V of the divider")]
    AtRail {
        /// The output voltage.
        volts: f64,
        /// Supply voltage.
        supply_volts: f64,
    },

    /// A count beyond the converter's range.
    #[error("{counts} counts exceeds the {max_counts} of the ADC")]
    CountsOutOfRange {
        /// Counts given.
        counts: u32,
        /// Largest count of the converter.
        max_counts: u32,
    },

    /// An error from phalanx-math (fits, tables).
    #[error(transparent)]
    Math(#[from] phalanx_math::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;

phalanx_math::impl_from_invalid!(Error);
