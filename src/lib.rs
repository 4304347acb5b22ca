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
//! | [`grasp`] | `phalanx-grasp` | grasp knowledge bases (CSV, Appendix C of 002), learned and nearest-neighbour patterns, leave-one-out, the GRASP taxonomy, size bins, thumb-first sequencing |
//! | [`glove`] | `phalanx-glove` | bend models (Eq. 3.5 of 002, Eq. 4 of 001), joint limits, coupling, servo PWM, servo-to-joint tables, learned mappers, the `HandMapping` pipeline and glove presets |
//! | [`learn`] | `phalanx-learn` | feed-forward regressors, data splits, Levenberg–Marquardt and backprop with MATLAB semantics, f32 and C/Rust export |
//! | [`na`] | `nalgebra` | the nalgebra version every phalanx crate uses |
//!
//! # Example
//!
//! ```
//! use phalanx::prelude::*;
//!
//! // Link 3 of the robotic thumb (Table 1 of 000_fb375101f8a70ec3.txt).
//! let link = DhLink::revolute(0.116, 0.0, 0.0, 0.0)?;
//! let tip = link.transform(std::f64::consts::FRAC_PI_2).translation.vector;
//! assert!((tip.y - 0.116).abs() < 1e-12);
//! # Ok::<(), phalanx::math::Error>(())
//! ```

#![deny(missing_docs)]

pub use phalanx_control as control;
pub use phalanx_glove as glove;
pub use phalanx_grasp as grasp;
pub use phalanx_kinematics as kinematics;
pub use phalanx_learn as learn;
pub use phalanx_math as math;
pub use phalanx_math::na;
pub use phalanx_sensors as sensors;

/// The names an example or application needs most, in one import.
pub mod prelude {
    pub use phalanx_control::{
        HoldGate, MultiRate, Pid, PidGains, PositionHold, RateLimiter, SlipCompensator,
        SlipDetector, VisualServo,
    };
    pub use phalanx_glove::{
        ArcsinBend, BendModel, Command, Fault, HandMapping, LinearBend, ServoPwm, TendonFinger,
    };
    pub use phalanx_grasp::{
        Grasp, GraspPredictor, GraspSequence, KnnGrasp, KnowledgeBase, NetworkGrasp,
        ObjectFeatures, SizeBins,
    };
    pub use phalanx_kinematics::presets::{extra_fingers, soft_hand};
    pub use phalanx_kinematics::{
        DlsIk, IkStatus, IkTarget, JointLimits, PinchContact, QpIk, SerialChain, SoftFinger,
        SoftHand, SoftIkSettings, StaticsStatus,
    };
    pub use phalanx_learn::{
        Activation, Backprop, Dataset, Init, LevenbergMarquardt, Performance, Ratios, Regressor,
        Split, StopReason,
    };
    pub use phalanx_math::na::{
        DMatrix, DVector, Isometry3, Matrix3, Matrix3x4, Matrix6xX, Point3, Translation3,
        UnitQuaternion, Vector3,
    };
    pub use phalanx_math::{
        Convention, DhLink, JointType, MinMaxScaler, Monotonicity, OutOfRange, Polynomial, Table1d,
        central_difference_jacobian, damped_least_squares, dh_transform, fit_r, manipulability,
        mse, pearson_r, pseudo_inverse, r_squared, rmse, sse,
    };
}

/// The README's code blocks, compiled and run as doctests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
