//! The GRASP taxonomy of Feix, Romero, Schmiedmayer, Dollar and Kragic
//! ("The GRASP Taxonomy of Human Grasp Types", IEEE Trans. Human-Machine
//! Systems, 2016): 33 grasps, each placed by power / intermediate /
//! precision, opposition type, the fingers of the second virtual finger,
//! and the thumb's position. The soft hand
//! performs all 33 (its Fig. 9).
//!
//! The properties follow the taxonomy's published table; the seed papers
//! only cite it, so they are not checked against a paper here. An
//! independent public encoding of the table agrees on type, opposition and
//! thumb for all 33 and on the second virtual finger for 31; for the
//! Writing Tripod and the Adduction Grip it gives "2" where this table has
//! "3" (the middle finger: the pen rests on it; the object is held between
//! index and middle).

use crate::error::Error;
use core::fmt;
use core::str::FromStr;

/// Power, intermediate or precision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GraspType {
    /// Held against the palm or with strength.
    Power,
    /// Between the two (mostly side opposition).
    Intermediate,
    /// Held by the finger pads for fine motion.
    Precision,
}

/// Which surfaces oppose each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Opposition {
    /// Fingers against the palm.
    Palm,
    /// Thumb pad against finger pads.
    Pad,
    /// Thumb against the side of a finger, or fingers against each other.
    Side,
}

/// Position of the thumb's carpometacarpal joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Thumb {
    /// Abducted, opposing the fingers.
    Abducted,
    /// Adducted, beside the index.
    Adducted,
}

macro_rules! grasps {
    ($( $variant:ident = $n:literal, $name:literal, $t:ident, $o:ident, $vf:literal, $th:ident; )*) => {
        /// The 33 grasps, numbered as in the taxonomy.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Grasp {
            $(
                #[doc = concat!("No. ", stringify!($n), ", ", $name, ".")]
                $variant = $n,
            )*
        }

        impl Grasp {
            /// All 33, in taxonomy order.
            pub const ALL: [Grasp; 33] = [$(Grasp::$variant),*];

            /// Name as the taxonomy writes it.
            pub fn name(self) -> &'static str {
                match self { $(Grasp::$variant => $name,)* }
            }

            /// Power, intermediate or precision.
            pub fn grasp_type(self) -> GraspType {
                match self { $(Grasp::$variant => GraspType::$t,)* }
            }

            /// Opposition type.
            pub fn opposition(self) -> Opposition {
                match self { $(Grasp::$variant => Opposition::$o,)* }
            }

            /// Fingers of the second virtual finger (2 = index … 5 = little).
            pub fn virtual_finger_2(self) -> &'static str {
                match self { $(Grasp::$variant => $vf,)* }
            }

            /// Thumb position.
            pub fn thumb(self) -> Thumb {
                match self { $(Grasp::$variant => Thumb::$th,)* }
            }
        }
    };
}

grasps! {
    LargeDiameter = 1, "Large Diameter", Power, Palm, "2-5", Abducted;
    SmallDiameter = 2, "Small Diameter", Power, Palm, "2-5", Abducted;
    MediumWrap = 3, "Medium Wrap", Power, Palm, "2-5", Abducted;
    AdductedThumb = 4, "Adducted Thumb", Power, Palm, "2-5", Adducted;
    LightTool = 5, "Light Tool", Power, Palm, "2-5", Adducted;
    Prismatic4Finger = 6, "Prismatic 4 Finger", Precision, Pad, "2-5", Abducted;
    Prismatic3Finger = 7, "Prismatic 3 Finger", Precision, Pad, "2-4", Abducted;
    Prismatic2Finger = 8, "Prismatic 2 Finger", Precision, Pad, "2-3", Abducted;
    PalmarPinch = 9, "Palmar Pinch", Precision, Pad, "2", Abducted;
    PowerDisk = 10, "Power Disk", Power, Palm, "2-5", Abducted;
    PowerSphere = 11, "Power Sphere", Power, Palm, "2-5", Abducted;
    PrecisionDisk = 12, "Precision Disk", Precision, Pad, "2-5", Abducted;
    PrecisionSphere = 13, "Precision Sphere", Precision, Pad, "2-5", Abducted;
    Tripod = 14, "Tripod", Precision, Pad, "2-3", Abducted;
    FixedHook = 15, "Fixed Hook", Power, Palm, "2-5", Adducted;
    Lateral = 16, "Lateral", Intermediate, Side, "2", Adducted;
    IndexFingerExtension = 17, "Index Finger Extension", Power, Palm, "3-5", Adducted;
    ExtensionType = 18, "Extension Type", Power, Pad, "2-5", Abducted;
    DistalType = 19, "Distal Type", Power, Pad, "2-5", Abducted;
    WritingTripod = 20, "Writing Tripod", Precision, Side, "3", Abducted;
    TripodVariation = 21, "Tripod Variation", Intermediate, Side, "3-4", Abducted;
    ParallelExtension = 22, "Parallel Extension", Precision, Pad, "2-5", Adducted;
    AdductionGrip = 23, "Adduction Grip", Intermediate, Side, "3", Abducted;
    TipPinch = 24, "Tip Pinch", Precision, Pad, "2", Abducted;
    LateralTripod = 25, "Lateral Tripod", Intermediate, Side, "3", Adducted;
    Sphere4Finger = 26, "Sphere 4 Finger", Power, Pad, "2-4", Abducted;
    Quadpod = 27, "Quadpod", Precision, Pad, "2-4", Abducted;
    Sphere3Finger = 28, "Sphere 3 Finger", Power, Pad, "2-3", Abducted;
    Stick = 29, "Stick", Intermediate, Side, "2", Adducted;
    Palmar = 30, "Palmar", Power, Palm, "2-5", Adducted;
    Ring = 31, "Ring", Power, Pad, "2", Abducted;
    Ventral = 32, "Ventral", Intermediate, Side, "2", Adducted;
    InferiorPincer = 33, "Inferior Pincer", Precision, Pad, "2", Abducted;
}

impl Grasp {
    /// Taxonomy number, 1..=33.
    pub fn number(self) -> u8 {
        self as u8
    }
}

impl fmt::Display for Grasp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Grasp {
    type Err = Error;

    /// By name, ignoring case, spaces, hyphens and underscores
    /// ("Prismatic 2 Finger", "prismatic-2-finger", "PRISMATIC_2_FINGER").
    fn from_str(s: &str) -> Result<Self, Error> {
        let key = |t: &str| {
            t.chars()
                .filter(|c| c.is_ascii_alphanumeric())
                .collect::<String>()
                .to_ascii_lowercase()
        };
        let wanted = key(s);
        Grasp::ALL
            .into_iter()
            .find(|g| key(g.name()) == wanted)
            .ok_or_else(|| Error::UnknownGrasp(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn thirty_three_distinct_grasps_numbered_in_order() {
        assert_eq!(Grasp::ALL.len(), 33);
        let names: HashSet<_> = Grasp::ALL.iter().map(|g| g.name()).collect();
        assert_eq!(names.len(), 33);
        for (k, g) in Grasp::ALL.iter().enumerate() {
            assert_eq!(g.number() as usize, k + 1);
        }
    }

    #[test]
    fn names_round_trip_and_are_forgiving() {
        for g in Grasp::ALL {
            assert_eq!(g.to_string().parse::<Grasp>().unwrap(), g);
        }
        assert_eq!(
            "prismatic-2-finger".parse::<Grasp>().unwrap(),
            Grasp::Prismatic2Finger
        );
        assert_eq!("TIP_PINCH".parse::<Grasp>().unwrap(), Grasp::TipPinch);
        assert!("fist".parse::<Grasp>().is_err());
    }

    #[test]
    fn classification_is_consistent() {
        // Palm opposition only in power grasps; side opposition never in power ones.
        for g in Grasp::ALL {
            if g.opposition() == Opposition::Palm {
                assert_eq!(g.grasp_type(), GraspType::Power, "{g}");
            }
            if g.opposition() == Opposition::Side {
                assert_ne!(g.grasp_type(), GraspType::Power, "{g}");
            }
        }
        assert_eq!(Grasp::Lateral.thumb(), Thumb::Adducted);
        assert_eq!(Grasp::Tripod.virtual_finger_2(), "2-3");
    }
}
