//! Teleoperation for phalanx: the operator's glove and the robot's hand on
//! different machines, as TELESAR V runs (the TELESAR V paper: the PC
//! sends the hand a target every 1 ms), with messages a ROS 2 machine
//! reads as its own topics.
//!
//! | item | what |
//! | --- | --- |
//! | [`msg::JointState`], [`msg::DiagnosticArray`] | the joint targets and the hand's state (`sensor_msgs/msg/JointState`, radians), faults and link quality (`diagnostic_msgs/msg/DiagnosticArray`), in CDR |
//! | [`cdr`] | little-endian plain CDR, every length checked before it allocates |
//! | [`typehash`] | REP-2016 type hashes (`RIHS01_…`), checked against ROS 2's own |
//! | [`keys`] | rmw_zenoh's key expressions, liveliness tokens, QoS strings and sample attachments |
//! | [`HandJoints`] | a `HandMapping`'s joints in radians: the operator's commands as targets, the robot's command as servo pulses, limits and safe pose for the deadman |
//! | [`Deadman`] | the robot side's hold, ramp to a safe pose and gentle re-engagement when targets stop or turn bad |
//! | `link` (feature `zenoh`) | Zenoh sessions (multicast scouting off by default), the operator's target publisher and the robot's subscriber, announced by liveliness tokens |
//!
//! Units: seconds for times, radians for joint positions.

#![deny(missing_docs)]

pub mod cdr;
mod deadman;
mod error;
mod hand;
pub mod keys;
#[cfg(feature = "zenoh")]
pub mod link;
pub mod msg;
pub mod typehash;

pub use deadman::{Deadman, DeadmanConfig, LinkState, LinkStats, Verdict};
pub use error::{Error, Result};
pub use hand::HandJoints;
/// The zenoh version of [`link`]'s sessions.
#[cfg(feature = "zenoh")]
pub use zenoh;
