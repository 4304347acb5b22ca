//! Kinematics of robot fingers for phalanx.
//!
//! Two kinds of finger, and whole hands:
//!
//! - rigid serial chains ([`SerialChain`]) from DH tables (Eq. (1) of
//!   the extra-fingers paper) or URDF, with mechanical and electrical
//!   limits and coupled (mimic) joints; forward kinematics, geometric
//!   Jacobians, damped least-squares IK ([`DlsIk`]) and differential IK as
//!   a quadratic program ([`QpIk`], clarabel); presets for the
//!   extra robotic fingers and a UR5-like arm; the coupled planar
//!   finger of TELESAR V with its closed-form IK ([`planar`], Eq. (2)-(3)
//!   of the TELESAR V paper);
//! - arms on TRAC-IK's terms: [`Restarts::arm`] (damped least squares
//!   restarted within a time budget) and [`Prefer`] (the first solution,
//!   the nearest the seed, or the best conditioned);
//! - whole hands as kinematic trees ([`KinematicTree`]) from URDF: every
//!   link frame in one pass, Jacobians of any link, mimic joints, and the
//!   path to a fingertip as a [`SerialChain`];
//! - the cable-driven soft finger and hand
//!   ([`SoftFinger`], [`SoftHand`]): the adjusted pseudo-rigid link model
//!   (Eq. 1-4), the Jacobians `J_P`, `J_r`, `J_m` (Eq. 5-11), Jacobian
//!   inverse kinematics (Eq. 12-13), statics with pull-only cables
//!   (Eq. 14-19) and Yoshikawa manipulability maps (Eq. 20).
//!
//! Units are SI at every boundary: metres, radians, newtons, newton-metres.
//! The presets convert the paper's millimetres and degrees.
//!
//! # Example
//!
//! ```
//! use phalanx_kinematics::{presets::soft_hand, IkStatus, PinchContact, SoftIk};
//!
//! let finger = soft_hand::finger();
//! // Where does the fingertip go at 60° of bending and 10° of abduction?
//! let q = finger.constrained(60f64.to_radians(), 10f64.to_radians())?;
//! let tip = finger.fingertip(&q)?;
//!
//! // Back from the fingertip to joint and motor angles.
//! let ik = finger.solve_ik(&tip, &SoftIk::default())?;
//! assert_eq!(ik.status, IkStatus::Converged);
//!
//! // Motor torques to pinch with 1 N at that pose.
//! let statics = finger.motor_torques(&ik.q, &[1.0, 0.0], &PinchContact::fingertip(&finger))?;
//! assert!(statics.motor_torques[0] > 0.0);
//!
//! // How dexterous is the finger there? (Eq. 20)
//! assert!(finger.manipulability(&ik.q)? > 0.0);
//! # Ok::<(), phalanx_kinematics::Error>(())
//! ```

#![deny(missing_docs)]

pub mod chain;
mod error;
mod ik;
pub mod planar;
pub mod presets;
pub mod soft;
pub mod spread;
pub mod tree;

pub use chain::{
    ARM_ATTEMPT_ITERATIONS, ARM_ATTEMPTS, ARM_STALL_WINDOW, ChainSample, DlsIk, IkTarget, Joint,
    MAX_CHAIN_LENGTH, MAX_STALL_WINDOW, MAX_WORKSPACE_SAMPLES, QpIk, SerialChain,
};
pub use error::{Error, Result};
pub use ik::{
    DEFAULT_IK_TIME_BUDGET, Deadline, IkModel, IkReport, IkSolver, IkStatus, MAX_TARGET_DISTANCE,
    Prefer, Restarts, TOLERANCE_RANGE,
};
pub use soft::{
    FingertipForce, HandManipulabilityMap, MAX_INITIAL_DAMPING, ManipulabilityMap, MountedFinger,
    PinchContact, PinchPosture, SoftFinger, SoftFingerParams, SoftHand, SoftIk, SoftIkReport,
    StaticsReport, StaticsStatus, WorkspacePoint,
};
pub use tree::KinematicTree;
