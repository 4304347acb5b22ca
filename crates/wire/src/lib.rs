//! The line formats between phalanx and the hardware of glove-driven
//! hands, without `std` and without allocating, so that glove and servo
//! firmware can share them with the host.
//!
//! | module | direction | format |
//! | --- | --- | --- |
//! | [`alpha`] | glove → host, host → glove | OpenGloves alpha keys (`A512(AB)2047B…`), force feedback, vibration, info |
//! | [`legacy`] | glove → host, host → glove | OpenGloves legacy, 13 `&`-separated integers; 5 force values back |
//! | [`Delimited`] | glove → host | readings separated by a delimiter, the Arduino gloves of the extra-fingers paper and the InMoov thesis |
//! | [`servo`] | host → board, board → host | pulse widths in µs with a checksum, acknowledged per frame |
//! | `pca9685` (feature `pca9685`) | host → board | the PCA9685 PWM board on `embedded-hal` 1.0 I²C |
//!
//! Every decoder takes one line (with or without its `\r\n`), never
//! panics on any bytes, and refuses a malformed line with a [`WireError`]
//! that names the byte offset and the cause; every encoder writes into a
//! caller's buffer and refuses a value its field cannot carry. Readings
//! stay in the glove's analog counts; [`AnalogMax`] turns them into
//! fractions and must match the board (1023 on AVR, 4095 on ESP32).
//!
//! ```
//! use phalanx_wire::{alpha, AnalogMax, Packet};
//! let line = b"A2047B4095C0D0E0\r\n";
//! match alpha::decode(line, AnalogMax::ESP32)? {
//!     Packet::Input(input) => {
//!         let index = input.curl[1].map(|c| AnalogMax::ESP32.fraction(c));
//!         assert_eq!(index, Some(1.0));
//!     }
//!     Packet::Info(_) => unreachable!(),
//! }
//! # Ok::<(), phalanx_wire::WireError>(())
//! ```

// Tests run with std (the mock I²C bus records `Vec`s); the library never does.
#![cfg_attr(not(test), no_std)]
#![deny(missing_docs)]

pub mod alpha;
mod delimited;
mod error;
mod glove;
pub mod legacy;
#[cfg(feature = "pca9685")]
pub mod pca9685;
pub mod servo;
mod text;

pub use delimited::Delimited;
pub use error::{ErrorKind, WireError};
pub use glove::{AnalogMax, Buttons, GloveInput, Info, Packet};
