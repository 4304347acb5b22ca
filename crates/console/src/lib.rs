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
//! | [`PAGE`] | the page itself, plain HTML, canvas and JavaScript |
//!
//! No I/O but the profile folder: `phalanx serve` (the CLI's `console`
//! feature) runs the glove, the servo board and the web server around it.

#![deny(missing_docs)]

pub mod calibration;
mod console;
mod error;
mod message;
pub mod skeleton;
mod store;
mod view;

pub use calibration::{Action, CalibrationFlow, FlowView, Step};
pub use console::{
    Console, GloveLink, HANDOVER_RANGE_S, MAX_NEIGHBOURS, MAX_TICK_S, Mode, Reply, Settings,
};
pub use error::{Error, Result};
pub use message::{MAX_MESSAGE_BYTES, MAX_NAME_CHARS, Request, check_name};
pub use store::{MAX_PROFILES, ProfileStore};
pub use view::{Hello, OutputView, Snapshot};

/// The console's page: one HTML file with its script and style inline,
/// served by `phalanx serve`.
pub const PAGE: &str = include_str!("../page/console.html");
