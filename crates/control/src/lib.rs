//! Controllers that run while a hand grasps, for phalanx.
//!
//! | item | what | paper |
//! | --- | --- | --- |
//! | [`PositionHold`], [`HoldGate`] | freeze the servos on a bent middle finger or a firm fingertip | Table 4 of the extra-fingers paper |
//! | [`SlipDetector`], [`SlipCompensator`] | marker displacement over `Δt` above a threshold; motors close by `k_s·|Δx|` | Eq. (24)-(25) of the soft-hand paper |
//! | [`Pid`], [`PidGains`] | anti-windup, filtered derivative on the measurement, output limits | section IV-E of the soft-hand paper |
//! | [`RateLimiter`], [`MultiRate`] | slew limiting; 50 Hz sensing with a 20 Hz network | section 3.1 of the extra-fingers paper |
//! | [`TorqueLimiter`], [`ContactFinger`] | position-based feed-forward torque caps per joint; a finger-and-object contact toy showing the stalled fingertip and the emerging pinch | section 3.2 of the TELESAR V paper |
//! | [`Contact`], [`HapticLaw`] | what each robot finger touches (a force, or a share of its limit: the torque limiter's torque over its cap, a servo's position error), and the law to the glove's force-feedback command: gain, dead band, ceiling, rise and release rates, release when the contact stream goes stale | section 3.2 of the TELESAR V paper |
//! | [`VisualServo`], [`Primitive`], [`InHandObject`] | pose error → finger primitives → per-primitive PID; a toy in-hand model to test it | section IV-E of the soft-hand paper |
//!
//! Units: SI at every boundary (rad, m, N, s), except the ADC counts of the
//! position hold's flex channel; the soft hand's motor angles and limits
//! are [`Rad`](phalanx_math::Rad), one [`FingerMotors`] per finger.
//!
//! **Safety.** Every motor or servo output here stays inside the limits it
//! was configured with, for any input including NaN and infinities; the
//! property tests of each module check it.
//!
//! # Example
//!
//! Close the soft hand a little more when the held bottle slips:
//!
//! ```
//! use phalanx_control::{FingerMotors, presets};
//! use phalanx_math::{Hand, Limits, Rad};
//!
//! // Motor limits: bend 0..0.95 rad, lateral ±1.2 rad
//! // (`phalanx::presets::soft_hand::motor_limits()` has the real ones).
//! let limits = Hand::splat(FingerMotors {
//!     bend: Limits::same(Rad(0.0), Rad(0.95))?,
//!     lateral: Limits::same(Rad(-1.2), Rad(1.2))?,
//! });
//! let mut slip = presets::soft_hand::slip_compensator(limits);
//! let mut motors = Hand::splat(FingerMotors { bend: Rad(0.8), lateral: Rad(0.0) });
//! for marker_mm in [0.0, 0.05, 0.4, 0.45] {
//!     if let Some(drop) = slip.update(marker_mm * 1e-3, &mut motors) {
//!         assert!((drop - 0.35e-3).abs() < 1e-12); // the 0.05 → 0.4 mm step
//!     }
//! }
//! assert!(motors.index.bend > Rad(0.8)); // the index bend motor closed
//!
//! // The extra fingers' hold: a firm touch freezes the servos.
//! let mut hold = presets::extra_fingers::position_hold();
//! assert!(hold.update(40.0, 9.8, 0.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

mod error;
mod feedback;
mod hold;
mod motors;
mod pid;
pub mod presets;
mod slip;
mod torque;
mod visual;

pub use error::{Error, Result};
pub use feedback::{Contact, FingerFeedback, HapticLaw, MAX_SHARE};
pub use hold::{Gated, HoldGate, PositionHold};
pub use motors::{FingerMotors, HandMotors, MotorGuard};
pub use pid::{MultiRate, Pid, PidGains, RateLimiter};
pub use slip::{SlipCompensator, SlipDetector, SlipMotor};
pub use torque::{ContactFinger, ContactState, Obstacle, TorqueLimiter};
pub use visual::{InHandObject, ObjectPose, Primitive, VisualServo};
