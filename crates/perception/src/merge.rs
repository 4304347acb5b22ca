//! Merging two calibrated views of a table top: the registration that
//! works where features do not.
//!
//! Two depth views placed by hand–eye calibration and the arm's forward
//! kinematics (Eq. 22 of the soft-hand paper) start a few
//! centimetres and degrees apart. ICP on the whole clouds fails there: the
//! table is most of both, matches itself under any shift along it and
//! holds the views wherever they start. FPFH matching fails too on
//! man-made objects, whose cylinders and box faces repeat the same
//! feature everywhere. What works, and is what this does:
//!
//! 1. fit the table in each view (RANSAC), its top the side its camera
//!    sees, and turn and lift the second so that the two tables coincide,
//!    which settles tilt and height;
//! 2. point-to-plane ICP on the points off the table only, with the match
//!    gate shrinking from 6 cm to 4 mm, pairs weighed down near the gate
//!    and those whose normals disagree left out (one camera sees an
//!    object's front, the other its back), which settles the shift and
//!    turn along the table;
//! 3. keep the start instead when it fits the objects better than the
//!    end (from a good start the coarse stages may wander and not come
//!    back), and say whether the result passes a stated check
//!    ([`MergeCheck`]).

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use crate::icp::{Icp, IcpMetric, IcpReport, Matcher};
use crate::plane::{Plane, Ransac};
use phalanx_math::na::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// One depth view: its cloud in the world frame, where calibration and
/// the arm's kinematics put it (Eq. 22 of the soft-hand paper), and the camera's position
/// there, which the normals and the table's top face.
#[derive(Debug, Clone, Copy)]
pub struct DepthView<'a> {
    /// Points in the world frame, m.
    pub cloud: &'a PointCloud,
    /// The camera's position in the world frame, m.
    pub eye: Point3<f64>,
}

/// Settings of [`TableTopMerge::register`].
#[derive(Debug, Clone, PartialEq)]
pub struct TableTopMerge {
    /// The table fit of each view.
    pub table: Ransac,
    /// Points farther than this from their table count as objects, m.
    pub object_height: f64,
    /// Match gates of the object-only ICP, coarse to fine, m.
    pub gates: Vec<f64>,
    /// Object points whose normals differ by more than this (rad) are
    /// not matched: one camera sees an object's front, the other its back.
    pub max_normal_angle: f64,
    /// Neighbours of each object point for its normal.
    pub normal_neighbours: usize,
    /// What a merge must show to be [`MergeStatus::Converged`].
    pub check: MergeCheck,
}

/// The check of a merge, on the objects (the table matches itself under
/// any shift along it, so only the objects tell a good merge from a bad
/// one): at the end, at least `min_object_fitness` of the second view's
/// object points lie within `gate` of the first's, at an RMS distance of
/// at most `max_object_rmse`.
///
/// | setting | default | unit | why |
/// | --- | --- | --- | --- |
/// | `gate` | 0.01 | m | a voxel of the pipeline |
/// | `min_object_fitness` | 0.35 | share | the test scene's views, from opposite sides, reach 0.6 at the truth and 0.31 at 2 cm / 2° off |
/// | `max_object_rmse` | 0.006 | m | depth noise at a metre plus a voxel's spread |
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MergeCheck {
    /// The match gate of the check, m.
    pub gate: f64,
    /// Least share of the second view's object points matched.
    pub min_object_fitness: f64,
    /// Largest RMS distance of those matches, m.
    pub max_object_rmse: f64,
}

impl Default for MergeCheck {
    fn default() -> Self {
        Self {
            gate: 0.01,
            min_object_fitness: 0.35,
            max_object_rmse: 0.006,
        }
    }
}

impl Default for TableTopMerge {
    /// Tables within 1 cm, objects above 1 cm, gates 6, 4, 2.5, 1.5, 1,
    /// 0.6 and 0.4 cm, normals within 60° from 12 neighbours, the default
    /// [`MergeCheck`].
    fn default() -> Self {
        Self {
            table: Ransac::default(),
            object_height: 0.01,
            gates: vec![0.06, 0.04, 0.025, 0.015, 0.01, 0.006, 0.004],
            max_normal_angle: 60f64.to_radians(),
            normal_neighbours: 12,
            check: MergeCheck::default(),
        }
    }
}

/// How a merge ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MergeStatus {
    /// The result passes the [`MergeCheck`].
    Converged,
    /// It does not: the views are too far apart to start from, or do not
    /// show the same objects. [`MergeReport::pose`] is the best found,
    /// not to be trusted.
    CheckFailed,
}

/// What [`TableTopMerge::register`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeReport {
    /// The pose taking the second view onto the first: the last stage's,
    /// or the start's (the tables made to coincide) when that fits the
    /// objects better.
    pub pose: Isometry3<f64>,
    /// Whether it passes the check.
    pub status: MergeStatus,
    /// Share of the second view's object points within the check's gate
    /// of the first's, at `pose`.
    pub object_fitness: f64,
    /// RMS distance of those matches, m.
    pub object_rmse: f64,
    /// Share of the first view's object points those matches reach.
    pub object_overlap: f64,
    /// After the tables were made to coincide.
    pub tables_aligned: Isometry3<f64>,
    /// The first view's table, its normal towards the objects.
    pub table: Plane,
    /// The object-only ICP, one report per gate.
    pub stages: Vec<IcpReport>,
}

/// The table plane of a view with its normal towards the camera, which
/// sees the table's top: a count of points on either side would let a
/// few stray points (flying pixels under the table) turn it over.
fn table_of(view: &DepthView<'_>, ransac: &Ransac) -> Result<Plane> {
    let fit = ransac.fit_plane(view.cloud.points())?;
    let height = fit.plane.distance(&view.eye);
    if height.abs() <= ransac.threshold {
        return Err(Error::InvalidParameter {
            name: "eye",
            value: height,
            reason: "the camera lies in its table's plane (within the fit's threshold): it cannot see the top",
        });
    }
    Ok(if height > 0.0 {
        fit.plane
    } else {
        Plane {
            normal: -fit.plane.normal,
            d: -fit.plane.d,
        }
    })
}

impl TableTopMerge {
    /// The pose taking `second` onto `first`, both in the world frame as
    /// calibration put them.
    ///
    /// # Errors
    ///
    /// As [`Ransac::fit_plane`] and [`Icp::register`];
    /// [`Error::InvalidParameter`] for no gates, a bad object height,
    /// normal angle or check, or a camera on its table's plane;
    /// [`Error::TooFewPoints`] when a view has nothing off its table. A
    /// merge that ran but fails its check is `Ok` with
    /// [`MergeStatus::CheckFailed`].
    pub fn register(&self, first: DepthView<'_>, second: DepthView<'_>) -> Result<MergeReport> {
        phalanx_math::check::positive("object_height", self.object_height)?;
        phalanx_math::check::positive("check gate", self.check.gate)?;
        phalanx_math::check::positive("max_object_rmse", self.check.max_object_rmse)?;
        phalanx_math::check::in_range(
            "min_object_fitness",
            self.check.min_object_fitness,
            (0.0, 1.0),
            "a share, in [0, 1]",
        )?;
        phalanx_math::check::all_finite("eye", first.eye.iter().chain(second.eye.iter()))?;
        if self.gates.is_empty() {
            return Err(Error::InvalidParameter {
                name: "gates",
                value: 0.0,
                reason: "needs at least one ICP gate",
            });
        }
        let (ta, tb) = (
            table_of(&first, &self.table)?,
            table_of(&second, &self.table)?,
        );
        // Turn the second table's normal onto the first's, then lift it.
        let turn = UnitQuaternion::rotation_between(&tb.normal, &ta.normal).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), core::f64::consts::PI)
        });
        let lift = (tb.d - ta.d) * ta.normal.into_inner();
        let tables_aligned = Isometry3::from_parts(Translation3::from(lift), turn);
        let objects = |c: &PointCloud, t: &Plane| {
            let keep: Vec<usize> = (0..c.len())
                .filter(|&i| t.distance(&c.points()[i]) > self.object_height)
                .collect();
            c.select(&keep)
        };
        let (oa, ob) = (objects(first.cloud, &ta), objects(second.cloud, &tb));
        if oa.len() < self.normal_neighbours.max(3) || ob.len() < self.normal_neighbours.max(3) {
            return Err(Error::TooFewPoints {
                what: "table-top merge (points off the table)",
                needed: self.normal_neighbours.max(3),
                got: oa.len().min(ob.len()),
            });
        }
        let oa = oa.estimate_normals(self.normal_neighbours, &first.eye)?;
        let ob = ob.estimate_normals(self.normal_neighbours, &second.eye)?;
        let mut pose = tables_aligned;
        let mut stages = Vec::with_capacity(self.gates.len());
        let onto_objects = Matcher::new(&oa)?;
        for &gate in &self.gates {
            let icp = Icp {
                metric: IcpMetric::PointToPlane,
                max_distance: gate,
                max_iterations: 30,
                max_normal_angle: Some(self.max_normal_angle),
                tukey: true,
                ..Icp::default()
            };
            let stage = icp.register_on(&onto_objects, &ob, &pose)?;
            pose = stage.pose;
            stages.push(stage);
        }
        // From a good start the coarse stages may wander and not come
        // back: keep the start when it fits the objects better than the
        // end, by what the last stage lowers.
        let check = Icp {
            max_distance: self.check.gate,
            max_normal_angle: Some(self.max_normal_angle),
            ..Icp::default()
        };
        let last = Icp {
            max_distance: self.gates[self.gates.len() - 1],
            max_normal_angle: Some(self.max_normal_angle),
            ..Icp::default()
        };
        let cost = |pose: &Isometry3<f64>| last.plane_cost_on(&onto_objects, &ob, pose);
        if cost(&tables_aligned) < cost(&pose) {
            pose = tables_aligned;
        }
        let seen = check.measure_on(&onto_objects, &ob, &pose);
        let passes = seen.fitness >= self.check.min_object_fitness
            && seen.inlier_rmse <= self.check.max_object_rmse;
        Ok(MergeReport {
            pose,
            status: if passes {
                MergeStatus::Converged
            } else {
                MergeStatus::CheckFailed
            },
            object_fitness: seen.fitness,
            object_rmse: seen.inlier_rmse,
            object_overlap: seen.overlap,
            tables_aligned,
            table: ta,
            stages,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::scene::{DepthCamera, Scene};
    use phalanx_math::na::Point3;

    const EYES: [Point3<f64>; 2] = [Point3::new(0.05, -0.7, 0.55), Point3::new(0.45, 0.5, 0.6)];

    /// The two views of the soft-hand scene in the world frame, where
    /// calibration puts them, at 240 × 180 pixels.
    fn views(flying: f64) -> [PointCloud; 2] {
        let scene = Scene::table_top();
        [0, 1].map(|k| {
            let pose = DepthCamera::look_at(EYES[k], Point3::origin()).unwrap();
            let camera = DepthCamera {
                width: 240,
                height: 180,
                focal: 217.0,
                flying,
                ..DepthCamera::vga(pose)
            };
            scene
                .render(&camera, 1 + k as u64)
                .unwrap()
                .cloud
                .transform(&pose)
        })
    }

    /// The merge of the second view, moved by `slip`, onto the first, on
    /// `voxel` clouds; and how far its pose is from undoing the slip (mm,
    /// degrees).
    fn merge(
        views: &[PointCloud; 2],
        slip: &Isometry3<f64>,
        voxel: f64,
    ) -> (MergeReport, f64, f64) {
        let first = views[0].voxel_down_sample(voxel).unwrap();
        let second = views[1].transform(slip).voxel_down_sample(voxel).unwrap();
        let r = TableTopMerge::default()
            .register(
                DepthView {
                    cloud: &first,
                    eye: EYES[0],
                },
                DepthView {
                    cloud: &second,
                    eye: slip * EYES[1],
                },
            )
            .unwrap();
        let e = r.pose * slip;
        let (mm, deg) = (
            e.translation.vector.norm() * 1e3,
            e.rotation.angle().to_degrees(),
        );
        (r, mm, deg)
    }

    fn slip(cm: f64, deg: f64) -> Isometry3<f64> {
        let d = cm / 100.0 / 3f64.sqrt();
        Isometry3::new(
            Vector3::new(d, -d, d),
            Vector3::new(0.0, 0.0, deg.to_radians()),
        )
    }

    #[test]
    fn from_the_truth_the_merge_stays_there() {
        // The coarse stages once walked 17 mm away from a perfect start.
        let (r, mm, deg) = merge(&views(0.0), &Isometry3::identity(), 0.005);
        assert_eq!(r.status, MergeStatus::Converged);
        assert!(mm <= 1.0 && deg <= 0.1, "{mm} mm, {deg}°");
        assert!(r.object_fitness >= 0.35 && r.object_overlap > 0.0, "{r:?}");
    }

    #[test]
    fn two_views_off_by_5_cm_and_10_degrees_are_merged() {
        let views = views(0.0);
        let s = slip(5.0, 10.0);
        for voxel in [0.005, 0.01] {
            let (r, mm, deg) = merge(&views, &s, voxel);
            assert_eq!(r.status, MergeStatus::Converged, "{voxel}");
            assert!(mm <= 3.0 && deg <= 0.5, "{voxel}: {mm} mm, {deg}°");
        }
        // Whole-cloud ICP from the same start stays far off.
        let first = views[0]
            .voxel_down_sample(0.005)
            .unwrap()
            .estimate_normals(20, &EYES[0])
            .unwrap();
        let second = views[1].transform(&s).voxel_down_sample(0.005).unwrap();
        let naive = Icp {
            metric: IcpMetric::PointToPlane,
            max_distance: 0.05,
            max_iterations: 60,
            ..Icp::default()
        }
        .register(&second, &first, &Isometry3::identity())
        .unwrap();
        let e = s * naive.pose;
        assert!(
            e.translation.vector.norm() > 0.01 || e.rotation.angle() > 2f64.to_radians(),
            "{e:?}"
        );
    }

    #[test]
    fn flying_pixels_do_not_turn_the_table_over() {
        // 1 % of pixels at a wrong depth, most of them under the table:
        // a count of points on each side once put the table's top below.
        let views = views(0.01);
        for (cm, deg) in [(0.0, 0.0), (5.0, 10.0)] {
            let (r, mm, err) = merge(&views, &slip(cm, deg), 0.01);
            assert!(r.table.normal.z > 0.99, "{:?}", r.table);
            assert!(
                r.status == MergeStatus::CheckFailed || (mm <= 5.0 && err <= 0.5),
                "{cm} cm: {mm} mm, {err}°, {:?}",
                r.status
            );
        }
    }

    #[test]
    fn a_start_too_far_off_is_not_called_converged() {
        let (r, mm, deg) = merge(&views(0.0), &slip(20.0, 45.0), 0.01);
        assert!(
            r.status == MergeStatus::CheckFailed || (mm <= 5.0 && deg <= 0.5),
            "{mm} mm, {deg}°: {r:?}"
        );
        assert!(r.object_fitness < 0.35 || mm <= 5.0);
    }

    #[test]
    fn bad_settings_are_refused() {
        let views = views(0.0);
        let view = |c| DepthView {
            cloud: c,
            eye: EYES[0],
        };
        let bad = [
            TableTopMerge {
                gates: Vec::new(),
                ..TableTopMerge::default()
            },
            TableTopMerge {
                check: MergeCheck {
                    min_object_fitness: 1.5,
                    ..MergeCheck::default()
                },
                ..TableTopMerge::default()
            },
        ];
        for m in bad {
            assert!(m.register(view(&views[0]), view(&views[1])).is_err());
        }
        let nowhere = DepthView {
            cloud: &views[1],
            eye: Point3::new(f64::NAN, 0.0, 0.0),
        };
        assert!(
            TableTopMerge::default()
                .register(view(&views[0]), nowhere)
                .is_err()
        );
        let level = DepthView {
            cloud: &views[1],
            eye: Point3::new(0.3, 0.2, 0.0),
        };
        assert!(matches!(
            TableTopMerge::default().register(view(&views[0]), level),
            Err(Error::InvalidParameter { name: "eye", .. })
        ));
    }
}
