//! # phalanx
//!
//! Libraries for glove-driven and soft robotic hands: from the raw reading
//! of a flex sensor, through calibration, learned or modelled mappings and
//! kinematics, to a safe actuator command and a grasp choice.
//!
//! This facade re-exports the workspace crates under short names, so that
//! one dependency brings everything and one nalgebra:
//!
//! | module | crate | what |
//! | --- | --- | --- |
//! | [`math`] | `phalanx-math` | DH transforms, pseudo-inverse, damped least squares, polynomial fits, tables, scaling, metrics |
//! | [`kinematics`] | `phalanx-kinematics` | serial chains (DH, URDF, Jacobians, IK) and the soft finger and hand (adjusted pseudo-rigid model, IK, statics, manipulability) |
//! | [`sensors`] | `phalanx-sensors` | dividers, ADCs, flex and FSR calibration, filters, fault detection, glove frames |
//! | [`control`] | `phalanx-control` | position hold, slip detection and compensation, PID, rate limiting, multi-rate loops, visual-servo layers |
//! | `grasp` (feature, default) | `phalanx-grasp` | grasp knowledge bases (CSV, Appendix C of the InMoov thesis), learned and nearest-neighbour patterns, leave-one-out, the GRASP taxonomy, size bins, thumb-first sequencing |
//! | [`glove`] | `phalanx-glove` | bend models (Eq. 3.5 of the InMoov thesis, Eq. 4 of the TELESAR V paper), joint limits, coupling, servo PWM, servo-to-joint tables, learned mappers, the `HandMapping` pipeline and glove presets |
//! | [`learn`] | `phalanx-learn` | feed-forward regressors, data splits, Levenberg–Marquardt and backprop with MATLAB semantics, f32 and C/Rust export |
//! | `perception` (feature, default) | `phalanx-perception` | point clouds and PLY files, k-d tree neighbours, normals, outlier removal, DBSCAN, RANSAC planes, bounding boxes |
//! | `io` (feature, default) | `phalanx-io` | glove streams on serial ports (OpenGloves, legacy, delimited), servo bridges, session recording and replay, the live pipeline |
//! | `console` (feature, default; with `io`) | `phalanx-console` | the live console's state: manual, glove and network modes with a hand-over blend, the calibration flow, the emergency stop, the page's messages |
//! | `retarget` (feature, default) | `phalanx-retarget` | 21 human hand keypoints onto any URDF hand: dex-retargeting's configs, vector, position and DexPilot objectives, limits as hard bounds |
//! | `teleop` (feature `teleop`) | `phalanx-teleop` | ROS 2 `JointState` and diagnostics in CDR, rmw_zenoh key expressions and type hashes, the robot side's deadman |
//! | [`na`] | `nalgebra` | the nalgebra version every phalanx crate uses |
//!
//! `phalanx = { version = "0.1", default-features = false }` leaves out
//! `serde` (every type's JSON/TOML file form), `grasp`, `io`, `console` and
//! `perception` (and with them serialport, TOML and the point-cloud
//! stack); `grasp::plan_grasp` needs `perception` too.
//!
//! # Example
//!
//! The per-paper presets bring each system whole; the prelude the names
//! in between:
//!
//! ```
//! use phalanx::prelude::*;
//!
//! // The robotic thumb of the extra-fingers paper, stretched out: 25 + 75 + 116 mm.
//! let thumb = presets::extra_fingers::robotic_thumb();
//! let tip = thumb.fk(&[0.0; 3])?.translation.vector;
//! assert!((tip.x - 0.216).abs() < 1e-12);
//! # Ok::<(), phalanx::kinematics::Error>(())
//! ```
//!
//! | module | what |
//! | --- | --- |
//! | [`presets`] | everything of each paper's system: chains, gloves, calibrations, mappings, controllers, knowledge base |
//! | [`prelude`] | the hand vocabulary and the main type of each step |

#![deny(missing_docs)]

#[cfg(feature = "console")]
pub use phalanx_console as console;
pub use phalanx_control as control;
pub use phalanx_glove as glove;
#[cfg(feature = "grasp")]
pub use phalanx_grasp as grasp;
#[cfg(feature = "io")]
pub use phalanx_io as io;
pub use phalanx_kinematics as kinematics;
pub use phalanx_learn as learn;
pub use phalanx_math as math;
pub use phalanx_math::na;
#[cfg(feature = "perception")]
pub use phalanx_perception as perception;
#[cfg(feature = "retarget")]
pub use phalanx_retarget as retarget;
pub use phalanx_sensors as sensors;
#[cfg(feature = "teleop")]
pub use phalanx_teleop as teleop;

pub mod presets;

/// The names an application needs most, in one import: the hand
/// vocabulary, the per-paper [`presets`], and the main type of each step
/// from a chain to a command. Everything else is one module away
/// (`phalanx::kinematics::QpIk`, `phalanx::learn::Backprop`, ...).
pub mod prelude {
    pub use crate::presets;
    pub use phalanx_glove::{Command, HandMapping};
    #[cfg(feature = "grasp")]
    pub use phalanx_grasp::{GraspPredictor, KnnGrasp, KnowledgeBase, ObjectFeatures};
    pub use phalanx_kinematics::{DlsIk, IkSolver, IkStatus, IkTarget, Restarts, SerialChain};
    pub use phalanx_learn::{
        Activation, Dataset, Init, LevenbergMarquardt, Regressor, Split, Trainer,
    };
    #[cfg(feature = "serde")]
    pub use phalanx_math::JsonFormat;
    pub use phalanx_math::{Deg, Finger, Hand, Limits, Order, Persist, Rad};
}

/// The README's code blocks, compiled and run as doctests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
