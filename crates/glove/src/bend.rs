//! Bend models: from a glove reading to an angle.
//!
//! - [`LinearBend`], Eq. (3.5) of the InMoov thesis: volts between
//!   a flat and a fully bent bound, linearly onto `0..final` degrees of
//!   servo, clamped at both ends;
//! - [`ArcsinBend`], Eq. (4) of the TELESAR V paper:
//!   `bend = A + asin(n) · B` of a normalised reading `n ∈ [0, 1]`, with
//!   `A` and `B` fitted from calibration poses.

use crate::error::{Error, Result};
use phalanx_math::check;

/// Eq. (3.5) of the InMoov thesis: `angle = (U − v) / (U − L) · final`, clamped to
/// `[0, final]` (the conditional flow of its Fig. 3.12), where `U` is the
/// reading flat and `L` fully bent. Either may be the larger.
///
/// ```
/// use phalanx_glove::LinearBend;
/// // Thumb, Table 3.1 of the InMoov thesis: 0.651 V flat, 0.355 V bent, 90° final.
/// let thumb = LinearBend::new(0.651, 0.355, 90.0)?;
/// assert!((thumb.angle_deg(0.503)? - 45.0).abs() < 1e-9);
/// assert_eq!(thumb.angle_deg(0.30)?, 90.0); // past the bent bound
/// # Ok::<(), phalanx_glove::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "LinearData"))]
pub struct LinearBend {
    flat: f64,
    bent: f64,
    final_deg: f64,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    LinearBend as LinearData {
        flat: f64,
        bent: f64,
        final_deg: f64,
    }
    load(d) => Self::new(d.flat, d.bent, d.final_deg);
}

impl LinearBend {
    /// Bounds `flat` (`U`) and `bent` (`L`) in reading units, and the final
    /// servo angle in degrees.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite values,
    /// [`Error::Degenerate`] for equal bounds, [`Error::InvalidParameter`]
    /// for a bound beyond ±[`check::MAX_MAGNITUDE`] (their span would
    /// overflow) or a final angle that is not positive or beyond it.
    pub fn new(flat: f64, bent: f64, final_deg: f64) -> Result<Self> {
        let mut m = Self {
            flat: 0.0,
            bent: 1.0,
            final_deg: check::magnitude("final angle", final_deg)?,
        };
        if final_deg <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "final_deg",
                value: final_deg,
                reason: "the final servo angle must be positive",
            });
        }
        m.set_bounds(flat, bent)?;
        Ok(m)
    }

    /// Replaces the flat and bent bounds at run time (the thesis GUI lets
    /// the user move them); on error the old bounds stay.
    ///
    /// # Errors
    ///
    /// As [`LinearBend::new`].
    pub fn set_bounds(&mut self, flat: f64, bent: f64) -> Result<()> {
        check::magnitude("flat bound", flat)?;
        check::magnitude("bent bound", bent)?;
        if flat == bent {
            return Err(Error::Degenerate("flat and bent bounds are equal"));
        }
        self.flat = flat;
        self.bent = bent;
        Ok(())
    }

    /// `(flat, bent)` bounds.
    pub fn bounds(&self) -> (f64, f64) {
        (self.flat, self.bent)
    }

    /// Final servo angle, degrees.
    pub fn final_deg(&self) -> f64 {
        self.final_deg
    }

    /// Servo angle in degrees for a reading, in `[0, final]`.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite reading.
    #[inline]
    pub fn angle_deg(&self, reading: f64) -> Result<f64> {
        check::finite("reading", reading)?;
        Ok(self.fraction(reading).clamp(0.0, 1.0) * self.final_deg)
    }

    /// How far a reading lies from flat (0) towards fully bent (1), not
    /// clamped: outside `[0, 1]` the reading is past a bound (±inf for a
    /// reading so far out that the ratio overflows, NaN for NaN).
    #[inline]
    pub fn fraction(&self, reading: f64) -> f64 {
        (self.flat - reading) / (self.flat - self.bent)
    }
}

/// What [`ArcsinBend`] does with a normalised reading outside `[0, 1]`,
/// where `asin` is undefined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum InputPolicy {
    /// Use the nearest end, 0 or 1: a glove a little past its calibrated
    /// range saturates.
    #[default]
    Clamp,
    /// Refuse with [`Error::OutOfRange`].
    Error,
}

/// Eq. (4) of the TELESAR V paper: `bend = A + asin(n) · B`, `n` the min/max-normalised
/// reading of Eq. (1). Angles are in the unit of the poses it was fitted
/// to (radians in the TELESAR preset).
///
/// ```
/// use phalanx_glove::ArcsinBend;
/// // Open hand reads 0.05 at 0 rad; the OK sign reads 0.6 at 1.1 rad.
/// let m = ArcsinBend::fit(&[(0.05, 0.0), (0.6, 1.1)])?;
/// assert!((m.bend(0.6)? - 1.1).abs() < 1e-12);
/// assert!(ArcsinBend::fit(&[(0.3, 0.0), (0.3, 1.0)]).is_err()); // same reading twice
/// # Ok::<(), phalanx_glove::Error>(())
/// ```
///
/// Loaded through the checks of [`ArcsinBend::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "ArcsinData", into = "ArcsinData"))]
pub struct ArcsinBend {
    a: f64,
    b: f64,
    policy: InputPolicy,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    ArcsinBend as ArcsinData {
        a: f64,
        b: f64,
        #[serde(default)]
        policy: InputPolicy,
    }
    load(d) => Ok(Self::new(d.a, d.b)?.with_policy(d.policy));
    save;
}

impl ArcsinBend {
    /// A model from `A` and `B`.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite coefficients,
    /// [`Error::InvalidParameter`] for one beyond ±[`check::MAX_MAGNITUDE`]
    /// (so that `A + asin(n)·B` cannot overflow).
    pub fn new(a: f64, b: f64) -> Result<Self> {
        Ok(Self {
            a: check::magnitude("A", a)?,
            b: check::magnitude("B", b)?,
            policy: InputPolicy::Clamp,
        })
    }

    /// The same model with another policy for readings outside `[0, 1]`.
    pub fn with_policy(mut self, policy: InputPolicy) -> Self {
        self.policy = policy;
        self
    }

    /// Offset `A`.
    pub fn a(&self) -> f64 {
        self.a
    }

    /// Gain `B` per radian of `asin(n)`.
    pub fn b(&self) -> f64 {
        self.b
    }

    /// What readings outside `[0, 1]` do.
    pub fn policy(&self) -> InputPolicy {
        self.policy
    }

    /// `A` and `B` from calibration poses `(n, angle)`: exact for two poses
    /// (the open hand and the OK sign of section 3.3 of the TELESAR V paper), least squares
    /// in `(1, asin n)` for more.
    ///
    /// # Errors
    ///
    /// [`Error::Degenerate`] for fewer than two poses or poses that all read
    /// the same; [`Error::OutOfRange`] for a reading outside `[0, 1]`;
    /// [`Error::NonFinite`] for NaN values.
    pub fn fit(poses: &[(f64, f64)]) -> Result<Self> {
        if poses.len() < 2 {
            return Err(Error::Degenerate("need at least two poses"));
        }
        let mut s = Vec::with_capacity(poses.len());
        for &(n, angle) in poses {
            check::finite("pose reading", n)?;
            check::finite("pose angle", angle)?;
            if !(0.0..=1.0).contains(&n) {
                return Err(Error::OutOfRange { value: n });
            }
            s.push((n.asin(), angle));
        }
        // Centred normal equations of angle = A + B·s.
        let count = s.len() as f64;
        let (ms, ma) = s.iter().fold((0.0, 0.0), |(x, y), &(si, ai)| {
            (x + si / count, y + ai / count)
        });
        let sxx: f64 = s.iter().map(|&(si, _)| (si - ms).powi(2)).sum();
        let sxy: f64 = s.iter().map(|&(si, ai)| (si - ms) * (ai - ma)).sum();
        // asin(n) lies in [0, π/2]: poses closer than 1e-9 rad read the
        // same bend.
        if sxx <= 1e-18 {
            return Err(Error::Degenerate("every pose reads the same bend"));
        }
        let b = sxy / sxx;
        Self::new(ma - b * ms, b)
    }

    /// The modelled bend for a normalised reading.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite readings,
    /// [`Error::OutOfRange`] outside `[0, 1]` under [`InputPolicy::Error`].
    #[inline]
    pub fn bend(&self, normalised: f64) -> Result<f64> {
        check::finite("normalised reading", normalised)?;
        let n = match self.policy {
            InputPolicy::Clamp => normalised.clamp(0.0, 1.0),
            InputPolicy::Error if (0.0..=1.0).contains(&normalised) => normalised,
            InputPolicy::Error => return Err(Error::OutOfRange { value: normalised }),
        };
        Ok(self.a + n.asin() * self.b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn table_3_1_endpoints() {
        // Thumb to pinky: (flat V, bent V, final °), Table 3.1 of the InMoov thesis.
        for (u, l, f) in [
            (0.651, 0.355, 90.0),
            (0.651, 0.421, 130.0),
            (0.617, 0.317, 175.0),
            (0.634, 0.330, 130.0),
            (0.552, 0.252, 90.0),
        ] {
            let m = LinearBend::new(u, l, f).unwrap();
            assert_relative_eq!(m.angle_deg(u).unwrap(), 0.0);
            assert_relative_eq!(m.angle_deg(l).unwrap(), f, epsilon = 1e-9);
            assert_relative_eq!(m.angle_deg((u + l) / 2.0).unwrap(), f / 2.0, epsilon = 1e-9);
            assert_eq!(m.angle_deg(u + 0.1).unwrap(), 0.0);
            assert_eq!(m.angle_deg(l - 0.1).unwrap(), f);
        }
    }

    #[test]
    fn bounds_reset_at_run_time_and_bad_bounds_keep_the_old() {
        let mut m = LinearBend::new(0.651, 0.355, 90.0).unwrap();
        // Table 3.3 calibrated bounds for the thumb.
        m.set_bounds(0.620, 0.360).unwrap();
        assert_relative_eq!(m.angle_deg(0.360).unwrap(), 90.0, epsilon = 1e-9);
        assert!(m.set_bounds(0.5, 0.5).is_err());
        assert!(m.set_bounds(f64::NAN, 0.5).is_err());
        // Finite bounds whose span overflows would make every angle NaN.
        assert!(matches!(
            m.set_bounds(1e308, -1e308),
            Err(Error::InvalidParameter { value, .. }) if value == 1e308
        ));
        assert!(LinearBend::new(-1e308, 1e308, 90.0).is_err());
        assert_eq!(m.bounds(), (0.620, 0.360));
        assert!(LinearBend::new(0.6, 0.3, 0.0).is_err());
        assert!(m.angle_deg(f64::NAN).is_err());
    }

    #[test]
    fn two_pose_fit_recovers_a_and_b_exactly() {
        let truth = ArcsinBend::new(0.1, 1.3).unwrap();
        let poses = [
            (0.0, truth.bend(0.0).unwrap()),
            (0.7, truth.bend(0.7).unwrap()),
        ];
        let fit = ArcsinBend::fit(&poses).unwrap();
        assert_relative_eq!(fit.a, 0.1, epsilon = 1e-14);
        assert_relative_eq!(fit.b, 1.3, epsilon = 1e-14);
        assert!(ArcsinBend::fit(&poses[..1]).is_err());
        assert!(ArcsinBend::fit(&[(0.0, 0.0), (1.2, 1.0)]).is_err());
    }

    #[test]
    fn out_of_range_policy() {
        let mut m = ArcsinBend::new(0.0, 1.0).unwrap();
        assert_relative_eq!(m.bend(1.3).unwrap(), core::f64::consts::FRAC_PI_2);
        assert_eq!(m.bend(-0.2).unwrap(), 0.0);
        m = m.with_policy(InputPolicy::Error);
        assert_eq!(m.policy(), InputPolicy::Error);
        assert!(matches!(m.bend(1.3), Err(Error::OutOfRange { .. })));
        assert!(m.bend(f64::INFINITY).is_err());
        // Inside [0, 1] the policy changes nothing.
        assert_relative_eq!(m.bend(0.5).unwrap(), 0.5f64.asin());
        let m = ArcsinBend::new(0.25, -1.5).unwrap();
        assert_eq!((m.a(), m.b(), m.policy()), (0.25, -1.5, InputPolicy::Clamp));
        assert_eq!(LinearBend::new(0.62, 0.36, 90.0).unwrap().final_deg(), 90.0);
    }

    proptest! {
        #[test]
        fn least_squares_fit_recovers_noise_free_models(a in -1.0f64..1.0, b in -2.0f64..2.0, ns in proptest::collection::vec(0.0f64..1.0, 3..10)) {
            let spread = ns.iter().fold(f64::INFINITY, |m: f64, &n| m.min(n)) - ns.iter().fold(0.0f64, |m, &n| m.max(n));
            prop_assume!(spread.abs() > 0.05);
            let poses: Vec<(f64, f64)> = ns.iter().map(|&n| (n, a + n.asin() * b)).collect();
            let fit = ArcsinBend::fit(&poses).unwrap();
            prop_assert!((fit.a - a).abs() < 1e-9 && (fit.b - b).abs() < 1e-9);
        }

        #[test]
        fn linear_bend_stays_in_range(u in -5.0f64..5.0, l in -5.0f64..5.0, f in 1.0f64..270.0, v in proptest::num::f64::ANY) {
            prop_assume!((u - l).abs() > 1e-6);
            let m = LinearBend::new(u, l, f).unwrap();
            match m.angle_deg(v) {
                Ok(a) => prop_assert!((0.0..=f).contains(&a)),
                Err(_) => prop_assert!(!v.is_finite()),
            }
        }

        #[test]
        fn an_accepted_model_gives_a_finite_angle_for_every_finite_reading(
            u in phalanx_testkit::hostile_f64(),
            l in phalanx_testkit::hostile_f64(),
            f in phalanx_testkit::hostile_f64(),
            v in phalanx_testkit::hostile_f64(),
            a in phalanx_testkit::hostile_f64(),
            b in phalanx_testkit::hostile_f64(),
        ) {
            if let (Ok(m), true) = (LinearBend::new(u, l, f), v.is_finite()) {
                let angle = m.angle_deg(v).unwrap();
                prop_assert!(angle.is_finite() && (0.0..=f).contains(&angle), "{angle}");
            }
            if let (Ok(m), true) = (ArcsinBend::new(a, b), v.is_finite()) {
                prop_assert!(m.bend(v).unwrap().is_finite());
            }
        }
    }
}
