//! Hardware I/O for glove-driven hands: a glove on a serial port, a servo
//! board on another, and the session files between them.
//!
//! | item | what |
//! | --- | --- |
//! | [`GloveFormat`] | OpenGloves alpha, legacy or delimited lines → named channels |
//! | [`LineFramer`] | bytes → lines of bounded length |
//! | [`SerialGlove`] | a [`GloveSource`] on a serial port: reset wait, reconnection, timestamps, [`Stats`] |
//! | [`LivePipeline`] | a glove line → the hand mapping → commands and servo pulses |
//! | [`ServoBridge`] | pulses → the checksummed servo protocol, clamped, acknowledged |
//! | [`JointServos`] | a URDF hand's joint positions → servo pulses, each servo a line of one joint |
//! | [`ServoThread`] | a [`ServoBridge`] on its own thread at a fixed frame rate, fed the latest pulses by a faster loop |
//! | [`Recorder`], [`Replay`] | session files (CSV), written as they go, replayed at the recorded pace or as fast as possible |
//! | [`Profile`] | which glove drives which hand over which ports (TOML or JSON, versioned, checked); the papers' set-ups built in |
//! | [`SetupCheck`] | what a session's lines say of the glove's set-up (a smaller or larger ADC than the profile's) |
//! | [`ports`] | the serial ports of the system |
//! | [`sim`] | a simulated glove, as lines or as a [`GloveSource`], for trying a set-up without hardware |
//!
//! The line formats themselves are [`phalanx_wire`] (re-exported as
//! [`wire`]), which builds without `std` for firmware.
//!
//! # Example
//!
//! The InMoov glove's lines (five divider voltages, thumb first) through
//! its built-in profile to servo commands and pulses:
//!
//! ```
//! use phalanx_io::{LivePipeline, Profile};
//!
//! let profile = Profile::load("inmoov")?;
//! let mut pipeline = LivePipeline::new(profile.glove.format()?, profile.mapping(None)?)?;
//! pipeline.map_line(b"0.620,0.620,0.580,0.620,0.520\n")?; // a flat hand
//! assert!(pipeline.commands().iter().all(|c| c.deg().0 == 0.0));
//! assert_eq!(pipeline.pulses_us(), [500.0; 5]); // 0.5 ms: each servo's 0°
//! pipeline.map_line(b"0.360,0.440,0.300,0.400,0.300\n")?; // a fist
//! assert!(pipeline.commands().iter().all(|c| c.deg().0 > 45.0));
//! // A broken line is an error, and the commands keep the last frame's.
//! let fist: Vec<f64> = pipeline.pulses_us().to_vec();
//! assert!(pipeline.map_line(b"0.4,oops\n").is_err());
//! assert_eq!(pipeline.pulses_us(), fist.as_slice());
//! # Ok::<(), phalanx_io::Error>(())
//! ```

#![deny(missing_docs)]

mod bridge;
mod error;
mod format;
mod framing;
mod joint_servos;
mod pipeline;
pub mod profile;
mod record;
mod serial;
mod servo_thread;
mod setup;
pub mod sim;
mod source;

pub use bridge::{BOARD_SILENT_AFTER, BridgeStats, ServoBridge};
pub use error::{Error, Result};
pub use format::{GloveFormat, GloveValue, LineKind, MAX_CHANNELS};
pub use framing::{Framed, LineFramer, MAX_LINE_CAP};
pub use joint_servos::{JointServo, JointServos, MAX_JOINT_POSITION};
pub use phalanx_wire as wire;
pub use pipeline::LivePipeline;
pub use profile::Profile;
pub use record::{MAX_ROW, MAX_SESSION_TIME_S, Pace, Recorder, Replay};
pub use serial::{MAX_BAUD, MAX_RESET_WAIT, SerialGlove, SerialSettings, ports};
/// The serialport version of [`SerialSettings::open`] and [`ports`].
pub use serialport;
pub use servo_thread::{SERVO_HZ_RANGE, ServoThread};
pub use setup::SetupCheck;
pub use source::{Event, Frame, GloveSource, Malformed, Stats};
