//! The one error type of `phalanx-sensors`.

phalanx_math::error_enum! {
    /// Everything that can go wrong in `phalanx-sensors`.
    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    #[non_exhaustive]
    pub enum Error {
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
    }
    wraps {
        /// An error from phalanx-math (fits, tables).
        Math(phalanx_math::Error),
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = core::result::Result<T, Error>;
