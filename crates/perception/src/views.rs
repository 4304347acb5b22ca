//! Merging two calibrated views of a table top: the registration that
//! works where features do not.
//!
//! Two depth views placed by hand–eye calibration and the arm's forward
//! kinematics (Eq. 22 of 003_ec059cf30876ebd3.txt) start a few
//! centimetres and degrees apart. ICP on the whole clouds fails there: the
//! table is most of both, matches itself under any shift along it and
//! holds the views wherever they start. FPFH matching fails too on
//! man-made objects, whose cylinders and box faces repeat the same
//! feature everywhere. What works, and is what this does:
//!
//! 1. fit the table in each view (RANSAC) and turn and lift the second so
//!    that the two tables coincide, which settles tilt and height;
//! 2. ICP on the points off the table only, point to point, with the
//!    match gate shrinking from 6 cm to 4 mm, which settles the shift and
//!    turn along the table;
//! 3. point-to-plane ICP on everything within the last gate, the final
//!    polish.

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use crate::icp::{Icp, IcpMetric, IcpReport, Matcher};
use crate::plane::{Plane, Ransac};
use phalanx_math::na::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Settings of [`TableTopMerge::register`].
#[derive(Debug, Clone, PartialEq)]
pub struct TableTopMerge {
    /// The table fit of each view.
    pub table: Ransac,
    /// Points farther than this from their table count as objects, m.
    pub object_height: f64,
    /// Match gates of the object-only ICP, coarse to fine, m.
    pub gates: Vec<f64>,
    /// The final point-to-plane ICP (its gate is the last of `gates`).
    pub polish: Icp,
}

impl Default for TableTopMerge {
    /// Tables within 1 cm, objects above 1 cm, gates 6, 4, 2.5, 1.5, 1,
    /// 0.6 and 0.4 cm, 60 point-to-plane iterations.
    fn default() -> Self {
        Self {
            table: Ransac::default(),
            object_height: 0.01,
            gates: vec![0.06, 0.04, 0.025, 0.015, 0.01, 0.006, 0.004],
            polish: Icp {
                metric: IcpMetric::PointToPlane,
                max_distance: 0.01,
                max_iterations: 60,
                tolerance: 1e-7,
                rmse_change: 1e-6,
            },
        }
    }
}

/// What [`TableTopMerge::register`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeReport {
    /// The pose taking the second view onto the first.
    pub pose: Isometry3<f64>,
    /// After the tables were made to coincide.
    pub tables_aligned: Isometry3<f64>,
    /// The first view's table, its normal towards the objects.
    pub table: Plane,
    /// The object-only ICP, one report per gate.
    pub stages: Vec<IcpReport>,
    /// The final point-to-plane ICP.
    pub polish: IcpReport,
}

/// The table plane of a view with its normal towards the objects.
fn table_of(cloud: &PointCloud, ransac: &Ransac) -> Result<Plane> {
    let fit = ransac.fit_plane(cloud.points())?;
    let above = cloud
        .points()
        .iter()
        .map(|p| fit.plane.distance(p))
        .filter(|d| d.abs() > ransac.threshold)
        .sum::<f64>();
    Ok(if above >= 0.0 {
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
    /// calibration put them; `first` needs normals for the final step.
    ///
    /// # Errors
    ///
    /// As [`Ransac::fit_plane`] and [`Icp::register`];
    /// [`Error::InvalidParameter`] for no gates or a bad object height;
    /// [`Error::TooFewPoints`] when a view has nothing off its table.
    pub fn register(&self, first: &PointCloud, second: &PointCloud) -> Result<MergeReport> {
        phalanx_math::check::positive("object_height", self.object_height)?;
        if self.gates.is_empty() {
            return Err(Error::InvalidParameter {
                name: "gates",
                value: 0.0,
                reason: "needs at least one ICP gate",
            });
        }
        let (ta, tb) = (
            table_of(first, &self.table)?,
            table_of(second, &self.table)?,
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
        let (oa, ob) = (objects(first, &ta), objects(second, &tb));
        if oa.is_empty() || ob.is_empty() {
            return Err(Error::TooFewPoints {
                what: "table-top merge (points off the table)",
                needed: 1,
                got: oa.len().min(ob.len()),
            });
        }
        let mut pose = tables_aligned;
        let mut stages = Vec::with_capacity(self.gates.len());
        let onto_objects = Matcher::new(&oa)?;
        for &gate in &self.gates {
            let icp = Icp {
                max_distance: gate,
                max_iterations: 30,
                ..Icp::default()
            };
            let stage = icp.register_on(&onto_objects, &ob, &pose)?;
            pose = stage.pose;
            stages.push(stage);
        }
        let polish = Icp {
            max_distance: self.gates[self.gates.len() - 1],
            ..self.polish
        }
        .register(second, first, &pose)?;
        Ok(MergeReport {
            pose: polish.pose,
            tables_aligned,
            table: ta,
            stages,
            polish,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::scene::{DepthCamera, Scene};
    use phalanx_math::na::Point3;

    #[test]
    fn two_views_off_by_5_cm_and_10_degrees_are_merged() {
        let scene = Scene::table_top_003();
        let eyes = [Point3::new(0.05, -0.7, 0.55), Point3::new(0.45, 0.5, 0.6)];
        let camera = |eye: &Point3<f64>| {
            let pose = DepthCamera::look_at(*eye, Point3::origin()).unwrap();
            DepthCamera {
                width: 240,
                height: 180,
                focal: 217.0,
                ..DepthCamera::vga(pose)
            }
        };
        let (ca, cb) = (camera(&eyes[0]), camera(&eyes[1]));
        let (va, vb) = (scene.render(&ca, 1).unwrap(), scene.render(&cb, 2).unwrap());
        let slip = Isometry3::new(
            Vector3::new(0.03, -0.03, 0.028),
            Vector3::new(0.0, 0.0, 10f64.to_radians()),
        );
        let first = va
            .cloud
            .transform(&ca.pose)
            .voxel_down_sample(0.005)
            .unwrap()
            .estimate_normals(20, &eyes[0])
            .unwrap();
        let second = vb
            .cloud
            .transform(&(slip * cb.pose))
            .voxel_down_sample(0.005)
            .unwrap();
        let r = TableTopMerge::default().register(&first, &second).unwrap();
        // The pose that undoes the slip.
        let e = slip * r.pose;
        assert!(
            e.translation.vector.norm() < 0.004 && e.rotation.angle() < 0.5f64.to_radians(),
            "{e:?}"
        );
        // Whole-cloud ICP from the same start stays far off.
        let naive = Icp {
            metric: IcpMetric::PointToPlane,
            max_distance: 0.05,
            max_iterations: 60,
            tolerance: 1e-7,
            rmse_change: 1e-6,
        }
        .register(&second, &first, &Isometry3::identity())
        .unwrap();
        let e = slip * naive.pose;
        assert!(
            e.translation.vector.norm() > 0.01 || e.rotation.angle() > 2f64.to_radians(),
            "{e:?}"
        );
    }
}
