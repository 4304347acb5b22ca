//! Hand retargeting for phalanx: a human hand, as the 21 keypoints of
//! MediaPipe or a glove's skeleton, onto any robot hand a URDF describes.
//!
//! | item | what |
//! | --- | --- |
//! | [`HandKeypoints`], [`KEYPOINT_NAMES`] | one frame of the human hand, metres, in the hand frame; [`HandKeypoints::from_camera`] from a tracker's frame |
//! | [`HandSkeleton`], [`DigitAngles`] | a glove's joint angles (or one curl per finger) into the same 21 keypoints, adult bone lengths by default, settable per user |
//! | [`GloveHand`] | a glove mapping's finger outputs as curls of a skeleton: any profile's glove as keypoints |
//! | [`RetargetConfig`], [`Task`] | dex-retargeting's YAML configs, read as they are, checked |
//! | [`Retargeter`] | the solver: vector, position and DexPilot objectives with Huber losses, analytic gradients through a [`phalanx_kinematics::KinematicTree`], joint limits as hard bounds, warm starts, a deadline |
//!
//! The objectives, their defaults and the order of the joints are
//! dex-retargeting's (so its users' configs and scores carry over); the
//! solver is ours: projected Levenberg–Marquardt on the reweighted Huber
//! residuals, where dex-retargeting runs nlopt's SLSQP over a torch loss.
//! An answer never leaves a URDF limit, mimic joints included.
//!
//! # Example
//!
//! ```
//! use phalanx_retarget::{HandKeypoints, RetargetConfig, Retargeter};
//! # let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../kinematics/tests/data/hands");
//! let yaml = "retargeting:\n  type: vector\n  urdf_path: allegro_hand/allegro_hand_right.urdf\n  \
//!     target_origin_link_names: [wrist, wrist, wrist, wrist]\n  \
//!     target_task_link_names: [link_15.0_tip, link_3.0_tip, link_7.0_tip, link_11.0_tip]\n  \
//!     target_link_human_indices: [[0, 0, 0, 0], [4, 8, 12, 16]]\n  scaling_factor: 1.6\n";
//! let config = RetargetConfig::from_yaml_str(yaml, dir.as_ref())?;
//! let mut allegro = Retargeter::new(&config)?;
//! let mut hand = [0.0; 63];
//! for (k, tip) in [4, 8, 12, 16].into_iter().enumerate() {
//!     // Four fingertips 9 cm out along z, 2 cm apart.
//!     hand[3 * tip + 1] = 0.02 * k as f64 - 0.03;
//!     hand[3 * tip + 2] = 0.09;
//! }
//! let report = allegro.retarget(&HandKeypoints::from_slice(&hand)?)?;
//! assert!(report.objective < report.start_objective);
//! let mut joints = vec![0.0; allegro.tree().joints().len()];
//! allegro.joint_positions_into(&mut joints)?;
//! for (q, j) in joints.iter().zip(allegro.tree().joints()) {
//!     let (lo, hi) = j.limits.unwrap().electrical();
//!     assert!(lo <= *q && *q <= hi);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod config;
mod error;
mod glove;
mod keypoints;
mod retargeter;
mod skeleton;

pub use config::{MAX_CONFIG_BYTES, RetargetConfig, Task};
pub use error::{Error, Result};
pub use glove::GloveHand;
pub use keypoints::{HandKeypoints, Handedness, KEYPOINT_NAMES, KEYPOINTS, TIPS, WRIST};
pub use retargeter::{RetargetReport, RetargetStatus, Retargeter, SolveOptions};
pub use skeleton::{Digit, DigitAngles, HandSkeleton};
