//! From a glove reading to a safe actuator command, for phalanx.
//!
//! | item | what | paper |
//! | --- | --- | --- |
//! | [`LinearBend`] | volts → servo angle between flat and bent bounds, clamped; bounds reset at run time | Eq. (3.5), Tables 3.1-3.3 of the InMoov thesis |
//! | [`ArcsinBend`] | `A + asin(n)·B`, fitted from the open hand and the OK sign (least squares for more poses) | Eq. (4), section 3.3 of the TELESAR V paper |
//! | [`ThumbRoll`] | thumb roll from the opposition, flexion and spread sensors (our formula; the paper does not print its own) | section 2.1 of the TELESAR V paper |
//! | [`ServoPwm`], [`ServoSpec`] | angle ↔ pulse width and duty cycle; direction and trim | Eq. (3.4) of the InMoov thesis |
//! | [`TendonFinger`] | one servo → three finger joints, and back where monotone | Table 2.1 of the InMoov thesis |
//! | [`LearnedMapper`] | a trained regressor run at its own rate | section 3.1 of the extra-fingers paper |
//! | [`HandMapping`] | calibration → model → coupling → offset → electrical limits → pulses, per frame, no allocation; JSON | the three systems |
//! | [`presets`] | InMoov, extra fingers, TELESAR V (Table 1 limits of the TELESAR V paper) | |
//!
//! Units: every output has an angle unit, fixed by the [`Deg`] or [`Rad`]
//! types it was built with, and every [`Command`] carries it, read back as
//! [`Command::deg`] or [`Command::rad`]; servos receive degrees, and
//! pulses are in µs (`Command::pulse_us`, [`ServoSpec::pulse_us`], as
//! servo boards take them) while a [`ServoPwm`] keeps the ms of Eq. (3.4)
//! of the InMoov thesis that defines it. The InMoov and extra-finger servos are
//! degrees, the TELESAR joints radians; readings keep their units (volts,
//! ADC counts, or normalised 0..1).
//!
//! [`Deg`]: phalanx_math::Deg
//! [`Rad`]: phalanx_math::Rad
//!
//! **Safety.** Every command [`HandMapping::apply`] writes is inside the
//! electrical limits of its output, for any frame: NaN, infinities, huge
//! values or missing channels give the output's safe value and a
//! [`Fault`] the caller can read.
//!
//! # Example
//!
//! TELESAR V: calibrate the index finger's middle joint from two poses,
//! then map a frame of the 14-sensor glove.
//!
//! ```
//! use phalanx_glove::{presets, ArcsinBend, BendModel, Command};
//!
//! let mut hand = presets::telesar::mapping();
//! // Open hand reads 0.08, the OK sign 0.55; the robot's J7 must then be
//! // at 0 and 70° (an assumed OK-sign angle for this example).
//! let j7 = ArcsinBend::fit(&[(0.08, 0.0), (0.55, 70f64.to_radians())])?;
//! *hand.model_mut(6).unwrap() = BendModel::Arcsin(j7);
//!
//! let mut commands = [Command::default(); 20];
//! let mut frame = [1.2; 14]; // volts
//! frame[4] = 1.0 + 1.4 * 0.55; // index middle sensor at the OK-sign reading
//! let report = hand.apply(&frame, &mut commands)?;
//! assert!((commands[6].deg().0 - 70.0).abs() < 1e-9); // a radian output, read in degrees
//! // The distal joint follows at 0.7.
//! assert!((commands[16].rad().0 - 0.7 * commands[6].rad().0).abs() < 1e-12);
//! assert_eq!(report.faults, 0);
//! # Ok::<(), phalanx_glove::Error>(())
//! ```

#![deny(missing_docs)]

mod bend;
mod error;
mod mapping;
pub mod presets;
mod servo;
mod thumb_roll;

pub use bend::{ArcsinBend, InputPolicy, LinearBend};
pub use error::{Error, Result};
pub use mapping::{
    BendModel, Command, DEFAULT_FAULT_HOLD_FRAMES, Fault, FrameReport, HandMapping, LearnedMapper,
    MAX_FAULT_HOLD_FRAMES, OutputSource, OutputSpec, ServoSpec,
};
pub use servo::{ServoPwm, TendonFinger};
pub use thumb_roll::ThumbRoll;
