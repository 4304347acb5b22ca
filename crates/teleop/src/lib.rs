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
//! | [`seal`] | with a shared secret, attachments sealed by an HMAC under the sender's password, so that no other publisher can write the sender, sequence or send time |
//! | [`HandJoints`] | a `HandMapping`'s joints in radians: the operator's commands as targets, the robot's command as servo pulses, limits and safe pose for the deadman |
//! | [`Deadman`] | the robot side's hold, ramp to a safe pose and gentle re-engagement when targets stop or turn bad |
//! | `link` (feature `zenoh`) | Zenoh sessions (multicast scouting off by default), the operator's target publisher and the robot's subscriber, announced by liveliness tokens |
//!
//! Units: seconds for times, radians for joint positions.
//!
//! # Example
//!
//! The robot side of a link: targets every 1 ms are followed (after 20
//! good ones, at the ramp rate until caught up), a bad one is dropped,
//! and when they stop the hand holds, then ramps to its safe pose.
//!
//! ```
//! use phalanx_math::{Limits, Rad};
//! use phalanx_teleop::{Deadman, LinkState, Verdict, presets::telesar::deadman_config};
//!
//! let limits = vec![Limits::same(Rad(-1.0), Rad(1.0))?, Limits::same(Rad(0.0), Rad(1.5))?];
//! let config = deadman_config(vec![0.0, 0.0], limits);
//! let mut hand = Deadman::new(config, &[0.0, 0.0], 0.0)?;
//! let operator = [7u8; 16];
//! for k in 1..=1000u64 {
//!     let t = k as f64 * 1e-3;
//!     assert_eq!(hand.on_target(t, operator, k, t, &[0.5, 0.5]), Verdict::Accepted);
//!     hand.tick(t);
//! }
//! assert_eq!(hand.state(), LinkState::Engaged);
//! assert!((hand.command()[0] - 0.5).abs() < 1e-9);
//! let bad = hand.on_target(1.001, operator, 1001, 1.001, &[f64::NAN, 0.5]);
//! assert_eq!(bad, Verdict::Malformed);
//! // Silence: 50 ms later the hand holds, then ramps at 1 rad/s.
//! for k in 1001..=3000u64 {
//!     hand.tick(k as f64 * 1e-3);
//! }
//! assert_eq!(hand.state(), LinkState::Ramping);
//! assert_eq!(hand.command(), [0.0, 0.0]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

pub mod cdr;
mod deadman;
mod error;
mod hand;
pub mod keys;
#[cfg(feature = "zenoh")]
pub mod link;
pub mod msg;
pub mod presets;
pub mod seal;
pub mod typehash;

pub use deadman::{Deadman, DeadmanConfig, LinkState, LinkStats, OFFSET_WINDOW, RESUMED, Verdict};
pub use error::{Error, Result};
pub use hand::HandJoints;
/// The zenoh version of [`link`]'s sessions.
#[cfg(feature = "zenoh")]
pub use zenoh;
