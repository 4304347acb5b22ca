//! A grasp from an object's bounding box, section IV-C of
//! the soft-hand paper: the hand's axes follow the box's (x along
//! the longest edge, y along the shortest, so the fingers close across
//! it), the hand approaches along the box's remaining axis, a top-down
//! approach (towards the table) takes a pinch grasp so that the fingers
//! stay off the table and any other a power grasp, and the shortest edge
//! picks the motor input through the size bins.

use crate::bins::{GraspMode, SizeBins};
use crate::error::{Error, Result};
use phalanx_math::na::{Point3, Rotation3, Unit, Vector3};
use phalanx_perception::Obb;

/// Approaches closer than this to straight down (45°) count as top-down.
const TOP_DOWN_COS: f64 = core::f64::consts::FRAC_1_SQRT_2;

/// A planned grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspPlan<T> {
    /// The box's centre, where the hand aims, m.
    pub centre: Point3<f64>,
    /// The hand's orientation: x along the longest edge, y along the
    /// shortest, z the approach direction (from the hand towards the
    /// object).
    pub orientation: Rotation3<f64>,
    /// Pinch from above, power from the side.
    pub mode: GraspMode,
    /// The shortest edge, mm.
    pub shortest_mm: f64,
    /// Its bin (0..5).
    pub bin: usize,
    /// The motor input stored for the bin.
    pub motor_input: T,
}

/// Edges within this share of the middle edge count as equal to it.
const TIE: f64 = 0.1;

/// The box's axes in the soft-hand paper's order (x longest, y shortest, z the middle
/// one, right-handed) with z facing `from` (where the hand comes from),
/// and the edge lengths in that order. When an edge is within 10 % of
/// the middle one the box does not say which to approach along; the one
/// closest to vertical is taken, so that a ball or a cube is grasped from
/// above, as the soft-hand paper grasps its tennis ball.
fn ordered_axes(b: &Obb, up: &Vector3<f64>, from: &Point3<f64>) -> ([Vector3<f64>; 3], [f64; 3]) {
    let axes: [Vector3<f64>; 3] =
        core::array::from_fn(|k| b.rotation.matrix().column(k).into_owned());
    let e = b.extents();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| e[j].total_cmp(&e[i]));
    let middle = e[order[1]];
    let approach = order
        .iter()
        .copied()
        .filter(|&k| (e[k] - middle).abs() <= TIE * middle)
        .max_by(|&i, &j| axes[i].dot(up).abs().total_cmp(&axes[j].dot(up).abs()))
        .unwrap_or(order[1]);
    let rest: Vec<usize> = order.iter().copied().filter(|&k| k != approach).collect();
    let (long, short) = (rest[0], rest[1]);
    let z = axes[approach];
    // Approach along −z from the side the hand is on.
    let z = if z.dot(&(from - b.centre)) >= 0.0 {
        z
    } else {
        -z
    };
    let y = axes[short];
    ([y.cross(&z), y, z], [e[long], e[short], e[approach]])
}

/// Plans the grasp of a box (from `phalanx_perception::Obb`, metres) for a
/// hand coming from `from`, over a table of normal `up`, with the motor
/// inputs of `power` and `pinch` bins.
///
/// ```
/// use phalanx_grasp::{plan_grasp, GraspMode, SizeBins};
/// use phalanx_math::na::{Point3, Rotation3, Vector3};
/// use phalanx_perception::Obb;
/// // The red chip can of Fig. 15(c), standing: 75.6 mm across, 160 mm tall.
/// let can = Obb {
///     centre: Point3::new(0.3, 0.0, 0.08),
///     rotation: Rotation3::identity(),
///     half_extents: Vector3::new(0.0378, 0.0378, 0.08),
/// };
/// let power = phalanx_grasp::presets::soft_hand::size_bins(GraspMode::Power, ["P1", "P2", "P3", "P4", "P5"])?;
/// let pinch = phalanx_grasp::presets::soft_hand::size_bins(GraspMode::Pinch, ["p1", "p2", "p3", "p4", "p5"])?;
/// let from_the_side = Point3::new(0.3, -0.5, 0.04);
/// let plan = plan_grasp(&can, &Vector3::z(), &from_the_side, &power, &pinch)?;
/// assert_eq!((plan.mode, plan.bin, plan.motor_input), (GraspMode::Power, 3, "P4"));
/// # Ok::<(), phalanx_grasp::Error>(())
/// ```
///
/// # Errors
///
/// [`Error::SizeOutOfRange`] when the shortest edge is outside the chosen
/// mode's range (too thin or too wide for the hand); [`Error::InvalidParameter`]
/// for a non-finite box or `from`, or an `up` with no direction.
pub fn plan_grasp<T: Clone>(
    b: &Obb,
    up: &Vector3<f64>,
    from: &Point3<f64>,
    power: &SizeBins<T>,
    pinch: &SizeBins<T>,
) -> Result<GraspPlan<T>> {
    let finite = b
        .centre
        .iter()
        .chain(b.half_extents.iter())
        .chain(b.rotation.matrix().iter())
        .chain(from.iter())
        .chain(up.iter())
        .all(|v| v.is_finite());
    // A box's axes must be a rotation (the fields are public).
    let m = b.rotation.matrix();
    let orthonormal = (m.transpose() * m - phalanx_math::na::Matrix3::identity()).amax() < 1e-6
        && (m.determinant() - 1.0).abs() < 1e-6;
    let up = Unit::try_new(*up, 1e-12).filter(|_| finite && orthonormal).ok_or(Error::InvalidParameter {
        name: "box",
        value: f64::NAN,
        reason: "the box (its axes a rotation), the hand's position and the table's normal must be finite, the normal non-zero",
    })?;
    let ([_, y, z], [_, shortest, _]) = ordered_axes(b, &up, from);
    // The approach direction is −z (from the hand into the object).
    let approach = -z;
    let mode = if approach.dot(&up) <= -TOP_DOWN_COS {
        GraspMode::Pinch
    } else {
        GraspMode::Power
    };
    let bins = match mode {
        GraspMode::Pinch => pinch,
        GraspMode::Power => power,
    };
    let shortest_mm = shortest * 1e3;
    let bin = bins.bin(shortest_mm)?;
    Ok(GraspPlan {
        centre: b.centre,
        // Right-handed with z the approach: x runs along the longest edge.
        orientation: Rotation3::from_basis_unchecked(&[y.cross(&approach), y, approach]),
        mode,
        shortest_mm,
        bin,
        motor_input: bins.motor_input(shortest_mm)?,
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use phalanx_math::na::UnitQuaternion;

    fn bins(mode: GraspMode) -> SizeBins<usize> {
        crate::presets::soft_hand::size_bins(mode, [0, 1, 2, 3, 4]).unwrap()
    }

    fn upright_box(size: [f64; 3], yaw: f64) -> Obb {
        Obb {
            centre: Point3::new(0.2, 0.1, size[2] / 2.0),
            rotation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw).to_rotation_matrix(),
            half_extents: Vector3::from(size) / 2.0,
        }
    }

    #[test]
    fn a_flat_box_from_above_is_pinched_across_its_shortest_edge() {
        // The jello box: 90 × 35 × 75 mm standing; its middle edge is the
        // height, so the hand comes down from above: pinch.
        let b = upright_box([0.09, 0.035, 0.075], 0.4);
        let above = Point3::new(0.2, 0.1, 0.5);
        let p = plan_grasp(
            &b,
            &Vector3::z(),
            &above,
            &bins(GraspMode::Power),
            &bins(GraspMode::Pinch),
        )
        .unwrap();
        assert_eq!(p.mode, GraspMode::Pinch);
        assert!((p.shortest_mm - 35.0).abs() < 1e-9);
        assert_eq!(p.bin, 1); // [30.4, 45.8) mm
        let m = p.orientation.matrix();
        assert!((m.column(2).into_owned() - -Vector3::z()).norm() < 1e-12); // approach downwards
        // y across the 35 mm edge, x along the 90 mm one.
        let b_axes = b.rotation.matrix();
        assert!(m.column(1).dot(&b_axes.column(1)).abs() > 1.0 - 1e-12);
        assert!(m.column(0).dot(&b_axes.column(0)).abs() > 1.0 - 1e-12);
        assert!((m.determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_standing_can_is_power_grasped_from_the_side() {
        // The red chip can standing: its two short edges are 75.6 mm and its
        // middle one too, so the approach is horizontal: power, bin 3.
        let b = upright_box([0.0756, 0.0756, 0.16], 0.0);
        let side = Point3::new(0.2, -0.4, 0.08);
        let p = plan_grasp(
            &b,
            &Vector3::z(),
            &side,
            &bins(GraspMode::Power),
            &bins(GraspMode::Pinch),
        )
        .unwrap();
        assert_eq!((p.mode, p.bin), (GraspMode::Power, 3));
        assert!(p.orientation.matrix().column(2).z.abs() < 1e-12);
    }

    #[test]
    fn a_ball_is_pinched_from_above() {
        // Section IV-C: the tennis ball is approached towards the table.
        let ball = upright_box([0.066, 0.0665, 0.0662], 0.3);
        let side = Point3::new(0.2, -0.4, 0.05);
        let p = plan_grasp(
            &ball,
            &Vector3::z(),
            &side,
            &bins(GraspMode::Power),
            &bins(GraspMode::Pinch),
        )
        .unwrap();
        assert_eq!((p.mode, p.bin), (GraspMode::Pinch, 3));
    }

    proptest::proptest! {
        #[test]
        fn hostile_boxes_give_an_error_or_a_finite_plan(
            v in phalanx_testkit::hostile_vec(10),
            yaw in -4.0..4.0f64,
        ) {
            let b = Obb {
                centre: Point3::new(v[0], v[1], v[2]),
                rotation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw).to_rotation_matrix(),
                half_extents: Vector3::new(v[3], v[4], v[5]),
            };
            let from = Point3::new(v[6], v[7], v[8]);
            if let Ok(p) = plan_grasp(&b, &Vector3::new(0.0, v[9], 1.0), &from, &bins(GraspMode::Power), &bins(GraspMode::Pinch)) {
                proptest::prop_assert!(p.orientation.matrix().iter().all(|x| x.is_finite()));
                proptest::prop_assert!(p.bin < 5 && p.shortest_mm.is_finite());
            }
        }
    }

    #[test]
    fn objects_outside_the_hand_are_refused() {
        let power = bins(GraspMode::Power);
        let pinch = bins(GraspMode::Pinch);
        let side = Point3::new(0.2, -0.4, 0.05);
        let drum = upright_box([0.12, 0.12, 0.1], 0.0);
        assert!(matches!(
            plan_grasp(&drum, &Vector3::z(), &side, &power, &pinch),
            Err(Error::SizeOutOfRange { side: "above", .. })
        ));
        let pen = upright_box([0.14, 0.01, 0.01], 0.0);
        assert!(matches!(
            plan_grasp(&pen, &Vector3::z(), &side, &power, &pinch),
            Err(Error::SizeOutOfRange { side: "below", .. })
        ));
        assert!(plan_grasp(&pen, &Vector3::zeros(), &side, &power, &pinch).is_err());
        let skewed = Obb {
            rotation: Rotation3::from_matrix_unchecked(phalanx_math::na::Matrix3::from_element(
                f64::NAN,
            )),
            ..pen
        };
        assert!(plan_grasp(&skewed, &Vector3::z(), &side, &power, &pinch).is_err());
        assert!(
            plan_grasp(
                &pen,
                &Vector3::z(),
                &Point3::new(f64::NAN, 0.0, 0.0),
                &power,
                &pinch
            )
            .is_err()
        );
    }
}
