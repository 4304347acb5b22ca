//! Shared math of the phalanx workspace.
//!
//! Every phalanx crate and every user of phalanx sees nalgebra through
//! [`na`], so there is one nalgebra version in a build. On top of it this
//! crate offers the small numerical tools the hand systems of the papers
//! need:
//!
//! | item | what | paper |
//! | --- | --- | --- |
//! | [`DhLink`], [`dh_transform`] | Denavit–Hartenberg link transform, standard and modified, revolute and prismatic | Eq. (1) of the extra-fingers paper |
//! | [`pseudo_inverse`], [`damped_least_squares`] | Moore–Penrose pseudo-inverse with rank report; damped least squares | Eq. (12) of the soft-hand paper |
//! | [`manipulability`] | Yoshikawa's `sqrt(det(J Jᵀ))` | Eq. (20) of the soft-hand paper |
//! | [`central_difference_jacobian`] | finite-difference Jacobian of any function | |
//! | [`Polynomial`] | least-squares fit (faer), Horner, derivative, monotonicity, inverse | FSR calibration, Fig. 9 of the extra-fingers paper |
//! | [`Table1d`] | piecewise-linear table with an out-of-range policy and inverse | Table 2.1 of the InMoov thesis |
//! | [`MinMaxScaler`] | MATLAB `mapminmax` | Eq. (11) of the extra-fingers paper |
//! | [`mse`], [`sse`], [`rmse`], [`fit_r`], [`pearson_r`], [`r_squared`] | fit metrics | Eq. (8)-(10) of the extra-fingers paper |
//! | [`Finger`], [`Hand`], [`Order`] | the hand as a type: one value per finger, arrays only through a named order | Appendix C of the InMoov thesis (index first) and the thumb-first gloves |
//! | [`Deg`], [`Rad`], [`AngleUnit`] | angles whose unit is in the type, for actuator boundaries | |
//! | [`Limits`], [`Clamp`], [`Coupling`] | mechanical and electrical limits, checked once; coupled (mimic) joints | Table 1 and section 3.1 of the TELESAR V paper |
//! | [`check`] | the validation every crate uses, and [`error_enum!`], which declares their errors with its four variants | |
//! | [`Persist`], [`JsonFormat`], [`Versioned`], [`checked_serde!`] | readers, writers, crash-safe `save`, one versioned JSON layout; file forms that load only through a type's checks | |
//!
//! Units: DH lengths in metres, angles in radians; [`Deg`] and [`Rad`]
//! where a value meets an actuator. Everything else is unit-agnostic and
//! keeps the unit of its input.
//!
//! Below the numerical tools sits the vocabulary every phalanx crate
//! shares: fingers, angle units and limits.
//!
//! Bad input (NaN, empty or mismatched data, degenerate ranges, unsorted
//! tables) is an [`Error`] that names the offending value, never a panic.
//!
//! # Example
//!
//! Fingertip of the robotic thumb of the extra-fingers paper (Table 1,
//! links 1-3) by the DH product, its position Jacobian by central
//! differences, and the manipulability of that Jacobian:
//!
//! ```
//! use phalanx_math::{central_difference_jacobian, manipulability, na, DhLink};
//! use std::f64::consts::FRAC_PI_2;
//!
//! let links = [
//!     DhLink::revolute(0.025, FRAC_PI_2, 0.0, 0.0)?,
//!     DhLink::revolute(0.075, FRAC_PI_2, 0.0, 0.0)?,
//!     DhLink::revolute(0.116, 0.0, 0.0, 0.0)?,
//! ];
//! let tip = |q: &[f64], out: &mut [f64]| {
//!     let t = links.iter().zip(q).try_fold(na::Isometry3::identity(), |t, (l, &qi)| {
//!         l.transform(qi).map(|link| t * link)
//!     });
//!     match t {
//!         Ok(t) => out.copy_from_slice(t.translation.vector.as_slice()),
//!         Err(_) => out.fill(f64::NAN), // refused below by the Jacobian
//!     }
//! };
//! let mut p = [0.0; 3];
//! tip(&[0.0, 0.0, 0.0], &mut p);
//! assert!((p[0] - 0.216).abs() < 1e-12); // 25 + 75 + 116 mm, stretched out
//!
//! let j = central_difference_jacobian(tip, &[0.3, 0.4, 0.5], 3)?;
//! let j = na::Matrix3::from_iterator(j.iter().copied());
//! assert!(manipulability(&j)? > 0.0);
//! # Ok::<(), phalanx_math::Error>(())
//! ```

#![deny(missing_docs)]

pub use nalgebra as na;

pub mod check;
mod dh;
mod error;
mod hand;
mod limits;
mod linalg;
mod metrics;
mod numdiff;
pub mod persist;
mod poly;
mod rng;
mod scale;
mod table;
mod trig;
mod units;

pub use dh::{Convention, DhLink, JointType, dh_transform};
pub use error::{Error, Result};
pub use hand::{Finger, Hand, Order};
pub use limits::{Clamp, Coupling, Limits};
pub use linalg::{
    PseudoInverse, cholesky_solve, cholesky_solve_fixed, damped_least_squares,
    default_rank_tolerance, manipulability, pseudo_inverse, pseudo_inverse_with_tolerance,
};
pub use metrics::{fit_r, mse, pearson_r, r_squared, rmse, sse};
pub use numdiff::{
    DEFAULT_DIFF_STEP, central_difference_jacobian, central_difference_jacobian_with_step,
};
pub use persist::Persist;
#[cfg(feature = "serde")]
pub use persist::{JsonFormat, Versioned};
pub use poly::{MAX_DEGREE, MAX_FIT_CONDITION, Monotonicity, PolyFit, Polynomial};
pub use rng::SplitMix64;
pub use scale::MinMaxScaler;
pub use table::{OutOfRange, Table1d};
pub use trig::sin_cos;
pub use units::{Angle, AngleUnit, Deg, Quantity, Rad};
