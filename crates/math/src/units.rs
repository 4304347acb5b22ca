//! Angles whose unit is in the type, for the actuator boundaries where
//! degrees (hobby servos, the papers' tables) meet radians (kinematics).
//!
//! [`Deg`] and [`Rad`] are plain newtypes: a function that takes `Deg`
//! cannot be handed radians. Where the unit is only known at run time (a
//! hand mapping whose outputs are servo degrees or joint radians), an
//! [`AngleUnit`] travels with the value.

/// An angle in degrees.
///
/// ```
/// use phalanx_math::{Deg, Rad};
/// let a = Deg(180.0);
/// assert_eq!(a.to_rad(), Rad(std::f64::consts::PI));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(transparent))]
pub struct Deg(pub f64);

/// An angle in radians.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(transparent))]
pub struct Rad(pub f64);

impl Deg {
    /// The same angle in radians.
    pub fn to_rad(self) -> Rad {
        Rad(self.0.to_radians())
    }
}

impl Rad {
    /// The same angle in degrees.
    pub fn to_deg(self) -> Deg {
        Deg(self.0.to_degrees())
    }
}

impl From<Deg> for Rad {
    fn from(a: Deg) -> Rad {
        a.to_rad()
    }
}

impl From<Rad> for Deg {
    fn from(a: Rad) -> Deg {
        a.to_deg()
    }
}

/// The unit of an angle known only at run time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum AngleUnit {
    /// Degrees.
    #[default]
    Deg,
    /// Radians.
    Rad,
}

impl AngleUnit {
    /// `value`, given in this unit, expressed in `to` (exactly `value`
    /// when the units are the same).
    pub fn convert(self, value: f64, to: AngleUnit) -> f64 {
        match (self, to) {
            (AngleUnit::Deg, AngleUnit::Rad) => value.to_radians(),
            (AngleUnit::Rad, AngleUnit::Deg) => value.to_degrees(),
            _ => value,
        }
    }

    /// `deg` or `rad`.
    pub fn symbol(self) -> &'static str {
        match self {
            AngleUnit::Deg => "deg",
            AngleUnit::Rad => "rad",
        }
    }
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f64 {}
    impl Sealed for super::Deg {}
    impl Sealed for super::Rad {}
}

/// A scalar that limits can bound: [`Deg`], [`Rad`], or `f64` for values
/// in a joint's own SI unit (radians for revolute, metres for prismatic
/// joints).
pub trait Quantity: sealed::Sealed + Copy + PartialOrd + core::fmt::Debug {
    /// The number, in the quantity's unit.
    fn value(self) -> f64;
    /// The quantity of a number in its unit.
    fn of(value: f64) -> Self;
}

/// An angle type with a unit fixed at compile time: [`Deg`] or [`Rad`].
pub trait Angle: Quantity {
    /// Its unit.
    const UNIT: AngleUnit;

    /// The angle, as a number in `unit`.
    fn value_in(self, unit: AngleUnit) -> f64 {
        Self::UNIT.convert(self.value(), unit)
    }
}

impl Quantity for f64 {
    fn value(self) -> f64 {
        self
    }
    fn of(value: f64) -> Self {
        value
    }
}

impl Quantity for Deg {
    fn value(self) -> f64 {
        self.0
    }
    fn of(value: f64) -> Self {
        Deg(value)
    }
}

impl Quantity for Rad {
    fn value(self) -> f64 {
        self.0
    }
    fn of(value: f64) -> Self {
        Rad(value)
    }
}

impl Angle for Deg {
    const UNIT: AngleUnit = AngleUnit::Deg;
}

impl Angle for Rad {
    const UNIT: AngleUnit = AngleUnit::Rad;
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn conversions_agree_both_ways() {
        assert_relative_eq!(Deg(90.0).to_rad().0, core::f64::consts::FRAC_PI_2);
        assert_relative_eq!(Rad(1.0).to_deg().0, 57.295_779_513_082_32);
        assert_eq!(AngleUnit::Deg.convert(130.0, AngleUnit::Deg), 130.0);
        assert_relative_eq!(
            AngleUnit::Deg.convert(130.0, AngleUnit::Rad),
            130f64.to_radians()
        );
        assert_relative_eq!(Deg(45.0).value_in(AngleUnit::Rad), Rad::from(Deg(45.0)).0);
        assert_relative_eq!(Rad(0.5).value_in(AngleUnit::Deg), Deg::from(Rad(0.5)).0);
        assert_eq!(Deg::UNIT.symbol(), "deg");
        assert_eq!(Rad::UNIT.symbol(), "rad");
    }
}
