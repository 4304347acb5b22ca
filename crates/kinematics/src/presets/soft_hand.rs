//! The cable-driven soft hand.
//!
//! Lengths from Table I, offset coefficients from Table II (read as mm/rad
//! and mm/rad², see [`crate::soft::Quadratic`]), radii and
//! elastic coefficients from Table III (its "mm·N" read as N·mm/rad, a
//! torque per radian), all converted to SI here. A finger's tip bends up
//! to 145° (Fig. 5), the thumb's up to 120° (two 60° notches), and both
//! abduct ±30° (section III-D).

use crate::soft::{
    AbductionOffset, FlexionJoints, FlexionOffset, MountedFinger, Quadratic, Segments, SoftFinger,
    SoftFingerParams, SoftHand,
};
use phalanx_math::na::{Isometry3, Translation3, UnitQuaternion, Vector3};

const MM: f64 = 1e-3;

fn quadratic(linear_mm: f64, quadratic_mm: f64) -> Quadratic {
    Quadratic {
        linear: linear_mm * MM,
        quadratic: quadratic_mm * MM,
    }
}

/// One of the four identical fingers.
///
/// ```
/// let f = phalanx_kinematics::presets::soft_hand::finger();
/// assert_eq!(f.segments.l_a, 0.031);
/// assert_eq!(f.flexion_radius, 4.35e-3);
/// ```
// Tables I-III are valid parameters (tested).
#[allow(clippy::expect_used)]
pub fn finger() -> SoftFinger {
    SoftFinger::new(SoftFingerParams {
        flexion_joints: FlexionJoints::Three,
        segments: Segments {
            l_a: 31.0 * MM,
            l_b: 29.0 * MM,
            l_c: 31.0 * MM,
            l_d: 15.0 * MM,
            l_e: 15.0 * MM,
        },
        flexion_offset: FlexionOffset {
            x: quadratic(0.38, 2.78),
            z: quadratic(-2.79, -3.16),
        },
        abduction_offset: AbductionOffset {
            y: quadratic(-1.83, -3.72),
            z: quadratic(-1.48, 3.60),
        },
        flexion_radius: 4.35 * MM,
        abduction_radius: 28.5 * MM,
        bend_spool_radius: 12.0 * MM,
        lateral_spool_radius: 12.0 * MM,
        flexion_stiffness: 22.9 * MM,
        abduction_stiffness: 762.1 * MM,
        max_bending: 145f64.to_radians(),
        max_abduction: 30f64.to_radians(),
    })
    .expect("Tables I-III are valid")
}

/// The thumb: two flexion joints (b and c), no `l_a`.
///
/// Its tip bends up to 120°. The paper measures only the fingers' range
/// (0°–145°, Fig. 5, about 48° per joint) and says that the notch
/// angles, 60° for every flexion joint, "determine the range of bending
/// angle";
/// the thumb has two such joints, so 2 × 60°. The fingers' 145° would
/// need 72.5° per thumb joint, past its notches.
// Its δ_z of Table II is 3.14 mm/rad², not π.
#[allow(clippy::approx_constant)]
// Tables I-III are valid parameters (tested).
#[allow(clippy::expect_used)]
pub fn thumb() -> SoftFinger {
    SoftFinger::new(SoftFingerParams {
        flexion_joints: FlexionJoints::Two,
        segments: Segments {
            l_a: 0.0,
            l_b: 32.0 * MM,
            l_c: 33.0 * MM,
            l_d: 18.0 * MM,
            l_e: 18.0 * MM,
        },
        flexion_offset: FlexionOffset {
            x: quadratic(0.21, 1.78),
            z: quadratic(-2.24, -2.88),
        },
        abduction_offset: AbductionOffset {
            y: quadratic(-1.76, -2.55),
            z: quadratic(-2.56, 3.14),
        },
        flexion_radius: 4.64 * MM,
        abduction_radius: 27.9 * MM,
        bend_spool_radius: 12.0 * MM,
        lateral_spool_radius: 12.0 * MM,
        flexion_stiffness: 43.6 * MM,
        abduction_stiffness: 831.2 * MM,
        max_bending: 120f64.to_radians(),
        max_abduction: 30f64.to_radians(),
    })
    .expect("Tables I-III are valid")
}

/// The whole hand in one frame: four fingers in a row and an opposed thumb
/// (section II-A of the soft-hand paper).
///
/// Hand frame: origin at the centre of the 114 × 114 mm palm, `z` out of
/// the palm along the straight fingers, `x` towards the thumb, which is the
/// direction the fingers bend. The paper gives no mounting coordinates;
/// these are read off its Fig. 2 and are assumptions to adjust: fingers
/// 22 mm apart along `y` at `x = −30 mm`; the thumb at `x = +40 mm`, turned
/// half a turn about `z` so that it bends towards the fingers, and leaning
/// 30° away from them (60° to the palm plane). Leaning the other way, the
/// straight thumb's tip would overhang the fingers' bases and never face
/// the fingertips across a gap, so the hand could pinch nothing; leaning
/// away, it pinches the 60 mm box of section IV-E
/// ([`SoftHand::pinch_posture`]).
pub fn hand() -> SoftHand {
    let finger_mount = |name: &str, y_mm: f64| MountedFinger {
        name: name.to_string(),
        finger: finger(),
        mount: Isometry3::from_parts(
            Translation3::new(-30.0 * MM, y_mm * MM, 0.0),
            UnitQuaternion::identity(),
        ),
    };
    let thumb_mount = MountedFinger {
        name: "thumb".to_string(),
        finger: thumb(),
        mount: Isometry3::from_parts(
            Translation3::new(40.0 * MM, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
                * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -30f64.to_radians()),
        ),
    };
    SoftHand {
        fingers: vec![
            finger_mount("index", 33.0),
            finger_mount("middle", 11.0),
            finger_mount("ring", -11.0),
            finger_mount("pinky", -33.0),
            thumb_mount,
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn no_flexion_joint_bends_past_its_60_degree_notch() {
        // Section II-A: the 60° notches bound each flexion joint; the
        // cable bends every joint of a finger alike.
        for (f, joints) in [(finger(), 3.0), (thumb(), 2.0)] {
            assert!(f.max_bending / joints <= 60f64.to_radians() + 1e-12);
        }
        // Fig. 5 measured the fingers to 145°; the thumb stops at 2 × 60°.
        assert_relative_eq!(finger().max_bending, 145f64.to_radians());
        assert_relative_eq!(thumb().max_bending, 120f64.to_radians());
    }

    #[test]
    fn tables_i_to_iii_are_fixtures() {
        let (f, t) = (finger(), thumb());
        // Table I, metres.
        assert_relative_eq!(
            f.fingertip(&[0.0; 4]).unwrap().z,
            0.031 + 0.029 + 0.031 + 0.015 + 0.015,
            epsilon = 1e-15
        );
        let thumb = [
            t.segments.l_b,
            t.segments.l_c,
            t.segments.l_d,
            t.segments.l_e,
        ];
        for (got, mm) in thumb.iter().zip([32.0, 33.0, 18.0, 18.0]) {
            assert_relative_eq!(*got, mm * 1e-3, epsilon = 1e-15);
        }
        // Table II, m/rad and m/rad².
        assert_relative_eq!(f.flexion_offset.x.quadratic, 2.78e-3, epsilon = 1e-18);
        assert_relative_eq!(f.abduction_offset.z.quadratic, 3.60e-3, epsilon = 1e-18);
        assert_relative_eq!(t.flexion_offset.z.linear, -2.24e-3, epsilon = 1e-18);
        // Table III, metres and N·m/rad.
        assert_relative_eq!(t.flexion_radius, 4.64e-3, epsilon = 1e-18);
        assert_relative_eq!(f.abduction_radius, 28.5e-3, epsilon = 1e-18);
        assert_relative_eq!(f.bend_spool_radius, 12e-3, epsilon = 1e-18);
        assert_relative_eq!(f.abduction_stiffness, 0.7621, epsilon = 1e-15);
        assert_relative_eq!(t.flexion_stiffness, 0.0436, epsilon = 1e-15);
    }

    #[cfg(feature = "serde")]
    #[test]
    fn hand_serde_round_trip() {
        let h = hand();
        let json = serde_json::to_string(&h).unwrap();
        let back: SoftHand = serde_json::from_str(&json).unwrap();
        assert_eq!(back, h);
    }

    #[test]
    fn thumb_is_opposed() {
        // The straight thumb leans away from the fingers at 60° to the
        // palm, and bending it moves its tip towards them (negative x).
        let h = hand();
        let straight = h.fingertip(4, &[0.0; 4]).unwrap();
        let bent = h
            .fingertip(4, &h.fingers[4].finger.constrained(1.0, 0.0).unwrap())
            .unwrap();
        let base = h.fingers[4].mount.translation.vector;
        let lean = (straight.x - base.x).atan2(straight.z - base.z);
        assert_relative_eq!(lean, 30f64.to_radians(), epsilon = 1e-12);
        assert!(bent.x < straight.x);
        assert!(h.fingertip(5, &[0.0; 4]).is_err());
    }

    #[test]
    fn the_hand_pinches_the_box_of_section_iv_e() {
        // Section IV-E: the 60 mm box is pinched with a mean w_norm of
        // 0.71; on the assumed mounts the best 60 mm pinch reaches at
        // least that, and a 150 mm one (wider than the hand) none.
        let h = hand();
        let step = 0.5f64.to_radians();
        let w_max = h.manipulability_map(2f64.to_radians()).unwrap().w_max;
        let pinch = h.pinch_posture(0.060, step, w_max).unwrap().unwrap();
        assert!(pinch.mean_w_norm >= 0.71, "{pinch:?}");
        assert!(h.pinch_posture(0.150, step, w_max).unwrap().is_none());
        assert!(h.pinch_posture(f64::NAN, step, w_max).is_err());
    }

    #[test]
    fn a_thumb_leaning_towards_the_fingers_pinches_nothing() {
        // The mount used before: 30° towards the fingers. No width from
        // 1 cm to 9 cm can be pinched at one height.
        let mut h = hand();
        h.fingers[4].mount.rotation =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
                * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 30f64.to_radians());
        let w_max = h.manipulability_map(2f64.to_radians()).unwrap().w_max;
        for mm in (10..=90).step_by(10) {
            let p = h
                .pinch_posture(f64::from(mm) * 1e-3, 1f64.to_radians(), w_max)
                .unwrap();
            assert!(p.is_none(), "{mm} mm");
        }
    }
}
