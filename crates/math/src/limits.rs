//! Joint and actuator limits, and coupled joints: the one definition that
//! kinematics, glove mappings and controllers share.

use crate::check;
use crate::error::{Error, Result};
use crate::units::Quantity;

/// Mechanical and electrical limits, as in Table 1 of
/// the TELESAR V paper: the electrical range is what commands and IK
/// are clamped to, and it lies inside the mechanical one (the hard stops).
///
/// `Q` carries the unit: `Limits<Deg>` for servo angles, `Limits<Rad>` for
/// joint angles, `Limits<f64>` for chain joints in their SI unit (radians
/// for revolute, metres for prismatic joints). Fields are private and
/// checked once, by [`Limits::new`] and on deserialisation.
///
/// ```
/// use phalanx_math::{Clamp, Deg, Limits};
/// // J1 of Table 1 of the TELESAR V paper: mechanical −125..5°, electrical −120..0°.
/// let j1 = Limits::new((Deg(-125.0), Deg(5.0)), (Deg(-120.0), Deg(0.0)))?;
/// assert_eq!(j1.clamp(Deg(3.0)), (Deg(0.0), Clamp::Upper));
/// assert_eq!(j1.clamp(Deg(-60.0)), (Deg(-60.0), Clamp::None));
/// assert!(Limits::new((Deg(0.0), Deg(90.0)), (Deg(-5.0), Deg(90.0))).is_err());
/// # Ok::<(), phalanx_math::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        try_from = "LimitsData<Q>",
        bound(
            serialize = "Q: serde::Serialize",
            deserialize = "Q: Quantity + serde::Deserialize<'de>"
        )
    )
)]
pub struct Limits<Q = f64> {
    mechanical: (Q, Q),
    electrical: (Q, Q),
}

#[cfg(feature = "serde")]
#[derive(serde::Deserialize)]
struct LimitsData<Q> {
    mechanical: (Q, Q),
    electrical: (Q, Q),
}

#[cfg(feature = "serde")]
impl<Q: Quantity> TryFrom<LimitsData<Q>> for Limits<Q> {
    type Error = Error;
    fn try_from(d: LimitsData<Q>) -> Result<Self> {
        Self::new(d.mechanical, d.electrical)
    }
}

/// Which limit a value was clamped to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Clamp {
    /// Inside the electrical range.
    #[default]
    None,
    /// Raised to the lower limit (NaN is raised there too).
    Lower,
    /// Lowered to the upper limit.
    Upper,
}

impl<Q: Quantity> Limits<Q> {
    /// Limits from mechanical and electrical `(lower, upper)` ranges.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidLimits`] unless every bound is finite and within
    /// ±[`check::MAX_MAGNITUDE`] (so that spans stay finite), each range is
    /// ordered (`lower <= upper`) and the electrical range lies inside the
    /// mechanical one.
    pub fn new(mechanical: (Q, Q), electrical: (Q, Q)) -> Result<Self> {
        let (ml, mu) = (mechanical.0.value(), mechanical.1.value());
        let (el, eu) = (electrical.0.value(), electrical.1.value());
        let bad = |reason| {
            Err(Error::InvalidLimits {
                mechanical: (ml, mu),
                electrical: (el, eu),
                reason,
            })
        };
        if ![ml, mu, el, eu]
            .iter()
            .all(|v| v.abs() <= check::MAX_MAGNITUDE)
        {
            return bad("every bound must be finite and within ±1e100");
        }
        if ml > mu || el > eu {
            return bad("a lower bound lies above its upper bound");
        }
        if el < ml || eu > mu {
            return bad("the electrical range leaves the mechanical range");
        }
        Ok(Self {
            mechanical,
            electrical,
        })
    }

    /// Limits whose mechanical and electrical ranges are the same.
    ///
    /// # Errors
    ///
    /// As [`Limits::new`].
    pub fn same(lower: Q, upper: Q) -> Result<Self> {
        Self::new((lower, upper), (lower, upper))
    }

    /// The hard stops `(lower, upper)`.
    pub fn mechanical(&self) -> (Q, Q) {
        self.mechanical
    }

    /// The commanded range `(lower, upper)`.
    pub fn electrical(&self) -> (Q, Q) {
        self.electrical
    }

    /// Whether `value` lies in the electrical range (false for NaN).
    pub fn contains(&self, value: Q) -> bool {
        let v = value.value();
        self.electrical.0.value() <= v && v <= self.electrical.1.value()
    }

    /// `value` clamped to the electrical range, and which limit it met.
    /// NaN gives the lower limit, flagged [`Clamp::Lower`].
    pub fn clamp(&self, value: Q) -> (Q, Clamp) {
        let (lo, hi) = (self.electrical.0.value(), self.electrical.1.value());
        let v = value.value();
        if v > hi {
            (self.electrical.1, Clamp::Upper)
        } else if v >= lo {
            (value, Clamp::None)
        } else {
            (self.electrical.0, Clamp::Lower)
        }
    }

    /// The same limits as plain numbers in `Q`'s unit.
    pub fn to_values(&self) -> Limits<f64> {
        let v = |(a, b): (Q, Q)| (a.value(), b.value());
        Limits {
            mechanical: v(self.mechanical),
            electrical: v(self.electrical),
        }
    }

    /// The same limits in another quantity, each bound mapped by `convert`
    /// (a unit conversion, which keeps the order of the bounds).
    ///
    /// # Errors
    ///
    /// As [`Limits::new`], should `convert` not keep the bounds finite and
    /// ordered.
    pub fn convert<R: Quantity>(&self, convert: impl Fn(Q) -> R) -> Result<Limits<R>> {
        let c = |(a, b): (Q, Q)| (convert(a), convert(b));
        Limits::new(c(self.mechanical), c(self.electrical))
    }
}

/// A joint whose value follows another's: `value = ratio · master +
/// offset` (URDF `<mimic>`; the coupled finger joints of section 3.1 of
/// the TELESAR V paper have ratio 0.7). The offset is in the
/// joint's unit. Fields are checked by [`Coupling::new`].
///
/// ```
/// use phalanx_math::Coupling;
/// let distal = Coupling::new("J7", 0.7, 0.0)?;
/// assert!((distal.follow(1.0) - 0.7).abs() < 1e-15);
/// assert!(Coupling::new("J7", f64::NAN, 0.0).is_err());
/// # Ok::<(), phalanx_math::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "CouplingData"))]
pub struct Coupling {
    master: String,
    ratio: f64,
    offset: f64,
}

#[cfg(feature = "serde")]
crate::checked_serde! {
    Coupling as CouplingData {
        master: String,
        ratio: f64,
        offset: f64,
    }
    load(d) => Self::new(d.master, d.ratio, d.offset);
}

impl Coupling {
    /// `value = ratio · master + offset`, following the joint or output
    /// named `master`.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a non-finite ratio or offset;
    /// [`Error::Empty`] for an empty master name.
    pub fn new(master: impl Into<String>, ratio: f64, offset: f64) -> Result<Self> {
        let master = master.into();
        if master.is_empty() {
            return Err(Error::Empty {
                what: "coupling master name",
            });
        }
        check::finite("coupling ratio", ratio)?;
        check::finite("coupling offset", offset)?;
        Ok(Self {
            master,
            ratio,
            offset,
        })
    }

    /// Name of the master joint or output.
    pub fn master(&self) -> &str {
        &self.master
    }

    /// Ratio to the master's value.
    pub fn ratio(&self) -> f64 {
        self.ratio
    }

    /// Offset, in the coupled joint's unit.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// The coupled value for a master value.
    #[inline]
    pub fn follow(&self, master: f64) -> f64 {
        self.ratio * master + self.offset
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::{Deg, Rad};
    use proptest::prelude::*;

    #[test]
    fn invalid_limits_are_refused_with_their_numbers() {
        let e = Limits::new((0.0, 1.0), (0.5, 2.0)).unwrap_err();
        assert!(matches!(
            e,
            Error::InvalidLimits {
                mechanical: (0.0, 1.0),
                electrical: (0.5, 2.0),
                ..
            }
        ));
        assert!(Limits::new((1.0, 0.0), (0.5, 0.5)).is_err());
        assert!(Limits::same(f64::NAN, 1.0).is_err());
        assert!(Limits::same(0.0, f64::INFINITY).is_err());
        // Finite, but their span overflows.
        assert!(Limits::same(-1e308, 1e308).is_err());
        assert!(Limits::same(-1e100, 1e100).is_ok());
        assert!(Limits::same(0.0, 0.0).is_ok());
    }

    #[test]
    fn degrees_convert_to_radians_keeping_checks() {
        let d = Limits::new((Deg(-45.0), Deg(90.0)), (Deg(-40.0), Deg(85.0))).unwrap();
        let r: Limits<Rad> = d.convert(Deg::to_rad).unwrap();
        assert_eq!(r.electrical().1, Rad(85f64.to_radians()));
        assert_eq!(d.to_values().mechanical(), (-45.0, 90.0));
    }

    #[cfg(feature = "serde")]
    #[test]
    fn loaded_limits_pass_the_constructor() {
        let ok = r#"{"mechanical":[-5.0,115.0],"electrical":[0.0,112.0]}"#;
        let l: Limits<Deg> = serde_json::from_str(ok).unwrap();
        assert_eq!(l.electrical(), (Deg(0.0), Deg(112.0)));
        let back: Limits<Deg> = serde_json::from_str(&serde_json::to_string(&l).unwrap()).unwrap();
        assert_eq!(back, l);
        let bad = r#"{"mechanical":[0.0,1.0],"electrical":[0.0,2.0]}"#;
        assert!(serde_json::from_str::<Limits<f64>>(bad).is_err());
        let bad = r#"{"master":"J7","ratio":null,"offset":0.0}"#;
        assert!(serde_json::from_str::<Coupling>(bad).is_err());
    }

    proptest! {
        #[test]
        fn clamp_lands_inside_for_every_input(
            a in -1e3f64..1e3, b in -1e3f64..1e3, v in proptest::num::f64::ANY
        ) {
            let l = Limits::same(a.min(b), a.max(b)).unwrap();
            let (c, how) = l.clamp(v);
            prop_assert!(l.contains(c));
            prop_assert_eq!(how == Clamp::None, l.contains(v));
            if l.contains(v) {
                prop_assert_eq!(c, v);
            }
        }
    }
}
