//! Denavit–Hartenberg link transforms.
//!
//! A link is described by four numbers: the link length `a` (metres), the
//! link twist `alpha` (radians), the link offset `d` (metres) and the joint
//! angle `theta` (radians). The joint variable adds to `theta` for a revolute
//! joint and to `d` for a prismatic one.
//!
//! Two conventions are in use:
//!
//! | convention | transform | used by |
//! | --- | --- | --- |
//! | [`Convention::Standard`] | `Rz(θ) · Tz(d) · Tx(a) · Rx(α)` | Eq. (1) of the extra-fingers paper, Spong, most papers |
//! | [`Convention::Modified`] | `Rx(α) · Tx(a) · Rz(θ) · Tz(d)` | Craig; `a` and `α` belong to the previous axis |
//!
//! The transform is built directly as a unit quaternion and a translation
//! from one `sin_cos` of the half joint angle; no 4×4 matrix is formed.

use crate::error::{Error, Result};
use crate::na::{Isometry3, Quaternion, Translation3, UnitQuaternion};

/// Which Denavit–Hartenberg convention a link follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Convention {
    /// Standard (distal) DH: `Rz(θ) · Tz(d) · Tx(a) · Rx(α)`.
    #[default]
    Standard,
    /// Modified (proximal, Craig) DH: `Rx(α) · Tx(a) · Rz(θ) · Tz(d)`.
    Modified,
}

/// What the joint variable of a link moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum JointType {
    /// The joint variable (radians) adds to `theta`.
    #[default]
    Revolute,
    /// The joint variable (metres) adds to `d`.
    Prismatic,
}

/// One Denavit–Hartenberg link: its four parameters, its joint type and its
/// convention.
///
/// Fields are validated by [`DhLink::new`] and on load; a link whose public
/// fields were changed is validated again where a chain is built from it
/// ([`DhLink::validate`]).
///
/// ```
/// use phalanx_math::{Convention, DhLink, JointType};
/// use std::f64::consts::FRAC_PI_2;
///
/// // Link 1 of Table 1 of the extra-fingers paper: a = 25 mm, α = 90°.
/// let link = DhLink::new(Convention::Standard, JointType::Revolute, 0.025, FRAC_PI_2, 0.0, 0.0)?;
/// let t = link.transform(FRAC_PI_2)?;
/// assert!((t.translation.vector.y - 0.025).abs() < 1e-12);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "DhData", into = "DhData"))]
pub struct DhLink {
    /// Convention the parameters are given in.
    pub convention: Convention,
    /// What the joint variable moves.
    pub joint: JointType,
    /// Link length `a`, metres.
    pub a: f64,
    /// Link twist `α`, radians.
    pub alpha: f64,
    /// Link offset `d`, metres (the constant part for a prismatic joint).
    pub d: f64,
    /// Joint angle `θ`, radians (the constant part for a revolute joint).
    pub theta: f64,
}

#[cfg(feature = "serde")]
crate::checked_serde! {
    DhLink as DhData {
        convention: Convention,
        joint: JointType,
        a: f64,
        alpha: f64,
        d: f64,
        theta: f64,
    }
    load(d) => Self::new(d.convention, d.joint, d.a, d.alpha, d.d, d.theta);
    save;
}

impl DhLink {
    /// A link from its parameters: `a` and `d` in metres, `alpha` and
    /// `theta` in radians.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] if any parameter is NaN or infinite.
    pub fn new(
        convention: Convention,
        joint: JointType,
        a: f64,
        alpha: f64,
        d: f64,
        theta: f64,
    ) -> Result<Self> {
        let link = Self {
            convention,
            joint,
            a,
            alpha,
            d,
            theta,
        };
        link.validate()?;
        Ok(link)
    }

    /// A standard-convention revolute link, the case of Eq. (1) of
    /// the extra-fingers paper.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] if any parameter is NaN or infinite.
    pub fn revolute(a: f64, alpha: f64, d: f64, theta_offset: f64) -> Result<Self> {
        Self::new(
            Convention::Standard,
            JointType::Revolute,
            a,
            alpha,
            d,
            theta_offset,
        )
    }

    /// Checks that every parameter is finite.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] naming the parameter (index 0..4 = a, alpha, d,
    /// theta).
    pub fn validate(&self) -> Result<()> {
        for (what, value) in [
            ("dh.a", self.a),
            ("dh.alpha", self.alpha),
            ("dh.d", self.d),
            ("dh.theta", self.theta),
        ] {
            if !value.is_finite() {
                return Err(Error::NonFinite {
                    what,
                    index: 0,
                    value,
                });
            }
        }
        Ok(())
    }

    /// The link transform for joint variable `q` (radians for a revolute
    /// joint, metres for a prismatic one).
    ///
    /// # Errors
    ///
    /// As [`dh_transform`], for a non-finite `q` or one whose sum with the
    /// link's constant part overflows.
    #[inline]
    pub fn transform(&self, q: f64) -> Result<Isometry3<f64>> {
        let (theta, d) = match self.joint {
            JointType::Revolute => (self.theta + q, self.d),
            JointType::Prismatic => (self.theta, self.d + q),
        };
        dh_transform(self.convention, self.a, self.alpha, d, theta)
    }
}

/// The DH transform of one link from its four parameters.
///
/// `a` and `d` in metres, `alpha` and `theta` in radians. In the standard
/// convention this is the matrix of Eq. (1) of the extra-fingers paper.
///
/// ```
/// use phalanx_math::{dh_transform, Convention};
/// let t = dh_transform(Convention::Standard, 0.075, 0.0, 0.0, 0.0)?;
/// assert_eq!(t.translation.vector.x, 0.075);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
///
/// # Errors
///
/// [`Error::NonFinite`] for a NaN or infinite parameter (`what` names
/// it), or a translation that overflows `f64`.
#[inline]
pub fn dh_transform(
    convention: Convention,
    a: f64,
    alpha: f64,
    d: f64,
    theta: f64,
) -> Result<Isometry3<f64>> {
    crate::check::all_finite("dh parameters [a, alpha, d, theta]", [a, alpha, d, theta])?;
    let t = dh_unchecked(convention, a, alpha, d, theta);
    crate::check::all_finite("dh translation", t.translation.vector.iter().copied())?;
    Ok(t)
}

#[inline]
fn dh_unchecked(convention: Convention, a: f64, alpha: f64, d: f64, theta: f64) -> Isometry3<f64> {
    // Half angles give the quaternion directly; double-angle identities give
    // cos θ and sin θ for the translation without a second sin_cos.
    let (sz, cz) = (0.5 * theta).sin_cos();
    let (sx, cx) = (0.5 * alpha).sin_cos();
    match convention {
        Convention::Standard => {
            // Rz(θ)·Rx(α); translation (a cos θ, a sin θ, d).
            let (sin_t, cos_t) = (2.0 * sz * cz, cz * cz - sz * sz);
            let rotation = Quaternion::new(cz * cx, cz * sx, sz * sx, sz * cx);
            Isometry3::from_parts(
                Translation3::new(a * cos_t, a * sin_t, d),
                UnitQuaternion::new_unchecked(rotation),
            )
        }
        Convention::Modified => {
            // Rx(α)·Rz(θ); translation Tx(a) + Rx(α)·(0, 0, d).
            let (sin_a, cos_a) = (2.0 * sx * cx, cx * cx - sx * sx);
            let rotation = Quaternion::new(cx * cz, sx * cz, -sx * sz, cx * sz);
            Isometry3::from_parts(
                Translation3::new(a, -sin_a * d, cos_a * d),
                UnitQuaternion::new_unchecked(rotation),
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::na::{Matrix4, Vector3};
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// Craig's modified DH matrix, written out entry by entry.
    fn craig_matrix(a: f64, alpha: f64, d: f64, theta: f64) -> Matrix4<f64> {
        let (st, ct) = theta.sin_cos();
        let (sa, ca) = alpha.sin_cos();
        Matrix4::new(
            ct,
            -st,
            0.0,
            a,
            st * ca,
            ct * ca,
            -sa,
            -sa * d,
            st * sa,
            ct * sa,
            ca,
            ca * d,
            0.0,
            0.0,
            0.0,
            1.0,
        )
    }

    #[test]
    fn standard_matches_eq1_of_the_extra_fingers_paper() {
        for &(a, alpha, d, theta) in &[
            (0.025, 90f64.to_radians(), 0.0, 30f64.to_radians()),
            (0.075, 90f64.to_radians(), 0.0, -45f64.to_radians()),
            (0.116, 0.0, 0.0, 120f64.to_radians()),
            (0.3, -1.0, 0.2, 3.0),
        ] {
            let t = dh_transform(Convention::Standard, a, alpha, d, theta).unwrap();
            assert_relative_eq!(
                t.to_homogeneous(),
                phalanx_testkit::dh_eq1_matrix(a, alpha, d, theta),
                epsilon = 1e-14
            );
        }
    }

    #[test]
    fn modified_matches_craig() {
        let t = dh_transform(Convention::Modified, 0.1, 0.7, -0.2, 1.9).unwrap();
        assert_relative_eq!(
            t.to_homogeneous(),
            craig_matrix(0.1, 0.7, -0.2, 1.9),
            epsilon = 1e-14
        );
    }

    #[test]
    fn prismatic_moves_along_z() {
        let link = DhLink::new(
            Convention::Standard,
            JointType::Prismatic,
            0.0,
            0.0,
            0.1,
            0.0,
        )
        .unwrap();
        let t = link.transform(0.05).unwrap();
        assert_relative_eq!(
            t.translation.vector,
            Vector3::new(0.0, 0.0, 0.15),
            epsilon = 1e-15
        );
        assert_relative_eq!(t.rotation.angle(), 0.0, epsilon = 1e-15);
    }

    #[test]
    fn revolute_adds_to_theta() {
        let link = DhLink::revolute(0.075, 0.0, 0.0, 0.25).unwrap();
        assert_relative_eq!(
            link.transform(0.5).unwrap().to_homogeneous(),
            phalanx_testkit::dh_eq1_matrix(0.075, 0.0, 0.0, 0.75),
            epsilon = 1e-14
        );
    }

    #[test]
    fn non_finite_parameters_are_rejected() {
        let err = DhLink::revolute(f64::NAN, 0.0, 0.0, 0.0).unwrap_err();
        assert!(matches!(err, Error::NonFinite { what: "dh.a", .. }));
        let err = DhLink::revolute(0.0, 0.0, 0.0, f64::INFINITY).unwrap_err();
        assert!(matches!(
            err,
            Error::NonFinite {
                what: "dh.theta",
                ..
            }
        ));
    }

    proptest! {
        #[test]
        fn transform_is_proper_rigid(
            a in -1.0..1.0f64, alpha in -7.0..7.0f64, d in -1.0..1.0f64, theta in -7.0..7.0f64,
            modified in any::<bool>(),
        ) {
            let convention = if modified { Convention::Modified } else { Convention::Standard };
            let m = dh_transform(convention, a, alpha, d, theta).unwrap().to_homogeneous();
            let r = m.fixed_view::<3, 3>(0, 0).into_owned();
            prop_assert!(relative_eq!(r.transpose() * r, crate::na::Matrix3::identity(), epsilon = 1e-12));
            prop_assert!(relative_eq!(r.determinant(), 1.0, epsilon = 1e-12));
            prop_assert!(relative_eq!(m.fixed_view::<1, 4>(3, 0).into_owned(),
                crate::na::RowVector4::new(0.0, 0.0, 0.0, 1.0)));
            let reference = if modified { craig_matrix(a, alpha, d, theta) } else { phalanx_testkit::dh_eq1_matrix(a, alpha, d, theta) };
            prop_assert!(relative_eq!(m, reference, epsilon = 1e-12));
        }
    }

    use approx::relative_eq;
}
