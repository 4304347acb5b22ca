//! The TELESAR V hand of the TELESAR V paper: its four fingers with
//! their spread (section 3.1) and its five-joint thumb.
//!
//! The paper prints the fingers' planar kinematics (Eq. (2)-(3)), the
//! joint limits of Table 1 and the phalanx lengths, but neither its Fig. 7
//! (the frames) nor where the fingers sit on the palm. What this module
//! adds to the paper, stated once:
//!
//! - **Hand frame**: origin at the middle finger's base, x along the
//!   straight fingers, y the side they flex to (the palm's), z towards the
//!   little finger. The bases sit 20 mm apart (each finger "is 20mm
//!   wide"): index −20 mm, middle 0, ring +20 mm, little +40 mm in z.
//! - **Spread**: the hand's one abduction drive J12 (0..15°, Table 1)
//!   spreads the index, ring and little fingers away from the middle one,
//!   which "was fixed"; each finger's spread joint has J12's range, turned
//!   to the thumb's side for the index. How the linkage shares J12 is not
//!   printed; [`spread_of`] takes the same angle for all three.
//! - **Thumb** ([`thumb`]): five joints, J1 opposition (−120..0°, about the
//!   palm's long axis), J2 abduction away from the index (−65..0°), J3 roll
//!   about the thumb's own axis (0..45°), then J5 (−40..85°) and J4
//!   (0..112°) flexing the proximal (25 mm) and distal (42 mm) phalanges.
//!   The thumb's base is 45 mm behind the knuckles, 15 mm to the palm side
//!   and 35 mm outside the middle finger, and at rest it points 45° away
//!   from the fingers in the palm's plane. The paper gives the thumb's
//!   distal phalanx (42 mm) and its proximal one (25 mm, as the fingers');
//!   which drive does what is our reading of Table 1's ranges (the widest,
//!   J1, for opposition; the two finger-like rows, J4 and J5, for flexion).

use crate::chain::{DlsIk, IkTarget, Joint, SerialChain};
use crate::ik::IkSolver;
use crate::planar::CoupledPlanarFinger;
use crate::spread::SpreadFinger;
use phalanx_math::na::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use phalanx_math::{Finger, JointType, Limits};

/// J12's range, Table 1 of the TELESAR V paper (electrical), rad.
pub const SPREAD_MAX: f64 = 15.0 * core::f64::consts::PI / 180.0;

/// One TELESAR V finger: the coupled planar chain of Eq. (2)-(3), with
/// phalanges of 45, 30 and 25 mm, coupling 0.7 (sections 3.1 and 3.3),
/// `θ_mcp` in −40..85° and `θ_pip` in 0..112° (the electrical limits of
/// Table 1).
///
/// Section 3.3 says "the 2nd joint angle of each finger is limited to
/// 0°–112° and the last joint of each finger is limited to −40°–85°", and
/// that the fingers "cannot independently bend from the 3rd joint and it
/// is coupled with the 2nd joint with an ratio of 0.7". The coupled 3rd
/// joint has no drive, so the −40°–85° drive is the other driven joint,
/// the knuckle (the only one of the three that bends backwards, as a
/// human MCP does), and the coupled joint spans 0..78.4°.
/// `phalanx_glove::presets::telesar` reads the paper the same way (J8/J7
/// of the index, knuckle and middle). The paper's text gives the
/// phalanges as 25, 30 and 45 mm from the palm while its equations put
/// 45 mm at the first joint; the equations are followed, since they are
/// what the paper's IK used.
///
/// ```
/// let f = phalanx_kinematics::presets::telesar::finger();
/// assert_eq!(f.coupling(), 0.7);
/// ```
// Constant, valid lengths and limits.
#[allow(clippy::expect_used)]
pub fn finger() -> CoupledPlanarFinger {
    CoupledPlanarFinger::new(
        [0.045, 0.030, 0.025],
        0.7,
        (-40f64.to_radians(), 85f64.to_radians()),
        (0.0, 112f64.to_radians()),
    )
    .expect("the TELESAR V finger is valid")
}

/// Where a finger's base sits in the hand frame, metres (see the module
/// documentation); the thumb's is the base of [`thumb`].
pub fn base_of(finger: Finger) -> Vector3<f64> {
    let z = match finger {
        Finger::Thumb => return Vector3::new(-0.045, 0.015, -0.035),
        Finger::Index => -0.020,
        Finger::Middle => 0.0,
        Finger::Ring => 0.020,
        Finger::Little => 0.040,
    };
    Vector3::new(0.0, 0.0, z)
}

/// A finger's spread for J12 (rad): `−J12` for the index (towards the
/// thumb), `0` for the middle finger, `J12` for the ring and little
/// fingers. The thumb has its own joints and gets `0`.
pub fn spread_of(finger: Finger, j12: f64) -> f64 {
    match finger {
        Finger::Index => -j12,
        Finger::Ring | Finger::Little => j12,
        Finger::Middle | Finger::Thumb => 0.0,
    }
}

/// A TELESAR V finger on its spread joint, in its base frame (add
/// [`base_of`] for the hand frame). The spread range is J12's, on the
/// side [`spread_of`] turns it; the middle finger's is `(0, 0)`; the
/// thumb, which is not a planar finger, is given the index's model (use
/// [`thumb`] for it).
// Constant limits within ±π/2.
#[allow(clippy::expect_used)]
pub fn spread_finger(finger: Finger) -> SpreadFinger {
    let limits = match finger {
        Finger::Thumb | Finger::Index => (-SPREAD_MAX, 0.0),
        Finger::Middle => (0.0, 0.0),
        Finger::Ring | Finger::Little => (0.0, SPREAD_MAX),
    };
    SpreadFinger::new(crate::presets::telesar::finger(), limits).expect("J12's range is valid")
}

/// The thumb as a [`SerialChain`] in the hand frame, joints in chain
/// order `J1, J2, J3, J5, J4` (opposition, abduction, roll, proximal and
/// distal flexion), limits from Table 1, the tool at the tip of the 42 mm
/// distal phalanx. See the module documentation for what is ours.
///
/// ```
/// use phalanx_kinematics::presets::telesar;
/// let thumb = telesar::thumb();
/// assert_eq!(thumb.dof(), 5);
/// // At rest the tip is 67 mm from the base.
/// let tip = thumb.fk(&[0.0; 5])?.translation.vector;
/// let base = telesar::base_of(phalanx_math::Finger::Thumb);
/// assert!(((tip - base).norm() - 0.067).abs() < 1e-12);
/// # Ok::<(), phalanx_kinematics::Error>(())
/// ```
// Constant, valid joints and limits.
#[allow(clippy::expect_used)]
pub fn thumb() -> SerialChain {
    let deg = |d: f64| d.to_radians();
    let at =
        |x: f64| Isometry3::from_parts(Translation3::new(x, 0.0, 0.0), UnitQuaternion::identity());
    // The rest direction is the hand's x turned 45° away from the fingers
    // (about y), so the hand's x axis in the thumb's frame is:
    let palm_axis = Unit::new_normalize(Vector3::new(1.0, 0.0, 1.0));
    let joint = |name: &str, origin, axis, (lo, hi): (f64, f64)| Joint {
        name: name.to_string(),
        kind: JointType::Revolute,
        origin,
        axis,
        limits: Some(Limits::same(deg(lo), deg(hi)).expect("Table 1 is ordered")),
        mimic: None,
    };
    let base = Isometry3::from_parts(
        Translation3::from(base_of(Finger::Thumb)),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), deg(45.0)),
    );
    SerialChain::new(
        vec![
            // Negative opposition swings the tip to the palm side (+y).
            joint("J1", Isometry3::identity(), -palm_axis, (-120.0, 0.0)),
            // Negative abduction moves the tip away from the index.
            joint(
                "J2",
                Isometry3::identity(),
                -Vector3::y_axis(),
                (-65.0, 0.0),
            ),
            joint("J3", Isometry3::identity(), Vector3::x_axis(), (0.0, 45.0)),
            joint(
                "J5",
                Isometry3::identity(),
                Vector3::z_axis(),
                (-40.0, 85.0),
            ),
            joint("J4", at(0.025), Vector3::z_axis(), (0.0, 112.0)),
        ],
        base,
        at(0.042),
    )
    .expect("the thumb's joints are valid")
}

/// How close (metres) the thumb's tip comes to the tip of `finger`: the
/// least distance over a 7 × 7 grid of the finger's knuckle and middle
/// joints (at zero spread), each solved for the thumb by [`DlsIk`] from
/// two starts. Zero (to the solver's 1 µm) where a pinch is possible.
///
/// # Errors
///
/// None for the preset's chains; the signature carries the solver's.
pub fn pinch_gap(finger: Finger) -> crate::Result<f64> {
    let thumb = thumb();
    let f = spread_finger(finger);
    let [(m0, m1), (p0, p1)] = f.planar().limits();
    let solver = DlsIk::default().with_max_iterations(200);
    let mut best = f64::INFINITY;
    for a in 0..=6u8 {
        for b in 0..=6u8 {
            let (u, v) = (f64::from(a) / 6.0, f64::from(b) / 6.0);
            let goal =
                f.fingertip([0.0, m0 + u * (m1 - m0), p0 + v * (p1 - p0)])? + base_of(finger);
            for start in [[-1.0, -0.3, 0.2, 0.5, 0.5], [-1.8, -0.2, 0.4, 1.0, 1.0]] {
                let r = solver.solve(&thumb, &IkTarget::Position(goal), &start)?;
                best = best.min((thumb.fk(&r.q)?.translation.vector - goal).norm());
            }
        }
    }
    Ok(best)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::Restarts;
    use crate::ik::IkStatus;
    use approx::assert_relative_eq;

    fn tip(q: [f64; 5]) -> Vector3<f64> {
        thumb().fk(&q).unwrap().translation.vector
    }

    #[test]
    fn thumb_joints_move_the_tip_as_documented() {
        let rest = tip([0.0; 5]);
        let base = base_of(Finger::Thumb);
        // At rest: 45° away from the fingers in the palm's plane.
        let d = (rest - base) / 0.067;
        assert_relative_eq!(
            d,
            Vector3::new(1.0, 0.0, -1.0) / 2f64.sqrt(),
            epsilon = 1e-12
        );
        // Opposition brings the tip to the palm side and across it.
        let opposed = tip([-120f64.to_radians(), 0.0, 0.0, 0.0, 0.0]);
        assert!(opposed.y > 0.05 && opposed.z > rest.z);
        // Abduction takes it away from the index (further to −z at rest).
        assert!(tip([0.0, -1.0, 0.0, 0.0, 0.0]).z < rest.z);
        // Roll turns the thumb about its own axis: the straight tip stays.
        assert_relative_eq!(tip([0.0, 0.0, 0.7, 0.0, 0.0]), rest, epsilon = 1e-12);
        // Flexion of either phalanx bends towards the palm (+y) at rest.
        assert!(tip([0.0, 0.0, 0.0, 0.5, 0.0]).y > 0.0);
        assert!(tip([0.0, 0.0, 0.0, 0.0, 0.5]).y > 0.0);
        // The distal phalanx alone sweeps a 42 mm circle about J4.
        let j4 = base + (rest - base) * (25.0 / 67.0);
        assert_relative_eq!(
            (tip([0.0, 0.0, 0.0, 0.0, 1.2]) - j4).norm(),
            0.042,
            epsilon = 1e-12
        );
    }

    #[test]
    fn thumb_limits_are_table_1() {
        let limits = thumb().variable_limits();
        let expect = [
            (-120.0, 0.0),
            (-65.0, 0.0),
            (0.0, 45.0),
            (-40.0, 85.0),
            (0.0, 112.0),
        ];
        for ((lo, hi), (elo, ehi)) in limits.into_iter().zip(expect) {
            assert_relative_eq!(lo.to_degrees(), elo, epsilon = 1e-12);
            assert_relative_eq!(hi.to_degrees(), ehi, epsilon = 1e-12);
        }
        let names: Vec<_> = thumb().variable_names().map(str::to_string).collect();
        assert_eq!(names, ["J1", "J2", "J3", "J5", "J4"]);
    }

    #[test]
    fn thumb_ik_round_trip() {
        let q = [-1.2, -0.3, 0.4, 0.6, 0.9];
        let goal = tip(q);
        let r = Restarts::new(DlsIk::default())
            .solve(&thumb(), &IkTarget::Position(goal), &[0.0; 5])
            .unwrap();
        assert_eq!(r.status, IkStatus::Converged);
        assert!((tip(r.q.as_slice().try_into().unwrap()) - goal).norm() < 1e-5);
    }

    #[test]
    fn spread_moves_index_to_the_thumb_and_others_away() {
        let j12 = SPREAD_MAX;
        for (finger, side) in [
            (Finger::Index, -1.0),
            (Finger::Ring, 1.0),
            (Finger::Little, 1.0),
        ] {
            let f = spread_finger(finger);
            let (lo, hi) = f.spread_limits();
            let psi = spread_of(finger, j12);
            assert!(psi >= lo && psi <= hi, "{finger}");
            let z = f.fingertip([psi, 0.0, 0.0]).unwrap().z;
            assert_relative_eq!(z, side * 0.1 * j12.sin(), epsilon = 1e-12);
        }
        assert_eq!(spread_of(Finger::Middle, j12), 0.0);
    }

    #[test]
    fn the_thumb_pinches_three_fingers_not_the_little_one() {
        // Section 4.1 of the TELESAR V paper: thumb–index, –middle and –ring pinches work,
        // thumb–little does not.
        for finger in [Finger::Index, Finger::Middle, Finger::Ring] {
            assert!(pinch_gap(finger).unwrap() < 1e-5, "{finger}");
        }
        assert!(pinch_gap(Finger::Little).unwrap() > 0.005);
    }
}
