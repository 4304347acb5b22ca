//! Flex and force sensing for glove-driven hands.
//!
//! Every system of the phalanx papers starts at a raw reading: a flex
//! sensor in a voltage divider read by an ADC, or a force-sensitive
//! resistor at a fingertip. This crate turns those readings into
//! calibrated, filtered, health-checked values:
//!
//! | item | what | paper |
//! | --- | --- | --- |
//! | [`VoltageDivider`], [`Adc`] | divider both ways, sensor on either leg; counts ↔ volts with saturation | Eq. (3.1) of the InMoov thesis; the 22 kΩ divider of the extra-fingers paper |
//! | [`ChannelCalibration`] | min/max normalisation with inversion and an out-of-range policy | Eq. (1) of the TELESAR V paper |
//! | [`GloveLayout`], [`CalibrationSession`], [`GloveCalibration`] | record, confirm, recalibrate, save and load a whole glove | section 2.1 of the TELESAR V paper |
//! | [`FsrCalibration`] | polynomial force curve from (counts, grams), monotone, inverse | Fig. 9 of the extra-fingers paper |
//! | [`LowPass`], [`OneEuro`], [`RateDivider`], [`rc_cutoff_hz`], [`rc_gain`] | first-order low-pass (also from R and C), the RC stage's cutoff and gain, One Euro, 50 Hz → 20 Hz | Eq. (3.2)-(3.3) of the InMoov thesis (3.2 corrected); section 3.1 of the extra-fingers paper |
//! | [`FaultDetector`], [`Health`] | rails, stuck, out of range, NaN, uncalibrated | section 2.1 of the TELESAR V paper |
//! | [`GloveProcessor`] | filter + normalise + health of a frame, allocation-free | |
//! | [`presets`] | the InMoov, extra-fingers and 5DT-14 gloves | Tables 3.1, 3.3 of the InMoov thesis |
//!
//! Units: raw values keep the unit they were read in (ADC counts or volts);
//! forces are newtons; rates are hertz.
//!
//! # Example
//!
//! Calibrate the three-sensor glove of the extra-fingers paper from a short recording, then
//! process a frame:
//!
//! ```
//! use phalanx_sensors::{presets, ChannelReading, FaultSettings, GloveProcessor};
//!
//! let mut session = presets::extra_fingers::glove().start_calibration();
//! for frame in [[700.0, 650.0, 690.0], [630.0, 600.0, 620.0], [560.0, 540.0, 550.0]] {
//!     session.record(&frame)?;
//! }
//! let calibration = session.confirm()?;
//!
//! let mut glove = GloveProcessor::new(calibration, Some((5.0, 50.0)), FaultSettings::adc_10bit(50))?;
//! let mut out = [ChannelReading::default(); 3];
//! glove.process(&[630.0, 595.0, 1023.0], &mut out)?;
//! assert!((out[0].bend - 70.0).abs() < 1e-9);  // half of the thumb's 140
//! assert!((out[1].bend - 55.0).abs() < 1e-9);  // half of the index's 110
//! assert!(out[2].health.pinned_high);          // middle sensor open
//! # Ok::<(), phalanx_sensors::Error>(())
//! ```

#![deny(missing_docs)]

mod calibration;
mod electrical;
mod error;
mod fault;
mod filter;
mod fsr;
mod glove;
pub mod presets;

pub use calibration::{ChannelCalibration, Direction, Normalised, RangeStatus};
pub use electrical::{Adc, AdcReading, Saturation, SensorLeg, VoltageDivider};
pub use error::{Error, Result};
pub use fault::{FaultDetector, FaultSettings, Health};
pub use filter::{LowPass, OneEuro, RateDivider, rc_cutoff_hz, rc_gain};
pub use fsr::{ForceReading, FsrCalibration, STANDARD_GRAVITY};
pub use glove::{
    CalibrationSession, ChannelReading, ChannelSpec, GloveCalibration, GloveLayout, GloveProcessor,
};
