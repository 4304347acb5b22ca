//! The live hand console of phalanx: the front panel of
//! the InMoov thesis (manual, glove and network modes) with the
//! calibration of the TELESAR V paper, as state that a server drives
//! and a page shows.
//!
//! | item | what |
//! | --- | --- |
//! | [`Console`] | modes, the hand-over blend, the emergency stop, profiles: the hand's commands, always inside its limits |
//! | [`Request`] | the page's messages, read strictly ([`MAX_MESSAGE_BYTES`], unknown fields refused) |
//! | [`Hello`], [`Snapshot`] | what the page is sent |
//! | [`calibration`] | the min/max and OK-sign steps, and [`CalibrationFlow`] |
//! | [`ProfileStore`] | calibrated mappings saved crash-safe in a folder |
//! | [`RobotHand`], [`RobotView`] | a URDF hand retargeted from the commanded hand, for the 3-D view |
//! | [`PAGE`] | the page itself, plain HTML, canvas and JavaScript |
//! | `server` (feature `server`) | [`PAGE`] and its WebSockets served by axum, with the pipeline on a thread of its own |
//!
//! No I/O but the profile folder, unless feature `server` is on: then
//! its `server` module runs the glove, the servo board and a web server around it
//! (`phalanx serve`, the CLI's `console` feature, is that module behind
//! a command line).
//!
//! # Example
//!
//! The InMoov hand from the page's sliders: a value outside an output's
//! limits is refused with the range, one inside is reached through the
//! hand-over blend, and the emergency stop holds the hand.
//!
//! ```
//! use phalanx_console::{Console, Request, Settings};
//! use phalanx_io::{LivePipeline, Profile};
//!
//! let profile = Profile::load("inmoov")?;
//! let pipeline = LivePipeline::new(profile.glove.format()?, profile.mapping(None)?)?;
//! let mut console = Console::new(pipeline, Vec::new(), Settings::default())?;
//! let send = |c: &mut Console, text: &str| c.handle(&Request::parse(text)?).map(|_| ());
//! send(&mut console, r#"{"type":"mode","mode":"manual"}"#)?;
//! let e = send(&mut console, r#"{"type":"manual","output":1,"value":1e308}"#).unwrap_err();
//! assert!(e.to_string().contains("[0, 130]"), "{e}");
//! send(&mut console, r#"{"type":"manual","output":1,"value":120}"#)?;
//! for _ in 0..200 {
//!     console.tick(0.01); // 2 s: the blend crosses the range in 1 s
//! }
//! assert_eq!(console.commands()[1].deg().0, 120.0);
//! send(&mut console, r#"{"type":"estop","engaged":true}"#)?;
//! let _ = send(&mut console, r#"{"type":"manual","output":1,"value":0}"#);
//! console.tick(1.0);
//! assert_eq!(console.commands()[1].deg().0, 120.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

pub mod calibration;
mod console;
mod error;
mod message;
mod robot;
#[cfg(feature = "server")]
pub mod server;
pub mod skeleton;
mod store;
mod view;

pub use calibration::{Action, CalibrationFlow, FlowView, Step};
pub use console::{
    Console, GloveLink, HANDOVER_RANGE_S, MAX_NEIGHBOURS, MAX_TICK_S, Mode, Reply, Settings,
};
pub use error::{Error, Result};
pub use message::{MAX_MESSAGE_BYTES, MAX_NAME_CHARS, Request, check_name};
pub use robot::{RobotHand, RobotView};
pub use store::{MAX_PROFILES, ProfileStore};
pub use view::{Hello, OutputView, Snapshot};

/// The console's page: one HTML file with its script and style inline,
/// served by `phalanx serve`.
pub const PAGE: &str = include_str!("../page/console.html");
